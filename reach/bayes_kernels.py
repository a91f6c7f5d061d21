"""The Numba kernels of the Bayesian predictor (`reach.bayes`): one move of a grid of probability masses along
every heading, and point masses put onto the grid, both with bilinear splatting.

A mass that lands between grid nodes is split over the four nodes around it in proportion to the bilinear
weights; mass that lands outside the grid is lost (and counted by `_advect`).
"""
from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def _advect(mass, weights, di, dj, fx, fy, out):
    """One move of every cell's mass along every heading with bilinear splatting; returns the mass that left.

    mass (nx, ny); weights (nx, ny, H) the heading probabilities of each cell (rows sum to one); the move along
    heading h is (di[h] + fx[h], dj[h] + fy[h]) cells, with 0 <= fx, fy < 1. `out` (nx, ny) is overwritten.
    """
    nx, ny = mass.shape
    n_h = weights.shape[2]
    out[:, :] = 0.0
    lost = 0.0
    for i in range(nx):
        for j in range(ny):
            m = mass[i, j]
            if m == 0.0:
                continue
            for h in range(n_h):
                w = m * weights[i, j, h]
                if w == 0.0:
                    continue
                i0 = i + di[h]
                j0 = j + dj[h]
                ax = fx[h]
                ay = fy[h]
                for ci in range(2):
                    ii = i0 + ci
                    wx = ax if ci == 1 else 1.0 - ax
                    for cj in range(2):
                        jj = j0 + cj
                        part = w * wx * (ay if cj == 1 else 1.0 - ay)
                        if 0 <= ii < nx and 0 <= jj < ny:
                            out[ii, jj] += part
                        else:
                            lost += part
    return lost


@njit(cache=True)
def _splat_points(px, py, w, x0, y0, dx, dy, out):
    """Add point masses w at (px, py) (metres) bilinearly onto the grid with origin (x0, y0) and spacing (dx, dy)."""
    nx, ny = out.shape
    for n in range(px.shape[0]):
        fx = (px[n] - x0) / dx
        fy = (py[n] - y0) / dy
        i0 = int(math.floor(fx))  # noqa: RUF046 - an integer for Numba
        j0 = int(math.floor(fy))  # noqa: RUF046 - an integer for Numba
        ax = fx - i0
        ay = fy - j0
        for ci in range(2):
            for cj in range(2):
                ii = i0 + ci
                jj = j0 + cj
                if 0 <= ii < nx and 0 <= jj < ny:
                    out[ii, jj] += w[n] * (ax if ci == 1 else 1.0 - ax) * (ay if cj == 1 else 1.0 - ay)
