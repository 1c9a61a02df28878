"""``cricket-gym train``: stable-baselines3 PPO on the native vector environment.

Hyperparameters come from ``configs/train/ppo.yml`` in rl-baselines3-zoo's format: a mapping
from environment id to ``n_envs``, ``n_timesteps``, ``policy``, ``policy_kwargs`` (a mapping,
never ``eval``-ed), ``normalize``, ``env_kwargs`` and PPO's own keyword arguments. Every key
and type is checked, with errors that name the key.

A run folder holds ``config.yml`` (the resolved config), ``tb/`` (TensorBoard logs),
``checkpoints/``, ``best/`` (the best model by periodic evaluation, with its statistics),
``eval/evaluations.npz`` and ``final.zip`` / ``final_vecnormalize.pkl``.

Checkpoints (``checkpoints/ppo_<steps>_steps.zip`` and ``..._vecnormalize.pkl``) are written
at every multiple of ``save_freq`` of the run's total step count, also after ``--resume`` (at
the first step at or past it when ``n_envs`` does not divide ``save_freq``), and between
rollouts once ``checkpoint_every_s`` seconds have passed since the last one (0: never), so a
kill, even SIGKILL, loses at most about that much work and the rollout under way. A checkpoint
due at the last step of a rollout waits for PPO's update on that rollout, so every rollout it
counts is trained on. Every file is written to a temporary file in the same folder, fsync-ed
and renamed into place; the statistics are renamed first and the zip records their size and
SHA-256, so a zip names a complete pair that belongs together. Ctrl-C or SIGTERM stops at the
next step (after an evaluation under way) and saves a checkpoint; a second one stops at once.
``--resume RUN`` continues from the newest intact checkpoint: a truncated or corrupt one is
refused with a message naming the file, moved aside to ``<name>.corrupt``, and the one before
it is tried. ``--timesteps`` with ``--resume`` sets a new total for the run. The evaluation
cadence (``eval_freq``) is aligned the same way, and on resume the evaluation log and the best
mean reward so far are read back, so ``best/`` never goes back to a worse model.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import pickle
import re
import signal
import sys
import threading
import time
import zipfile
import zlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import CONFIG_DIR, ConfigError, CricketGymError

DEFAULT_ENV = "cricket_gym/CricketStairs-v0"
DEFAULT_CONFIG = CONFIG_DIR / "train" / "ppo.yml"

#: PPO keyword arguments a config may set, with the types they accept.
PPO_KEYS: dict[str, tuple[type, ...]] = {
    "learning_rate": (float, int, str),
    "n_steps": (int,),
    "batch_size": (int,),
    "n_epochs": (int,),
    "gamma": (float, int),
    "gae_lambda": (float, int),
    "clip_range": (float, int, str),
    "clip_range_vf": (float, int, type(None)),
    "normalize_advantage": (bool,),
    "ent_coef": (float, int),
    "vf_coef": (float, int),
    "max_grad_norm": (float, int),
    "use_sde": (bool,),
    "sde_sample_freq": (int,),
    "target_kl": (float, int, type(None)),
}
#: The zoo's own keys.
ZOO_KEYS: dict[str, tuple[type, ...]] = {
    "n_envs": (int,),
    "n_timesteps": (int, float),
    "policy": (str,),
    "policy_kwargs": (dict,),
    "normalize": (bool, dict),
}
#: Ours, under the file's top-level ``cricket_gym:`` section keyed by env id (rl-zoo reads
#: only the entry of the env id it trains, so it ignores the section; the same keys in that
#: entry would reach PPO's constructor there and fail): the environment's keyword arguments,
#: the evaluation period and the checkpoint periods in steps and in seconds.
EXTRA_KEYS: dict[str, tuple[type, ...]] = {
    "env_kwargs": (dict,),
    "eval_freq": (int,),
    "n_eval_episodes": (int,),
    "save_freq": (int,),
    "checkpoint_every_s": (int, float),
}
POLICY_KWARGS: dict[str, tuple[type, ...]] = {
    "net_arch": (list, dict),
    "activation_fn": (str,),
    "log_std_init": (float, int),
    "ortho_init": (bool,),
    "squash_output": (bool,),
}
ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu", "gelu")


@dataclass
class TrainConfig:
    """One environment's resolved hyperparameters."""

    env_id: str
    n_envs: int = 2
    n_timesteps: int = 100_000
    policy: str = "MlpPolicy"
    policy_kwargs: dict[str, Any] = field(default_factory=dict)
    normalize: dict[str, Any] = field(default_factory=dict)
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    eval_freq: int = 10_000
    n_eval_episodes: int = 5
    save_freq: int = 10_000
    checkpoint_every_s: float = 300.0
    ppo: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """The config in the file's format (the zoo's entry and our section)."""
        d: dict[str, Any] = {
            "n_envs": self.n_envs,
            "n_timesteps": self.n_timesteps,
            "policy": self.policy,
            "policy_kwargs": self.policy_kwargs,
            "normalize": self.normalize or False,
            **self.ppo,
        }
        extra = {
            "env_kwargs": self.env_kwargs,
            "eval_freq": self.eval_freq,
            "n_eval_episodes": self.n_eval_episodes,
            "save_freq": self.save_freq,
            "checkpoint_every_s": self.checkpoint_every_s,
        }
        return {self.env_id: d, "cricket_gym": {self.env_id: extra}}


