"""H at scattered cells for a system that only evaluates its Hamiltonian on boxes (the narrow band's fallback)."""
from __future__ import annotations

import numpy as np

from .grid import Grid


def hamiltonian_on_cells(system, grid: Grid, cells: np.ndarray, t: float, p: np.ndarray) -> np.ndarray:
    """H at scattered cells for a system that only has `hamiltonian(grid, box, t, p)`.

    cells (n,) flat C-order grid indices, p (ndim, n). The costates are scattered into their bounding box
    (zeros elsewhere; H is evaluated pointwise), H is evaluated there and gathered back: (n,).
    """
    if len(cells) == 0:
        return np.zeros(0)
    idx = np.unravel_index(cells, grid.shape)
    box = tuple(slice(int(i.min()), int(i.max()) + 1) for i in idx)
    bshape = tuple(b.stop - b.start for b in box)
    local = np.ravel_multi_index(tuple(i - b.start for i, b in zip(idx, box)), bshape)
    pb = np.zeros((grid.ndim, int(np.prod(bshape))))
    pb[:, local] = p
    h = np.asarray(system.hamiltonian(grid, box, t, pb.reshape((grid.ndim,) + bshape)), dtype=float)
    return np.broadcast_to(h, bshape).reshape(-1)[local]
