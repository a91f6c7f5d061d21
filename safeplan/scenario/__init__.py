"""Scenario files: TOML under `scenarios/`, loaded into validated, frozen dataclasses.

A scenario says everything one closed-loop episode needs: the world (bounds, static obstacles), the robot
(start, goal, limits), the humans (how each really walks, and the model the robot uses to predict them),
the predictor and planner settings, and the run (duration, seed, sensing). `load_scenario(path)` reads and
checks a file; every problem raises `ScenarioError` naming the file, the key and what is wrong (an unknown
key, a missing field, a wrong type, a polygon that is not valid, a start inside an obstacle, ...).
`check_scenario(path)` (what `safeplan check` runs) also builds every predictor, planner and simulated person,
so that the options passed on to them are checked too.

Modules: `spec` (the dataclasses), `read` and `humans` (dict -> Scenario), `write` (Scenario -> dict), `files`
(finding and loading files), `validate` (the full check). The tables are read with `safeplan.config.Table`.

File format (every key; see `scenarios/*.toml` for complete examples, and docs/guide/scenarios.md):

    name = "misspecified_goal"            # optional, default: the file name
    description = "..."                   # optional

    [world]
    bounds = [xmin, ymin, xmax, ymax]     # metres: plot extent, where wanderers stay, and the sensing area
    enclosed = false                      # true: the bounds are walls the planner must avoid
    [[world.obstacles]]                   # any number; exactly one of polygon / box / circle
    name = "wall"                         # optional
    polygon = [[x, y], [x, y], ...]       # a simple polygon (>= 3 corners); or
    box = [xmin, ymin, xmax, ymax]        # an axis-aligned rectangle; or
    circle = [x, y, radius]

    [robot]
    start = [x, y, heading]               # m, m, rad (heading from +x, counter-clockwise)
    speed = 0.0                           # initial speed, m/s
    goal = [x, y]
    goal_tolerance = 0.3                  # reached when the centre is this close to the goal (m)
    v_max = 0.6; omega_max = 1.1; radius = 0.2; dt = 0.05   # DubinsCar limits (m/s, rad/s, m, s)

    [[humans]]                            # any number
    name = "h0"; radius = 0.2; speed = 0.6        # true walking speed (m/s)
    start = [x, y]                        # not for a replay (it starts where its track does)
    [humans.behaviour]                    # how the person really walks (see safeplan.agents)
    kind = "goal"                         # toward `goal`, heading noise `heading_noise` (rad) redrawn every
                                          #   `noise_dt` s; stops there (or `then = "wander"`)
         | "waypoints"                    # scripted: straight lines through `waypoints`, `loop = false`
         | "wander"                       # heading random walk, `turn_noise` rad/sqrt(s), inside the bounds
         | "stand"                        # does not move
         | "replay"                       # a recorded track: `file` (ETH/UCY text, relative to this file) and
                                          #   `pedestrian` id, or inline `times` + `positions`; `time_step` s
                                          #   per `frame_step` frame ids (default 0.4 s, biwi_eth 0.667 s);
                                          #   `start_frame` (frame id at t = 0), `origin` subtracted
    [humans.model]                        # what the robot believes
    kind = "goal_directed"                # `goals` [[x, y], ...] (>= 2), `sigma` rad (scalar or per goal)
         | "rational_irrational"          # `sigma`, and `nominal_heading` (rad) or `goal` [x, y] or
                                          #   `nominal = "observed"` (the heading last observed)
    speed = 0.6                           # model speed (default: the human's speed)
    prior = [0.5, 0.5]                    # one probability per hypothesis

    [predictor]
    kind = "bafrs" | "bayes" | "frs"
    horizon = 1.5                         # s predicted ahead at every replan, or one per planner kind:
                                          #   horizon = {nlp = 3.0, spline = 1.5}
    step = 0.25                           # s between predicted sets
    gamma = 1.0                           # observation rate of the belief (1/s), tracker and BA-FRS alike
    r0 = 0.15                             # initial disk around the measured position (m), >= cell / sqrt(2)
    calibration = "calib.toml"            # optional: a calibration TOML file (relative to this file); None
    clip_to_reach = true                  # intersect every set with the disk r0 + v (t - t_k): the exact full
                                          #   FRS at the model's speed v (trims grid margins beyond it)
    [predictor.bafrs]                     # keyword arguments of reach.BAFRSPredictor (delta, cell, ...)
    [predictor.bayes]                     # of reach.BayesPredictor (mass, cell, dt, ...)
    [predictor.frs]                       # of reach.FullFRSPredictor (cell, ...)

    [planner]
    kind = "nlp" | "spline"
    horizon = 3.0; dt = 0.1               # s
    replan = 0.5                          # s between replans (the executed part of every plan)
    [planner.nlp]                         # keyword arguments of safeplan.NLPPlanner (may override horizon, dt)
    [planner.spline]                      # of safeplan.SplinePlanner (may override horizon, dt)
    (predictions look min(predictor.horizon, the planner's horizon) ahead)

    [run]
    duration = 20.0                       # s, the episode ends at the goal or here
    seed = 0                              # randomness of the simulated humans
    sense_dt = 0.1                        # s between position observations (headings come from them)
    sensing_range = inf                   # m: humans farther away are not predicted
    personal_space = 0.8                  # m, centre-to-centre (for the metric "time within personal space")
    stop_on_collision = true              # the episode ends at the first contact (as in CrowdNav)
"""
from ..config import REQUIRED
from ..errors import ScenarioError
from .files import DEFAULT_SCENARIO, SCENARIO_DIR, find_scenario, list_scenarios, load_scenario
from .read import scenario_from_dict
from .spec import (BEHAVIOUR_KINDS, BIWI_ETH_STEP, ETHUCY_STEP, MODEL_KINDS, PLANNER_KINDS, PREDICTOR_KINDS,
                   BehaviourConfig, HumanConfig, ModelConfig, Obstacle, PlannerConfig, PredictorConfig, RobotConfig,
                   RunConfig, Scenario, World)
from .validate import check_scenario

__all__ = ["REQUIRED", "ScenarioError", "DEFAULT_SCENARIO", "SCENARIO_DIR", "find_scenario", "list_scenarios",
           "load_scenario", "scenario_from_dict", "check_scenario", "BEHAVIOUR_KINDS", "BIWI_ETH_STEP",
           "ETHUCY_STEP", "MODEL_KINDS", "PLANNER_KINDS", "PREDICTOR_KINDS", "BehaviourConfig", "HumanConfig",
           "ModelConfig", "Obstacle", "PlannerConfig", "PredictorConfig", "RobotConfig", "RunConfig", "Scenario",
           "World"]
