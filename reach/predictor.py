"""The predictor interface: where a person can be, from a measured position and a belief, as a `reach.Occupancy`.

Every predictor of `reach` (BA-FRS, full FRS, Bayesian, constant velocity, ...) is a `Predictor`: an object with
a `kind` name (a short string such as "bafrs", used in logs, tables and configuration files) and
`predict(position, belief, times) -> Occupancy`. A predictor that also needs the person's velocity (the
constant-velocity baseline) sets `uses_velocity = True` and takes it as the keyword argument `velocity`;
`reach.OnlinePredictor` passes it.
"""
from __future__ import annotations

from .occupancy import Occupancy


class Predictor:
    """Base class of the predictors: `predict(position, belief, times) -> reach.Occupancy`.

    Attributes
    ----------
    kind : str
        The predictor's name in configuration files and tables ("bafrs", "frs", "bayes", "cv", ...).
    uses_velocity : bool
        Whether `predict` takes the keyword argument `velocity` (m/s, shape (2,)): the velocity estimated
        from the last observed displacement.
    """

    kind: str = "predictor"
    uses_velocity: bool = False

    def predict(self, position, belief, times) -> Occupancy:
        """The sets where the person can be at `times`.

        Parameters
        ----------
        position : array-like (2,)
            The measured position (m) at times[0].
        belief : array-like (K,)
            The belief over the model's hypotheses at times[0] (ignored by predictors without a model).
        times : array-like (T,)
            Strictly increasing absolute times (s), T >= 2.

        Returns
        -------
        reach.Occupancy
            One set per time; the set at times[0] holds the measured position.
        """
        raise NotImplementedError
