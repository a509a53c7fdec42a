"""Shared test fixtures and settings."""

import os

import matplotlib

matplotlib.use("Agg")

# CI runs slow scenarios in a short form; a developer can run the long form with RADOPT_SHORT=0.
SHORT = os.environ.get("RADOPT_SHORT", "1") != "0"
