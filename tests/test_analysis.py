"""Prediction analysis (issue 4): t_min / t_max of the belief against the closed form, an independent ODE
integration, Monte-Carlo δ-likely sequences (goal-directed model), the 1-D reduction against the joint problem,
the infinite-t_max case, bad input and the figure."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import reach
from reach import GoalDirectedHuman, ModelError, RationalIrrationalHuman, analyze_belief_times, belief_time_closed_form
from reach.analysis import belief_travel_time

PAPER = RationalIrrationalHuman(sigma=0.1, speed=0.2)  # nominal heading 0
PRIOR = (0.1, 0.9)
DELTA = 0.3
TARGET = 0.9
GOALS = GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=math.pi / 4)


def ode_time(r, p0, p1, gamma=1.0):
    """Time for p' = gamma p (1 - p) (r - 1) / (1 + (r - 1) p) to go from p0 to p1, by numerical integration."""
    def rhs(t, y):
        p = y[0]
        return [gamma * p * (1 - p) * (r - 1) / (1 + (r - 1) * p)]

    def hit(t, y):
        return y[0] - p1
    hit.terminal = True
    sol = solve_ivp(rhs, (0, 1e3), [p0], events=hit, rtol=1e-11, atol=1e-13)
    return sol.t_events[0][0]


# --------------------------------------------------------------------------------------------------------------
# closed form
# --------------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("r,p0,p1,gamma", [(25.066, 0.1, 0.9, 1.0), (1.885, 0.1, 0.9544, 1.0), (3.0, 0.4, 0.7, 2.5),
                                           (1.05, 0.5, 0.6, 0.5)])
def test_travel_time_is_the_integral_of_the_belief_ode(r, p0, p1, gamma):
    assert belief_travel_time(r, p0, p1, gamma) == pytest.approx(ode_time(r, p0, p1, gamma), rel=1e-7)


def test_travel_time_limits():
    assert belief_travel_time(1.0, 0.1, 0.9) == math.inf
    assert belief_travel_time(0.5, 0.1, 0.9) == math.inf
    assert belief_travel_time(1.0 + 1e-10, 0.1, 0.9) == math.inf  # rounding of an arc edge counts as r = 1
    # an observation impossible under the other hypothesis: p' = gamma (1 - p)
    assert belief_travel_time(math.inf, 0.2, 0.8, gamma=2.0) == pytest.approx(math.log(0.8 / 0.2) / 2.0)
    assert belief_travel_time(5.0, 0.3, 0.3) == 0.0


def test_closed_form_paper_example():
    cf = belief_time_closed_form(PAPER, PRIOR, 0, DELTA, TARGET)
    sigma = PAPER.sigma
    edge = math.sqrt(-2 * sigma ** 2 * math.log(math.sqrt(2 * math.pi) * sigma * DELTA))
    assert math.degrees(edge) == pytest.approx(13.03, abs=0.01)
    assert cf.heading_fast == pytest.approx(0.0, abs=1e-6)  # the nominal heading
    assert abs(cf.heading_slow) == pytest.approx(edge, abs=1e-8)  # the edge of the allowed arc
    assert cf.ratio_fast == pytest.approx(math.sqrt(2 * math.pi) / sigma, rel=1e-9)
    assert cf.ratio_slow == pytest.approx(2 * math.pi * DELTA, rel=1e-8)
    assert cf.arcs[0][0] == pytest.approx(-edge, abs=1e-8) and cf.arcs[0][1] == pytest.approx(edge, abs=1e-8)
    assert cf.t_min == pytest.approx(ode_time(cf.ratio_fast, 0.1, TARGET), rel=1e-7)
    assert cf.t_max == pytest.approx(ode_time(cf.ratio_slow, 0.1, TARGET), rel=1e-7)
    assert cf.t_min == pytest.approx(2.3798, abs=1e-4) and cf.t_max == pytest.approx(7.1630, abs=1e-4)
    assert cf.reason_min is None and cf.reason_max is None


