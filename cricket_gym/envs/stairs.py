"""``cricket_gym/CricketStairs-v0``: climb a staircase, joint by joint."""

from __future__ import annotations

from typing import Any

from ._base import CricketEnv


class CricketStairsEnv(CricketEnv):
    """
    ## Description
    The Cricket, a quadruped whose four legs end in tracks, stands before a staircase
    (the paper climbs rises of 1-4 track heights h_t = 0.1 m; ``rise`` accepts 0.2-4.5). In residual
    mode (the default) the paper's scripted climbing gait runs inside the simulation and the
    agent adds offsets to its joint targets and belt speeds at every control step (50 Hz); the
    gait's planner re-anchors on the measured state, so the offsets change what it plans next.
    With ``residual=False`` the action is the targets themselves. Energy is the paper's motor
    model (eqs. 3-8): positive mechanical work plus armature heat of 16 joints and 4 tracks.

    ## Action Space
    ``Box(-1, 1, (20,), float32)``: 16 joint offsets (× ``residual_scale`` rad; legs fl, fr, rl,
    rr, joints 1-4) then 4 belt speed offsets (× ``track_residual_scale`` m/s). With
    ``residual=False``: joint targets across the joint ranges and belt speeds of
    ``± max_track_speed_m_s`` (``configs/env/common.yaml``).

    ## Observation Space
    ``Box(-100, 100, (65,), float32)`` (entries clipped) with the default 12-point scan (``env.obs_names``):
    joint angles q (16, rad) and speeds q̇ (16), belt speeds (4), gravity in the body frame (3),
    body linear and angular velocity in the body frame (6), body height above the terrain (1),
    gait phase sin, cos (2: which of the FR, FL, RL, RR movement loops runs, and how far),
    track contact flags (4), static stability margin (1, m, clipped to ±0.5), and the terrain
    height scan ahead relative to the body (12).

    ## Rewards
    Per step (weights in ``configs/env/common.yaml`` under ``reward``):
    ``reward_progress`` = ``progress_per_m`` × forward body progress;
    ``reward_energy`` = −``energy_per_j`` × the step's energy (J);
    ``reward_stability`` = ``stability`` × clip(margin / ``stability_clip_m``, −1, 1);
    ``reward_fall`` = −``fall_penalty`` on tipping, body contact or a blow-up;
    ``reward_success`` = ``success_bonus`` when all four tracks rest on the top tread.
    Each term is in ``info``.

    ## Starting State
    The robot stands in the climbing posture 0.52 m before the first riser, settled for 25
    control steps. ``rise`` may be a (low, high) range drawn at reset; domain randomisation
    scales masses, friction and motor constants.

    ## Episode End
    Terminated on success (all four tracks on the top tread), tipping (tilt above
    ``max_tilt_rad``), body-terrain contact, a physics blow-up, or (residual mode, with
    ``terminate_on_gait_failure``, the default) the scripted gait giving up, on the step
    after (``info["termination"]`` says which: ``"gait_failure"`` for the last, with the
    fall penalty). Truncated at 5000 steps (100 s) by the registration's time limit.

    ## Info
    ``energy_j``, ``energy_mech_j``, ``energy_heat_j`` (since reset), ``step_energy_j``,
    ``distance_m`` (path length s), ``energy_per_m`` (eq. 8), ``progress_m``,
    ``stability_margin_m``, ``min_stability_margin_m``, ``phase`` (gait phase 1-3), ``success``,
    ``termination``, ``rise_ht``, ``time_s``, each reward term, ``gait_failure`` (the gait's
    reason) once the scripted gait has given up, and ``actuator_log`` (per physics step τ and θ̇) with
    ``config={"log_actuators": True}``.

    ## Arguments
    ``gymnasium.make("cricket_gym/CricketStairs-v0", rise=None, tread_m=None, n_steps=None,
    friction=None, domain_randomization=None, config=None, residual=True,
    residual_scale=None, render_mode=None)``: ``config`` is a YAML file or a mapping overriding
    ``configs/env/``; None keeps the file's value (``rise_ht``: 1 h_t). ``rise`` is in h_t,
    0.2-4.5 (lower steps
    count as flat ground); ``friction`` at least 0.45 (on less the planted tracks slip out
    from under the gait's stance), with domain randomisation its lowest scaled value too.
    Actions of any integer or float dtype (arrays or lists) are accepted and cast; values
    outside [-1, 1] are clipped.

    ## Version History
    * v0: initial version.
    """

    _task = "stairs"

    def __init__(
        self,
        *,
        residual: bool = True,
        residual_scale: float | None = None,
        track_residual_scale: float | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(
            residual=residual,
            residual_scale=residual_scale,
            track_residual_scale=track_residual_scale,
            **kwargs,
        )

    @classmethod
    def task_overrides(
        cls,
        *,
        residual: bool = True,
        residual_scale: float | None = None,
        track_residual_scale: float | None = None,
        **rest: Any,
    ) -> dict[str, Any]:
        """``residual``, ``residual_scale`` (rad) and ``track_residual_scale`` (m/s)."""
        super().task_overrides(**rest)
        out: dict[str, Any] = {"residual": bool(residual)}
        if residual_scale is not None:
            out["residual_scale_rad"] = residual_scale
        if track_residual_scale is not None:
            out["track_residual_scale_m_s"] = track_residual_scale
        return out
