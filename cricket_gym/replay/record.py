"""Episode recordings: what a cricket-gym environment exposes at each step, in one file.

:class:`RecordEpisode` wraps an environment and writes its first episode;
:func:`record_episode` runs a policy for one episode and writes it; :func:`load_recording`
reads a file back (and refuses a missing, truncated or foreign one with a
:class:`RecordingError` that names the file and what was expected).

The file is a compressed NumPy archive (``np.savez_compressed``, no pickled objects): one
row per environment step (row 0 is the reset) of

- ``time_s``; ``link_pos`` (T, L, 3) and ``link_quat`` (T, L, 4, w x y z) of every URDF link;
  ``q`` (T, 16) joint angles (recovered from the link poses, unwrapped over time);
- ``belt_speed_m_s`` (T, 4): the belts' speed where the observation has it (the stairs
  task), else the track motors' pulley speed times the pulley radius (actuator log), else NaN;
- ``track_contact`` (T, 4); ``contact_points`` (T, K, 3) and ``contact_track`` (T, K), NaN and
  -1 past each row's points; ``support_polygon`` (T, P, 2), the convex hull of the contact
  points seen from above, NaN-padded; ``track_force_n`` (T, 4, 3), each track's contact
  force (normal plus friction, world N, the mean over the step's last control period) and
  ``track_cop_m`` (T, 4, 3), its centre of pressure (world m; zeros for an unloaded track);
  ``com`` (T, 3); ``stability_margin_m`` (T,);
- ``power_w`` (each step's energy over its duration), ``energy_j``, ``energy_mech_j``,
  ``energy_heat_j`` (T,); with the actuator log
  (``config={"log_actuators": True}``, which :func:`record_episode` and the command line
  switch on): ``joint_tau_nm``, ``joint_power_w`` (mechanical + heat, eqs. 3-8) (T, 16),
  ``track_tau_nm``, ``track_power_w`` (T, 4), ``leg_power_w`` (T, 4: a leg's four joints and
  its track) and, where each step's log covers the whole step, ``leg_energy_j`` (T, 4);
- ``reward`` (T,), ``action`` (T, A), ``obs`` (T, D), and ``info_<key>`` (T,) for every
  numeric or boolean entry of the step's info (the reward terms ``info_reward_*``, the gait's
  ``info_phase``, ...);
- the terrain boxes ``terrain`` (B, 7: min xyz, max xyz, friction), the URDF's text and path,
  the robot config's text, the environment's resolved config (``config_yaml``) and ``meta``
  (JSON: environment id, keyword arguments, seed, link, joint, observation and info names,
  how the episode ended).

A step of ``CricketStairs-v0`` is one 20 ms control period, so its recording has every
control step; a step of ``CricketModeSwitch-v0`` is a 1 s decision and one of
``CricketGaitTune-v0`` a movement loop, so theirs hold one row per decision or loop (the
core's environments expose their state only between steps).
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from ..geometry import convex_hull
from .urdf import UrdfModel, joint_angles, parse_urdf, quat_to_matrix, rpy_matrix

__all__ = [
    "FORMAT",
    "RecordEpisode",
    "Recording",
    "RecordingError",
    "load_recording",
    "record_episode",
]

FORMAT = "cricket-gym-recording"
VERSION = 2

Policy = Callable[[npt.NDArray[np.float32], Mapping[str, Any]], Any]


class RecordingError(ValueError):
    """A recording file is missing, unreadable or not a cricket-gym recording, or a
    recorder was used wrongly; the message names the file or argument."""


#: Per-step arrays every recording has, with their number of dimensions.
REQUIRED: dict[str, int] = {
    "time_s": 1,
    "link_pos": 3,
    "link_quat": 3,
    "q": 2,
    "belt_speed_m_s": 2,
    "track_contact": 2,
    "contact_points": 3,
    "contact_track": 2,
    "track_force_n": 3,
    "track_cop_m": 3,
    "support_polygon": 3,
    "com": 2,
    "stability_margin_m": 1,
    "power_w": 1,
    "energy_j": 1,
    "energy_mech_j": 1,
    "energy_heat_j": 1,
    "reward": 1,
    "action": 2,
    "obs": 2,
}
#: Per-step arrays present when the actuator log was on.
OPTIONAL: dict[str, int] = {
    "joint_tau_nm": 2,
    "joint_power_w": 2,
    "track_tau_nm": 2,
    "track_power_w": 2,
    "leg_power_w": 2,
    "leg_energy_j": 2,
}
_TEXT = ("meta", "urdf", "robot_yaml", "config_yaml")
LEGS = ("fl", "fr", "rl", "rr")


@dataclass
class Recording:
    """One recorded episode (see the module docstring for the arrays)."""

    meta: dict[str, Any]
    arrays: dict[str, npt.NDArray[Any]]
    urdf: str
    robot_yaml: str
    config_yaml: str
    terrain: npt.NDArray[np.float64]
    _model: UrdfModel | None = field(default=None, repr=False)

    @property
    def n_frames(self) -> int:
        """Rows (the reset and each step)."""
        return int(self.arrays["time_s"].shape[0])

    @property
    def time_s(self) -> npt.NDArray[np.float64]:
        return self.arrays["time_s"]

    @property
    def duration_s(self) -> float:
        """Simulated seconds from the reset to the last row."""
        t = self.time_s
        return float(t[-1] - t[0]) if t.size else 0.0

    @property
    def link_names(self) -> list[str]:
        return list(self.meta["link_names"])

    @property
    def model(self) -> UrdfModel:
        """The URDF's links and joints."""
        if self._model is None:
            self._model = parse_urdf(
                self.urdf, f"the URDF in {self.meta.get('file', 'the recording')}"
            )
        return self._model

    def __getitem__(self, key: str) -> npt.NDArray[Any]:
        return self.arrays[key]

    def get(self, key: str) -> npt.NDArray[Any] | None:
        return self.arrays.get(key)

    def frame_at(self, t: float) -> int:
        """The last row at or before simulated time ``t`` (clamped to the recording)."""
        # (1e-9 s: the recorded times are sums of physics steps, 20 s may read 19.99999999)
        i = int(np.searchsorted(self.time_s, t + 1e-9, side="right")) - 1
        return min(max(i, 0), self.n_frames - 1)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the recording to ``path`` exactly as given (atomically: a temporary file
        beside it, then a rename)."""
        out = Path(path)
        if out.parent and not out.parent.is_dir():
            out.parent.mkdir(parents=True, exist_ok=True)
        payload: dict[str, Any] = {k: v for k, v in self.arrays.items()}
        payload["meta"] = np.array(json.dumps(self.meta, allow_nan=True))
        payload["urdf"] = np.array(self.urdf)
        payload["robot_yaml"] = np.array(self.robot_yaml)
        payload["config_yaml"] = np.array(self.config_yaml)
        payload["terrain"] = self.terrain
        tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
        try:
            with tmp.open("wb") as f:  # a file object: savez would append .npz to a name
                np.savez_compressed(f, **payload)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, out)
        finally:
            if tmp.exists():
                tmp.unlink()
        return out


def load_recording(path: str | os.PathLike[str]) -> Recording:
    """Read a recording written by :class:`RecordEpisode` or :func:`record_episode`.

    Raises :class:`RecordingError` naming the file when it does not exist, is not a NumPy
    archive (truncated, corrupt, another kind of file), or lacks or mis-shapes an array."""
    p = Path(path)
    if not p.exists():
        raise RecordingError(
            f"recording {p}: no such file (expected a .npz recording written "
            "by `--record FILE` or RecordEpisode)"
        )
    if not p.is_file():
        raise RecordingError(f"recording {p}: not a file")
    try:
        # Opened here, so that the file is closed when NumPy gives up on a broken archive.
        with p.open("rb") as f, np.load(f, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, KeyError) as e:
        raise RecordingError(
            f"recording {p}: not a readable cricket-gym recording (expected a compressed NumPy "
            f".npz archive written by `--record FILE` or RecordEpisode; {type(e).__name__}: {e})"
        ) from None
    missing = [k for k in (*_TEXT, "terrain") if k not in data]
    if missing:
        raise RecordingError(f"recording {p}: not a cricket-gym recording: missing {missing}")
    try:
        meta = json.loads(str(data["meta"]))
    except json.JSONDecodeError as e:
        raise RecordingError(f"recording {p}: its meta entry is not JSON ({e})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise RecordingError(f"recording {p}: meta.format is not {FORMAT!r}")
    if meta.get("version") != VERSION:
        raise RecordingError(
            f"recording {p}: format version {meta.get('version')!r}, this cricket-gym reads "
            f"version {VERSION}"
        )
    missing = [k for k in REQUIRED if k not in data]
    if missing:
        raise RecordingError(f"recording {p}: not a cricket-gym recording: missing {missing}")
    arrays = {k: v for k, v in data.items() if k not in (*_TEXT, "terrain")}
    n = arrays["time_s"].shape[0] if arrays["time_s"].ndim == 1 else -1
    if n < 1:
        raise RecordingError(f"recording {p}: time_s must be a non-empty 1-D array")
    for k, nd in {**REQUIRED, **OPTIONAL}.items():
        if k not in arrays:
            continue
        a = arrays[k]
        if a.ndim != nd or a.shape[0] != n:
            raise RecordingError(
                f"recording {p}: {k} has shape {a.shape}, expected {nd} dimensions with "
                f"{n} rows (one per time_s entry)"
            )
    n_links = len(meta.get("link_names", []))
    for k in ("link_pos", "link_quat"):
        if arrays[k].shape[1] != n_links:
            raise RecordingError(
                f"recording {p}: {k} has {arrays[k].shape[1]} links, meta names {n_links}"
            )
    if not np.all(np.diff(arrays["time_s"]) >= 0):
        raise RecordingError(f"recording {p}: time_s is not non-decreasing")
    terrain = np.asarray(data["terrain"], dtype=np.float64)
    if terrain.ndim != 2 or terrain.shape[1] != 7:
        raise RecordingError(f"recording {p}: terrain has shape {terrain.shape}, expected (B, 7)")
    meta["file"] = str(p)
    rec = Recording(
        meta, arrays, str(data["urdf"]), str(data["robot_yaml"]), str(data["config_yaml"]), terrain
    )
    try:
        rec.model  # noqa: B018  (parse the URDF now, so that a bad one is refused here)
    except ValueError as e:
        raise RecordingError(f"recording {p}: {e}") from None
    return rec


# ---------------------------------------------------------------------------------------
def _segment_distance(
    p: npt.NDArray[np.float64], a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """Distances (n,) of points p (n, 3) to the segment a-b."""
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def track_segment(model: UrdfModel, link: str) -> tuple[npt.NDArray[np.float64], ...]:
    """The ends (in the link's frame) of the axis of ``link``'s capsule (the track)."""
    for s in model.links.get(link, []):
        if s.kind in ("capsule", "cylinder"):
            c = np.asarray(s.xyz)
            axis = rpy_matrix(s.rpy) @ np.array([0.0, 0.0, 1.0])
            return c - axis * s.size[1] / 2, c + axis * s.size[1] / 2
    raise ValueError(f"link {link!r} has no capsule or cylinder collision shape")


def _yaml(text: str) -> Any:
    import yaml

    return yaml.safe_load(text)


def _json_safe(x: Any) -> Any:
    """Keyword arguments as JSON values (NumPy numbers and arrays, paths as strings)."""
    if isinstance(x, Mapping):
        return {str(k): _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, os.PathLike):
        return os.fspath(x)
    if x is None or isinstance(x, (bool, int, float, str)):
        return x
    return repr(x)


class EpisodeRecorder:
    """Collects the rows of one episode of a cricket-gym environment (the unwrapped
    :class:`cricket_gym.envs._base.CricketEnv`)."""

    def __init__(
        self, env: gym.Env[Any, Any], env_id: str | None = None, seed: int | None = None
    ) -> None:
        from .. import CONFIG_DIR, Simulation
        from ..envs._base import CricketEnv

        base = env.unwrapped
        if not isinstance(base, CricketEnv):
            raise RecordingError(
                f"RecordEpisode: expected a cricket-gym environment, got {type(base).__name__}"
            )
        self._env = base
        kwargs = dict(getattr(base, "_ezpickle_kwargs", {}))
        config_dir = Path(kwargs.get("config_dir") or CONFIG_DIR)
        robot_path = config_dir / "robot" / "cricket.yaml"
        self._robot_yaml = robot_path.read_text()
        robot = _yaml(self._robot_yaml)
        urdf_path = robot_path.parent / str(robot.get("urdf", "cricket.urdf"))
        self._urdf = urdf_path.read_text()
        self._model = parse_urdf(self._urdf, str(urdf_path))
        sim = Simulation(config_dir)
        self._joint_names = list(sim.joint_names)
        self._dt_s = float(sim.dt_s)
        motors = getattr(sim, "motor_constants", None)
        self._motors = np.array(motors() if motors is not None else [], dtype=np.float64)
        tracks = robot.get("tracks", {})
        self._legs = [leg for leg in LEGS if leg in tracks] or list(tracks)
        self._pulley_r = np.array([float(tracks[leg]["pulley_radius_m"]) for leg in self._legs])
        self._track_links = [str(tracks[leg]["link"]) for leg in self._legs]
        spec = getattr(env, "spec", None) or getattr(base, "spec", None)
        self.meta: dict[str, Any] = {
            "format": FORMAT,
            "version": VERSION,
            "env_id": env_id or (spec.id if spec is not None else type(base).__name__),
            "env_class": type(base).__name__,
            "env_kwargs": _json_safe({k: v for k, v in kwargs.items() if v is not None}),
            "seed": seed,
            "config_dir": str(config_dir),
            "urdf_path": str(urdf_path),
            "robot_yaml_path": str(robot_path),
            "joint_names": self._joint_names,
            "legs": self._legs,
            "track_links": self._track_links,
            "obs_names": list(base.obs_names),
            "step_s": float(base.dt),
            "physics_dt_s": self._dt_s,
            "control_period_s": float(sim.control_period_s),
        }
        self._rows: list[dict[str, Any]] = []
        self._info_keys: list[str] = []
        self._events: list[dict[str, Any]] = []
        self._link_names: list[str] | None = None
        self._terrain: npt.NDArray[np.float64] | None = None
        self._log_complete = True
        self._energy_err = 0.0

    def add(
        self, obs: Any, info: Mapping[str, Any], action: Any = None, reward: SupportsFloat = 0.0
    ) -> None:
        """One row: the state after the reset (``action`` None) or after a step."""
        d = self._env._core.render_data(0)
        if self._link_names is None:
            self._link_names = [str(p[0]) for p in d["link_poses"]]
            self._terrain = np.array(
                [[*b["min"], *b["max"], b["friction"]] for b in d["terrain_boxes"]],
                dtype=np.float64,
            ).reshape(-1, 7)
        row: dict[str, Any] = {
            "time_s": float(info.get("time_s", d["time_s"])),
            "link_pos": np.array([p[1] for p in d["link_poses"]]),
            "link_quat": np.array([p[2] for p in d["link_poses"]]),
            "com": np.asarray(d["com"], dtype=np.float64),
            "contact_points": np.asarray(d["contact_points"], dtype=np.float64).reshape(-1, 3),
            "track_contact": np.asarray(d["track_contact"], dtype=bool),
            "track_force_n": np.asarray(d["track_force_n"], dtype=np.float64).reshape(-1, 3),
            "track_cop_m": np.asarray(d["track_cop_m"], dtype=np.float64).reshape(-1, 3),
            "stability_margin_m": float(d["stability_margin_m"]),
            "reward": float(reward),
            "obs": np.asarray(obs, dtype=np.float32).ravel(),
            "action": None if action is None else np.asarray(action, dtype=np.float32).ravel(),
            "info": {},
        }
        for k, v in info.items():
            if isinstance(v, (bool, np.bool_, int, float, np.integer, np.floating)):
                row["info"][k] = float(v)
                if k not in self._info_keys:
                    self._info_keys.append(k)
            elif isinstance(v, str):
                self._events.append({"row": len(self._rows), "key": k, "text": v})
        log = info.get("actuator_log")
        if isinstance(log, np.ndarray) and log.ndim == 2 and log.shape[1] == 40:
            row["log"] = log
        self._rows.append(row)

    def _actuators(self, rows: list[dict[str, Any]], n: int) -> dict[str, npt.NDArray[Any]]:
        """Per-joint and per-track torque and power from the actuator log (eqs. 3-8: the
        positive mechanical power τ·ω plus the armature heat (τ/K_t)²·R_a)."""
        nj, nt = len(self._joint_names), len(self._legs)
        if self._motors.shape != (nj + nt, 2) or not any("log" in r for r in rows):
            return {}
        kt, ra = self._motors[:, 0], self._motors[:, 1]
        tau = np.full((n, nj + nt), np.nan)
        omega = np.full((n, nj + nt), np.nan)
        power = np.full((n, nj + nt), np.nan)
        step_j = np.zeros(n)
        for i, r in enumerate(rows):
            log = r.get("log")
            if log is None:
                if i > 0:
                    self._log_complete = False
                continue
            t = np.concatenate([log[:, :nj], log[:, 2 * nj : 2 * nj + nt]], axis=1)
            w = np.concatenate([log[:, nj : 2 * nj], log[:, 2 * nj + nt :]], axis=1)
            p = np.maximum(t * w, 0.0) + (t / kt) ** 2 * ra
            tau[i], omega[i], power[i] = t[-1], w[-1], p.mean(axis=0)
            step_j[i] = p.sum() * self._dt_s
            covered = log.shape[0] * self._dt_s
            dt = r["time_s"] - rows[i - 1]["time_s"] if i > 0 else covered
            if abs(covered - dt) > 1e-6 * max(dt, 1.0):
                self._log_complete = False
            step = r["info"].get("step_energy_j")
            if step is not None and step > 0 and self._log_complete:
                self._energy_err = max(self._energy_err, abs(step_j[i] - step) / step)
        out: dict[str, npt.NDArray[Any]] = {
            "joint_tau_nm": tau[:, :nj].astype(np.float32),
            "joint_power_w": power[:, :nj].astype(np.float32),
            "track_tau_nm": tau[:, nj:].astype(np.float32),
            "track_power_w": power[:, nj:].astype(np.float32),
        }
        per_leg = nj // nt
        leg = np.stack(
            [
                power[:, k * per_leg : (k + 1) * per_leg].sum(axis=1) + power[:, nj + k]
                for k in range(nt)
            ],
            axis=1,
        )
        out["leg_power_w"] = leg.astype(np.float32)
        if self._log_complete:
            dt = np.diff(np.array([r["time_s"] for r in rows]), prepend=rows[0]["time_s"])
            out["leg_energy_j"] = np.cumsum(np.nan_to_num(leg) * dt[:, None], axis=0)
        out["_belt"] = (omega[:, nj:] * self._pulley_r).astype(np.float32)
        return out

    def finish(self, complete: bool) -> Recording:
        """The rows as a :class:`Recording`; ``complete``: the episode ended (not cut short)."""
        rows = self._rows
        if not rows:
            raise RecordingError("RecordEpisode: nothing recorded (reset the environment first)")
        n = len(rows)
        names = self._link_names or []
        link_quat = np.stack([r["link_quat"] for r in rows])
        q = np.unwrap(joint_angles(self._model, names, link_quat, self._joint_names), axis=0)
        k = max(1, max(r["contact_points"].shape[0] for r in rows))
        pts = np.full((n, k, 3), np.nan, dtype=np.float32)
        which = np.full((n, k), -1, dtype=np.int8)
        hull = np.full((n, k, 2), np.nan, dtype=np.float32)
        rot = quat_to_matrix(link_quat)
        li = {nm: i for i, nm in enumerate(names)}
        segs = [track_segment(self._model, link) for link in self._track_links]
        for i, r in enumerate(rows):
            c = r["contact_points"]
            if not len(c):
                continue
            pts[i, : len(c)] = c
            dist = []
            for (a, b), link in zip(segs, self._track_links, strict=True):
                j = li[link]
                pa = r["link_pos"][j] + rot[i, j] @ a
                pb = r["link_pos"][j] + rot[i, j] @ b
                dist.append(_segment_distance(c, pa, pb))
            which[i, : len(c)] = np.argmin(np.stack(dist), axis=0)
            h = convex_hull(c[:, :2])
            hull[i, : len(h)] = h
        info = {
            key: np.array([r["info"].get(key, np.nan) for r in rows], dtype=np.float64)
            for key in self._info_keys
        }
        time_s = np.array([r["time_s"] for r in rows], dtype=np.float64)
        # The energy spent in each step over its duration: a step of the mode switch or the
        # gait tuning spans many control periods, whose info's step_energy_j is the last one's.
        energy = info.get("energy_j")
        step_j = (
            np.diff(energy, prepend=energy[0])
            if energy is not None
            else info.get("step_energy_j", np.zeros(n))
        )
        dt = np.diff(time_s, prepend=time_s[0])
        power = np.divide(step_j, dt, out=np.zeros(n), where=dt > 0)
        n_act = max((r["action"].size for r in rows if r["action"] is not None), default=0)
        action = np.full((n, n_act), np.nan, dtype=np.float32)
        for i, r in enumerate(rows):
            if r["action"] is not None and r["action"].size == n_act:
                action[i] = r["action"]
        arrays: dict[str, npt.NDArray[Any]] = {
            "time_s": time_s,
            "link_pos": np.stack([r["link_pos"] for r in rows]).astype(np.float32),
            "link_quat": link_quat.astype(np.float32),
            "q": q.astype(np.float32),
            "track_contact": np.stack([r["track_contact"] for r in rows]),
            "contact_points": pts,
            "contact_track": which,
            "track_force_n": np.stack([r["track_force_n"] for r in rows]).astype(np.float32),
            "track_cop_m": np.stack([r["track_cop_m"] for r in rows]).astype(np.float32),
            "support_polygon": hull,
            "com": np.stack([r["com"] for r in rows]).astype(np.float32),
            "stability_margin_m": np.array([r["stability_margin_m"] for r in rows]),
            "power_w": power,
            "energy_j": info.get("energy_j", np.full(n, np.nan)),
            "energy_mech_j": info.get("energy_mech_j", np.full(n, np.nan)),
            "energy_heat_j": info.get("energy_heat_j", np.full(n, np.nan)),
            "reward": np.array([r["reward"] for r in rows]),
            "action": action,
            "obs": np.stack([r["obs"] for r in rows]),
        }
        act = self._actuators(rows, n)
        belt = act.pop("_belt", None)
        arrays.update(act)
        names_obs = self.meta["obs_names"]
        cols = [
            names_obs.index(f"track_speed_{i}")
            for i in range(len(self._legs))
            if f"track_speed_{i}" in names_obs
        ]
        if len(cols) == len(self._legs):  # the belts' speed state, observed
            belt = arrays["obs"][:, cols].astype(np.float32)
        elif belt is None:
            belt = np.full((n, len(self._legs)), np.nan, dtype=np.float32)
        arrays["belt_speed_m_s"] = belt
        for key, v in info.items():
            arrays[f"info_{key}"] = v
        last = rows[-1]["info"]
        meta = dict(self.meta)
        meta.update(
            link_names=names,
            info_keys=self._info_keys,
            events=self._events,
            complete=complete,
            success=bool(last.get("success", 0.0)),
            termination=next(
                (e["text"] for e in reversed(self._events) if e["key"] == "termination"), None
            ),
            actuator_log=bool(act),
            actuator_log_covers_steps=bool(act) and self._log_complete,
            actuator_energy_rel_error=self._energy_err if act else None,
            frames=n,
        )
        return Recording(
            meta,
            arrays,
            self._urdf,
            self._robot_yaml,
            str(self._env.config_yaml),
            self._terrain if self._terrain is not None else np.zeros((0, 7)),
        )


class RecordEpisode(gym.Wrapper[Any, Any, Any, Any]):
    """Writes the first episode of a cricket-gym environment to ``path`` (exactly as given)
    when it ends, or at :meth:`close` if it was cut short (``meta["complete"]`` False).

    Make the environment with ``config={"log_actuators": True}`` for the per-joint, per-track
    and per-leg power and energy; without it the file has the totals only::

        env = RecordEpisode(gym.make("cricket_gym/CricketStairs-v0", rise=2.0,
                                     config={"log_actuators": True}), "climb.npz")
    """

    def __init__(self, env: gym.Env[Any, Any], path: str | os.PathLike[str]) -> None:
        super().__init__(env)
        if not str(path):
            raise RecordingError("RecordEpisode: path is empty (expected a file name)")
        self.path = Path(path)
        self._recorder: EpisodeRecorder | None = None
        self._done = False
        self.recording: Recording | None = None
        """The recording once written."""

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        if self._recorder is not None and not self._done:
            self._write(complete=False)
        if not self._done:
            env_id = self.spec.id if self.spec is not None else None
            self._recorder = EpisodeRecorder(self.env, env_id, seed)
            self._recorder.add(obs, info)
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, term, trunc, info = self.env.step(action)
        if self._recorder is not None and not self._done:
            self._recorder.add(obs, info, action, reward)
            if term or trunc:
                self._write(complete=True)
        return obs, reward, term, trunc, info

    def _write(self, complete: bool) -> None:
        assert self._recorder is not None
        self.recording = self._recorder.finish(complete)
        self.recording.save(self.path)
        self._done = True
        self._recorder = None

    def close(self) -> None:
        if self._recorder is not None and not self._done:
            self._write(complete=False)
        super().close()


def with_actuator_log(env_kwargs: Mapping[str, Any] | None) -> dict[str, Any]:
    """``env_kwargs`` with the core's actuator log switched on (a ``config`` mapping gets
    ``log_actuators: True``; a config file is read and the key added)."""
    kwargs = dict(env_kwargs or {})
    config = kwargs.get("config")
    if config is None:
        kwargs["config"] = {"log_actuators": True}
    elif isinstance(config, Mapping):
        kwargs["config"] = {**config, "log_actuators": True}
    else:
        p = Path(config)
        if not p.is_file():
            raise RecordingError(f"config {p}: no such file")
        loaded = _yaml(p.read_text()) or {}
        if not isinstance(loaded, dict):
            raise RecordingError(f"config {p}: expected a mapping of config keys")
        kwargs["config"] = {**loaded, "log_actuators": True}
    return kwargs


def record_episode(
    env_id: str,
    policy: Policy,
    path: str | os.PathLike[str],
    *,
    seed: int = 0,
    env_kwargs: Mapping[str, Any] | None = None,
) -> Recording:
    """Run one episode of ``env_id`` with ``policy(obs, info) -> action`` (the actuator log
    on) and write it to ``path``; returns the recording."""
    env = RecordEpisode(gym.make(env_id, **with_actuator_log(env_kwargs)), path)
    try:
        obs, info = env.reset(seed=seed)
        done = False
        while not done:
            obs, _, term, trunc, info = env.step(policy(obs, info))
            done = term or trunc
    finally:
        env.close()
    assert env.recording is not None
    return env.recording


def _ending(meta: Mapping[str, Any]) -> str:
    if not meta.get("complete"):
        return "cut short"
    return str(meta.get("termination") or "truncated (time limit)")


def recording_summary(rec: Recording) -> str:
    """One line about a recording: environment, frames, simulated time, end, size per
    simulated minute."""
    size = os.path.getsize(rec.meta["file"]) if "file" in rec.meta else math.nan
    per_min = size / max(rec.duration_s / 60.0, 1e-9)
    return (
        f"{rec.meta.get('env_id')}: {rec.n_frames} frames over {rec.duration_s:.1f} s "
        f"simulated, {_ending(rec.meta)}; "
        f"{size / 1e6:.2f} MB ({per_min / 1e6:.2f} MB per simulated minute)"
    )