def test_paper_t_min_needs_target_0954():
    """The paper's t_min = 3.2 s comes out for a target of about 0.954, not the 0.9 it states."""
    cf = belief_time_closed_form(PAPER, PRIOR, "rational", DELTA, 0.9544)
    assert cf.t_min == pytest.approx(3.20, abs=0.005)
    assert cf.t_max == pytest.approx(8.90, abs=0.01)  # not the paper's 11.2 s


def test_closed_form_needs_position_independence():
    with pytest.raises(ModelError, match="depends on the position"):
        belief_time_closed_form(GOALS, (0.5, 0.5), 0, 0.3, 0.9)
    with pytest.raises(ModelError, match="depends on the position"):
        belief_time_closed_form(RationalIrrationalHuman(sigma=0.1, goal=(3.0, 0.0)), PRIOR, 0, 0.3, 0.9)


# --------------------------------------------------------------------------------------------------------------
# the HJ computation, 1-D belief problem
# --------------------------------------------------------------------------------------------------------------

def test_hj_agrees_with_closed_form_and_converges():
    cf = belief_time_closed_form(PAPER, PRIOR, 0, DELTA, TARGET)
    err_min, err_max = [], []
    for n in (21, 41, 101):
        res = analyze_belief_times(PAPER, PRIOR, 0, DELTA, TARGET, belief_cells=n)
        assert res.method == "belief" and res.grid.shape == (n,)
        err_min.append(abs(res.t_min / cf.t_min - 1))
        err_max.append(abs(res.t_max / cf.t_max - 1))
    assert err_min[-1] < 0.05 and err_max[-1] < 0.05
    assert err_min[-1] < 1e-4 and err_max[-1] < 1e-4  # measured: 1e-6 and 5e-6 at 101 cells
    assert err_min[0] > err_min[1] > err_min[2]
    assert err_max[0] > err_max[1] > err_max[2]


def test_sequences_are_the_nominal_heading_and_the_arc_edge():
    res = analyze_belief_times(PAPER, PRIOR, 0, DELTA, TARGET)
    cf = res.closed_form
    np.testing.assert_allclose(res.fastest.headings, 0.0, atol=1e-9)  # walk straight: the nominal heading
    np.testing.assert_allclose(np.abs(res.slowest.headings), abs(cf.heading_slow), atol=1e-12)
    assert math.degrees(abs(res.slowest.headings[0])) == pytest.approx(13.03, abs=0.01)
    # the sequences, integrated on their own, reach the target at the closed-form times
    assert res.fastest.reached_at == pytest.approx(cf.t_min, rel=1e-6)
    assert res.slowest.reached_at == pytest.approx(cf.t_max, rel=1e-6)
    assert res.fastest.q[-1] == pytest.approx(TARGET) and res.slowest.q[-1] == pytest.approx(TARGET)
    np.testing.assert_allclose(res.fastest.beliefs.sum(axis=1), 1.0)
    assert res.fastest.beliefs[0, 0] == pytest.approx(0.1)
    # the belief along the sequences is the closed-form flow
    np.testing.assert_allclose(res.slowest.q, cf.belief_at(res.slowest.times, "slow"), atol=1e-7)


def test_arrival_fields_are_the_travel_times_from_every_belief():
    res = analyze_belief_times(PAPER, PRIOR, 0, DELTA, TARGET, belief_cells=101)
    cf = res.closed_form
    q = res.grid.axes[0]
    for hv, r in ((res.values_fast, cf.ratio_fast), (res.values_slow, cf.ratio_slow)):
        assert hv.values.shape[1:] == res.grid.shape and len(hv.times) == len(hv.values)
        for i in np.nonzero((q >= 0.1) & (q < TARGET))[0]:
            assert hv.arrival[i] == pytest.approx(belief_travel_time(r, q[i], TARGET), rel=2e-3)
        assert np.all(hv.arrival[q >= TARGET] == 0.0)


def test_full_dissipation_bound_is_stiff():
    """With the plain bound max(|f_fast|, |f_slow|), a coarse belief grid overestimates t_max (the paper's case);
    the monotone bound the analysis uses by default does not."""
    cf = belief_time_closed_form(PAPER, PRIOR, 0, DELTA, 0.9544)
    plain = [analyze_belief_times(PAPER, PRIOR, 0, DELTA, 0.9544, belief_cells=n, monotone=False).t_max
             for n in (41, 101)]
    assert plain[0] > 1.03 * cf.t_max  # measured +4.8 %
    assert abs(plain[1] / cf.t_max - 1) < 1e-3
    mono = analyze_belief_times(PAPER, PRIOR, 0, DELTA, 0.9544, belief_cells=41)
    assert abs(mono.t_max / cf.t_max - 1) < 1e-3


