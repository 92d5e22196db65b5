"""Checked-in URDF models, installed as the package ``physics.urdf`` (see README.md)."""
