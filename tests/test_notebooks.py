"""Every notebook in notebooks/ runs top to bottom without an error, writes only into its
results/ folder, and is stored as make_notebooks.py generates it, executed (outputs kept)."""

import importlib.util
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

HERE = Path(__file__).parent.parent / "notebooks"
NOTEBOOKS = sorted(HERE.glob("*.ipynb"))
MAX_BYTES = 1_500_000
"""A stored notebook (outputs included) stays below this size."""


def _generator():
    spec = importlib.util.spec_from_file_location("make_notebooks", HERE / "make_notebooks.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_executes(path, tmp_path, monkeypatch):
    """Each notebook run top to bottom in a kernel of its own. The long ones: 03 ~60 s (three
    OCP solves, the first compile of the thermal OCP library at substeps 2 in the suite), 06
    ~30 s (a Dask campaign); the rest 9-20 s, mostly a kernel start and a closed loop."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(path, as_version=4)
    NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    ).execute()
    errors = [
        o
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.get("outputs", [])
        if o.get("output_type") == "error"
    ]
    assert not errors
    # everything it wrote is under results/ (ignored by git), in the notebook's own folder
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]
    assert [p.name for p in (tmp_path / "results").iterdir()] == [path.stem]


def test_the_stored_notebooks_are_the_generated_ones_executed():
    gen = _generator()
    assert sorted(s.name for s in gen.NOTEBOOKS) == [p.name for p in NOTEBOOKS]
    gitignore = (HERE.parent / ".gitignore").read_text().splitlines()
    assert "results/" in gitignore  # where the notebooks write (notebooks/results/...)
    for spec in gen.NOTEBOOKS:
        stored = nbformat.read(HERE / spec.name, as_version=4)
        fresh = gen.build(spec)
        assert [c.source for c in stored.cells] == [c.source for c in fresh.cells], (
            f"{spec.name} differs from make_notebooks.py: run "
            f"`python notebooks/make_notebooks.py --execute {spec.name}`"
        )
        code = [c for c in stored.cells if c.cell_type == "code"]
        # executed and saved with outputs, in order, without errors
        assert [c.execution_count for c in code] == list(range(1, len(code) + 1)), spec.name
        outs = [o for c in code for o in c.outputs]
        assert any(o.output_type in ("stream", "execute_result", "display_data") for o in outs)
        assert not any(o.output_type == "error" for o in outs), spec.name
        assert (HERE / spec.name).stat().st_size < MAX_BYTES, spec.name
        # each notebook checks its key numbers: assert cells that compare numbers
        asserts = [c for c in code if "\nassert " in "\n" + c.source]
        assert asserts and any(("<" in c.source or "==" in c.source) for c in asserts), spec.name


def test_notebooks_that_draw_store_their_figures():
    for name in ("01_paper_reproduction", "02_allocation", "04_closed_loop_mpc"):
        nb = nbformat.read(HERE / f"{name}.ipynb", as_version=4)
        pngs = [
            o for c in nb.cells for o in c.get("outputs", []) if "image/png" in o.get("data", {})
        ]
        assert pngs, name
