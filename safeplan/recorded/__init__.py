"""The recorded-pedestrian benchmark: windows of the ETH/UCY recordings that the robot must cross.

Each window is a scenario (a dict in the scenario file layout, `safeplan.scenario.scenario_from_dict`) in which
the people replay their recorded tracks and do not react to the robot, and the robot crosses the scene between
two points chosen so that its straight path meets people. The robot does not know where anyone is going: each
person is modelled as rational / irrational around the heading last observed (`nominal = "observed"`), so the
BA-FRS, the Bayesian set and the full FRS all predict from the same model.

Recordings (`load_recording`, `read_ethucy`; module `safeplan.recorded.ethucy`): `frame ped x y` rows in
metres; 10 frame ids are 0.4 s in every file but `biwi_eth` (0.667 s); frame ids have gaps where nobody was
annotated, so times are frame ids times the step, never row counts; a track is cut where one person's
consecutive frames are more than `MAX_GAP_STEPS` steps apart. Every row is checked: a NaN or infinite value, a
duplicated frame, a jump faster than `MAX_SPEED` (10 m/s) or an empty file raises `RecordingError` naming the
file and the line(s). The same parser reads the replay files of scenario files.

Choosing a window (`find_windows`), per scene, deterministic (no randomness):
1. candidate start times t0 every `stride` seconds; the robot's straight path is a segment of length
   `path_length` through the median position of the people present in [t0, t0 + duration / 2], at each of
   `n_angles` directions (both ways), inside the scene's extent (the 2nd-98th percentile box of all positions);
2. along that path at `approach_speed` (m/s, the robot's cruise), a person "meets" the robot when their
   centre-to-centre distance drops below `meet_distance` (m) while the robot is still walking the path;
3. a candidate is kept when at least one person meets the robot and nobody is within `clear_start` (m) of the
   start, nor of the robot walking its path, during the first second (`safeplan.recorded.clear_start`: the
   distance from the start is exact, on the tracks as the scenario replays them, extended by the lead-in the
   window is chosen for: `find_windows(lead_in=...)`, `window_scenarios(clear_for_lead_in=...)`); its people are those who come within `include_distance` (m) of the path, the
   `max_humans` nearest to it if there are more (the crowd is *thinned*: the others are left out of the episode,
   which happens in the dense student scenes; `Window.thinned` counts them); the score is the number met minus
   the number left out, then the number met, then fewer people;
4. the best-scoring windows that do not overlap in time are taken, up to `windows` per scene.

The people in a window's scenario are those present during [t0 - 1 s, t0 + duration + 2 s] who come within
`include_distance` of the path; times are relative to t0 (a person can be present before it). With
`lead_in` > 0 (s), every included track whose first annotated sample falls after t0 - 1 s is extended backward
by `lead_in` seconds at its first observed velocity (`extend_backward`, module `safeplan.recorded.lead_in`), so
that the person walks into view instead of appearing next to the robot; the recorded samples are kept as they
are, and the window's key and label carry the lead-in. The windows are chosen clear for the lead-in
(`clear_for_lead_in`, by default the lead-in itself); runs with and without a lead-in that give the same
`clear_for_lead_in` share their windows, because a window clear for a lead-in is clear for every shorter one.

`window_scenarios(**params)` is what a sweep file's `[[recorded]]` table calls. The tables of the benchmark (per
scene and overall: success, collisions, minimum distance, time to goal, coverage of the true future positions
at every look-ahead, conservativeness against the full FRS) come from `safeplan.summary.recorded_tables` over
the sweep's rows.

Data: `ethucy_dir()`: the eight files shipped in `safeplan/data/ethucy/` (credits in its README.md), or the folder
named by the environment variable SAFEPLAN_ETHUCY.
Credit: ETH (biwi_*) Pellegrini et al., ICCV 2009; UCY (crowds_*, students*, uni_examples) Lerner et al.,
Computer Graphics Forum 2007 (as distributed with Trajectron++).
"""
from .ethucy import (
                     MAX_GAP_STEPS,
                     MAX_SPEED,
                     SCENES,
                     STEP,
                     STEP_BIWI_ETH,
                     EthucyRows,
                     Recording,
                     RecordingError,
                     Track,
                     default_step,
                     ethucy_dir,
                     load_recording,
                     read_ethucy,
                     scene_step,
)
from .lead_in import FIRST_VELOCITY_SAMPLES, extend_backward, first_velocity
from .windows import Window, find_windows, window_scenarios

__all__ = ["FIRST_VELOCITY_SAMPLES", "MAX_GAP_STEPS", "MAX_SPEED", "SCENES", "STEP", "STEP_BIWI_ETH", "EthucyRows",
           "Recording", "RecordingError", "Track", "Window", "default_step", "ethucy_dir", "extend_backward",
           "find_windows", "first_velocity", "load_recording", "read_ethucy", "scene_step", "window_scenarios"]
