"""The NLP planner's solver machinery: the shared solver pair, the lean IPOPT settings and the compiled core.

Each option is checked against an independent reference: a planner that builds its own solvers (sharing), IPOPT's
and CasADi's defaults (lean_ipopt), the SX functions (compiled), and every plan is verified by the exact check.
"""
from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import box

from reach import Occupancy
from safeplan import NLPPlanner
from safeplan.plan import PlanStatus, check_trajectory, make_problem
from safeplan.planners import nlp_compiled, nlp_solver


def crossing():
    """A person crossing the robot's way to (3, 0): disks of radius 0.3 m moving down x = 1.5 at 0.5 m/s."""
    ts = np.arange(0.0, 5.0, 0.1)
    return Occupancy.from_disks(ts, np.column_stack([np.full(len(ts), 1.5), 1.2 - 0.5 * ts]), 0.3)


def receding(planner, steps=4, replan=0.5):
    """Plan `steps` times, each from the previous plan's state at t0 + replan (the closed loop's receding
    horizon); returns the plans."""
    planner.reset()
    state, plans = np.array([0.0, 0.0, 0.0, 0.3]), []
    occ, obstacle = crossing(), box(2.0, 0.8, 2.6, 1.4)
    for k in range(steps):
        t0 = k * replan
        plan = planner.plan(state, (3.0, 0.0), obstacles=[obstacle], humans=[occ], t0=t0)
        plans.append(plan)
        x = plan.state_at(t0 + replan)
        state = np.array([x[0], x[1], x[2], plan.control_at(t0 + replan)[0]])
    return plans


def verified(planner, plan) -> bool:
    """The exact check of the plan, run again here."""
    problem = make_problem(planner.robot, plan.states[0], (3.0, 0.0), [box(2.0, 0.8, 2.6, 1.4)], [crossing()],
                           plan.times[0])
    return check_trajectory(planner.robot, problem, plan.times, plan.controls).collision_free


def test_planners_of_equal_settings_share_one_solver_pair_and_plan_alike():
    nlp_solver.clear_shared()
    a, b = NLPPlanner(), NLPPlanner()
    own = NLPPlanner(reuse_solver=False)
    assert a._solvers is b._solvers                   # built once
    assert own._solvers is not a._solvers
    assert NLPPlanner(max_iter=81)._solvers is not a._solvers    # other settings, other solvers
    shared_plans, own_plans = receding(a), receding(own)
    for p_own, p_a in zip(own_plans, shared_plans):
        assert p_own.status == p_a.status
        np.testing.assert_array_equal(p_own.controls, p_a.controls)
    # the other sharing planner solves something else in between: a's receding horizon is unchanged (each
    # planner keeps its own warm start; a solve depends only on its inputs)
    assert b.plan([0, 0, 0, 0.3], (1.0, 2.0), humans=[crossing()]).ok
    for p, q in zip(receding(a), own_plans):
        np.testing.assert_array_equal(p.controls, q.controls)


def test_shared_store_is_bounded():
    nlp_solver.clear_shared()
    for k in range(nlp_solver.SHARED_LIMIT + 2):
        NLPPlanner(max_iter=60 + k)
    assert len(nlp_solver._SHARED) == nlp_solver.SHARED_LIMIT


def test_lean_ipopt_options_and_their_override():
    lean = nlp_solver.ipopt_options(80, 10.0, 1e-3, True, {})
    default = nlp_solver.ipopt_options(80, 10.0, 1e-3, False, {})
    assert lean["ipopt.mumps_scaling"] == 0 and lean["ipopt.mumps_permuting_scaling"] == 0 and lean["no_nlp_grad"]
    assert not any(k in default for k in ("ipopt.mumps_scaling", "ipopt.mumps_permuting_scaling", "no_nlp_grad"))
    assert nlp_solver.ipopt_options(80, 10.0, 1e-3, True, {"ipopt.mumps_scaling": 77})["ipopt.mumps_scaling"] == 77
    warm = nlp_solver.warm_options(lean, 1e-5, 40, {})
    assert warm["ipopt.max_iter"] == 40 and warm["ipopt.mumps_scaling"] == 0


