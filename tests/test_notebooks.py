"""The teaching notebooks run top to bottom in a fresh kernel (jupytext script -> nbclient).

The notebooks are executed two at a time (each in its own ``python3`` kernel, the venv's
interpreter) by a module fixture; each test then checks one notebook's outcome. A warm run takes
10-25 s per notebook; the per-cell timeout (300 s) leaves room for numba compiling the kernels
into an empty cache on a fresh clone.
"""

from __future__ import annotations

import os
import time
import traceback
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import jupytext
import nbclient
import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("[0-9][0-9]_*.py"))


def _execute(path: Path) -> tuple[object, float, str]:
    nb = jupytext.read(path)
    client = nbclient.NotebookClient(
        nb, kernel_name="python3", timeout=300, resources={"metadata": {"path": str(path.parent)}}
    )
    start = time.perf_counter()
    try:
        client.execute()  # raises CellExecutionError on the first failing cell
        error = ""
    except Exception:
        error = traceback.format_exc(limit=1)[-4000:]
    return nb, time.perf_counter() - start, error


@pytest.fixture(scope="module")
def executed():
    workers = max(1, min(2, os.cpu_count() or 1))
    with ThreadPoolExecutor(workers) as ex:
        return dict(zip(NOTEBOOKS, ex.map(_execute, NOTEBOOKS), strict=True))


def test_there_are_notebooks():
    assert len(NOTEBOOKS) >= 4, NOTEBOOKS
    for path in NOTEBOOKS:
        nb = jupytext.read(path)
        assert nb.metadata.get("kernelspec", {}).get("name") == "python3", path.name
        assert nb.cells[0].cell_type == "markdown", path.name


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs(executed, path):
    nb, seconds, error = executed[path]
    assert not error, error
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(c.execution_count for c in code)
    errors = [o for c in code for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors
    print(f"{path.name}: {seconds:.1f} s")
