"""Shared test settings."""

from __future__ import annotations

from hypothesis import HealthCheck, settings


def property_settings(max_examples: int):
    """Deterministic, modest property runs: CI must not depend on a random seed."""
    return settings(
        max_examples=max_examples,
        deadline=None,
        derandomize=True,
        database=None,  # no replay of examples saved by earlier runs: CI sees the same set
        suppress_health_check=[HealthCheck.too_slow],
    )
