"""The symmetry cache of BA-FRS predictions (reach.cache): containment of the direct solve, rigid motion, Monte-Carlo
coverage, the disk tables (keys, atomic files, corrupt files) and the refusal of models without the symmetry."""
from __future__ import annotations

import math
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest
import shapely

import reach
from reach import cache as rcache
from reach.cache import CachedBAFRSPredictor, bafrs_predictor, default_cache_dir, is_symmetric

# a small, fast setting in the recorded benchmark's family: sigma 0.3, delta 0.1, gamma 1, cell 0.25
OPTS = dict(delta=0.1, gamma=1.0, r0=0.2, cell=0.25, belief_cells=11, pad=0.5)
SIGMA, SPEED = 0.3, 1.0
TIMES = np.arange(0.0, 1.0 + 1e-9, 0.25)
CELL = OPTS["cell"]
TOL = 1e-9


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    """Every test uses its own cache folder, never the user's, and starts with an empty in-memory table."""
    monkeypatch.setenv("SAFEPLAN_CACHE", str(tmp_path / "env-cache"))
    rcache._MEMORY.clear()
    yield
    rcache._MEMORY.clear()


def make(tmp_path, heading=0.0, **kw):
    human = reach.RationalIrrationalHuman(sigma=SIGMA, speed=SPEED, nominal_heading=heading)
    return CachedBAFRSPredictor(human, cache_dir=tmp_path / "tables", **{**OPTS, **kw})


def direct(heading, halfwidth=0.2):
    human = reach.RationalIrrationalHuman(sigma=SIGMA, speed=SPEED, nominal_heading=heading)
    return reach.BAFRSPredictor(human, belief_halfwidth=halfwidth, **OPTS)


def excess(inner, outer) -> float:
    """How far `inner` reaches beyond `outer` (m): the largest distance from a vertex of inner to outer, and the
    width of inner - outer (its area over its perimeter) for the edges between vertices."""
    if inner.is_empty:
        return 0.0
    pts = shapely.get_coordinates(inner)
    d = float(np.max(shapely.distance(outer, shapely.points(pts)))) if not outer.is_empty else math.inf
    rest = inner.difference(outer)
    width = rest.area / rest.length if not rest.is_empty and rest.length > 0 else 0.0
    return max(d, width)


def test_symmetry_is_recognised_only_for_a_fixed_nominal_heading():
    assert is_symmetric(reach.RationalIrrationalHuman(sigma=0.3, nominal_heading=1.0))
    assert not is_symmetric(reach.RationalIrrationalHuman(sigma=0.3, goal=(3.0, 0.0)))
    assert not is_symmetric(reach.GoalDirectedHuman(goals=[(2, 2), (2, -2)]))


@pytest.mark.parametrize("human", [reach.RationalIrrationalHuman(sigma=0.3, goal=(3.0, 0.0)),
                                   reach.GoalDirectedHuman(goals=[(2, 2), (2, -2)])])
def test_models_without_the_symmetry_are_refused_and_solved_directly(tmp_path, human):
    with pytest.raises(reach.ModelError, match="BAFRSPredictor"):
        CachedBAFRSPredictor(human, delta=0.1, cache_dir=tmp_path)
    pred = bafrs_predictor(human, 0.1, cache=True, cache_dir=tmp_path, cell=0.25, r0=0.2)
    assert type(pred) is reach.BAFRSPredictor
    sym = bafrs_predictor(reach.RationalIrrationalHuman(sigma=0.3), 0.1, cache_dir=tmp_path, cell=0.25, r0=0.2)
    assert type(sym) is CachedBAFRSPredictor
    assert type(bafrs_predictor(reach.RationalIrrationalHuman(sigma=0.3), 0.1, cache=False, cell=0.25,
                                r0=0.2)) is reach.BAFRSPredictor


def test_lookup_contains_the_direct_solve_at_heading_zero(tmp_path):
    """At the origin with heading 0 the looked-up set contains the direct solve for every belief (monotonicity of
    reachable sets in the initial set, plus the containment margin for the solver's departure from it), to 1e-9 m,
    at every time."""
    pred = make(tmp_path)
    rng = np.random.default_rng(11)
    edges = pred.edges
    beliefs = [0.0, 1.0, edges[3], edges[3] - 1e-6, edges[7] + 1e-6] + list(rng.uniform(0, 1, 5))
    for p in beliefs:
        looked_up = pred.predict((0.0, 0.0), (p, 1 - p), TIMES, heading=0.0)
        solved = pred.direct.predict((0.0, 0.0), (p, 1 - p), TIMES)
        i, a, b = pred.last_entry
        assert a - 1e-12 <= p <= b + 1e-12
        for k in range(len(TIMES)):
            assert excess(solved.sets[k], looked_up.sets[k]) <= TOL, (p, k)



