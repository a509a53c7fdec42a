"""Shared plotting set-up: a non-interactive backend and one figure style."""

from radopt.plotting.style import new_figure, save_figure

__all__ = ["new_figure", "save_figure"]