def _check_type(where: str, key: str, value: Any, types: tuple[type, ...]) -> None:
    ok = isinstance(value, types) and not (isinstance(value, bool) and bool not in types)
    if not ok:
        names = ", ".join(t.__name__ for t in types)
        raise ConfigError(f"{where}: `{key}` must be {names}, got {value!r}")


def parse_config(doc: Mapping[str, Any], env_id: str, where: str) -> TrainConfig:
    """Validate one env id's entry of a zoo-style hyperparameter mapping."""
    if env_id not in doc:
        raise ConfigError(
            f"{where}: no hyperparameters for {env_id!r} (it has {sorted(doc)}); add a section"
        )
    entry = doc[env_id]
    if not isinstance(entry, Mapping):
        raise ConfigError(f"{where}: the entry of {env_id!r} must be a mapping")
    cfg = TrainConfig(env_id=env_id)
    section = doc.get("cricket_gym", {})
    if not isinstance(section, Mapping):
        raise ConfigError(f"{where}: `cricket_gym` must be a mapping from env id to settings")
    extras = section.get(env_id, {})
    if not isinstance(extras, Mapping):
        raise ConfigError(f"{where}: `cricket_gym.{env_id}` must be a mapping")
    for key, value in extras.items():
        if key not in EXTRA_KEYS:
            raise ConfigError(
                f"{where}: unknown key `cricket_gym.{env_id}.{key}`; expected one of "
                f"{sorted(EXTRA_KEYS)}"
            )
        _check_type(where, f"cricket_gym.{env_id}.{key}", value, EXTRA_KEYS[key])
        setattr(cfg, key, dict(value) if isinstance(value, Mapping) else value)
    for key, value in entry.items():
        if key in ZOO_KEYS:
            _check_type(where, key, value, ZOO_KEYS[key])
        elif key in PPO_KEYS:
            _check_type(where, key, value, PPO_KEYS[key])
            cfg.ppo[key] = value
            continue
        else:
            raise ConfigError(
                f"{where}: unknown key `{key}` for {env_id!r}; expected one of "
                f"{sorted(ZOO_KEYS) + sorted(PPO_KEYS)} (ours go under `cricket_gym:`)"
            )
        if key == "normalize":
            cfg.normalize = (
                dict(value) if isinstance(value, dict) else ({"norm_obs": True} if value else {})
            )
        elif key == "n_timesteps":
            cfg.n_timesteps = int(value)
        elif key == "policy_kwargs":
            for pk, pv in value.items():
                if pk not in POLICY_KWARGS:
                    raise ConfigError(
                        f"{where}: unknown policy_kwargs key `{pk}`; expected one of "
                        f"{sorted(POLICY_KWARGS)}"
                    )
                _check_type(where, f"policy_kwargs.{pk}", pv, POLICY_KWARGS[pk])
                if pk == "activation_fn" and pv not in ACTIVATIONS:
                    raise ConfigError(
                        f"{where}: `policy_kwargs.activation_fn` must be one of {ACTIVATIONS}, "
                        f"got {pv!r}"
                    )
            cfg.policy_kwargs = dict(value)
        else:
            setattr(cfg, key, value)
    for key in ("n_envs", "n_timesteps", "eval_freq", "n_eval_episodes", "save_freq"):
        if getattr(cfg, key) < 1:
            raise ConfigError(f"{where}: `{key}` must be >= 1, got {getattr(cfg, key)}")
    if not (math.isfinite(cfg.checkpoint_every_s) and cfg.checkpoint_every_s >= 0):
        raise ConfigError(
            f"{where}: `cricket_gym.{env_id}.checkpoint_every_s` must be a number >= 0 "
            f"(seconds; 0 turns wall-time checkpoints off), got {cfg.checkpoint_every_s!r}"
        )
    if cfg.policy not in ("MlpPolicy",):
        raise ConfigError(f"{where}: `policy` must be 'MlpPolicy', got {cfg.policy!r}")
    for key in ("learning_rate", "clip_range"):
        v = cfg.ppo.get(key)
        if isinstance(v, str) and not re.fullmatch(r"lin_[0-9.eE+-]+", v):
            raise ConfigError(f"{where}: `{key}` must be a number or 'lin_<number>', got {v!r}")
    return cfg


