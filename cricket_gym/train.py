"""``cricket-gym train``: stable-baselines3 PPO on the native vector environment.

Hyperparameters come from ``configs/train/ppo.yml`` in rl-baselines3-zoo's format: a mapping
from environment id to ``n_envs``, ``n_timesteps``, ``policy``, ``policy_kwargs`` (a mapping,
never ``eval``-ed), ``normalize``, ``env_kwargs`` and PPO's own keyword arguments. Every key
and type is checked, with errors that name the key.

A run folder holds ``config.yml`` (the resolved config), ``tb/`` (TensorBoard logs),
``checkpoints/`` (the model and its VecNormalize statistics every ``save_freq`` steps, written
atomically), ``best/`` (the best model by periodic evaluation, with its statistics) and
``final.zip`` / ``final_vecnormalize.pkl``. Ctrl-C or SIGTERM saves a checkpoint before
stopping; ``--resume RUN`` continues from the newest checkpoint.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import sys
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import CONFIG_DIR, ConfigError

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
#: Ours, under the file's top-level ``cricket_gym:`` section keyed by env id (rl-zoo ignores
#: it): the environment's keyword arguments and the evaluation and checkpoint periods.
EXTRA_KEYS: dict[str, tuple[type, ...]] = {
    "env_kwargs": (dict,),
    "eval_freq": (int,),
    "n_eval_episodes": (int,),
    "save_freq": (int,),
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
    if cfg.policy not in ("MlpPolicy",):
        raise ConfigError(f"{where}: `policy` must be 'MlpPolicy', got {cfg.policy!r}")
    for key in ("learning_rate", "clip_range"):
        v = cfg.ppo.get(key)
        if isinstance(v, str) and not re.fullmatch(r"lin_[0-9.eE+-]+", v):
            raise ConfigError(f"{where}: `{key}` must be a number or 'lin_<number>', got {v!r}")
    return cfg


def load_config(path: str | os.PathLike[str], env_id: str) -> TrainConfig:
    """Read a zoo-style YAML file and validate ``env_id``'s entry."""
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
    return parse_config(doc, env_id, str(path))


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


def _atomic_save(save: Any, path: Path) -> None:
    """Save through ``save(tmp)`` then rename, so a kill never leaves half a file."""
    tmp = path.with_name(path.name + ".tmp")
    save(tmp)
    written = tmp if tmp.exists() else tmp.with_name(tmp.name + ".zip")
    os.replace(written, path)


def save_model(model: Any, venv: Any, stem: Path) -> None:
    """``stem.zip`` and, with normalisation, ``stem_vecnormalize.pkl``, atomically."""
    from stable_baselines3.common.vec_env import VecNormalize

    stem.parent.mkdir(parents=True, exist_ok=True)
    _atomic_save(model.save, stem.with_suffix(".zip"))
    if isinstance(venv, VecNormalize):
        _atomic_save(venv.save, stem.with_name(stem.name + "_vecnormalize.pkl"))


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


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM (a kill) stops training like Ctrl-C, so the checkpoint is saved."""

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _callbacks(cfg: TrainConfig, run_dir: Path, venv: Any, seed: int) -> list[Any]:
    from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

    class Checkpoint(BaseCallback):
        """Model and VecNormalize statistics every ``save_freq`` environment steps."""

        def __init__(self) -> None:
            super().__init__()
            self.last = 0

        def _on_step(self) -> bool:
            if self.num_timesteps - self.last >= cfg.save_freq:
                self.last = self.num_timesteps
                save_model(
                    self.model,
                    self.model.get_env(),
                    run_dir / "checkpoints" / f"ppo_{self.num_timesteps}_steps",
                )
            return True

    class SaveStatsWithBest(BaseCallback):
        def _on_step(self) -> bool:
            env = self.model.get_env()
            if hasattr(env, "save"):
                _atomic_save(env.save, run_dir / "best" / "best_model_vecnormalize.pkl")
            return True

    eval_env = make_venv(cfg, seed + 10_000, n_envs=1, training=False)
    every = max(cfg.eval_freq // cfg.n_envs, 1)
    evaluator = EvalCallback(
        eval_env,
        n_eval_episodes=cfg.n_eval_episodes,
        eval_freq=every,
        best_model_save_path=str(run_dir / "best"),
        log_path=str(run_dir / "eval"),
        deterministic=True,
        callback_on_new_best=SaveStatsWithBest(),
        verbose=0,
    )
    return [Checkpoint(), evaluator]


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
    """Train (or resume) a run; returns its folder. See the module docstring."""
    import yaml
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    set_threads()
    if resume is not None:
        rdir = Path(resume)
        if not (rdir / "config.yml").is_file():
            raise ConfigError(f"--resume {rdir}: not a run folder (no config.yml)")
        meta = yaml.safe_load((rdir / "config.yml").read_text())
        env_id, seed = meta["env_id"], int(meta["seed"])

        cfg = parse_config(meta["hyperparameters"], env_id, str(rdir / "config.yml"))
        done = checkpoints(rdir)
        if not done:
            raise ConfigError(f"--resume {rdir}: no checkpoint to resume from")
        steps, ckpt = done[-1]
    else:
        cfg = load_config(config or DEFAULT_CONFIG, env_id)
        if timesteps is not None:
            if timesteps < 1:
                raise ConfigError(f"--timesteps must be >= 1, got {timesteps}")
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
        (rdir / "config.yml").write_text(yaml.safe_dump(meta, sort_keys=False))
        steps, ckpt = 0, None

    venv = make_venv(cfg, seed)
    if ckpt is not None:
        stats = ckpt.with_name(ckpt.stem + "_vecnormalize.pkl")
        if isinstance(venv, VecNormalize) and stats.exists():
            venv = VecNormalize.load(str(stats), venv.venv)
        model = PPO.load(str(ckpt), env=venv, device="cpu")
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
    remaining = cfg.n_timesteps - steps
    interrupted = False
    try:
        with _sigterm_as_interrupt():
            if remaining > 0:
                model.learn(
                    total_timesteps=remaining,
                    callback=_callbacks(cfg, rdir, model.get_env(), seed),
                    reset_num_timesteps=ckpt is None,
                    tb_log_name="PPO",
                    progress_bar=progress_bar,
                )
    except KeyboardInterrupt:
        interrupted = True
    save_model(
        model,
        model.get_env(),
        rdir / "checkpoints" / f"ppo_{model.num_timesteps}_steps",
    )
    if not interrupted:
        save_model(model, model.get_env(), rdir / "final")
        (rdir / "final.json").write_text(
            json.dumps({"env_id": env_id, "env_kwargs": cfg.env_kwargs, "seed": seed}, indent=2)
        )
    venv.close()
    if interrupted:
        print(f"interrupted at {model.num_timesteps} steps; resume with --resume {rdir}")
        raise KeyboardInterrupt
    return rdir