@pytest.mark.parametrize("delta", [0.15, 1 / (2 * math.pi)])
def test_t_max_infinite_when_delta_at_most_uniform_density(delta):
    res = analyze_belief_times(PAPER, PRIOR, 0, delta, TARGET, horizon=12.0)
    assert res.t_max == math.inf
    assert res.slowest.reached_at == math.inf
    assert res.reason_max is not None and "2 pi δ" in res.reason_max and "never reaches" in res.reason_max
    assert res.closed_form.t_max == math.inf
    assert math.isfinite(res.t_min) and res.reason_min is None
    assert res.t_min == pytest.approx(res.closed_form.t_min, rel=1e-3)
    # the slowest sequence keeps the belief from rising
    assert res.slowest.q[-1] <= PRIOR[0] + 1e-9


def test_horizon_too_short_is_reported():
    res = analyze_belief_times(PAPER, PRIOR, 0, DELTA, TARGET, horizon=5.0, belief_cells=41)
    assert math.isfinite(res.t_min) and res.t_max == math.inf
    assert "horizon of 5 s" in res.reason_max and res.closed_form.t_max == pytest.approx(7.163, abs=1e-3)
    short = analyze_belief_times(PAPER, PRIOR, 0, DELTA, TARGET, horizon=1.0, belief_cells=41)
    assert short.t_min == math.inf and "horizon of 1 s" in short.reason_min


def test_irrational_hypothesis():
    """λ* = irrational: the most informative heading is opposite the nominal one; walking straight is allowed and
    makes the belief fall, so t_max is infinite."""
    res = analyze_belief_times(PAPER, PRIOR, "irrational", 0.1, 0.95)
    assert abs(abs(res.fastest.headings[0]) - math.pi) < 1e-6
    # P(u|rational) is ~0 there: p' = gamma (1 - p), t_min = ln((1 - 0.9) / (1 - 0.95))
    assert res.t_min == pytest.approx(math.log(2.0), rel=1e-3)
    assert res.t_max == math.inf and "moves the belief away" in res.reason_max


def test_gamma_scales_time():
    a = belief_time_closed_form(PAPER, PRIOR, 0, DELTA, TARGET, gamma=1.0)
    b = analyze_belief_times(PAPER, PRIOR, 0, DELTA, TARGET, gamma=4.0)
    assert b.t_min == pytest.approx(a.t_min / 4, rel=1e-3) and b.t_max == pytest.approx(a.t_max / 4, rel=1e-3)


# --------------------------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs,match", [
    (dict(target=1.0), "strictly between 0 and 1"),
    (dict(target=0.0), "strictly between 0 and 1"),
    (dict(target=1.5), "strictly between 0 and 1"),
    (dict(target=float("nan")), "strictly between 0 and 1"),
    (dict(prior=(0.95, 0.05)), "already gives"),
    (dict(prior=(0.9, 0.1)), "already gives"),
    (dict(prior=(0.0, 1.0)), "probability 0"),
    (dict(prior=(0.2, 0.9)), "does not sum to one"),
    (dict(prior=(0.2, 0.3, 0.5)), "2 entries"),
    (dict(true_lambda=2), "unknown λ\\*"),
    (dict(true_lambda=-1), "unknown λ\\*"),
    (dict(true_lambda="sane"), "unknown λ\\*"),
    (dict(true_lambda=0.5), "unknown λ\\*"),
    (dict(true_lambda=True), "unknown λ\\*"),
    (dict(delta=-0.1), "delta"),
    (dict(delta=5.0), "no heading is δ-likely"),
    (dict(gamma=0.0), "gamma"),
])
def test_bad_input(kwargs, match):
    args = dict(human=PAPER, prior=PRIOR, true_lambda=0, delta=DELTA, target=TARGET)
    args.update(kwargs)
    with pytest.raises(ModelError, match=match):
        analyze_belief_times(**args)
    with pytest.raises(ModelError, match=match):
        belief_time_closed_form(**args)


