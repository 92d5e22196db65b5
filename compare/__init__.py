"""Comparison of the models: metrics, Rerun logging, speed sweep and the trailer-xval CLI."""