def read_config_file(path: str | os.PathLike[str]) -> Mapping[str, Any]:
    """The mapping from environment id to hyperparameters of a training YAML file (SB3's or
    RLlib's); an unreadable file, bad YAML or another top level is a :class:`ConfigError`."""
    import yaml

    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as e:
        raise ConfigError(f"cannot read the training config {path}: {e}") from e
    except yaml.YAMLError as e:
        raise ConfigError(f"{path}: not valid YAML: {e}") from e
    if not isinstance(doc, Mapping):
        raise ConfigError(f"{path}: expected a mapping from environment id to hyperparameters")
    return doc


def load_config(path: str | os.PathLike[str], env_id: str) -> TrainConfig:
    """Read a zoo-style YAML file and validate ``env_id``'s entry."""
    return parse_config(read_config_file(path), env_id, str(path))


def _schedule(v: Any) -> Any:
    """rl-zoo's ``lin_<x>``: linear decay from x to 0 over training."""
    if isinstance(v, str):
        start = float(v.split("_", 1)[1])
        return lambda progress: progress * start
    return v


def _policy_kwargs(pk: Mapping[str, Any]) -> dict[str, Any]:
    import torch

    out = dict(pk)
    if "activation_fn" in out:
        out["activation_fn"] = {
            "tanh": torch.nn.Tanh,
            "relu": torch.nn.ReLU,
            "elu": torch.nn.ELU,
            "leaky_relu": torch.nn.LeakyReLU,
            "gelu": torch.nn.GELU,
        }[out["activation_fn"]]
    return out


def set_threads() -> None:
    """One torch thread: on 2 CPUs the other core steps the simulations."""
    import torch

    torch.set_num_threads(1)
    with contextlib.suppress(RuntimeError):  # already set in this process
        torch.set_num_interop_threads(1)


#: The member of a checkpoint zip that records its step count and its statistics' digest.
MANIFEST = "cricket_gym_checkpoint.json"


class CheckpointError(CricketGymError):
    """A saved model or its statistics is truncated, corrupt or missing; names the file."""


def _stats_path(model_zip: Path) -> Path:
    """``x.zip``'s VecNormalize statistics: ``x_vecnormalize.pkl`` beside it."""
    return model_zip.with_name(model_zip.stem + "_vecnormalize.pkl")


