"""The metrics of the predictions logged in an episode (`safeplan.metrics`): coverage of the true future positions
and conservativeness against the full FRS disk.
"""
from __future__ import annotations

import numpy as np

from reach import reach_disk


def coverage_pairs(episode):
    """Per (step, person, predicted time tau > t_k) with the person present at tau:
    rows (t_k, i, tau, inside, area, frs_area)."""
    rows = []
    sc = episode.scenario
    r0 = float(sc.predictor.r0)
    for step in episode.steps:
        for i, hs in enumerate(step.humans):
            occ = hs.occupancy
            if occ is None:
                continue
            v = float(sc.humans[i].model.speed)
            for j in range(1, len(occ.times)):
                tau = float(occ.times[j])
                if tau > episode.human_times[-1] + 1e-9 or not episode.human_present(i, tau):
                    continue
                p = episode.human_position(i, tau)
                inside = bool(occ.contains(p[None, :], tau)[0])
                area = float(occ.sets[j].area)
                frs = reach_disk(p, r0 + v * (tau - step.t)).area     # the centre does not change the area
                rows.append((step.t, i, tau, inside, area, frs))
    return rows


def coverage(episode) -> float | None:
    """Share of the true future positions inside the predicted set at their time (see the module docstring).

    Over every pair (step k, person i, predicted time tau > t_k) with the person present at tau: the fraction
    with h_i(tau) inside the predicted set at tau.

    Parameters
    ----------
    episode : safeplan.Episode
        A logged episode with its predictions.

    Returns
    -------
    float or None
        The share, in [0, 1]; None when there is no such pair (nothing was predicted).
    """
    rows = coverage_pairs(episode)
    if not rows:
        return None
    return float(np.mean([r[3] for r in rows]))


def conservativeness(episode) -> float | None:
    """Mean predicted area over the full FRS area at the same time (see the module docstring).

    sum over the coverage pairs of area(set at tau) / sum of area(reach_disk(r0 + v_i (tau - t_k))), the disk
    of a person of model speed v_i (m/s) grown from a disk of radius `predictor.r0` (m); area-weighted, so the
    long look-aheads dominate.

    Parameters
    ----------
    episode : safeplan.Episode
        A logged episode with its predictions.

    Returns
    -------
    float or None
        The ratio (1 for the full FRS clipped to that disk, smaller for tighter predictors); None when there is
        no pair.
    """
    rows = coverage_pairs(episode)
    if not rows:
        return None
    return float(sum(r[4] for r in rows) / sum(r[5] for r in rows))