def test_the_shared_xy_margin_is_carried_to_every_entry(tmp_path):
    """xy_margin="shared" reaches the entries: at heading 0 the looked-up set contains the direct solve with the
    same margin at every time, and is smaller than the one-cell margin's where the belief allowance exceeds 0.7
    cell (here 0.675 m/s x t on 11 belief cells: from t = 0.25 s on) and the set does not fill the reach disk (a
    belief that keeps the headings near the nominal one: P(rational) 0.8 and above here)."""
    shared, cell = make(tmp_path, xy_margin="shared"), make(tmp_path)
    assert shared.direct.xy_margin == "shared" and cell.direct.xy_margin == "cell"
    for p in (0.83, 0.95):
        looked_up = shared.predict((0.0, 0.0), (p, 1 - p), TIMES, heading=0.0)
        solved = shared.direct.predict((0.0, 0.0), (p, 1 - p), TIMES)
        wide = cell.predict((0.0, 0.0), (p, 1 - p), TIMES, heading=0.0)
        for k in range(len(TIMES)):
            assert excess(solved.sets[k], looked_up.sets[k]) <= TOL, (p, k)
            assert excess(looked_up.sets[k], wide.sets[k]) <= TOL, (p, k)
        assert looked_up.sets[-1].area < 0.95 * wide.sets[-1].area, p
    with pytest.raises(reach.ModelError, match="xy_margin"):
        make(tmp_path, xy_margin="half")


def test_containment_needs_the_wider_box_and_the_margin(tmp_path):
    """The test above can fail: the direct solve at the far end of the interval is not contained in the set
    computed around the interval's start alone (the belief matters), so containment needs the widened box."""
    # wide intervals: [0, 0.5], [0.5, 1]; without the belief-resolution allowance, which would hide the belief's
    # effect on this coarse belief grid
    pred = make(tmp_path, belief_intervals=2, belief_margin=0.0)
    start_only = pred.direct.predict((0.0, 0.0), (0.5, 0.5), TIMES)
    far_end = pred.direct.predict((0.0, 0.0), (0.0, 1.0), TIMES)
    assert excess(far_end.sets[-1], start_only.sets[-1]) > CELL
    looked_up = pred.predict((0.0, 0.0), (0.0, 1.0), TIMES)
    assert excess(far_end.sets[-1], looked_up.sets[-1]) <= TOL
    # the solver is not exactly monotone (WENO5): without the containment margin, direct sets reached up to 0.19
    # cells beyond their entry here; the default margin (half a cell) covers that
    raw = make(tmp_path, containment_margin=0.0, belief_margin=0.0)
    worst = 0.0
    for p in (0.1, 0.3, 0.5, 0.6):
        looked_up = raw.predict((0.0, 0.0), (p, 1 - p), TIMES)
        solved = raw.direct.predict((0.0, 0.0), (p, 1 - p), TIMES)
        worst = max(worst, max(excess(s, g) for s, g in zip(solved.sets, looked_up.sets)))
    assert worst < make(tmp_path).containment_margin


def test_rigid_motion_differs_from_a_direct_solve_by_at_most_a_cell(tmp_path):
    """At random (off-lattice) positions and headings, the moved entry differs from the direct solve from the
    same initial set (grown by the same containment margin) by at most a cell (the grid is not rotation-invariant),
    and contains the direct solve with the usual belief box once grown by a cell."""
    pred = make(tmp_path)
    rng = np.random.default_rng(5)
    for _ in range(3):
        x = rng.uniform(-20, 20, 2)
        theta = rng.uniform(-math.pi, math.pi)
        p = rng.uniform(0, 1)
        moved = pred.predict(x, (p, 1 - p), TIMES + 7.3, heading=theta)
        i, a, b = pred.last_entry
        same_box = direct(theta, halfwidth=0.2 + (b - a) / 2).predict(x, ((a + b) / 2, 1 - (a + b) / 2),
                                                                      TIMES + 7.3)
        same_box = same_box.buffer(pred.containment_margin)
        usual = direct(theta).predict(x, (p, 1 - p), TIMES + 7.3)
        assert np.allclose(moved.times, TIMES + 7.3)
        for k in range(1, len(TIMES)):
            hd = shapely.hausdorff_distance(moved.sets[k], same_box.sets[k], densify=0.1)
            assert hd <= CELL + TOL, (x, theta, p, k, hd)
            assert excess(usual.sets[k], moved.sets[k]) <= CELL + TOL