def test_bad_input_other():
    three = GoalDirectedHuman(goals=[(2, 2), (2, -2), (2, 0)])
    with pytest.raises(ModelError, match="two hypotheses"):
        analyze_belief_times(three, (0.3, 0.3, 0.4), 0, 0.1, 0.9)
    with pytest.raises(ModelError, match="1-D belief reduction does not apply"):
        analyze_belief_times(GOALS, (0.5, 0.5), 0, 0.3, 0.9, method="belief")
    with pytest.raises(reach.GridError, match="must cover"):
        analyze_belief_times(PAPER, PRIOR, 0, DELTA, TARGET, grid=reach.Grid((0.2,), (1.0,), (41,)))
    with pytest.raises(ModelError, match="horizon"):
        analyze_belief_times(PAPER, PRIOR, 0, DELTA, TARGET, horizon=-1)
    with pytest.raises(ModelError, match="method"):
        analyze_belief_times(PAPER, PRIOR, 0, DELTA, TARGET, method="fast")


# --------------------------------------------------------------------------------------------------------------
# the joint (x, y, belief) problem
# --------------------------------------------------------------------------------------------------------------

def test_joint_problem_reproduces_the_belief_reduction():
    """Solved over (x, y, q), the position-independent example gives the 1-D answers (with the plain dissipation
    bound, which is what the joint problem must use)."""
    joint = analyze_belief_times(PAPER, PRIOR, 0, DELTA, TARGET, method="joint", horizon=8.0, cell=0.5,
                                 belief_cells=41, n_headings=16)
    one = analyze_belief_times(PAPER, PRIOR, 0, DELTA, TARGET, belief_cells=41, monotone=False)
    assert joint.method == "joint" and joint.grid.ndim == 3
    assert joint.t_min == pytest.approx(one.t_min, rel=2e-3)
    assert joint.t_max == pytest.approx(one.t_max, rel=2e-3)
    np.testing.assert_allclose(joint.fastest.headings[:-1], 0.0, atol=0.03)
    np.testing.assert_allclose(np.abs(joint.slowest.headings), abs(joint.closed_form.heading_slow), atol=1e-6)
    assert joint.slowest.reached_at == pytest.approx(joint.closed_form.t_max, rel=1e-3)


def _allowed_headings(human, x, delta, n=720):
    u = np.linspace(-np.pi, np.pi, n, endpoint=False)
    L = human.likelihood(u, x)  # (M, n, 2)
    return u, L


def greedy_and_random_times(human, delta, q0, target, n_random=200, dt=0.01, t_end=6.0, seed=1):
    """Hitting times of δ-likely heading sequences, integrated here independently of reach.analysis (explicit RK2
    on the belief, headings on a 0.5 degree circle, allowed where P(u|x;λ*=0) >= δ): greedy most / least
    informative (the allowed heading of largest / smallest instantaneous q') and random ones (a uniformly drawn
    allowed heading, redrawn every 0.25 s). Every one is an admissible sequence, so t_min <= all <= t_max."""
    rng = np.random.default_rng(seed)
    n = n_random + 2
    x = np.zeros((n, 2))
    q = np.full(n, q0)
    hit = np.full(n, np.inf)
    cur = np.zeros(n)
    t = 0.0
    last = -1.0
    while t < t_end and np.any(np.isinf(hit)):
        u, L = _allowed_headings(human, x, delta)
        ls, lo = L[:, :, 0], L[:, :, 1]
        allowed = ls >= delta
        rate = q[:, None] * (1 - q[:, None]) * (ls - lo) / (q[:, None] * ls + (1 - q[:, None]) * lo)
        r_masked_hi = np.where(allowed, rate, -np.inf)
        r_masked_lo = np.where(allowed, rate, np.inf)
        cur[0] = u[np.argmax(r_masked_hi[0])]
        cur[1] = u[np.argmin(r_masked_lo[1])]
        if t - last >= 0.25 - 1e-9:
            last = t
            pick = np.argmax(rng.random((n, len(u))) * allowed, axis=1)
            cur[2:] = u[pick[2:]]
        else:  # keep a random path's heading while it stays allowed
            j = np.round((cur + np.pi) / (2 * np.pi) * len(u)).astype(int) % len(u)
            ok = allowed[np.arange(n), j]
            pick = np.argmax(rng.random((n, len(u))) * allowed, axis=1)
            cur[2:] = np.where(ok[2:], cur[2:], u[pick[2:]])
        e = np.stack([np.cos(cur), np.sin(cur)], 1)
        xm = x + 0.5 * dt * human.speed * e
        Lm = human.likelihood_at(cur, xm)

        def f(qq):
            return qq * (1 - qq) * (Lm[:, 0] - Lm[:, 1]) / (qq * Lm[:, 0] + (1 - qq) * Lm[:, 1])
        qm = q + 0.5 * dt * f(q)
        q_new = q + dt * f(qm)
        x = x + dt * human.speed * e
        newly = np.isinf(hit) & (q_new >= target)
        hit[newly] = t + dt * (target - q[newly]) / (q_new[newly] - q[newly])
        q = q_new
        t += dt
    return hit


