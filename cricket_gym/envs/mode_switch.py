"""``cricket_gym/CricketModeSwitch-v0``: roll or walk, over a random course."""

from __future__ import annotations

from typing import Any

from ._base import CricketEnv


class CricketModeSwitchEnv(CricketEnv):
    """
    ## Description
    A course of flat stretches, blocks and short staircases of random heights from 0 to 4 h_t,
    drawn from the reset seed (``course`` in ``configs/env/common.yaml``). Every decision
    period (1 s) the agent chooses to roll on the tracks (the rolling controller, which mounts
    rises up to about h_t with its flippers) or to walk (the scripted climbing gait toward the
    highest level in the scan ahead, or its movement loops on flat ground; a walk that starts
    straddling an edge or near a riser first rolls back, its ``mode`` already 1, and a climb
    starts by rolling to the stairs task's start distance). The paper's rule (Fig. 7) switches to walking when the
    rolling energy per metre E_R exceeds a threshold on the predicted walking energy E_W; the
    agent sees both and learns its own rule.

    ## Action Space
    ``Discrete(2)``: 0 roll, 1 walk.

    ## Observation Space
    ``Box(-100, 100, (21,), float32)`` (entries clipped) with the default scan: E_R over the sliding window
    (cleared at each change of mode, so it measures the mode running now) and
    E_W from ``configs/walking_energy.yaml`` for the highest rise ahead (both kJ/m), the mode
    (0/1), the time in it (/10 s), gravity in the body frame (3), forward speed (m/s), the
    stability margin (m) and the terrain scan relative to the body (12).

    ## Rewards
    −``energy_per_m_scale`` × the period's energy per metre travelled (divided by at least
    ``min_distance_m``), ``success_bonus`` at the goal, −``failure_penalty`` on a fall, and
    −``switch_penalty`` (0 by default) in the period each change of mode starts.

    ## Starting State
    Rolling posture at the start of the course, settled.

    ## Episode End
    Terminated at the goal (``goal_fraction`` of the course length), on tipping, body contact,
    a blow-up, or (with ``terminate_on_gait_failure``, the default) the walking mode's climb or
    walk giving up or doing nothing, on the control step after (``info["termination"]`` is
    ``"gait_failure"``, with −``failure_penalty``; off, the robot holds its posture).
    Truncated at 150 decisions.

    ## Info
    The energy keys, ``period_energy_j``, ``period_distance_m``, ``rolling_energy_per_m``,
    ``walking_energy_per_m``, ``rise_ahead_m``, ``mode``, ``switches``, ``walk_time_s``,
    ``obstacle_cleared`` (1 once the present walk's climb has all four tracks on the level it
    went up to with no rise left ahead: Fig. 7's "until the obstacle is cleared"; 0 again at
    the next change of mode),
    the reward terms (``reward_efficiency``, ``reward_terminal``, ``reward_switch``), and
    ``gait_failure`` (why the walking mode gave up) once it has. Once ``obstacle_cleared``
    the walking mode holds the climb's stance until the agent switches (the flat-ground
    walking loops cannot start from it).

    ## Arguments
    The shared ones, plus ``decision_period_s`` (None keeps the config's 1 s). ``rise`` is not
    used: the course draws its own heights.

    ## Version History
    * v0: initial version.
    """

    _task = "mode_switch"

    def __init__(self, *, decision_period_s: float | None = None, **kwargs: Any) -> None:
        super().__init__(decision_period_s=decision_period_s, **kwargs)

    @classmethod
    def task_overrides(
        cls, *, decision_period_s: float | None = None, **rest: Any
    ) -> dict[str, Any]:
        """``decision_period_s`` (s)."""
        super().task_overrides(**rest)
        return {} if decision_period_s is None else {"decision_period_s": decision_period_s}
