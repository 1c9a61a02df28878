"""Seeded evaluation episodes of a policy, logged one record per episode.

``cricket-gym evaluate MODEL`` runs a trained model; :func:`run_episodes` also runs the
scripted baselines (the zero residual / zero tuning action is the scripted gait; the mode
switch's Fig. 7 rule, always-roll and always-walk), which is what ``cricket-gym bench``
compares.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import pickle
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from . import ConfigError

Policy = Callable[[npt.NDArray[np.float32], Mapping[str, Any]], Any]


@dataclass
class Episode:
    """What one evaluation episode did (from its last info)."""

    policy: str
    env_id: str
    seed: int
    rise_ht: float
    success: bool
    steps: int
    time_s: float
    energy_j: float
    energy_mech_j: float
    energy_heat_j: float
    distance_m: float
    energy_per_m: float
    min_stability_margin_m: float
    termination: str | None
    switches: int
    gait_failure: str | None = None
    """Why the scripted gait gave up (``info["gait_failure"]``), if it did."""


def run_episodes(
    env_id: str,
    policy: Policy,
    seeds: Sequence[int],
    *,
    name: str,
    env_kwargs: Mapping[str, Any] | None = None,
    video: str | os.PathLike[str] | None = None,
    record: str | os.PathLike[str] | None = None,
) -> list[Episode]:
    """One episode per seed with ``policy(obs, info) -> action``; ``video`` writes an MP4 of
    the first episode (needs moviepy), ``record`` a recording of it for ``cricket-gym
    replay`` (:class:`cricket_gym.replay.RecordEpisode`, with the actuator log on)."""
    kwargs = dict(env_kwargs or {})
    if video is not None:
        kwargs["render_mode"] = "rgb_array"
    if record is not None:
        from .replay.record import RecordEpisode, with_actuator_log

        kwargs = with_actuator_log(kwargs)
    env = gym.make(env_id, **kwargs)
    if record is not None:
        env = RecordEpisode(env, record)
    if video is not None:
        from gymnasium.wrappers import RecordVideo

        path = Path(video)
        env = RecordVideo(
            env,
            str(path.parent / (path.stem + "_frames")),
            episode_trigger=lambda i: i == 0,
            name_prefix=path.stem,
            disable_logger=True,
        )
    out = []
    try:
        for seed in seeds:
            obs, info = env.reset(seed=int(seed))
            steps, done = 0, False
            while not done:
                obs, _, term, trunc, info = env.step(policy(obs, info))
                steps += 1
                done = term or trunc
            out.append(
                Episode(
                    policy=name,
                    env_id=env_id,
                    seed=int(seed),
                    rise_ht=float(info["rise_ht"]),
                    success=bool(info["success"]),
                    steps=steps,
                    time_s=float(info["time_s"]),
                    energy_j=float(info["energy_j"]),
                    energy_mech_j=float(info["energy_mech_j"]),
                    energy_heat_j=float(info["energy_heat_j"]),
                    distance_m=float(info["distance_m"]),
                    energy_per_m=float(info["energy_per_m"]),
                    min_stability_margin_m=float(info["min_stability_margin_m"]),
                    termination=info.get("termination"),
                    switches=int(info.get("switches", 0)),
                    gait_failure=info.get("gait_failure"),
                )
            )
    finally:
        env.close()
    if video is not None:
        folder = Path(video).parent / (Path(video).stem + "_frames")
        frames = sorted(folder.glob("*.mp4"))
        if frames:
            os.replace(frames[0], video)
        with contextlib.suppress(OSError):  # only if nothing else is in it
            folder.rmdir()
    return out


def zero_policy(env_id: str) -> Policy:
    """The scripted baseline: zero residual (stairs), zero tuning (gait), always roll."""
    env = gym.make(env_id)
    act_space = env.action_space
    env.close()
    zero = np.zeros(act_space.shape, dtype=np.float32) if act_space.shape else 0
    return lambda obs, info: zero


def constant_policy(action: int) -> Policy:
    """Always the same discrete action (mode switch: 0 roll, 1 walk)."""
    return lambda obs, info: np.int64(action)


def fig7_rule(
    factor: float = 1.0, window_s: float = 1.0, walk_m: float = 0.94, roll_hold_s: float = 3.0
) -> Policy:
    """The paper's mode-transition rule (Fig. 7) on the mode switch's info: walk when the
    rolling energy per metre E_R has exceeded T_R = factor × E_W for ``window_s``, for one
    vehicle length (``walk_m``) or until the obstacle is cleared (``info["obstacle_cleared"]``:
    the walk's climb has all four tracks on the level it went up to, with no rise left
    ahead), then roll again.

    ``factor``, ``window_s``, ``walk_m`` and ``roll_hold_s`` default to
    ``rust_env/src/locomotion/mode_switch.rs``'s ``ModeSwitchParams`` (``threshold_factor``,
    ``window_s``, ``walk_distance_m``, ``cooldown_s``), and this mirrors its state machine
    on the environment's decision period. The factor and window defaults are measured
    against factors of 0.8-2 and windows of 1-5 s by ``tools/sweep_fig7.py`` (its docstring
    has the commands, docs/results/README.md the figures).

    After a walk, E_R is compared with T_R only once the robot has rolled for
    ``roll_hold_s`` (the state machine's cooldown; ASSUMPTION): E_R over the first 2 s of
    rolling includes the change from the climb's stance into the rolling posture (598-602
    J/m after a 1.5 h_t block, against 478 J/m predicted for walking on the flat top; 417
    J/m by 3 s), so with a shorter hold the rule walks again on the flat top, where the
    walking loops cannot start from that stance. With holds of 0, 1, 2, 3 and 5 s
    (``fig7_rule(roll_hold_s=H)`` on the single-block courses of ``tools/sweep_fig7.py
    --block 1.5 --seeds 1,2,3,7``), 2, 2, 4, 4 and 4 of the 4 courses reach the goal; 3 s
    keeps a second in hand.

    The one difference from the state machine: the vehicle length is measured as forward
    progress along the course (``info["progress_m"]``), not path length: a climb's body
    shifts back and forth, and at 3 h_t its path passes 0.94 m with only the front legs up,
    where rolling again ends in body contact.
    """
    state: dict[str, Any] = {}

    def policy(obs: npt.NDArray[np.float32], info: Mapping[str, Any]) -> np.int64:
        now = float(info.get("time_s", 0.0))
        if now == 0.0:  # the reset's info: a new episode
            state.update(above_s=0.0, walk_from=None, t=0.0, roll_from=-math.inf)
        dist = float(info.get("progress_m", 0.0))
        if state["walk_from"] is not None:
            cleared = bool(info.get("obstacle_cleared", 0.0))
            if dist - state["walk_from"] < walk_m and not cleared:
                return np.int64(1)
            # Roll again; E_R is measured afresh from here (this info's is the walk's).
            state.update(walk_from=None, above_s=0.0, t=now, roll_from=now)
            return np.int64(0)
        e_r = float(info.get("rolling_energy_per_m", 0.0))
        e_w = float(info.get("walking_energy_per_m", math.inf))
        period = now - state["t"]
        state["t"] = now
        # (1e-6: time_s is a sum of physics steps, so a 3 s hold may read 2.9999999)
        above = e_r > factor * e_w and now - state["roll_from"] >= roll_hold_s - 1e-6
        state["above_s"] = state["above_s"] + period if above else 0.0
        if state["above_s"] >= window_s:
            state["walk_from"] = dist
            return np.int64(1)
        return np.int64(0)

    return policy


def model_sidecar(model: Path) -> dict[str, Any]:
    """The env id and keyword arguments a model was trained with: ``<stem>.json`` beside it,
    or the run's ``config.yml`` above it."""
    import yaml

    side = model.with_suffix(".json")
    if side.is_file():
        return json.loads(side.read_text())
    for parent in model.parents:
        cfg = parent / "config.yml"
        if cfg.is_file():
            meta = yaml.safe_load(cfg.read_text())
            env_id = meta["env_id"]
            extras = meta["hyperparameters"].get("cricket_gym", {}).get(env_id, {})
            return {"env_id": env_id, "env_kwargs": extras.get("env_kwargs", {})}
    raise ConfigError(
        f"{model}: cannot tell which environment it was trained on (no {side.name} beside it "
        "and no run config.yml above it)"
    )