def test_moved_sets_hold_the_monte_carlo_delta_likely_paths(tmp_path):
    """>= 99 % of δ-likely paths (reach.sample_delta_likely_paths, starts spread on the initial disk) lie in the
    looked-up set at every time, at a random position and heading."""
    pred = make(tmp_path)
    rng = np.random.default_rng(3)
    for x, theta, p in (((4.2, -1.7), 2.3, 0.9), ((-3.1, 5.5), -1.1, 0.4)):
        model = reach.RationalIrrationalHuman(sigma=SIGMA, speed=SPEED, nominal_heading=theta)
        occ = pred.predict(x, (p, 1 - p), TIMES, heading=theta)
        paths, _, info = reach.sample_delta_likely_paths(model, x, (p, 1 - p), TIMES, OPTS["delta"], OPTS["gamma"],
                                                         n=400, rng=rng, initial_radius=OPTS["r0"],
                                                         return_info=True)
        valid = info["valid"]
        assert valid.mean() > 0.9
        for k in range(1, len(TIMES)):
            inside = occ.contains(paths[valid, k], TIMES[k])
            assert inside.mean() >= 0.99, (x, theta, p, k, inside.mean())


def test_heading_defaults_to_the_model_and_rotates_about_the_position(tmp_path):
    theta = 0.9
    pred = make(tmp_path, heading=theta)
    a = pred.predict((1.0, 2.0), (0.7, 0.3), TIMES)
    b = pred.predict((1.0, 2.0), (0.7, 0.3), TIMES, heading=theta)
    assert all(g.equals_exact(h, 0.0) for g, h in zip(a.sets, b.sets))
    # the canonical set is longer along its heading: the moved set's centroid lies ahead along theta
    c = np.array(a.sets[-1].centroid.coords[0]) - (1.0, 2.0)
    assert np.dot(c, (math.cos(theta), math.sin(theta))) > 0.2
    assert abs(math.cos(theta) * c[1] - math.sin(theta) * c[0]) < 0.05


def test_tables_are_persisted_and_reused_without_pickle(tmp_path):
    pred = make(tmp_path)
    counts = pred.build(TIMES)
    assert counts["built"] == pred.belief_intervals and counts["disk"] == 0
    folder = pred.table_dir(TIMES)
    files = sorted(folder.glob("entry*.npz"))
    assert len(files) == pred.belief_intervals and (folder / "params.json").exists()
    assert not list(folder.glob("*.tmp"))
    with np.load(files[0], allow_pickle=False) as f:
        assert str(f["key"]) == pred.cache_key(TIMES)
    first = pred.predict((0.0, 0.0), (0.35, 0.65), TIMES)
    rcache._MEMORY.clear()
    again = make(tmp_path)
    counts = again.build(TIMES + 3.0)  # other absolute times, same relative ones: the same table
    assert counts["disk"] == again.belief_intervals and counts["built"] == 0
    assert again.build(TIMES)["memory"] == again.belief_intervals
    reread = again.predict((0.0, 0.0), (0.35, 0.65), TIMES)
    assert all(g.equals_exact(h, 0.0) for g, h in zip(first.sets, reread.sets))


def test_a_corrupt_or_foreign_entry_is_rebuilt_never_trusted(tmp_path):
    pred = make(tmp_path)
    pred.build(TIMES)
    good = pred.predict((0.0, 0.0), (0.05, 0.95), TIMES)
    folder = pred.table_dir(TIMES)
    (folder / "entry0000.npz").write_bytes(b"not a table")
    # an entry that is readable but belongs to another interval
    os.replace(folder / "entry0009.npz", folder / "entry0001.npz")
    rcache._MEMORY.clear()
    fresh = make(tmp_path)
    with pytest.warns(reach.ReachWarning, match="rebuilt"):
        counts = fresh.build(TIMES)
    assert counts["built"] == 3  # entries 0 and 1 were damaged, entry 9 is gone
    again = fresh.predict((0.0, 0.0), (0.05, 0.95), TIMES)
    assert all(g.equals_exact(h, 1e-12) for g, h in zip(good.sets, again.sets))
    rcache._MEMORY.clear()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert make(tmp_path).build(TIMES)["disk"] == fresh.belief_intervals


def test_the_key_changes_with_every_parameter_that_changes_the_sets(tmp_path):
    base = make(tmp_path)
    key = base.cache_key(TIMES)
    assert make(tmp_path, heading=2.0).cache_key(TIMES + 4.0) == key  # heading and t0 do not change the sets
    assert base.cache_key(TIMES + 1e-12) == key
    variants = [dict(delta=0.2), dict(gamma=0.5), dict(r0=0.25), dict(cell=0.2), dict(belief_cells=13),
                dict(belief_halfwidth=0.15), dict(n_headings=96), dict(pad=0.6), dict(margin=0.3),
                dict(belief_scale=0.5), dict(belief_intervals=5), dict(containment_margin=0.2),
                dict(settings=reach.Settings(scheme="eno2", integrator="rk2")),
                dict(intrinsic=reach.MixingToward((0.5, 0.5), 0.1)), dict(xy_margin="shared")]
    keys = {key}
    for v in variants:
        keys.add(make(tmp_path, **v).cache_key(TIMES))
    human = reach.RationalIrrationalHuman(sigma=0.31, speed=SPEED)
    keys.add(CachedBAFRSPredictor(human, **OPTS).cache_key(TIMES))
    human = reach.RationalIrrationalHuman(sigma=SIGMA, speed=1.1)
    keys.add(CachedBAFRSPredictor(human, **OPTS).cache_key(TIMES))
    keys.add(base.cache_key(TIMES[:-1]))
    keys.add(base.cache_key(TIMES * 1.01))
    assert len(keys) == len(variants) + 5


