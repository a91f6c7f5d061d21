"""The compiled Hamiltonian of the joint (x, y, belief) analysis system against a plain numpy evaluation of its
definition, H = max (or min) over each cell's heading samples of p_x v cos u + p_y v sin u + p_q q', and the
exact float64 maximum / minimum intrinsics it reduces with."""
import math

import numpy as np
import pytest
from numba import njit

import reach
from reach.analysis.joint_kernels import joint_hamiltonian, joint_hamiltonian_before, maxnum64, minnum64
from reach.analysis.systems import JointBeliefSystem


def reference_hamiltonian(p, start, bshape, ny, qaxis, gq, ev, Ls, Dl, maximise):
    """H at every cell of the box (box order), from the definition, with numpy (one heading axis)."""
    ix = np.arange(bshape[0]) + start[0]
    iy = np.arange(bshape[1]) + start[1]
    iq = np.arange(bshape[2]) + start[2]
    cxy = (ix[:, None] * ny + iy[None, :]).reshape(-1)                      # (nbx nby,)
    q = qaxis[iq][None, :, None]                                             # (1, nbq, 1)
    g = gq[iq][None, :, None]
    pp = p.reshape(3, len(cxy), len(iq))[..., None]                          # (3, nxy, nbq, 1)
    lo, dl = Ls[cxy][:, None, :], Dl[cxy][:, None, :]                         # (nxy, 1, nh)
    qdot = g * dl / np.maximum(lo + q * dl, 1e-300)
    val = pp[0] * ev[cxy, 0][:, None, :] + pp[1] * ev[cxy, 1][:, None, :] + pp[2] * qdot
    return (val.max(axis=-1) if maximise else val.min(axis=-1)).reshape(-1)


def random_tables(rng, nx, ny, nq, nh):
    qaxis = np.linspace(0.0, 1.0, nq)
    gq = 0.7 * qaxis * (1.0 - qaxis)
    u = rng.uniform(-math.pi, math.pi, (nx * ny, nh))
    ev = np.ascontiguousarray(np.stack([0.6 * np.cos(u), 0.6 * np.sin(u)], axis=1))
    Lo = rng.uniform(0.01, 2.0, (nx * ny, nh))
    Ls = rng.uniform(0.01, 2.0, (nx * ny, nh))
    return qaxis, gq, ev, Lo, np.ascontiguousarray(Ls - Lo)


@pytest.mark.parametrize("maximise", [True, False])
@pytest.mark.parametrize("shape, start, bshape, nh", [
    ((5, 4, 7), (0, 0, 0), (5, 4, 7), 13),       # the whole grid, an odd heading count
    ((9, 8, 11), (2, 3, 4), (5, 4, 6), 48),      # a box inside the grid, the default heading count
    ((3, 3, 2), (1, 0, 1), (1, 3, 1), 1),        # one heading, one belief cell
])
def test_kernel_is_the_definition(maximise, shape, start, bshape, nh):
    rng = np.random.default_rng(sum(shape) + nh)
    nx, ny, nq = shape
    qaxis, gq, ev, Lo, Dl = random_tables(rng, nx, ny, nq, nh)
    p = rng.standard_normal((3, int(np.prod(bshape))))
    args = (p, np.array(start, dtype=np.int64), np.array(bshape, dtype=np.int64), ny, qaxis, gq, ev, Lo, Dl,
            maximise)
    want = reference_hamiltonian(*args)
    for kernel in (joint_hamiltonian, joint_hamiltonian_before):
        out = np.full(p.shape[1], np.nan)
        kernel(*args, out)
        scale = np.abs(p).max() * (0.6 + np.abs(gq).max() * np.abs(Dl).max() / 1e-2)
        np.testing.assert_allclose(out, want, rtol=0, atol=1e-14 * scale, err_msg=kernel.__name__)


def test_system_hamiltonian_matches_the_earlier_kernel():
    """The analysis system of the paper's two-goal person, on a coarse grid: H with the kernel in use equals H with
    the earlier kernel (same expression, loop order changed) to rounding, for both controls."""
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=math.pi / 4)
    grid = reach.Grid((-1.0, -1.6, 0.0), (1.6, 1.6, 1.0), (7, 9, 6))
    rng = np.random.default_rng(3)
    p = rng.standard_normal((3,) + grid.shape)
    box = (slice(1, 6), slice(0, 9), slice(2, 6))
    for control in ("max", "min"):
        system = JointBeliefSystem(human, 0, grid, 0.3, control=control, n_headings=24)
        before = system.with_control(control)
        before.hamiltonian_kernel = joint_hamiltonian_before
        pb = np.ascontiguousarray(p[(slice(None),) + box])
        h_new = system.hamiltonian(grid, box, 0.0, pb)
        h_old = before.hamiltonian(grid, box, 0.0, pb)
        assert h_new.shape == pb.shape[1:]
        np.testing.assert_allclose(h_new, h_old, rtol=1e-13, atol=1e-13)
        assert system.hamiltonian_kernel is joint_hamiltonian


@njit
def _maxmin(a, b):
    return maxnum64(a, b), minnum64(a, b)


def test_maxnum_minnum_are_the_exact_maximum_and_minimum():
    rng = np.random.default_rng(0)
    vals = np.concatenate([rng.standard_normal(200) * 10.0 ** rng.integers(-300, 300, 200),
                           [np.inf, -np.inf, 1e-300, -1e-300, 5e-324, 1.0, 1.0]])
    for a in vals[::7]:
        for b in vals:
            hi, lo = _maxmin(a, b)
            assert hi == max(a, b) and lo == min(a, b), (a, b)
    # of a NaN and a number, the number (llvm.maxnum / minnum semantics)
    assert _maxmin(np.nan, 2.0) == (2.0, 2.0)
    assert _maxmin(-3.0, np.nan) == (-3.0, -3.0)
