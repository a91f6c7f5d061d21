"""Files of the prediction cache (`reach.cache`): the folder, the key's ingredients and atomic entry files.

An entry file (`.npz`, read with allow_pickle=False) holds `key` (the table's SHA-256), `index` (the belief
interval), `lo` and `hi` (its ends), `times` (relative prediction times, s), `format`, and the T geometries as
WKB: the bytes concatenated in `wkb` (uint8) and their boundaries in `offsets` (T + 1 int64). Every file is
written to a temporary name in the same folder and renamed over the target (`os.replace`), so a reader sees the
old file or the new one, never half of one.
"""
from __future__ import annotations

import hashlib
import os
import tempfile
from functools import lru_cache
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon

#: Bumped whenever the file layout or the meaning of an entry changes.
FORMAT_VERSION = 1
# modules whose source determines the sets: their bytes are part of every key, so a changed solver never
# serves a stale table
SOURCES = ("bafrs.py", "bafrs_kernels.py", "bafrs_system.py", "bafrs_tables.py", "belief_checks.py",
           "belief_resolution.py", "beliefs.py", "grid.py", "models.py", "angles.py", "wrapped_normal.py",
           "model_inputs.py", "human_model.py", "intrinsic.py", "rational_irrational_human.py", "occupancy.py",
           "occupancy_from_grid.py", "occupancy_serialisation.py", "polygonal.py", "contours.py", "circumscribed.py",
           "grid_edges.py", "reach_disk.py", "schemes.py", "stencils.py", "cell_hamiltonian.py", "narrowband.py",
           "padded_dissipation.py", "settings.py", "solution.py", "solver.py", "solver_outputs.py", "xy_margin.py", "systems.py",
           "predictor.py",
           "cache.py", "cache_entries.py", "rigid_motion.py", "heading_view.py", "cache_store.py",
           "bafrs_inputs.py", "bafrs_window.py", "bafrs_defaults.py", "bafrs_initial_values.py",
           "bafrs_belief_margins.py", "lost_parts.py")


def default_cache_dir() -> Path:
    """The folder of the prediction tables.

    Returns
    -------
    pathlib.Path
        `$SAFEPLAN_CACHE`, else `$XDG_CACHE_HOME/safeplan`, else `~/.cache/safeplan`.
    """
    env = os.environ.get("SAFEPLAN_CACHE")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg).expanduser() if xdg else Path.home() / ".cache") / "safeplan"


@lru_cache(maxsize=1)
def source_digest() -> str:
    """SHA-256 (hex) of the source files in `SOURCES`."""
    h = hashlib.sha256()
    here = Path(__file__).resolve().parent
    for name in SOURCES:
        h.update(name.encode())
        h.update((here / name).read_bytes())
    return h.hexdigest()


@lru_cache(maxsize=1)
def library_version() -> str:
    """The installed safeplan distribution's version, or "unknown" for a source checkout."""
    try:
        from importlib.metadata import version
        return version("safeplan")
    except Exception:  # noqa: BLE001 - not installed: the source digest still keys the tables
        return "unknown"


def atomic_write(path: Path, write) -> None:
    """Call write(binary file) on a temporary file next to `path`, then rename it to `path` (OSError on failure;
    the temporary file is removed)."""
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_entry(path: Path, key: str, index: int, lo: float, hi: float, times: np.ndarray, geoms) -> None:
    """Write one table entry atomically (the folder is created if needed); OSError when it cannot be written."""
    parts = [shapely.to_wkb(g) for g in geoms]
    offsets = np.concatenate([[0], np.cumsum([len(b) for b in parts])]).astype(np.int64)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda fh: np.savez(
        fh, key=np.array(key), index=np.array(index), lo=np.array(lo), hi=np.array(hi), times=times,
        format=np.array(FORMAT_VERSION), wkb=np.frombuffer(b"".join(parts), dtype=np.uint8), offsets=offsets))


def read_entry(path: Path, key: str, index: int, times: np.ndarray) -> list:
    """The geometries of an entry file; ValueError (or the reader's own error) when the file is damaged or
    belongs to another table, interval or set of times."""
    with np.load(path, allow_pickle=False) as f:
        ok = (str(f["key"]) == key and int(f["index"]) == index and np.array_equal(f["times"], times)
              and int(f["format"]) == FORMAT_VERSION)
        blob, offsets = f["wkb"], f["offsets"]
    if not ok:
        raise ValueError("its key, interval or times are not this entry's")
    if offsets.shape != (len(times) + 1,) or offsets[0] != 0 or offsets[-1] != len(blob) \
            or np.any(np.diff(offsets) <= 0):
        raise ValueError("its geometry offsets are inconsistent")
    raw = blob.tobytes()
    geoms = list(shapely.from_wkb([raw[offsets[k]:offsets[k + 1]] for k in range(len(times))]))
    if not all(isinstance(g, (Polygon, MultiPolygon)) for g in geoms):
        raise ValueError("it holds geometries that are not polygons")
    return geoms
