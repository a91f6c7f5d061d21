"""The NLP's SX core functions compiled to C, cached on disk: `NLPPlanner(compiled=True)`.

CasADi evaluates an SX function in its virtual machine; the same function as compiled C is about 1.6 times as
fast, and the planner's core functions (cost, rows, their Jacobian and Lagrangian Hessian) are a quarter to a
third of an IPOPT solve. `compile_core` writes the four functions' C code (`casadi.CodeGenerator`), compiles it once
with the system's C compiler into a shared library named by the SHA-256 of the code and the compiler command,
in `<cache>/nlp/` (`<cache>` = `$SAFEPLAN_CACHE`, else `$XDG_CACHE_HOME/safeplan`, else `~/.cache/safeplan`),
and loads it (`casadi.external`). Later planners (in any process) with the same structure load the library
without compiling. Compiling takes tens of seconds (once per structure and machine); the library is written
to a temporary name and renamed, so processes compiling at once never load a half-written file.

Whatever goes wrong (no compiler, a compiler error, a library that does not load or does not reproduce the
SX functions' values at a test point) the SX functions are kept and the reason is reported
(`NLPPlanner.compiled_status`): the plans are the same either way, only slower.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

#: The compiler flags (-O1: most of -O2's speed for a fraction of its compile time on this large code).
FLAGS = ("-O1", "-fPIC", "-shared")
#: Longest compile accepted (s); a slower compile is abandoned and the SX functions kept.
COMPILE_TIMEOUT = 900.0


def cache_folder() -> Path:
    """The folder of the compiled libraries: `<cache>/nlp` (see the module docstring)."""
    env = os.environ.get("SAFEPLAN_CACHE")
    if env:
        base = Path(env).expanduser()
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = (Path(xdg).expanduser() if xdg else Path.home() / ".cache") / "safeplan"
    return base / "nlp"


def find_compiler() -> str | None:
    """The C compiler: `$CC` if set and found, else cc, gcc or clang on the PATH; None when there is none."""
    for name in ([os.environ["CC"]] if os.environ.get("CC") else []) + ["cc", "gcc", "clang"]:
        path = shutil.which(name)
        if path:
            return path
    return None


def _agrees(compiled: list, functions: list) -> bool:
    """Whether the compiled functions reproduce the SX ones at a random point (relative 1e-9)."""
    rng = np.random.default_rng(0)
    for c, f in zip(compiled, functions):
        args = [rng.uniform(0.5, 1.5, f.sparsity_in(i).shape) for i in range(f.n_in())]
        for a, b in zip(c(*args) if f.n_out() > 1 else [c(*args)], f(*args) if f.n_out() > 1 else [f(*args)]):
            a, b = np.asarray(ca.DM(a)), np.asarray(ca.DM(b))
            if a.shape != b.shape or not np.allclose(a, b, rtol=1e-9, atol=1e-12, equal_nan=True):
                return False
    return True


def compile_core(functions: list, folder: Path | None = None) -> tuple[list, str]:
    """The functions as compiled C (loaded from the cache or compiled now), or the functions themselves.

    Parameters
    ----------
    functions : list of casadi.Function
        SX functions with distinct names.
    folder : pathlib.Path or None, optional
        Where the libraries live; None (default): `cache_folder()`.

    Returns
    -------
    tuple of (list of casadi.Function, str)
        The functions to use (compiled, or the given ones when compiling failed) and what happened: "compiled
        (<library>)", "loaded (<library>)" or "not compiled: <reason>".
    """
    compiler = find_compiler()
    if compiler is None:
        return functions, "not compiled: no C compiler (cc, gcc or clang) on the PATH"
    try:
        gen = ca.CodeGenerator("safeplan_nlp_core.c")
        for f in functions:
            gen.add(f)
        code = gen.dump()
    except RuntimeError as exc:  # CasADi cannot generate code for these functions
        return functions, f"not compiled: code generation failed ({type(exc).__name__}: {exc})"
    digest = hashlib.sha256("\n".join([code, compiler, *FLAGS]).encode()).hexdigest()[:20]
    folder = Path(folder) if folder is not None else cache_folder()
    library = folder / f"safeplan_nlp_{digest}.so"
    how = "loaded"
    if not library.exists():
        how = "compiled"
        try:
            folder.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(dir=folder, prefix=".build-") as tmp:
                source = Path(tmp) / "safeplan_nlp_core.c"
                source.write_text(code)
                built = Path(tmp) / library.name
                run = subprocess.run([compiler, *FLAGS, str(source), "-o", str(built), "-lm"], capture_output=True,
                                     text=True, timeout=COMPILE_TIMEOUT, check=False)
                if run.returncode != 0:
                    return functions, (f"not compiled: {compiler} failed (exit {run.returncode}): "
                                       f"{run.stderr.strip()[:300]}")
                os.replace(built, library)
        except (OSError, subprocess.SubprocessError) as exc:
            return functions, f"not compiled: {type(exc).__name__}: {exc}"
    try:
        compiled = [ca.external(f.name(), str(library)) for f in functions]
    except RuntimeError as exc:  # a library that does not load
        return functions, f"not compiled: {library} did not load ({type(exc).__name__}: {exc})"
    if not _agrees(compiled, functions):
        return functions, f"not compiled: {library} does not reproduce the SX functions"
    return compiled, f"{how} ({library})"