def _temp_path(path: Path) -> Path:
    """A hidden temporary file beside ``path`` (the same folder, so a rename is atomic)."""
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def _fsync(path: Path) -> None:
    """Flush a file's or a folder's contents (a folder's: its renames) to the disk."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        with contextlib.suppress(OSError):  # folders cannot be fsync-ed everywhere
            os.fsync(fd)
    finally:
        os.close(fd)


def _replace_all(files: list[tuple[Path, bytes]]) -> None:
    """Write every ``(path, data)`` to a temporary file beside it and fsync them all, then
    rename them into place in the order given, so that a kill leaves each path either as it
    was or complete, and the renames of a pair follow each other at once."""
    temps: list[Path] = []
    try:
        for path, data in files:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = _temp_path(path)
            temps.append(tmp)
            with open(tmp, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
        for (path, _), tmp in zip(files, temps, strict=True):
            os.replace(tmp, path)
    except BaseException:
        for tmp in temps:
            with contextlib.suppress(OSError):
                tmp.unlink()
        raise
    for folder in {path.parent for path, _ in files}:
        _fsync(folder)


def save_model(model: Any, venv: Any, stem: Path) -> None:
    """``stem.zip`` and, with normalisation, ``stem_vecnormalize.pkl``, atomically.

    The statistics are renamed into place first and the zip, renamed last, records their size
    and SHA-256 (member ``cricket_gym_checkpoint.json``, with the step count; stable-baselines3
    ignores it), so a zip always names a complete pair that belongs together."""
    import io

    from stable_baselines3.common.vec_env import VecNormalize

    model_zip = stem.with_name(stem.name + ".zip")
    files: list[tuple[Path, bytes]] = []
    record: dict[str, Any] = {"num_timesteps": int(model.num_timesteps), "vecnormalize": None}
    if isinstance(venv, VecNormalize):
        stats = pickle.dumps(venv)  # what VecNormalize.save writes
        files.append((_stats_path(model_zip), stats))
        record["vecnormalize"] = {
            "file": _stats_path(model_zip).name,
            "bytes": len(stats),
            "sha256": hashlib.sha256(stats).hexdigest(),
        }
    buf = io.BytesIO()
    model.save(buf)
    with zipfile.ZipFile(buf, "a") as z:
        z.writestr(MANIFEST, json.dumps(record))
    files.append((model_zip, buf.getvalue()))
    _replace_all(files)


def verify_checkpoint(path: str | os.PathLike[str], normalized: bool = False) -> dict[str, Any]:
    """Check a saved model and its statistics without loading them; returns the zip's record
    (``num_timesteps``, ``vecnormalize``; empty for zips saved without one).

    The zip must be complete and every member must pass its CRC check; the statistics beside
    it must have the size and SHA-256 the zip records (without a record: they must unpickle);
    ``normalized``: the statistics must exist. Raises :class:`CheckpointError` naming the file
    that fails."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as z:
            bad = z.testzip()
            names = set(z.namelist())
            record = json.loads(z.read(MANIFEST)) if MANIFEST in names else {}
    except FileNotFoundError as e:
        raise CheckpointError(f"{path}: no such checkpoint") from e
    except (OSError, EOFError, ValueError, zipfile.BadZipFile, zlib.error) as e:
        raise CheckpointError(
            f"{path}: truncated or corrupt checkpoint (not a readable zip: {e})"
        ) from e
    if bad is not None:
        raise CheckpointError(f"{path}: corrupt checkpoint (member {bad!r} fails its CRC check)")
    if not {"data", "policy.pth"} <= names or not isinstance(record, dict):
        raise CheckpointError(
            f"{path}: truncated or corrupt checkpoint (no stable-baselines3 `data` and "
            "`policy.pth` in it)"
        )
    stats = _stats_path(path)
    want = record.get("vecnormalize")
    if want:
        try:
            data = stats.read_bytes()
        except OSError as e:
            raise CheckpointError(
                f"{stats}: missing or unreadable ({e}); {path.name} was saved with it"
            ) from e
        if len(data) != want["bytes"] or hashlib.sha256(data).hexdigest() != want["sha256"]:
            raise CheckpointError(
                f"{stats}: truncated or corrupt ({len(data)} bytes; {path.name} was saved with "
                f"{want['bytes']} bytes of another SHA-256)"
            )
    elif stats.is_file():
        try:
            pickle.loads(stats.read_bytes())
        except Exception as e:
            raise CheckpointError(f"{stats}: truncated or corrupt ({type(e).__name__}: {e})") from e
    elif normalized:
        raise CheckpointError(
            f"{stats}: missing; the run normalises observations, so {path.name} needs it"
        )
    return record


