"""reach: Hamilton-Jacobi level sets (Numba) and reachability-based prediction of people.

`reach` never imports `safeplan`; its hand-over to planners is `reach.Occupancy`.
"""
from .errors import (GridError, ModelError, OccupancyError, ReachError, ReachWarning, SettingsError,
                     TruncatedPredictionError)
from .grid import Grid
from .contours import contour_set
from .occupancy import Occupancy

__all__ = ["Grid", "Occupancy", "contour_set", "ReachError", "GridError", "SettingsError", "OccupancyError",
           "ModelError", "ReachWarning", "TruncatedPredictionError"]
from .solver import Settings, Solution, solve, default_margin
from .systems import ConstantSpeedHuman, DubinsCarSystem, System

__all__ += ["Settings", "Solution", "solve", "default_margin", "System", "ConstantSpeedHuman", "DubinsCarSystem"]
from .predictor import Predictor
from .bafrs import BAFRSPredictor, BAFRSSystem
from .frs import FullFRSPredictor
from .reach_disk import clip_to_reach, reach_disk

__all__ += ["Predictor", "BAFRSPredictor", "BAFRSSystem", "FullFRSPredictor", "reach_disk", "clip_to_reach"]
from .angles import wrap_angle
from .goal_directed_human import GoalDirectedHuman
from .human_model import HumanModel
from .rational_irrational_human import RationalIrrationalHuman
from .wrapped_normal import wrapped_normal_pdf
from .beliefs import bayes_update, belief_flow, belief_rate, observation_flow, posterior_table, validate_belief
from .intrinsic import IntrinsicChange, MixingToward
from .belief_tracker import BeliefTracker
from .arcs import ArcSet
from .controls import allowed_arcs, allowed_arcs_many
from .heading_mask import allowed_mask
from .montecarlo import sample_delta_likely_paths, sample_trajectories
from .bayes import BayesPredictor, mass_threshold

__all__ += ["HumanModel", "GoalDirectedHuman", "RationalIrrationalHuman", "wrap_angle", "wrapped_normal_pdf",
            "BeliefTracker", "IntrinsicChange", "MixingToward", "bayes_update", "belief_flow", "belief_rate",
            "observation_flow", "posterior_table", "validate_belief", "ArcSet", "allowed_arcs", "allowed_arcs_many",
            "allowed_mask", "sample_delta_likely_paths", "sample_trajectories", "BayesPredictor", "mass_threshold"]
from .cache import CachedBAFRSPredictor, HeadingView, bafrs_predictor, default_cache_dir, is_symmetric

__all__ += ["CachedBAFRSPredictor", "HeadingView", "bafrs_predictor", "default_cache_dir", "is_symmetric"]

from .analysis import BeliefTimes, ClosedFormTimes, analyze_belief_times, belief_time_closed_form

__all__ += ["analyze_belief_times", "belief_time_closed_form", "BeliefTimes", "ClosedFormTimes"]
from .cv import ConstantVelocityPredictor
from .online import ObservationError, OnlinePredictor, observed_heading, prediction_times
from .conformal import CalibrationError, conformal_quantile, make_samples, wilson_interval
from .calibration import Calibration, calibrate, register_predictor
from .speed_band import RelativeSpeedBand, fit_relative_speed_band

__all__ += ["ConstantVelocityPredictor", "OnlinePredictor", "ObservationError", "observed_heading",
            "prediction_times", "CalibrationError", "conformal_quantile", "make_samples", "wilson_interval",
            "Calibration", "calibrate", "register_predictor", "RelativeSpeedBand", "fit_relative_speed_band"]



def __getattr__(name):
    # `reach.DubinsCar`, the old name of `reach.DubinsCarSystem`, kept for one release (not in __all__)
    from .systems import deprecated_name
    return deprecated_name(__name__, name)
