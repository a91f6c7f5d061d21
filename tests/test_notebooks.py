"""Every notebook in notebooks/ runs from top to bottom (so none of them rots).

The kernel is this interpreter's own: a temporary kernelspec named "python3" whose command is sys.executable is put
first on JUPYTER_PATH, so a fresh virtual environment needs nothing installed with `ipykernel install`, and a
"python3" kernelspec elsewhere on the machine (pointing at another Python) is never picked up.
SAFEPLAN_QUICK=1 tells the closed-loop notebooks to use short episodes.
"""
import json
import os
import sys
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))


@pytest.fixture(scope="module")
def kernel_env(tmp_path_factory):
    root = tmp_path_factory.mktemp("jupyter")
    spec = root / "kernels" / "python3"
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "Python 3 (safeplan tests)", "language": "python"}))
    old = {k: os.environ.get(k) for k in ("JUPYTER_PATH", "SAFEPLAN_QUICK", "MPLBACKEND")}
    os.environ["JUPYTER_PATH"] = str(root) + (os.pathsep + old["JUPYTER_PATH"] if old["JUPYTER_PATH"] else "")
    os.environ["SAFEPLAN_QUICK"] = "1"
    os.environ["MPLBACKEND"] = "Agg"
    yield
    for k, v in old.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


def test_there_are_notebooks():
    names = {p.name for p in NOTEBOOKS}
    assert {"closed_loop_misspecified_goal.ipynb", "spline_vs_nlp.ipynb"} <= names


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, kernel_env, tmp_path):
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(nb, kernel_name="python3", timeout=600, resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors
