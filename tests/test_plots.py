"""reach.plots: each figure function draws what it is given (patches, extents, pixels) and saves a PNG."""
from __future__ import annotations

import numpy as np
import shapely

import reach
from reach import plots


def _disk_occupancy():
    times = np.array([0.0, 0.5, 1.0])
    sets = [shapely.Point(1.0, -2.0).buffer(0.2 + 0.5 * t) for t in times]
    return reach.Occupancy(times, sets)


def test_plot_occupancy_draws_one_outline_per_time_covering_each_set(tmp_path):
    occ = _disk_occupancy()
    path = tmp_path / "occ.png"
    fig = plots.plot_occupancy(occ, label="disk", path=path)
    ax = fig.axes[0]
    assert len(ax.patches) == len(occ.times)
    # every patch is the outline of its set: same bounds
    for patch, t in zip(ax.patches, occ.times):
        verts = patch.get_path().vertices
        bx = occ.at(t).bounds
        assert np.allclose([verts[:, 0].min(), verts[:, 1].min(), verts[:, 0].max(), verts[:, 1].max()], bx,
                           atol=1e-9)
    # later times are drawn darker (larger alpha)
    alphas = [p.get_alpha() for p in ax.patches]
    assert all(a < b for a, b in zip(alphas, alphas[1:]))
    assert [h.get_label() for h in ax.get_legend_handles_labels()[0]] == ["disk"]
    assert path.stat().st_size > 1000 and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_occupancy_at_chosen_times_only():
    occ = _disk_occupancy()
    fig = plots.plot_occupancy(occ, times=[1.0])
    assert len(fig.axes[0].patches) == 1
    verts = fig.axes[0].patches[0].get_path().vertices
    assert np.isclose(verts[:, 0].max() - verts[:, 0].min(), occ.at(1.0).bounds[2] - occ.at(1.0).bounds[0])


def test_plot_distribution_shows_the_probabilities_on_the_grid(tmp_path):
    grid = reach.Grid((-1.0, -2.0), (1.0, 2.0), (11, 21))
    X, Y = np.meshgrid(grid.axes[0], grid.axes[1], indexing="ij")
    probs = np.exp(-(X ** 2 + Y ** 2))
    probs /= probs.sum()
    fig = plots.plot_distribution(grid, probs, title="gauss", path=tmp_path / "d.png")
    ax = fig.axes[0]
    mesh = ax.collections[0]
    shown = np.asarray(mesh.get_array()).reshape(len(grid.axes[1]), len(grid.axes[0]))
    assert np.allclose(shown, probs.T)
    assert ax.get_title() == "gauss"
    assert (tmp_path / "d.png").is_file()


def test_plot_distribution_of_the_bayesian_predictor_sums_to_one():
    human = reach.GoalDirectedHuman([(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    pred = reach.BayesPredictor(human, cell=0.2)
    grid, probs, _ = pred.distribution((0.0, 0.0), (0.5, 0.5), [0.0, 0.5, 1.0])
    fig = plots.plot_distribution(grid, probs[-1])
    shown = np.asarray(fig.axes[0].collections[0].get_array())
    assert np.isclose(shown.sum(), probs[-1].sum()) and 0.99 < probs[-1].sum() <= 1.0 + 1e-9
