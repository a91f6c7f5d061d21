"""The BA-FRS Hamiltonian kernel against a direct NumPy evaluation of its definition.

H(z, p) = drift(z, p) + max over the allowed headings j and speeds s in [v_lo, v_hi] of [s p_xy . e_j + sum_k p_Pk gamma P+_k(u_j)], with
P+_k(u_j) = P_k L_k(u_j) / sum_i P_i L_i(u_j), the allowed headings those whose window-maximum mixture reaches δ
(all of them where none does), drift = sum_k p_Pk (rate (ref_k - P_k) - gamma P_k). The reference below is
written from that definition in float64, cell by cell; the kernels work in float32 on vectorised heading loops
and walk the cells incrementally, so they are checked on the band path (scattered and shuffled cells, runs
crossing the end of the belief axis; with the per-cell tables kept between calls on the same cells, and without)
and on the box path, for two and three hypotheses.
"""
import numpy as np
import pytest

import reach
from reach.bafrs_system import BAFRSSystem
from reach.beliefs import MixingToward


def reference_hamiltonian(system, cells, p):
    """H at flat grid indices `cells` (n,) for costates p (ndim, n), in float64 from the definition."""
    grid, K = system.grid, system.K
    idx = np.unravel_index(cells, grid.shape)
    out = np.empty(len(cells))
    for c in range(len(cells)):
        P = np.array([np.clip(system.baxes[k, idx[2 + k][c]], 0.0, 1.0) for k in range(K - 1)])
        if P.sum() > 1.0:
            P = P / P.sum()
        P = np.append(P, 1.0 - P.sum())
        q = idx[0][c] * grid.shape[1] + idx[1][c]
        m = P @ system.Lc[q]            # (nh,) the mixture at the heading samples
        mm = P @ system.Lm[q]           # its window maxima
        allowed = mm >= system.delta
        if not allowed.any():
            allowed[:] = True
        # speed in [v_lo, v_hi]: s p_xy . e_j is linear in s, its maximum at one end of the band
        val = np.maximum(p[0, c] * system.ev[0] + p[1, c] * system.ev[1],
                         p[0, c] * system.evlo[0] + p[1, c] * system.evlo[1])
        drift = 0.0
        for k in range(K - 1):
            val = val + p[2 + k, c] * system.gamma * P[k] * system.Lc[q, k] / m
            drift += p[2 + k, c] * (system.mix_rate * (system.mix_ref[k] - P[k]) - system.gamma * P[k])
        out[c] = drift + val[allowed].max()
    return out


def two_goal_system(delta=0.1, intrinsic=None):
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    grid = reach.Grid((-2.0, -2.0, 0.0), (2.0, 2.0, 1.0), (21, 19, 17))
    return BAFRSSystem(human, grid, delta, gamma=1.3, n_headings=72, intrinsic=intrinsic)


def three_goal_system():
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0), (-2.0, 0.5)], speed=0.8, sigma=np.pi / 5)
    grid = reach.Grid((-1.5, -1.5, 0.0, 0.0), (1.5, 1.5, 1.0, 1.0), (9, 11, 7, 7))
    return BAFRSSystem(human, grid, 0.08, gamma=0.7, n_headings=40)


def speed_band_system():
    human = reach.RationalIrrationalHuman(sigma=0.4, speed=1.2, nominal_heading=0.3, min_speed=0.3)
    grid = reach.Grid((-2.0, -2.0, 0.0), (2.0, 2.0, 1.0), (17, 21, 15))
    return BAFRSSystem(human, grid, 0.1, gamma=1.0, n_headings=48)


def scale(system):
    return max(np.abs(system.ev).max(), system.gamma) * 4.0


@pytest.mark.parametrize("make", [two_goal_system, three_goal_system,
                                  lambda: two_goal_system(delta=5.0),
                                  lambda: two_goal_system(intrinsic=MixingToward((0.3, 0.7), 0.4)),
                                  speed_band_system],
                         ids=["two-goals", "three-goals-4d", "no-heading-likely", "mixing", "speed-band"])
def test_band_kernel_matches_the_definition(make):
    system = make()
    grid = system.grid
    rng = np.random.default_rng(3)
    # runs along the last axis (as the band gives them, some crossing into the next row), then shuffled cells
    starts = rng.choice(grid.size - 12, 40, replace=False)
    runs = np.unique(np.concatenate([np.arange(s, s + rng.integers(1, 12)) for s in starts]))
    for tabulate in (True, False):
        system.tabulate = tabulate
        for cells in (runs, runs, rng.permutation(runs), runs[5:]):  # the same cells twice: the tables are kept
            p = rng.normal(size=(grid.ndim, len(cells)))
            got = system.hamiltonian_cells(grid, cells.astype(np.int64), 0.0, np.ascontiguousarray(p))
            np.testing.assert_allclose(got, reference_hamiltonian(system, cells, p), rtol=0,
                                       atol=1e-5 * scale(system))
    assert system._tables.builds == 3


@pytest.mark.parametrize("make", [two_goal_system, three_goal_system, speed_band_system],
                         ids=["two-goals", "three-goals-4d", "speed-band"])
def test_box_kernel_matches_the_definition(make):
    system = make()
    grid = system.grid
    box = tuple(slice(1, n - 2) for n in grid.shape)
    bshape = tuple(b.stop - b.start for b in box)
    p = np.random.default_rng(4).normal(size=(grid.ndim,) + bshape)
    got = system.hamiltonian(grid, box, 0.0, p).reshape(-1)
    cells = np.ravel_multi_index(np.indices(bshape).reshape(grid.ndim, -1)
                                 + np.array([b.start for b in box])[:, None], grid.shape)
    ref = reference_hamiltonian(system, cells, p.reshape(grid.ndim, -1))
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-5 * scale(system))