def model_policy(model: str | os.PathLike[str]) -> tuple[Policy, dict[str, Any]]:
    """A trained PPO model as a policy (its VecNormalize statistics applied to the
    observations), and its sidecar. A folder is an RLlib run or checkpoint
    (:func:`cricket_gym.rllib.checkpoint_policy`)."""
    path = Path(model)
    if path.is_dir():
        from .rllib import checkpoint_policy

        return checkpoint_policy(path)
    from stable_baselines3 import PPO

    if not path.is_file():
        raise ConfigError(f"model {path}: no such file")
    side = model_sidecar(path)
    ppo = PPO.load(str(path), device="cpu")
    stats_path = path.with_name(path.stem + "_vecnormalize.pkl")
    stats = None
    if stats_path.is_file():
        with stats_path.open("rb") as f:
            stats = pickle.load(f)
    discrete = isinstance(ppo.action_space, gym.spaces.Discrete)

    def policy(obs: npt.NDArray[np.float32], info: Mapping[str, Any]) -> Any:
        o = stats.normalize_obs(obs) if stats is not None else obs
        action, _ = ppo.predict(o, deterministic=True)
        return np.int64(action) if discrete else action

    return policy, side


def summarize(episodes: Sequence[Episode]) -> dict[str, Any]:
    """Success rate and means/stds over episodes (energy per metre over finite values)."""
    epm = np.array([e.energy_per_m for e in episodes if math.isfinite(e.energy_per_m)])
    total = np.array([e.energy_j for e in episodes])
    mech = np.array([e.energy_mech_j for e in episodes])
    return {
        "episodes": len(episodes),
        "success_rate": float(np.mean([e.success for e in episodes])) if episodes else 0.0,
        "energy_per_m_mean": float(epm.mean()) if epm.size else math.nan,
        "energy_per_m_std": float(epm.std()) if epm.size else math.nan,
        "time_s_mean": float(np.mean([e.time_s for e in episodes])) if episodes else math.nan,
        "energy_j_mean": float(total.mean()) if episodes else math.nan,
        "mech_share": float(mech.sum() / total.sum()) if total.sum() > 0 else math.nan,
        "min_stability_margin_m": min(
            (e.min_stability_margin_m for e in episodes), default=math.nan
        ),
        "switches_mean": float(np.mean([e.switches for e in episodes])) if episodes else 0.0,
        "failures": sum(1 for e in episodes if not e.success),
    }


def evaluate(
    model: str | os.PathLike[str],
    *,
    episodes: int = 10,
    seed: int = 0,
    rise: float | None = None,
    video: str | None = None,
    record: str | None = None,
) -> tuple[dict[str, Any], list[Episode]]:
    """Evaluate a saved model; returns the summary and the episode records."""
    if episodes < 1:
        raise ConfigError(f"--episodes must be >= 1, got {episodes}")
    policy, side = model_policy(model)
    kwargs = dict(side.get("env_kwargs", {}))
    if rise is not None:
        kwargs["rise"] = rise
    eps = run_episodes(
        side["env_id"],
        policy,
        range(seed, seed + episodes),
        name=Path(model).stem,
        env_kwargs=kwargs,
        video=video,
        record=record,
    )
    summary = {"model": str(model), "env_id": side["env_id"], **summarize(eps)}
    summary["episode_log"] = [asdict(e) for e in eps]
    return summary, eps
