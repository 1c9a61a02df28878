"""``cricket_gym/CricketGaitTune-v0``: set the scripted gait's parameters loop by loop."""

from __future__ import annotations

from ._base import CricketEnv


class CricketGaitTuneEnv(CricketEnv):
    """
    ## Description
    The paper's scripted climbing gait climbs one step; before each movement loop (one leg's
    step: FR, FL, RL, RR in the paper's order) the agent sets the gait parameters the loop
    runs with. A whole climb is a short episode of a few dozen decisions.

    ## Action Space
    ``Box(-1, 1, (4,), float32)``: stride (m), swing clearance (m), the body shift beyond the
    minimum stability margin before a lift (m) and the joint acceleration limit (rad/s²).
    0 is the value in ``configs/gait/climb.yaml``; −1 and +1 are the safe bounds of
    ``gait_bounds`` in ``configs/env/common.yaml`` (piecewise linear between).

    ## Observation Space
    ``Box(-100, 100, (31,), float32)`` (entries clipped) with the default scan (``env.obs_names``): the rise (h_t),
    the next leg (one-hot, 4), which tracks rest on the top level (4), gravity in the body
    frame (3), body height above the start level and distance to the riser (2), stability
    margin (1), the parameters in force (4) and the terrain scan relative to the body (12).

    ## Rewards
    −``energy_per_m_scale`` × the loop's energy per metre of forward progress (divided by at
    least ``min_distance_m``), plus ``success_bonus`` when all four tracks reach the top, minus
    ``failure_penalty`` when the climb fails (``configs/env/common.yaml``, ``efficiency``).

    ## Starting State
    As ``CricketStairs-v0``.

    ## Episode End
    Terminated when the gait reaches the top (success), fails (a refused lift, no reachable
    foothold: ``info["termination"]`` is ``"gait_failure"`` and ``info["gait_failure"]`` has the
    planner's message), the robot tips, touches the terrain with its body, blows up, or a loop
    exceeds ``max_loop_s``. Truncated at 200 loops.

    ## Info
    The energy keys of ``CricketStairs-v0`` plus ``loop_energy_j``, ``loop_progress_m``,
    ``loop_energy_per_m``, ``reward_efficiency``, ``reward_terminal``, the four parameters and
    ``gait_failure`` once the gait has given up.

    ## Arguments
    The shared ones (see ``CricketStairsEnv``).

    ## Version History
    * v0: initial version.
    """

    _task = "gait_tune"