def checkpoints(run_dir: Path) -> list[tuple[int, Path]]:
    """The run's checkpoints as (timesteps, path), oldest first."""
    out = []
    for p in (run_dir / "checkpoints").glob("ppo_*_steps.zip"):
        m = re.fullmatch(r"ppo_(\d+)_steps\.zip", p.name)
        if m:
            out.append((int(m.group(1)), p))
    return sorted(out)


def make_venv(cfg: TrainConfig, seed: int, n_envs: int | None = None, training: bool = True) -> Any:
    """The native vector environment, normalised as the config says."""
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from .sb3 import CricketVecEnv

    venv = CricketVecEnv(cfg.env_id, n_envs=n_envs or cfg.n_envs, **cfg.env_kwargs)
    venv.seed(seed)
    venv = VecMonitor(venv)
    if cfg.normalize:
        kw = {"norm_obs": True, "norm_reward": True, **cfg.normalize}
        if not training:
            kw["norm_reward"] = False
        venv = VecNormalize(venv, training=training, **kw)
    return venv


def _set_aside(model_zip: Path) -> Path:
    """Rename a refused checkpoint (the zip and its statistics) to ``<name>.corrupt``."""
    for p in (model_zip, _stats_path(model_zip)):
        with contextlib.suppress(FileNotFoundError):
            os.replace(p, p.with_name(p.name + ".corrupt"))
    return model_zip.with_name(model_zip.name + ".corrupt")


def _remove_temp_files(run_dir: Path) -> None:
    """Temporary files that a killed process left (they were never renamed into place)."""
    for pattern in (".*.tmp", ".*.tmp.npz"):
        for p in run_dir.rglob(pattern):
            with contextlib.suppress(OSError):
                p.unlink()