def test_lean_ipopt_reaches_the_optimum_of_the_default_settings():
    """MUMPS's scaling changes the linear algebra, not the NLP: both settings converge to the same plan (within
    IPOPT's tolerance), and both plans pass the exact check."""
    lean, default = NLPPlanner(lean_ipopt=True), NLPPlanner(lean_ipopt=False, reuse_solver=False)
    for p, q in zip(receding(lean), receding(default)):
        assert p.status == q.status and p.status in (PlanStatus.OK, PlanStatus.FALLBACK)
        assert verified(lean, p) and verified(default, q)
        np.testing.assert_allclose(p.states[:, :2], q.states[:, :2], atol=0.02)


SMALL = {"horizon": 0.6, "dt": 0.2, "grid_size": 8, "obstacle_grid_size": 8}   # a small NLP: compiles in seconds


@pytest.fixture(scope="module")
def compiled_cache(tmp_path_factory):
    if nlp_compiled.find_compiler() is None:
        pytest.skip("no C compiler")
    return tmp_path_factory.mktemp("nlp-cache")


def test_compiled_core_plans_exactly_as_the_sx_core(compiled_cache, monkeypatch):
    monkeypatch.setenv("SAFEPLAN_CACHE", str(compiled_cache))
    nlp_solver.clear_shared()
    compiled = NLPPlanner(compiled=True, **SMALL)
    assert compiled.compiled_status.startswith(("compiled", "loaded")), compiled.compiled_status
    library = compiled.compiled_status.split("(", 1)[1].rstrip(")")
    assert library.startswith(str(compiled_cache / "nlp"))
    sx = NLPPlanner(**SMALL)
    assert sx.compiled_status.startswith("not compiled")
    for p, q in zip(receding(compiled, steps=3, replan=0.2), receding(sx, steps=3, replan=0.2)):
        assert p.status == q.status
        np.testing.assert_allclose(p.controls, q.controls, rtol=0, atol=1e-7)
    # a later planner (a new process, here a cleared store) loads the library instead of compiling
    nlp_solver.clear_shared()
    again = NLPPlanner(compiled=True, **SMALL)
    assert again.compiled_status == f"loaded ({library})"


def test_a_failed_compile_keeps_the_sx_core(tmp_path, monkeypatch):
    monkeypatch.setenv("SAFEPLAN_CACHE", str(tmp_path))
    nlp_solver.clear_shared()
    monkeypatch.setattr(nlp_compiled, "find_compiler", lambda: "/bin/false")
    planner = NLPPlanner(compiled=True, **SMALL)
    assert planner.compiled_status.startswith("not compiled: /bin/false failed"), planner.compiled_status
    assert not list((tmp_path / "nlp").glob("*.so"))
    reference = NLPPlanner(reuse_solver=False, **SMALL)
    p, q = receding(planner, steps=2, replan=0.2), receding(reference, steps=2, replan=0.2)
    for a, b in zip(p, q):
        np.testing.assert_array_equal(a.controls, b.controls)
    nlp_solver.clear_shared()
    monkeypatch.setattr(nlp_compiled, "find_compiler", lambda: None)
    assert NLPPlanner(compiled=True, **SMALL).compiled_status == ("not compiled: no C compiler (cc, gcc or clang) "
                                                                   "on the PATH")


def test_compile_core_refuses_a_library_that_does_not_reproduce_the_functions(tmp_path, monkeypatch):
    """A library whose functions differ from the SX ones (here: a stale file under the expected name) is not used."""
    import casadi as ca
    if nlp_compiled.find_compiler() is None:
        pytest.skip("no C compiler")
    x = ca.SX.sym("x")
    good, other = ca.Function("f_core", [x], [x * x]), ca.Function("f_core", [x], [x * x + 1])
    funcs, status = nlp_compiled.compile_core([other], folder=tmp_path)
    assert status.startswith("compiled")
    stale = status.split("(", 1)[1].rstrip(")")
    # the library of `other` under the name `good` would get
    monkeypatch.setattr(nlp_compiled.hashlib, "sha256", lambda data: type("H", (), {
        "hexdigest": lambda self: stale.rsplit("_", 1)[1].split(".")[0]})())
    funcs, status = nlp_compiled.compile_core([good], folder=tmp_path)
    assert funcs[0] is good and "does not reproduce" in status