def test_goal_directed_model_against_independent_sequences():
    """The paper's two-goal person (λ* = goal (2, 2), prior 0.5): the HJ t_min is no later than any δ-likely
    sequence integrated independently, t_max no earlier, and both are close to the greedy sequences'."""
    res = analyze_belief_times(GOALS, (0.5, 0.5), 0, 0.3, 0.9, horizon=4.0, cell=0.4, belief_cells=26)
    assert res.method == "joint" and res.closed_form is None
    assert math.isfinite(res.t_min) and math.isfinite(res.t_max) and res.t_min < res.t_max
    hits = greedy_and_random_times(GOALS, 0.3, 0.5, 0.9)
    assert np.all(np.isfinite(hits))  # every δ-likely sequence gets there (t_max is finite)
    greedy_fast, greedy_slow = hits[0], hits[1]
    assert res.t_min <= hits.min() * 1.01
    assert res.t_max >= hits.max() * 0.99
    assert res.t_min == pytest.approx(greedy_fast, rel=0.02)  # measured 1.652 s vs 1.65 s
    assert res.t_max == pytest.approx(greedy_slow, rel=0.03)  # measured 3.248 s (3.223 s on finer grids) vs 3.22 s
    # the recovered sequences are δ-likely at every step (at its midpoint, where the heading is chosen) and
    # reach the target near the HJ times
    for p, t in ((res.fastest, res.t_min), (res.slowest, res.t_max)):
        mid = 0.5 * (p.positions[:-1] + p.positions[1:])
        L = GOALS.likelihood_at(p.headings[:-1], mid)
        assert np.all(L[:, 0] >= 0.3 * (1 - 1e-4))
        assert p.reached_at == pytest.approx(t, rel=0.02)
    # the most informative first observation turns away from the other goal (legible), beyond the goal direction
    assert res.fastest.headings[0] > math.pi / 4 + 0.5
    # the least informative one turns toward it
    assert res.slowest.headings[0] < math.pi / 4 - 0.5


# --------------------------------------------------------------------------------------------------------------
# figure
# --------------------------------------------------------------------------------------------------------------

def test_plot(tmp_path):
    from reach.analysis_plots import plot_belief_times

    res = analyze_belief_times(PAPER, PRIOR, 0, DELTA, TARGET, belief_cells=41)
    out = tmp_path / "belief.png"
    fig = plot_belief_times(res, path=out)
    assert out.exists() and out.stat().st_size > 1000
    ax = fig.axes[0]
    assert len(fig.axes) == 2
    assert any(np.allclose(line.get_ydata(), TARGET) for line in ax.get_lines())
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("t_min" in s for s in labels) and any("t_max" in s for s in labels)
    inf = analyze_belief_times(PAPER, PRIOR, 0, 0.15, TARGET, horizon=5.0, belief_cells=41)
    fig2 = inf.plot()
    assert any("inf" in t.get_text() for t in fig2.axes[0].get_legend().get_texts())