def test_cache_folder_follows_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("SAFEPLAN_CACHE", str(tmp_path / "a"))
    assert default_cache_dir() == tmp_path / "a"
    monkeypatch.delenv("SAFEPLAN_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache_dir() == tmp_path / "xdg" / "safeplan"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert default_cache_dir() == tmp_path / "home" / ".cache" / "safeplan"


def test_an_unwritable_cache_folder_keeps_tables_in_memory(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("the user's file")
    human = reach.RationalIrrationalHuman(sigma=SIGMA, speed=SPEED)
    pred = CachedBAFRSPredictor(human, cache_dir=blocker, **OPTS)
    with pytest.warns(reach.ReachWarning, match="not writable"):
        occ = pred.predict((0.0, 0.0), (0.5, 0.5), TIMES)
    assert not occ.sets[-1].is_empty
    assert blocker.read_text() == "the user's file"
    assert pred.predict((0.0, 0.0), (0.5, 0.5), TIMES) is not None and pred.last_timing["source"] == "memory"


def test_bad_input_gets_our_errors(tmp_path):
    pred = make(tmp_path)
    with pytest.raises(reach.ModelError, match="belief"):
        pred.predict((0.0, 0.0), (0.5, 0.6), TIMES)
    with pytest.raises(reach.ModelError, match="heading"):
        pred.predict((0.0, 0.0), (0.5, 0.5), TIMES, heading=float("nan"))
    with pytest.raises(reach.ModelError, match="position"):
        pred.predict((0.0, np.inf), (0.5, 0.5), TIMES)
    with pytest.raises(reach.ModelError, match="times"):
        pred.predict((0.0, 0.0), (0.5, 0.5), [0.0])
    with pytest.raises(reach.ModelError, match="belief_intervals"):
        make(tmp_path, belief_intervals=0)
    with pytest.raises(reach.ModelError, match="containment_margin"):
        make(tmp_path, containment_margin=-0.1)
    with pytest.raises(reach.ModelError, match="r0"):
        make(tmp_path, r0=0.01)


def test_parallel_build_equals_the_serial_one(tmp_path):
    serial = make(tmp_path / "s", belief_intervals=4)
    serial.build(TIMES)
    rcache._MEMORY.clear()
    parallel = make(tmp_path / "p", belief_intervals=4)
    assert parallel.build(TIMES, processes=2)["built"] == 4
    assert len(list(parallel.table_dir(TIMES).glob("entry*.npz"))) == 4
    for p in (0.1, 0.4, 0.6, 0.9):
        a = serial.predict((1.0, 1.0), (p, 1 - p), TIMES, heading=0.3)
        b = parallel.predict((1.0, 1.0), (p, 1 - p), TIMES, heading=0.3)
        assert all(g.equals_exact(h, 1e-12) for g, h in zip(a.sets, b.sets))


def test_clipping_to_the_reach_disk_keeps_every_reachable_point(tmp_path):
    """clip_to_reach=True: each set lies in the disk r0 + v (t - t0) around the position (circumscribed polygon)
    and keeps every point of the unclipped set inside the true disk."""
    plain, clipped = make(tmp_path), make(tmp_path, clip_to_reach=True)
    assert plain.cache_key(TIMES) != clipped.cache_key(TIMES)
    x, theta = (2.5, -1.0), 0.8
    for p in (0.1, 0.5, 0.95):
        a = plain.predict(x, (p, 1 - p), TIMES + 1.0, heading=theta)
        b = clipped.predict(x, (p, 1 - p), TIMES + 1.0, heading=theta)
        for k, t in enumerate(TIMES):
            r = OPTS["r0"] + SPEED * t
            inner = shapely.Point(x).buffer(r, quad_segs=64)  # inscribed: inside the true disk
            # within the circumscribed 128-gon's vertex radius (the clip is done in the entry's frame, then turned)
            vertex_radius = np.hypot(*(shapely.get_coordinates(b.sets[k]) - x).T).max()
            assert vertex_radius <= r / math.cos(math.pi / 128) * (1 + 1e-9) + TOL   # reach.reach_disk
            assert excess(a.sets[k].intersection(inner), b.sets[k]) <= TOL
        assert b.sets[-1].area < a.sets[-1].area  # the margins reach beyond the disk: clipping trims them


WORKER = """
import sys, numpy as np, reach
human = reach.RationalIrrationalHuman(sigma={sigma}, speed={speed})
pred = reach.CachedBAFRSPredictor(human, cache_dir=sys.argv[1], belief_intervals=3, **{opts!r})
counts = pred.build(np.array({times!r}))
print(counts["built"] + counts["disk"])
"""


def test_processes_share_one_folder(tmp_path):
    """Two processes building the same table into one folder at once both finish, and leave only whole files
    that a third reads without a warning."""
    code = WORKER.format(sigma=SIGMA, speed=SPEED, opts=OPTS, times=TIMES.tolist())
    env = {**os.environ, "PYTHONPATH": os.path.dirname(os.path.dirname(os.path.abspath(__file__)))}
    folder = str(tmp_path / "shared")
    procs = [subprocess.Popen([sys.executable, "-c", code, folder], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, env=env) for _ in range(2)]
    outs = [p.communicate(timeout=600) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [o[1][-2000:] for o in outs]
    assert [o[0].strip() for o in outs] == ["3", "3"]
    human = reach.RationalIrrationalHuman(sigma=SIGMA, speed=SPEED)
    reader = CachedBAFRSPredictor(human, cache_dir=folder, belief_intervals=3, **OPTS)
    assert not list(reader.table_dir(TIMES).glob("*.tmp"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert reader.build(TIMES)["disk"] == 3


def test_predict_many_matches_single_predictions(tmp_path):
    pred = make(tmp_path)
    pos = [(0.0, 0.0), (3.0, -1.0), (-2.0, 4.0)]
    bel = [(0.9, 0.1), (0.2, 0.8), (0.55, 0.45)]
    hs = [0.0, 1.0, -2.5]
    many = pred.predict_many(pos, bel, TIMES, hs)
    for occ, x, b, h in zip(many, pos, bel, hs):
        one = pred.predict(x, b, TIMES, h)
        assert all(g.equals_exact(k, 0.0) for g, k in zip(occ.sets, one.sets))


def test_import_reach_does_not_import_scipy_optimize():
    code = "import sys, reach; print('scipy.optimize' in sys.modules)"
    env = {**os.environ, "PYTHONPATH": os.path.dirname(os.path.dirname(os.path.abspath(__file__)))}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.strip() == "False"
    assert reach.BeliefTimes is reach.analysis.BeliefTimes  # the lazy names still resolve
