"""Figure creation and saving without pyplot: works under any backend and leaves it alone.

Figures are ``matplotlib.figure.Figure`` objects (not registered with pyplot, so nothing pops
up and nothing needs closing); ``save_figure`` renders them to PNG with the Agg canvas.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

GAS_COLOURS = {"He": "tab:blue", "Ar": "tab:orange", "N2": "tab:green"}


def new_blank_figure(size=(7.0, 4.5)) -> Figure:
    """A new figure with no axes (size in inches), independent of pyplot and its backend."""
    return Figure(figsize=size)


def new_figure(nrows: int = 1, ncols: int = 1, *, size=(7.0, 4.5), **kw):
    """A new (figure, axes) pair with a grid on every axis."""
    fig = new_blank_figure(size)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    for ax in axes.flat:
        ax.grid(True, which="both", alpha=0.3)
    return fig, (axes[0, 0] if nrows * ncols == 1 else axes)


def save_figure(fig, path: str | Path, *, dpi: int = 150) -> Path:
    """Save as PNG (150 dpi), creating the folder if needed; return the path.

    A figure title (suptitle) gets its own strip above the axes.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if fig.get_suptitle():
        inch = 0.45 / fig.get_figheight()  # the title's strip: 0.45 in
        fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - inch))
    else:
        fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    return path
