"""Shared test fixtures and settings."""

import matplotlib

matplotlib.use("Agg")
