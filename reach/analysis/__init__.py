"""Prediction analysis (paper section V): how soon, and how late at most, the belief becomes right.

Two hypotheses λ* (the hypothesised truth) and λ' (the other), the belief coordinate q = P(λ*), the prior q0.
While the person shows headings u that are at least δ-likely under λ*, U(x) = {u : P(u | x; λ*) >= δ}, the
belief moves as (with no intrinsic change of λ)

    q' = gamma q (1 - q) (r - 1) / (1 + (r - 1) q),   r(x, u) = P(u | x; λ*) / P(u | x; λ'),

and the person as x' = v (cos u, sin u). The questions: t_min, the earliest time at which the belief can reach
q >= target (the most informative δ-likely observations), and t_max, the time by which it has reached the target
whatever δ-likely observations are shown (the least informative ones); both with the observation sequences.

HJ formulation (backward, an equivalent of the paper's forward sets). With the target set {q >= target} as
the initial set of a backward reachable tube, l(z) = target - q:
- "some control" (Hamiltonian max over U): z0 lies in the tube at τ exactly when some δ-likely sequence
  from z0 reaches the target by τ, i.e. when the forward reachable set of z0 touches the target by τ.
  t_min = the first τ with W_max(τ, z0) <= 0.
- "every control" (min over U): z0 lies in the tube at τ when every δ-likely sequence from z0 has reached the
  target by τ, i.e. when the forward set of states reachable without having reached the target is empty.
  t_max = the first τ with W_min(τ, z0) <= 0 (inf if that never happens within the horizon).
The crossing times are interpolated between output times, at every cell: the arrival-time fields T_min(z),
T_max(z) (the minimum and the maximum time to the target from every state) are part of the result, and the
extremal observation sequences follow from them: u = argmin_u grad T_min . f for the fastest, argmax_u
grad T_max . f for the slowest, held over short steps and integrated forward from z0 (the belief in log-odds;
each sequence's own hitting time, `BeliefPath.reached_at`, is an independent check of the HJ numbers).

Structure: when the policy does not depend on the position, f_q depends on u only through r, and f_q grows
with r at every q, so the extremal headings are the allowed headings of largest and smallest r, the same at
every instant: the problem is 1-D in q (`method="belief"`) and has the closed form of
`belief_time_closed_form`. Otherwise (goal-directed people) it is solved over (x, y, q) (`method="joint"`).
"""
from .closed_form import (DEFAULT_HORIZON_BELIEF, DEFAULT_HORIZON_JOINT, RATIO_TOL, ClosedFormTimes,
                          belief_time_closed_form, belief_travel_time, position_independent)
from .driver import analyze_belief_times
from .results import BeliefPath, BeliefTimes, HJValues
from .systems import BeliefSystem, JointBeliefSystem, headings_for

__all__ = ["analyze_belief_times", "belief_time_closed_form", "belief_travel_time", "BeliefTimes",
           "ClosedFormTimes", "BeliefPath", "HJValues", "position_independent", "BeliefSystem",
           "JointBeliefSystem", "headings_for", "DEFAULT_HORIZON_BELIEF", "DEFAULT_HORIZON_JOINT", "RATIO_TOL"]
