"""The documentation: the mkdocs site builds in strict mode (no broken link, anchor or API reference), the README is
a short front door whose links resolve, nothing points outside the repository, and the benchmarks' results pages
carry their command, date and machine."""
from __future__ import annotations

import argparse
import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DOCS = REPO / "docs"


def doc_files():
    return [REPO / "README.md"] + sorted(p for p in DOCS.rglob("*.md") if "notebooks" not in p.parts)


def notebooks():
    return sorted((REPO / "notebooks").glob("*.ipynb"))


def test_mkdocs_build_strict(tmp_path):
    for mod in ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python", "mkdocs_jupyter"):
        pytest.importorskip(mod, reason="the docs extra is not installed: pip install -e '.[docs]'")
    site = tmp_path / "site"
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--config-file",
                           str(REPO / "mkdocs.yml"), "--site-dir", str(site)],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    warnings = [line for line in proc.stderr.splitlines() if "WARNING" in line or "ERROR" in line]
    assert proc.returncode == 0, "mkdocs build --strict failed:\n" + "\n".join(warnings or [proc.stderr[-3000:]])
    # the generated API reference really holds the docstrings, and the notebooks are rendered
    api = (site / "api" / "reach_predictors" / "index.html").read_text()
    assert "BAFRSPredictor" in api and "predict" in api
    assert (site / "notebooks" / "prediction_analysis" / "index.html").is_file()
    assert (site / "results" / "sweep" / "index.html").is_file()


def test_readme_is_a_short_front_door():
    text = (REPO / "README.md").read_text()
    assert len(text.splitlines()) <= 250
    assert "make demo" in text and "make test" in text


LINK = re.compile(r"\]\(([^)\s]+)\)")


@pytest.mark.parametrize("page", doc_files(), ids=lambda p: str(p.relative_to(REPO)))
def test_relative_links_resolve(page):
    """Every relative link (and image) of the README and of the doc pages points at a file of the repository."""
    missing = []
    for target in LINK.findall(page.read_text()):
        if re.match(r"^[a-z]+:", target) or target.startswith("#"):
            continue
        path = (page.parent / target.split("#")[0]).resolve()
        if not path.exists():
            missing.append(target)
    assert not missing, f"{page.relative_to(REPO)}: links to missing files: {missing}"


#: What a user's checkout does not have: the team's reference folder and notes, and this machine's folders
#: (spelled in pieces so that this file does not name them itself).
OUTSIDE = ("../" + "shared", "DESIGN" + ".md", "/t" + "mp/", "/wo" + "rk/")


def source_files():
    """Code, tests, shipped scenario and sweep files and benchmarks (they are read by users too)."""
    files = []
    for folder, pattern in (("reach", "*.py"), ("safeplan", "*.py"), ("safeplan", "*.toml"), ("tests", "*.py"),
                            ("benchmarks", "*.py"), ("examples", "*.py")):
        files += sorted((REPO / folder).rglob(pattern))
    return [f for f in files if "__pycache__" not in f.parts]


@pytest.mark.parametrize("page", doc_files() + notebooks(), ids=lambda p: str(p.relative_to(REPO)))
def test_nothing_outside_the_repository(page):
    """Users get the repository alone: no reference to the team's reference material or temporary folders."""
    text = page.read_text()
    for bad in OUTSIDE:
        assert bad not in text, f"{page.relative_to(REPO)} refers to {bad!r}"


def test_no_source_file_points_outside_the_repository():
    found = [f"{f.relative_to(REPO)}: {bad}" for f in source_files() for bad in OUTSIDE[:2]
             if bad in f.read_text(errors="replace")]
    assert not found, found


def load_common():
    spec = importlib.util.spec_from_file_location("bench_common", REPO / "benchmarks" / "_common.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_results_page_has_command_date_machine_and_table(tmp_path):
    common = load_common()
    import numpy
    rows = [{"case": "a|b", "median_s": 0.012345, "steps": 60, "note": None},
            {"case": "c", "median_s": 1.5, "steps": 120, "note": "x"}]
    text = common.results_page("bench_x", [("solve times", rows, {"runs": 7})], description="What it measures.")
    lines = text.splitlines()
    assert lines[0] == "# bench_x"
    # the thread settings of the environment (if any) come first, then the command
    assert any(re.match(r"^\| command \| `([A-Z_]+=\S+ )*python ", line) for line in lines)
    assert any(re.match(r"^\| date \| \d{4}-\d\d-\d\d \d\d:\d\d UTC \|$", line) for line in lines)
    assert f"| numpy | {numpy.__version__} |" in lines
    assert any(line.startswith("| logical cores | ") for line in lines)
    assert "## solve times" in lines and "Settings: `runs=7`" in lines
    header = next(line for line in lines if line.startswith("| case"))
    assert [c.strip() for c in header.strip("|").split("|")] == ["case", "median_s", "steps", "note"]
    body = [line for line in lines if line.startswith("| a\\|b") or line.startswith("| c ")]
    assert len(body) == 2 and "0.01235" in body[0] and "| 1.5 " in body[1]   # 4 significant digits, pipe escaped
    assert text.rstrip().endswith("What it measures.")


def test_write_docs_only_with_the_flag(tmp_path):
    common = load_common()
    p = argparse.ArgumentParser()
    common.add_docs_option(p)
    assert common.write_docs(p.parse_args([]), "bench_x", [("t", [{"a": 1}], {})]) is None
    assert not list(tmp_path.iterdir())
    common.EMITTED.clear()
    common.emit("first table", [{"a": 1.0}], as_json=False)
    common.emit("second table", [{"b": 2}], as_json=False, meta={"k": "v"})
    path = common.write_docs(p.parse_args(["--write-docs", str(tmp_path)]), "bench_x", description="doc")
    assert path == tmp_path / "bench_x.md"
    text = path.read_text()
    assert text.index("## first table") < text.index("## second table")     # every emitted table, in order
    assert p.parse_args(["--write-docs"]).write_docs == str(REPO / "docs" / "results")


def test_command_line_names_the_script_and_the_thread_settings(monkeypatch):
    common = load_common()
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.delenv("NUMBA_THREADING_LAYER", raising=False)
    monkeypatch.setenv("NUMBA_NUM_THREADS", "1")
    script = REPO / "benchmarks" / "bench_reach.py"
    assert common.command_line([str(script), "--runs", "7", "a b"]) == \
        "NUMBA_NUM_THREADS=1 python benchmarks/bench_reach.py --runs 7 'a b'"
    monkeypatch.delenv("NUMBA_NUM_THREADS")
    assert common.command_line([str(script)]) == "python benchmarks/bench_reach.py"
