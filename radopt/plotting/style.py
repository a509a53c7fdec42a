"""Figure creation and saving with the Agg backend (no screen needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

GAS_COLOURS = {"He": "tab:blue", "Ar": "tab:orange", "N2": "tab:green"}


def new_figure(nrows: int = 1, ncols: int = 1, *, size=(7.0, 4.5), **kw):
    """A new (figure, axes) pair with a grid on every axis."""
    fig, axes = plt.subplots(nrows, ncols, figsize=size, squeeze=False, **kw)
    for ax in axes.flat:
        ax.grid(True, which="both", alpha=0.3)
    return fig, (axes[0, 0] if nrows * ncols == 1 else axes)


def save_figure(fig, path: str | Path) -> Path:
    """Save as PNG (150 dpi), create the folder if needed, close the figure; return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path
