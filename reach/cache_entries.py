"""The table of a `reach.CachedBAFRSPredictor`: its entries (the canonical sets of one belief interval each), solved
once, kept in memory for the process and on disk for every process (`reach.cache_store`).

`CacheTableEntries` is the part of `CachedBAFRSPredictor` that finds, solves, reads and writes entries; the
predictor (`reach.cache`) holds the parameters, the key and the lookup.
"""
from __future__ import annotations

import json
import time as _time
import warnings
from pathlib import Path

import numpy as np
import shapely

from .cache_store import atomic_write, read_entry, write_entry
from .errors import ReachWarning
from .polygonal import as_polygonal as _as_polygonal
from .reach_disk import reach_disk
from .rigid_motion import grow

# in-memory tables shared by every predictor of a process: key -> {entry index: list of canonical geometries}
_MEMORY: dict = {}
_MEMORY_MAX = 64


class CacheTableEntries:
    """The entries of a prediction table (a base class of `reach.CachedBAFRSPredictor`).

    It relies on the predictor's attributes: `edges` (belief_intervals + 1,) P(rational) edges of the intervals,
    `belief_intervals`, `_entry_solver` (the direct solver of an entry), `direct`, `containment_margin` (m),
    `clip_to_reach`, `persist`, `cache_dir`, `_params`, and its `cache_key(times)` and `relative_times(times)`.
    """

    def _solve_entry(self, rel: np.ndarray, i: int) -> list:
        """The canonical sets (origin, heading 0) of entry i at relative times rel: T shapely geometries."""
        mid = 0.5 * (self.edges[i] + self.edges[i + 1])
        occ = self._entry_solver.predict((0.0, 0.0), (mid, 1.0 - mid), rel)
        sets = grow(occ.sets, self.containment_margin)
        if self.clip_to_reach:
            radii = self.direct.r0 + self.direct.human.speed * rel
            sets = [g if g.is_empty else _as_polygonal(g.intersection(reach_disk((0.0, 0.0), r)))
                    for g, r in zip(sets, radii)]
        return sets

    def _entry_path(self, key: str, i: int) -> Path:
        return self.cache_dir / "bafrs" / key / f"entry{i:04d}.npz"

    def _table(self, key: str) -> dict:
        table = _MEMORY.get(key)
        if table is None:
            if len(_MEMORY) >= _MEMORY_MAX:
                _MEMORY.pop(next(iter(_MEMORY)))
            table = _MEMORY[key] = {}
        return table

    def _entry(self, rel: np.ndarray, key: str, i: int) -> tuple[list, str]:
        """Entry i's canonical geometries and where they came from ("memory", "disk" or "built")."""
        table = self._table(key)
        geoms = table.get(i)
        if geoms is not None:
            return geoms, "memory"
        path = self._entry_path(key, i)
        if self.persist and path.exists():
            geoms = self._read(path, key, i, rel)
            if geoms is not None:
                table[i] = geoms
                return geoms, "disk"
        geoms = self._solve_entry(rel, i)
        table[i] = geoms
        if self.persist:
            self._write(path, key, i, rel, geoms)
        return geoms, "built"

    def _read(self, path: Path, key: str, i: int, rel: np.ndarray):
        """The geometries of an entry file, or None (with a warning) when it is unreadable or not this entry's."""
        try:
            return read_entry(path, key, i, rel)
        except Exception as exc:  # noqa: BLE001 - any damage means: rebuild, never trust
            warnings.warn(f"prediction cache entry {path} is unreadable or stale ({exc}); it is rebuilt",
                          ReachWarning, stacklevel=4)
            return None

    def _write(self, path: Path, key: str, i: int, rel: np.ndarray, geoms: list) -> None:
        """Write an entry (and the table's params.json) atomically; warn once and go on when it cannot be."""
        try:
            write_entry(path, key, i, float(self.edges[i]), float(self.edges[i + 1]), rel, geoms)
            meta = path.parent / "params.json"
            if not meta.exists():
                text = json.dumps({**self._params, "times": rel.tolist()}, indent=1, sort_keys=True)
                atomic_write(meta, lambda fh: fh.write(text.encode()))
        except OSError as exc:
            if not self._warned_io:
                warnings.warn(f"prediction cache folder {self.cache_dir} is not writable ({exc}); tables are kept "
                              f"in memory only", ReachWarning, stacklevel=4)
                self._warned_io = True

    def build(self, times, processes: int = 1) -> dict:
        """Compute (or load) every entry of the table for these prediction times.

        Parameters
        ----------
        times : array_like, shape (T,)
            Prediction times, s (only times - times[0] matters).
        processes : int
            Worker processes for the missing entries (> 1 solves them in parallel).

        Returns
        -------
        dict
            Entry counts "memory", "disk" and "built" (where each entry came from) and "seconds" (wall time, s).
        """
        rel = self.relative_times(times)
        key = self.cache_key(times)
        t0 = _time.perf_counter()
        counts = {"memory": 0, "disk": 0, "built": 0}
        missing = []
        table = self._table(key)
        for i in range(self.belief_intervals):
            if i in table:
                counts["memory"] += 1
            elif self.persist and self._entry_path(key, i).exists() and \
                    (g := self._read(self._entry_path(key, i), key, i, rel)) is not None:
                table[i] = g
                counts["disk"] += 1
            else:
                missing.append(i)
        if missing and int(processes) > 1:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor
            with ProcessPoolExecutor(max_workers=int(processes),
                                     mp_context=multiprocessing.get_context("spawn")) as pool:
                results = pool.map(_solve_entry_wkb, [(self, rel, i) for i in missing])
                for i, wkbs in zip(missing, results):
                    geoms = list(shapely.from_wkb(wkbs))
                    table[i] = geoms
                    if self.persist:
                        self._write(self._entry_path(key, i), key, i, rel, geoms)
        else:
            for i in missing:
                self._entry(rel, key, i)
        counts["built"] = len(missing)
        counts["seconds"] = _time.perf_counter() - t0
        return counts


def _solve_entry_wkb(args) -> list:
    """Worker of `CachedBAFRSPredictor.build`: one entry's canonical sets as WKB bytes."""
    predictor, rel, i = args
    return [shapely.to_wkb(g) for g in predictor._solve_entry(rel, i)]
