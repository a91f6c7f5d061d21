"""IPOPT solvers of `NLPPlanner`'s NLP: the cold and warm nlpsol pair, called through `Function.buffer()`, and the
per-process store that lets planners of equal settings share one built pair.

Building the pair (the symbolic NLP, its derivatives and two nlpsol instances) costs about 0.1 s of CPU;
a sweep makes a new planner for every episode. With `shared=True` (the default of `NLPPlanner(reuse_solver=...)`)
the pair is built once per process and thread for each distinct structure and set of IPOPT settings, and kept
(the most recent `SHARED_LIMIT` of them). Sharing is safe because a solve depends only on its inputs (the
initial point, multipliers, parameters and bounds are all passed anew on every call); the planner keeps its own
warm-start state.
"""
from __future__ import annotations

import threading
from collections import OrderedDict

import casadi as ca
import numpy as np

from .nlp_formulation import Formulation, NLPStructure, formulate

#: How many built solver pairs a process keeps (least recently used dropped first).
SHARED_LIMIT = 4
_SHARED: OrderedDict = OrderedDict()
_LOCK = threading.Lock()


class BufferedSolver:
    """An nlpsol called through `Function.buffer()`: inputs and outputs are numpy arrays shared with CasADi
    (no conversion; converting the tens of thousands of grid values to a DM costs milliseconds per call).

    Parameters
    ----------
    solver : casadi.Function
        The nlpsol.
    """

    def __init__(self, solver: ca.Function):
        self.solver = solver
        self.inputs = {n: np.zeros(solver.numel_in(i)) for i, n in enumerate(solver.name_in())}
        self.outputs = {n: np.zeros(solver.numel_out(i)) for i, n in enumerate(solver.name_out())}
        self._buffer, self._trigger = solver.buffer()
        for i, n in enumerate(solver.name_in()):
            self._buffer.set_arg(i, memoryview(self.inputs[n]))
        for i, n in enumerate(solver.name_out()):
            self._buffer.set_res(i, memoryview(self.outputs[n]))

    def solve(self, **args) -> tuple[dict, dict]:
        """Solve with the given inputs (x0, p, lbx, ubx, lbg, ubg, lam_x0, lam_g0; missing multipliers are zero).

        Returns
        -------
        tuple of (dict, dict)
            Copies of the outputs (x, f, g, lam_x, lam_g, lam_p) and the solver's stats (return_status,
            iter_count, ...).
        """
        for n, arr in self.inputs.items():
            if n in args:
                arr[:] = np.asarray(args[n], dtype=float).ravel()
            elif n.startswith("lam"):
                arr[:] = 0.0
        self._trigger()
        return {n: v.copy() for n, v in self.outputs.items()}, dict(self._buffer.stats())


def ipopt_options(max_iter: int, max_cpu_time: float, tol: float, lean: bool, extra: dict) -> dict:
    """nlpsol options of the cold solver: silent, the limits and tolerances, and `extra` ("ipopt."-prefixed).

    With `lean`: MUMPS's own row/column scaling and permuting scaling of the KKT matrix are off
    (`mumps_scaling = 0`, `mumps_permuting_scaling = 0`; on the planner's small, well-scaled KKT systems they cost
    about a sixth of the time per iteration, and the iterates' course stays the same to within a few iterations
    in a thousand), and CasADi does not build the gradient of the Lagrangian (`no_nlp_grad`; it is never used:
    the solution and multipliers are bit-identical without it).
    """
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.max_iter": int(max_iter), "ipopt.max_cpu_time": float(max_cpu_time),
            "ipopt.tol": float(tol), "ipopt.acceptable_tol": 10 * float(tol), "ipopt.acceptable_iter": 3,
            "error_on_fail": False, "calc_lam_p": False}  # the sensitivity to the (large) parameters is never needed
    if lean:
        opts.update({"ipopt.mumps_scaling": 0, "ipopt.mumps_permuting_scaling": 0, "no_nlp_grad": True})
    opts.update(extra)
    return opts


def warm_options(cold: dict, warm_mu: float, warm_max_iter: int, extra: dict) -> dict:
    """The warm solver's options: the cold ones, plus IPOPT's warm start of the primal and dual point with a small
    initial barrier parameter `warm_mu` (iterates kept close to where they are), at most `warm_max_iter`
    iterations, and `extra`."""
    return {**cold, "ipopt.warm_start_init_point": "yes", "ipopt.mu_init": float(warm_mu),
            "ipopt.warm_start_bound_push": 1e-6, "ipopt.warm_start_slack_bound_push": 1e-6,
            "ipopt.warm_start_mult_bound_push": 1e-6, "ipopt.warm_start_bound_frac": 1e-6,
            "ipopt.warm_start_slack_bound_frac": 1e-6, "ipopt.max_iter": int(warm_max_iter), **extra}


def build_solvers(formulation: Formulation, cold: dict, warm: dict) -> dict:
    """The {"cold", "warm"} pair of `BufferedSolver` for a formulation and the two option sets."""
    opts = {**formulation.derivatives}
    return {"cold": BufferedSolver(ca.nlpsol("safeplan_nlp_cold", "ipopt", formulation.problem, {**opts, **cold})),
            "warm": BufferedSolver(ca.nlpsol("safeplan_nlp_warm", "ipopt", formulation.problem, {**opts, **warm}))}


def solvers_for(structure: NLPStructure, cold: dict, warm: dict, shared: bool = True,
                compiled: bool = False) -> tuple[Formulation, dict]:
    """The formulation and solver pair for a structure and option sets: built anew, or (`shared`) the pair this
    process and thread built before for equal arguments.

    Parameters
    ----------
    structure : NLPStructure
        What fixes the NLP's symbols.
    cold, warm : dict
        nlpsol options of the cold and warm solvers (`ipopt_options`, `warm_options`).
    shared : bool, optional
        Reuse a pair built before in this thread (default True).
    compiled : bool, optional
        Core functions as compiled C (`nlp_formulation.formulate`); default False.

    Returns
    -------
    tuple of (Formulation, dict)
        The formulation and {"cold": BufferedSolver, "warm": BufferedSolver}.
    """
    if not shared:
        formulation = formulate(structure, compiled)
        return formulation, build_solvers(formulation, cold, warm)
    key = (threading.get_ident(), structure.key(), bool(compiled), repr(sorted(cold.items())),
           repr(sorted(warm.items())))
    with _LOCK:
        hit = _SHARED.get(key)
        if hit is not None:
            _SHARED.move_to_end(key)
            return hit
    formulation = formulate(structure, compiled)
    built = (formulation, build_solvers(formulation, cold, warm))
    with _LOCK:
        _SHARED[key] = built
        while len(_SHARED) > SHARED_LIMIT:
            _SHARED.popitem(last=False)
    return built


def clear_shared() -> None:
    """Drop every shared solver pair of this process."""
    with _LOCK:
        _SHARED.clear()