def _resume_from(run_dir: Path, venv: Any) -> tuple[Any, Any, int]:
    """The newest intact checkpoint of ``run_dir`` loaded onto ``venv``: (model, its venv,
    steps). Refused ones are named on stderr and moved aside; the previous one is tried."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    found = checkpoints(run_dir)
    if not found:
        raise ConfigError(f"--resume {run_dir}: no checkpoint to resume from")
    normalized = isinstance(venv, VecNormalize)
    refused: list[str] = []
    for steps, path in reversed(found):
        try:
            record = verify_checkpoint(path, normalized=normalized)
            if record.get("num_timesteps", steps) != steps:
                raise CheckpointError(
                    f"{path}: records {record['num_timesteps']} steps, its name {steps}"
                )
        except CheckpointError as e:
            aside = _set_aside(path)
            refused.append(path.name)
            print(f"cricket-gym train: refusing {e}; moved aside to {aside.name}", file=sys.stderr)
            continue
        env = VecNormalize.load(str(_stats_path(path)), venv.venv) if normalized else venv
        model = PPO.load(str(path), env=env, device="cpu")
        if refused:
            print(
                f"cricket-gym train: resuming from the previous intact checkpoint {path} "
                f"({steps} steps)",
                file=sys.stderr,
            )
        return model, env, steps
    raise CheckpointError(
        f"--resume {run_dir}: no intact checkpoint (refused {', '.join(refused)})"
    )


class _Stop:
    """Set by SIGINT or SIGTERM: training stops at the next step and saves a checkpoint."""

    requested = False


@contextlib.contextmanager
def _stop_on_signals() -> Iterator[_Stop]:
    """Ctrl-C or SIGTERM asks training to stop at the next step (a second one raises
    KeyboardInterrupt at once), so no signal lands inside an update or a write."""
    stop = _Stop()

    def handler(signum: int, frame: Any) -> None:
        if stop.requested:
            raise KeyboardInterrupt
        stop.requested = True
        print(
            f"cricket-gym train: {signal.Signals(signum).name}: stopping at the next step "
            "(again to stop at once)",
            file=sys.stderr,
        )

    if threading.current_thread() is not threading.main_thread():
        yield stop  # signal handlers can only be set in the main thread
        return
    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _callbacks(cfg: TrainConfig, run_dir: Path, seed: int, stop: _Stop) -> list[Any]:
    import numpy as np
    from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

    class Checkpoint(BaseCallback):
        """The model and its statistics at every multiple of ``save_freq`` of the total step
        count (one taken at a rollout's last step waits for PPO's update on that rollout) and
        between rollouts once ``checkpoint_every_s`` have passed since the last one."""

        def _init_callback(self) -> None:
            self.mark = self.model.num_timesteps // cfg.save_freq
            self.last_save = time.monotonic()
            self.pending = False

        def _save(self) -> None:
            steps = self.model.num_timesteps
            stem = run_dir / "checkpoints" / f"ppo_{steps}_steps"
            save_model(self.model, self.model.get_env(), stem)
            self.last_save = time.monotonic()
            self.pending = False

        def _on_step(self) -> bool:
            if stop.requested:
                return False
            k = self.num_timesteps // cfg.save_freq
            if k > self.mark:
                self.mark = k
                rollout_full = self.locals.get("n_steps", 0) + 1 >= self.locals.get(
                    "n_rollout_steps", self.model.n_steps
                )
                if rollout_full:
                    self.pending = True
                else:
                    self._save()
            return True

        def _on_rollout_start(self) -> None:
            every = cfg.checkpoint_every_s
            if self.pending or (every > 0 and time.monotonic() - self.last_save >= every):
                self._save()

    class Best(BaseCallback):
        def _on_step(self) -> bool:
            save_model(self.model, self.model.get_env(), run_dir / "best" / "best_model")
            return True

    class Evaluator(EvalCallback):
        """SB3's evaluation at every multiple of ``eval_freq`` of the total step count, its
        log (``eval/evaluations.npz``) and the best model written atomically; on resume the
        log and the best mean reward so far are read back, so ``best/`` never regresses."""

        def __init__(self) -> None:
            super().__init__(
                make_venv(cfg, seed + 10_000, n_envs=1, training=False),
                n_eval_episodes=cfg.n_eval_episodes,
                eval_freq=1,  # every call that _on_step lets through
                log_path=str(run_dir / "eval"),
                best_model_save_path=None,  # Best saves the model with its statistics
                deterministic=True,
                callback_on_new_best=Best(),
                verbose=0,
            )
            self.log_file = run_dir / "eval" / "evaluations.npz"
            # SB3 writes the log here (numpy adds .npz); _on_step renames it into place.
            self.log_path = str(self.log_file.with_name(f".evaluations.{os.getpid()}.tmp"))

        def _init_callback(self) -> None:
            super()._init_callback()
            self.mark = self.model.num_timesteps // cfg.eval_freq
            if not self.log_file.is_file():
                return
            try:
                with np.load(self.log_file) as d:
                    self.evaluations_timesteps = [int(t) for t in d["timesteps"]]
                    self.evaluations_results = [list(r) for r in d["results"]]
                    self.evaluations_length = [list(r) for r in d["ep_lengths"]]
                    if "successes" in d:
                        self.evaluations_successes = [list(r) for r in d["successes"]]
            except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
                print(f"cricket-gym train: {self.log_file} unreadable ({e})", file=sys.stderr)
                return
            if self.evaluations_results and (run_dir / "best" / "best_model.zip").is_file():
                self.best_mean_reward = max(float(np.mean(r)) for r in self.evaluations_results)

        def _on_step(self) -> bool:
            k = self.num_timesteps // cfg.eval_freq
            if stop.requested or k <= self.mark:
                return True
            self.mark = k
            go_on = super()._on_step()
            written = Path(self.log_path + ".npz")
            if written.is_file():
                _fsync(written)
                os.replace(written, self.log_file)
                _fsync(self.log_file.parent)
            return go_on

    return [Checkpoint(), Evaluator()]


def _write_yaml(path: Path, doc: Mapping[str, Any]) -> None:
    import yaml

    _replace_all([(path, yaml.safe_dump(dict(doc), sort_keys=False).encode())])


def train(
    *,
    config: str | os.PathLike[str] | None = None,
    env_id: str = DEFAULT_ENV,
    timesteps: int | None = None,
    seed: int = 0,
    run_dir: str | os.PathLike[str] | None = None,
    resume: str | os.PathLike[str] | None = None,
    progress_bar: bool = True,
) -> Path:
    """Train (or resume) a run; returns its folder. See the module docstring. With
    ``resume``, ``timesteps`` (if given) is the run's new total and ``config``, ``env_id``,
    ``seed`` and ``run_dir`` are the run's own."""
    import yaml
    from stable_baselines3 import PPO

    set_threads()
    if timesteps is not None and timesteps < 1:
        raise ConfigError(f"--timesteps must be >= 1, got {timesteps}")
    if resume is not None:
        rdir = Path(resume)
        if not (rdir / "config.yml").is_file():
            raise ConfigError(f"--resume {rdir}: not a run folder (no config.yml)")
        meta = yaml.safe_load((rdir / "config.yml").read_text())
        env_id, seed = meta["env_id"], int(meta["seed"])
        cfg = parse_config(meta["hyperparameters"], env_id, str(rdir / "config.yml"))
        if timesteps is not None and timesteps != cfg.n_timesteps:
            cfg.n_timesteps = timesteps
            _write_yaml(rdir / "config.yml", {**meta, "hyperparameters": cfg.as_dict()})
        _remove_temp_files(rdir)
    else:
        cfg = load_config(config or DEFAULT_CONFIG, env_id)
        if timesteps is not None:
            cfg.n_timesteps = timesteps
        stamp = time.strftime("%Y%m%d-%H%M%S")
        rdir = (
            Path(run_dir)
            if run_dir is not None
            else Path("runs") / f"{env_id.split('/')[-1]}-{stamp}-s{seed}"
        )
        if (rdir / "config.yml").exists():
            raise ConfigError(
                f"{rdir} already holds a run; use --resume {rdir} or another --run-dir"
            )
        rdir.mkdir(parents=True, exist_ok=True)
        meta = {
            "env_id": env_id,
            "seed": seed,
            "command": " ".join(sys.argv),
            "hyperparameters": cfg.as_dict(),
        }
        _write_yaml(rdir / "config.yml", meta)

    venv = make_venv(cfg, seed)
    if resume is not None:
        model, venv, steps = _resume_from(rdir, venv)
        model.tensorboard_log = str(rdir / "tb")  # the run folder may have moved
        model._last_obs = None  # learn() resets the fresh environments
    else:
        ppo = {k: _schedule(v) for k, v in cfg.ppo.items()}
        model = PPO(
            cfg.policy,
            venv,
            seed=seed,
            device="cpu",
            tensorboard_log=str(rdir / "tb"),
            policy_kwargs=_policy_kwargs(cfg.policy_kwargs),
            verbose=0,
            **ppo,
        )
        steps = 0
    remaining = cfg.n_timesteps - steps
    with _stop_on_signals() as stop:
        try:
            if remaining > 0:
                callbacks = _callbacks(cfg, rdir, seed, stop)
                try:
                    model.learn(
                        total_timesteps=remaining,
                        callback=callbacks,
                        reset_num_timesteps=resume is None,
                        tb_log_name="PPO",
                        progress_bar=progress_bar,
                    )
                finally:
                    callbacks[-1].eval_env.close()
        except KeyboardInterrupt:
            stop.requested = True
        finished = model.num_timesteps >= cfg.n_timesteps
        save_model(
            model,
            model.get_env(),
            rdir / "checkpoints" / f"ppo_{model.num_timesteps}_steps",
        )
        if finished:
            save_model(model, model.get_env(), rdir / "final")
            info = {"env_id": env_id, "env_kwargs": cfg.env_kwargs, "seed": seed}
            _replace_all([(rdir / "final.json", json.dumps(info, indent=2).encode())])
    venv.close()
    if not finished:
        print(f"interrupted at {model.num_timesteps} steps; resume with --resume {rdir}")
        raise KeyboardInterrupt
    return rdir
