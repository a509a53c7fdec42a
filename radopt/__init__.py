"""radopt: attitude control of small spacecraft with radiometric actuators."""

__version__ = "0.1.0"
