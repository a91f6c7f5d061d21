"""`BeliefTracker`: the belief P(λ) followed along an observed path, one observation at a time.

This is the estimator of the closed loop and of `reach.OnlinePredictor`: each observed heading and position
moves the belief by the dynamics of `reach.beliefs` (continuous, exact for no intrinsic change) or by one
discrete Bayes update.
"""
from __future__ import annotations

import math

import numpy as np

from .belief_checks import _check_gamma, validate_belief
from .beliefs import bayes_update, belief_flow
from .errors import ModelError
from .intrinsic import IntrinsicChange, _check_intrinsic
from .human_model import HumanModel
from .model_inputs import as_positions


class BeliefTracker:
    """Follows the belief along an observed path (the closed loop's estimator).

    Parameters
    ----------
    model : HumanModel
        The heading model (K hypotheses).
    prior : array_like, shape (K,)
        The initial belief (non-negative, summing to 1).
    gamma : float
        Observation rate, 1/s, >= 0.
    intrinsic : IntrinsicChange, optional
        Intrinsic change k(P) of the belief; default none.
    mode : {"continuous", "bayes"}
        "continuous" integrates dP/dt = gamma (P+ - P) + k(P) over each observation's duration dt with the
        heading and position held fixed (`belief_flow`, exact for k = 0); "bayes" applies one discrete Bayes
        update per observation (dt then only drives k).

    Raises
    ------
    ModelError
        When `model` is not a `HumanModel`, `mode` is unknown, or `prior`, `gamma` or `intrinsic` is invalid.
    """

    def __init__(self, model: HumanModel, prior, gamma: float = 1.0, intrinsic: IntrinsicChange | None = None,
                 mode: str = "continuous"):
        if not isinstance(model, HumanModel):
            raise ModelError(f"model must be a HumanModel, got {model!r}")
        if mode not in ("continuous", "bayes"):
            raise ModelError(f"mode must be 'continuous' or 'bayes', got {mode!r}")
        self.model = model
        self.gamma = _check_gamma(gamma)
        self.intrinsic = _check_intrinsic(intrinsic, model.n_lambda)
        self.mode = mode
        self._belief = validate_belief(prior, model.n_lambda, "prior")
        if self._belief.ndim != 1:
            raise ModelError(f"prior must be one belief of {model.n_lambda} entries, got shape {self._belief.shape}")

    @property
    def belief(self) -> np.ndarray:
        """The current belief, shape (K,) (a copy)."""
        return self._belief.copy()

    def reset(self, prior) -> None:
        """Restart from a new belief.

        Parameters
        ----------
        prior : array_like, shape (K,)
            The new belief.

        Raises
        ------
        ModelError
            When `prior` is not a belief of K entries.
        """
        self._belief = validate_belief(prior, self.model.n_lambda, "prior")

    def observe(self, position, heading, dt: float) -> np.ndarray:
        """Take in one observation: the person at `position` walked with `heading` for `dt`.

        Parameters
        ----------
        position : array_like, shape (2,)
            Position of the observation, m.
        heading : float
            Observed heading, rad.
        dt : float
            How long the heading was held, s, >= 0.

        Returns
        -------
        numpy.ndarray, shape (K,)
            The updated belief (a copy).
        """
        if self.mode == "continuous":
            self._belief = belief_flow(self.model, self._belief, heading, position, dt, self.gamma, self.intrinsic)
        else:
            self._belief = bayes_update(self.model, self._belief, heading, position)
            if self.intrinsic is not None and dt > 0:
                self._belief = self.intrinsic.flow(self._belief, dt)
        return self.belief

    def observe_track(self, positions, times, min_step: float = 1e-6) -> np.ndarray:
        """Observe a recorded track.

        The heading of each segment is atan2 of its displacement, observed at the segment's start; a segment
        shorter than `min_step` carries no heading, so only k acts on it.

        Parameters
        ----------
        positions : array_like, shape (T, 2)
            Positions along the track, m.
        times : array_like, shape (T,)
            Their times, s, non-decreasing.
        min_step : float
            Shortest segment that carries a heading, m.

        Returns
        -------
        numpy.ndarray, shape (T, K)
            The belief after each point (row 0 is the belief before the track).

        Raises
        ------
        ModelError
            When the positions are malformed or the times are not T finite non-decreasing values.
        """
        pos = as_positions(positions)
        t = np.asarray(times, dtype=float).reshape(-1)
        if len(t) != len(pos) or np.any(np.diff(t) < 0) or not np.all(np.isfinite(t)):
            raise ModelError(f"times must be {len(pos)} finite non-decreasing values, got {times!r}")
        out = [self.belief]
        for k in range(1, len(pos)):
            d = pos[k] - pos[k - 1]
            dt = t[k] - t[k - 1]
            if np.hypot(*d) >= min_step:
                self.observe(pos[k - 1], math.atan2(d[1], d[0]), dt)
            elif self.intrinsic is not None and dt > 0:
                self._belief = self.intrinsic.flow(self._belief, dt)
            out.append(self.belief)
        return np.array(out)
