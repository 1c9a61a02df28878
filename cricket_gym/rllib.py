"""``cricket-gym train --engine rllib``: Ray RLlib's PPO, from one machine to a cluster.

Nothing of Ray is imported until one of the functions below that needs it runs, so the rest
of the package works without the ``distributed`` extra; without it they raise
:class:`MissingDependencyError` with the command that installs it.

Environments. Each RLlib env runner holds one :class:`NextStepVectorEnv`: one Rust
``BatchEnv`` of ``envs_per_runner`` simulations stepped in one call with the GIL released,
built through Gymnasium's vector entry point (RLlib's ``gym_env_vectorize_mode=
"vector_entry_point"``). RLlib's env runner expects Gymnasium's ``NEXT_STEP`` autoreset: the
step that ends an episode returns its last observation, and the next step returns the new
episode's first observation and is not counted (its action, reward and flags are ignored).
The native core resets in the same step (``SAME_STEP``) and steps all its simulations at
once, so the adapter resets an ended simulation with a seed of its own, steps it along with
the others on the next call (that step is thrown away) and resets it again with the same
seed, which gives back the same first observation (the core is deterministic): RLlib sees
every episode exactly as the core plays it, at the cost of one extra reset and one
discarded step per episode.

Hyperparameters come from ``configs/train/rllib_ppo.yml`` (one entry per env id; every key
checked, with errors that name it). A run folder holds ``config.yml`` (the resolved config),
``tb/`` (TensorBoard), ``checkpoints/iter_<i>_steps_<n>/`` (RLlib's own checkpoints, each
written to a hidden folder and renamed into place, with ``cricket_gym_checkpoint.json``
recording steps and iteration), ``final/`` and ``final.json``, and ``placement.json``
(which node each env runner ran on). ``--resume RUN`` continues from the newest complete
checkpoint; Ctrl-C or SIGTERM stops after the iteration under way and saves one.

Ray: without ``address`` a local Ray starts with the command and stops with it, bound to
127.0.0.1 only (no dashboard, no usage statistics); with ``address`` the command joins that
cluster (``ray start --head`` on one node, ``ray start --address=HEAD:PORT`` on the others).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import sys
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import CONFIG_DIR, ConfigError, CricketGymError
from ._core import InvalidInputError

DEFAULT_CONFIG = CONFIG_DIR / "train" / "rllib_ppo.yml"
INSTALL_HINT = 'pip install -e ".[distributed]" (or pip install "ray[rllib]")'
#: The name :func:`make_env` is registered under with RLlib.
RLLIB_ENV = "cricket_gym_native_vector"
#: The record inside every checkpoint folder.
MANIFEST = "cricket_gym_checkpoint.json"


class MissingDependencyError(CricketGymError):
    """Ray RLlib is needed and not installed; the message says how to install it."""


def require_ray(local: bool = False) -> Any:
    """Import Ray with its usage statistics off; :class:`MissingDependencyError` without it.

    ``local``: a Ray of this machine alone is to be started, so Ray is put in its
    single-machine mode before it is first imported (Ray reads the variable at import): every
    process then binds the loopback address (without it Ray replaces 127.0.0.1 by the
    machine's primary address). Not for joining a cluster, whose other nodes must reach this
    one."""
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    if local:
        os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    try:
        import ray
        import ray.rllib
    except ImportError as e:
        raise MissingDependencyError(
            f"--engine rllib needs Ray RLlib, which is not installed ({e}); install it with "
            f"{INSTALL_HINT}"
        ) from e
    return ray


# --- the environment -------------------------------------------------------------------


class NextStepVectorEnv(VectorEnv[Any, Any, Any]):
    """``num_envs`` simulations of a registered cricket_gym id in one Rust ``BatchEnv``, with
    Gymnasium's ``NEXT_STEP`` autoreset (what RLlib's env runners expect); see the module
    docstring. ``reset(seed=s)`` starts simulation i from seed ``s + i``; later episodes take
    seeds drawn from ``s``. Every reset's info holds ``episode_seed``, the seed the episode
    started from (``gym.make(env_id).reset(seed=episode_seed)`` starts the same episode).
    """

    metadata: dict[str, Any] = {  # noqa: RUF012 (Gymnasium's convention)
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": [],
    }

    def __init__(
        self,
        env_id: str,
        num_envs: int,
        max_episode_steps: int | None = None,
        **kwargs: Any,
    ) -> None:
        from .envs._base import make_core, spaces_of

        spec = gym.spec(env_id)
        entry = spec.entry_point
        env_cls = gym.envs.registration.load_env_creator(entry) if isinstance(entry, str) else entry
        steps = max_episode_steps if max_episode_steps is not None else spec.max_episode_steps
        self._core = make_core(env_cls, num_envs, steps, False, **{**spec.kwargs, **kwargs})
        self.env_id = env_id
        self.num_envs = int(num_envs)
        self.render_mode = None
        self.single_observation_space, self.single_action_space = spaces_of(self._core)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        n, dim = self.num_envs, self._core.obs_dim
        self._obs = np.zeros((n, dim), dtype=np.float32)
        self._first = np.zeros((n, dim), dtype=np.float32)
        self._rew = np.zeros(n, dtype=np.float64)
        self._term = np.zeros(n, dtype=bool)
        self._trunc = np.zeros(n, dtype=bool)
        self._pending = np.zeros(n, dtype=bool)  # ended last step: report the first obs now
        self._episode_seed = [0] * n
        self._seeds = np.random.default_rng()
        self._started = False

    def _next_seed(self) -> int:
        return int(self._seeds.integers(0, 2**63 - 1))

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        """Reset every simulation (an int seed: simulation i gets ``seed + i``)."""
        from .envs._base import core_seed

        if isinstance(seed, int):
            self._seeds = np.random.default_rng(core_seed(seed))
            seeds = [core_seed(seed + i) for i in range(self.num_envs)]
        elif seed is None:
            if not self._started:
                self._seeds = np.random.default_rng()
            seeds = [self._next_seed() for _ in range(self.num_envs)]
        else:
            if len(seed) != self.num_envs:
                raise InvalidInputError(
                    f"invalid input `seed`: expected {self.num_envs} seeds, got {len(seed)}"
                )
            seeds = [core_seed(s) if s is not None else self._next_seed() for s in seed]
        self._started = True
        self._episode_seed = list(seeds)
        self._pending[:] = False
        infos: dict[str, Any] = {}
        for i, info in enumerate(self._core.reset_into(seeds, self._obs)):
            info["episode_seed"] = seeds[i]
            infos = self._add_info(infos, info, i)
        return self._obs.copy(), infos

    def step(
        self, actions: Any
    ) -> tuple[
        npt.NDArray[np.float32],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        dict[str, Any],
    ]:
        """Step every simulation; one that ended on the previous step reports its new
        episode's first observation (reward 0, not ended), as ``NEXT_STEP`` autoreset does."""
        from .vector import batch_actions

        step_infos = self._core.step_into(
            batch_actions(self._core, actions), self._obs, self._rew, self._term, self._trunc
        )
        ended = (self._term | self._trunc) & ~self._pending
        seeds: list[int | None] = [None] * self.num_envs
        for i in np.flatnonzero(self._pending):
            seeds[i] = self._episode_seed[i]  # back to the first state of the new episode
        for i in np.flatnonzero(ended):
            self._episode_seed[i] = self._next_seed()
            seeds[i] = self._episode_seed[i]
        reset_infos: list[Any] = [None] * self.num_envs
        if any(s is not None for s in seeds):
            reset_infos = list(self._core.reset_into(seeds, self._first))
        obs = self._obs.copy()
        infos: dict[str, Any] = {}
        for i in range(self.num_envs):
            info = step_infos[i]
            if self._pending[i]:
                obs[i] = self._first[i]
                self._rew[i] = 0.0
                self._term[i] = self._trunc[i] = False
                info = reset_infos[i]
                info["episode_seed"] = seeds[i]
            infos = self._add_info(infos, info, i)
        self._pending = ended
        return obs, self._rew.copy(), self._term.copy(), self._trunc.copy(), infos

    def close_extras(self, **kwargs: Any) -> None:
        """Stop the simulations and their helper threads."""
        core = getattr(self, "_core", None)
        if core is not None:
            core.close()


def make_env(ctx: Mapping[str, Any]) -> gym.Env[Any, Any] | NextStepVectorEnv:
    """RLlib's env creator: ``ctx`` (RLlib's ``env_config``) holds ``env_id`` and
    ``env_kwargs``; with ``num_envs`` (the vector entry point) the native vector environment,
    else a single environment."""
    import cricket_gym  # noqa: F401  (registers the ids in an env runner's process)

    kwargs = dict(ctx.get("env_kwargs", {}))
    if "num_envs" in ctx:
        return NextStepVectorEnv(ctx["env_id"], int(ctx["num_envs"]), **kwargs)
    return gym.make(ctx["env_id"], **kwargs)


# --- the config ------------------------------------------------------------------------

#: RLlib PPO's ``training()`` arguments a config may set, with the types they accept.
PPO_KEYS: dict[str, tuple[type, ...]] = {
    "train_batch_size": (int,),
    "minibatch_size": (int,),
    "num_epochs": (int,),
    "lr": (float, int),
    "gamma": (float, int),
    "lambda_": (float, int),
    "clip_param": (float, int),
    "vf_clip_param": (float, int),
    "vf_loss_coeff": (float, int),
    "entropy_coeff": (float, int),
    "kl_coeff": (float, int),
    "use_kl_loss": (bool,),
    "grad_clip": (float, int, type(None)),
}
#: ``model:`` keys (RLlib's ``DefaultModelConfig``).
MODEL_KEYS: dict[str, tuple[type, ...]] = {
    "fcnet_hiddens": (list,),
    "fcnet_activation": (str,),
    "vf_share_layers": (bool,),
    "free_log_std": (bool,),
}
ACTIVATIONS = ("tanh", "relu", "swish", "linear")
#: Ours.
RUN_KEYS: dict[str, tuple[type, ...]] = {
    "timesteps": (int,),
    "num_env_runners": (int,),
    "envs_per_runner": (int,),
    "normalize_obs": (bool,),
    "env_kwargs": (dict,),
    "checkpoint_every_iters": (int,),
    "checkpoint_every_s": (int, float),
    "model": (dict,),
}


@dataclass
class RLlibConfig:
    """One environment's resolved RLlib settings."""

    env_id: str
    timesteps: int = 100_000
    num_env_runners: int = 1
    envs_per_runner: int = 2
    normalize_obs: bool = True
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    checkpoint_every_iters: int = 10
    checkpoint_every_s: float = 300.0
    model: dict[str, Any] = field(default_factory=dict)
    ppo: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """The config in the file's format."""
        return {
            self.env_id: {
                "timesteps": self.timesteps,
                "num_env_runners": self.num_env_runners,
                "envs_per_runner": self.envs_per_runner,
                "normalize_obs": self.normalize_obs,
                "env_kwargs": self.env_kwargs,
                "checkpoint_every_iters": self.checkpoint_every_iters,
                "checkpoint_every_s": self.checkpoint_every_s,
                "model": self.model,
                **self.ppo,
            }
        }


def _check_type(where: str, key: str, value: Any, types: tuple[type, ...]) -> None:
    ok = isinstance(value, types) and not (isinstance(value, bool) and bool not in types)
    if not ok:
        names = ", ".join(t.__name__ for t in types)
        raise ConfigError(f"{where}: `{key}` must be {names}, got {value!r}")


def parse_config(doc: Mapping[str, Any], env_id: str, where: str) -> RLlibConfig:
    """Validate one env id's entry of an RLlib hyperparameter mapping."""
    if env_id not in doc:
        raise ConfigError(
            f"{where}: no RLlib hyperparameters for {env_id!r} (it has {sorted(doc)}); add "
            "a section"
        )
    entry = doc[env_id]
    if not isinstance(entry, Mapping):
        raise ConfigError(f"{where}: the entry of {env_id!r} must be a mapping")
    cfg = RLlibConfig(env_id=env_id)
    for key, value in entry.items():
        if key in PPO_KEYS:
            _check_type(where, key, value, PPO_KEYS[key])
            cfg.ppo[key] = value
        elif key in RUN_KEYS:
            _check_type(where, key, value, RUN_KEYS[key])
            setattr(cfg, key, dict(value) if isinstance(value, Mapping) else value)
        else:
            raise ConfigError(
                f"{where}: unknown key `{key}` for {env_id!r}; expected one of "
                f"{sorted(RUN_KEYS) + sorted(PPO_KEYS)}"
            )
    for key, value in cfg.model.items():
        if key not in MODEL_KEYS:
            raise ConfigError(
                f"{where}: unknown key `model.{key}`; expected one of {sorted(MODEL_KEYS)}"
            )
        _check_type(where, f"model.{key}", value, MODEL_KEYS[key])
    hidden = cfg.model.get("fcnet_hiddens", [])
    if not all(isinstance(h, int) and not isinstance(h, bool) and h >= 1 for h in hidden):
        raise ConfigError(
            f"{where}: `model.fcnet_hiddens` must be a list of layer sizes >= 1, got {hidden!r}"
        )
    act = cfg.model.get("fcnet_activation", "tanh")
    if act not in ACTIVATIONS:
        raise ConfigError(
            f"{where}: `model.fcnet_activation` must be one of {ACTIVATIONS}, got {act!r}"
        )
    for key in ("timesteps", "envs_per_runner", "checkpoint_every_iters"):
        if getattr(cfg, key) < 1:
            raise ConfigError(f"{where}: `{key}` must be >= 1, got {getattr(cfg, key)}")
    if cfg.num_env_runners < 0:
        raise ConfigError(
            f"{where}: `num_env_runners` must be >= 0 (0: sample in the driver), got "
            f"{cfg.num_env_runners}"
        )
    for key in ("train_batch_size", "minibatch_size", "num_epochs"):
        if key in cfg.ppo and cfg.ppo[key] < 1:
            raise ConfigError(f"{where}: `{key}` must be >= 1, got {cfg.ppo[key]}")
    if cfg.ppo.get("minibatch_size", 0) > cfg.ppo.get("train_batch_size", math.inf):
        raise ConfigError(
            f"{where}: `minibatch_size` ({cfg.ppo['minibatch_size']}) must be <= "
            f"`train_batch_size` ({cfg.ppo['train_batch_size']})"
        )
    for key in ("lr", "gamma", "lambda_", "clip_param", "vf_clip_param"):
        v = cfg.ppo.get(key)
        if v is not None and not (math.isfinite(v) and v > 0):
            raise ConfigError(f"{where}: `{key}` must be a finite number > 0, got {v!r}")
    for key in ("gamma", "lambda_"):
        if cfg.ppo.get(key, 0) > 1:
            raise ConfigError(f"{where}: `{key}` must be in (0, 1], got {cfg.ppo[key]!r}")
    if not (math.isfinite(cfg.checkpoint_every_s) and cfg.checkpoint_every_s >= 0):
        raise ConfigError(
            f"{where}: `checkpoint_every_s` must be a number >= 0 (0: off), got "
            f"{cfg.checkpoint_every_s!r}"
        )
    return cfg


def load_config(path: str | os.PathLike[str], env_id: str) -> RLlibConfig:
    """Read an RLlib hyperparameter YAML file and validate ``env_id``'s entry."""
    from .train import read_config_file

    return parse_config(read_config_file(path), env_id, str(path))


def algo_config(cfg: RLlibConfig, seed: int) -> Any:
    """RLlib's ``PPOConfig`` for ``cfg`` (imports Ray)."""
    require_ray()
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
    from ray.tune.registry import register_env

    conn: Any = None
    if cfg.normalize_obs:
        from ray.rllib.connectors.env_to_module import MeanStdFilter

        def conn(env: Any, spaces: Any = None, device: Any = None) -> Any:
            return MeanStdFilter()

    model = {"fcnet_hiddens": [64, 64], "fcnet_activation": "tanh", "vf_share_layers": False}
    model.update(cfg.model)
    runners: dict[str, Any] = {
        "num_env_runners": cfg.num_env_runners,
        "num_envs_per_env_runner": cfg.envs_per_runner,
        "gym_env_vectorize_mode": "vector_entry_point",
        "num_cpus_per_env_runner": 1,
        "rollout_fragment_length": "auto",
    }
    if conn is not None:
        runners["env_to_module_connector"] = conn
    register_env(RLLIB_ENV, make_env)
    return (
        PPOConfig()
        .framework("torch")
        .environment(env=RLLIB_ENV, env_config={"env_id": cfg.env_id, "env_kwargs": cfg.env_kwargs})
        .env_runners(**runners)
        .learners(num_learners=0)
        .training(**cfg.ppo)
        .rl_module(model_config=DefaultModelConfig(**model))
        .debugging(seed=seed, log_level="WARN")
        .fault_tolerance(restart_failed_env_runners=True)
    )


# --- Ray -------------------------------------------------------------------------------


def on_loopback(address: str | None) -> bool:
    """Whether Ray stays on this machine: no address (a local Ray) or a loopback one (a
    cluster of nodes on this machine, as the tests start)."""
    if address is None:
        return True
    host = address.rsplit(":", 1)[0].strip("[]")
    return host in ("localhost", "::1") or host.startswith("127.")


@contextlib.contextmanager
def ray_session(address: str | None = None, num_cpus: int | None = None) -> Iterator[Any]:
    """Ray for the duration of the block: a local one bound to 127.0.0.1 (stopped at the
    end), or the cluster at ``address`` (only this command's driver disconnects)."""
    ray = require_ray(local=on_loopback(address))
    if ray.is_initialized():
        yield ray
        return
    kwargs: dict[str, Any] = {"log_to_driver": False, "configure_logging": True}
    kwargs["logging_level"] = "WARNING"
    if address is None:
        ray.init(
            address="local",  # a new Ray of its own, never a running cluster found by chance
            include_dashboard=False,
            _node_ip_address="127.0.0.1",
            num_cpus=num_cpus,
            **kwargs,
        )
        ip = ray.util.get_node_ip_address()
        if ip != "127.0.0.1":
            ray.shutdown()
            raise CricketGymError(
                f"the local Ray bound {ip}, not 127.0.0.1: Ray was imported before "
                "cricket_gym.rllib could set RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0; set it in "
                "the environment"
            )
    else:
        try:
            ray.init(address=address, **kwargs)
        except (ConnectionError, RuntimeError, ValueError) as e:
            raise CricketGymError(
                f"--address {address}: cannot join the Ray cluster there ({e}); start it with "
                "`ray start --head --port PORT` and pass HEAD_IP:PORT"
            ) from e
    try:
        yield ray
    finally:
        ray.shutdown()


# --- checkpoints -----------------------------------------------------------------------


def checkpoints(run_dir: Path) -> list[tuple[int, Path]]:
    """The run's complete checkpoints as (steps, folder), oldest first."""
    out = []
    for p in (run_dir / "checkpoints").glob("iter_*_steps_*"):
        rec = p / MANIFEST
        if p.is_dir() and rec.is_file():
            with contextlib.suppress(ValueError, KeyError, OSError):
                out.append((int(json.loads(rec.read_text())["steps"]), p))
    return sorted(out)


def save_checkpoint(algo: Any, folder: Path, record: Mapping[str, Any]) -> Path:
    """RLlib's checkpoint of ``algo`` into ``folder``, written into a hidden folder beside it
    and renamed into place (a kill leaves no half-written checkpoint under that name)."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = folder.with_name(f".{folder.name}.{os.getpid()}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    algo.save_to_path(str(tmp.resolve()))
    (tmp / MANIFEST).write_text(json.dumps(dict(record)))
    if folder.exists():
        shutil.rmtree(folder)
    os.replace(tmp, folder)
    return folder


def _placement(algo: Any) -> list[dict[str, Any]]:
    """Where each remote env runner runs: its index, node id, node address and pid."""
    import ray

    def where(runner: Any) -> dict[str, Any]:
        ctx = ray.get_runtime_context()
        return {
            "node_id": ctx.get_node_id(),
            "node_ip": ray.util.get_node_ip_address(),
            "pid": os.getpid(),
            "num_envs": int(runner.num_envs),
        }

    if algo.config.num_env_runners == 0:
        return [{"runner": 0, **where(algo.env_runner)}]
    found = algo.env_runner_group.foreach_env_runner(where, local_env_runner=False)
    return [{"runner": i + 1, **w} for i, w in enumerate(found)]


# --- training --------------------------------------------------------------------------


def _scalars(result: Mapping[str, Any]) -> dict[str, float]:
    """The numbers of an iteration's result worth plotting, flattened with '/'."""
    out: dict[str, float] = {}

    def walk(prefix: str, d: Mapping[str, Any]) -> None:
        for k, v in d.items():
            name = f"{prefix}/{k}" if prefix else str(k)
            if isinstance(v, Mapping):
                walk(name, v)
            elif (
                isinstance(v, (int, float, np.number))
                and not isinstance(v, bool)
                and math.isfinite(float(v))
            ):
                out[name] = float(v)

    walk("", {k: result[k] for k in ("env_runners", "learners") if k in result})
    return out


def _steps(result: Mapping[str, Any]) -> int:
    runners = result.get("env_runners", {})
    return int(
        runners.get(
            "num_env_steps_sampled_lifetime", result.get("num_env_steps_sampled_lifetime", 0)
        )
    )


def train(
    *,
    config: str | os.PathLike[str] | None = None,
    env_id: str = "cricket_gym/CricketStairs-v0",
    timesteps: int | None = None,
    seed: int = 0,
    run_dir: str | os.PathLike[str] | None = None,
    resume: str | os.PathLike[str] | None = None,
    progress_bar: bool = True,
    num_env_runners: int | None = None,
    envs_per_runner: int | None = None,
    address: str | None = None,
) -> Path:
    """Train (or resume) an RLlib PPO run; returns its folder. With ``resume``, ``timesteps``
    (if given) is the run's new total and the run's own config and seed are used;
    ``num_env_runners`` and ``envs_per_runner`` may change on resume."""
    import yaml

    from .train import _replace_all, _stop_on_signals

    require_ray(local=on_loopback(address))
    if timesteps is not None and timesteps < 1:
        raise ConfigError(f"--timesteps must be >= 1, got {timesteps}")
    for name, v, lo in (
        ("--num-env-runners", num_env_runners, 0),
        ("--envs-per-runner", envs_per_runner, 1),
    ):
        if v is not None and v < lo:
            raise ConfigError(f"{name} must be >= {lo}, got {v}")
    if resume is not None:
        rdir = Path(resume)
        if not (rdir / "config.yml").is_file():
            raise ConfigError(f"--resume {rdir}: not a run folder (no config.yml)")
        meta = yaml.safe_load((rdir / "config.yml").read_text())
        if meta.get("engine") != "rllib":
            raise ConfigError(f"--resume {rdir}: not an RLlib run (engine {meta.get('engine')!r})")
        env_id, seed = meta["env_id"], int(meta["seed"])
        cfg = parse_config(meta["hyperparameters"], env_id, str(rdir / "config.yml"))
        found = checkpoints(rdir)
        if not found:
            raise ConfigError(f"--resume {rdir}: no complete checkpoint to resume from")
    else:
        cfg = load_config(config or DEFAULT_CONFIG, env_id)
        stamp = time.strftime("%Y%m%d-%H%M%S")
        rdir = (
            Path(run_dir)
            if run_dir is not None
            else Path("runs") / f"{env_id.split('/')[-1]}-rllib-{stamp}-s{seed}"
        )
        if (rdir / "config.yml").exists():
            raise ConfigError(
                f"{rdir} already holds a run; use --resume {rdir} or another --run-dir"
            )
        meta = {"engine": "rllib", "env_id": env_id, "seed": seed}
        found = []
    if timesteps is not None:
        cfg.timesteps = timesteps
    if num_env_runners is not None:
        cfg.num_env_runners = num_env_runners
    if envs_per_runner is not None:
        cfg.envs_per_runner = envs_per_runner
    rdir.mkdir(parents=True, exist_ok=True)
    meta = {
        **meta,
        "command": " ".join(sys.argv),
        "address": address,
        "hyperparameters": cfg.as_dict(),
    }
    _replace_all([(rdir / "config.yml", yaml.safe_dump(meta, sort_keys=False).encode())])
    for tmp in (rdir / "checkpoints").glob(".*.tmp"):
        shutil.rmtree(tmp, ignore_errors=True)  # left by a killed process

    from torch.utils.tensorboard import SummaryWriter

    cpus = max(os.cpu_count() or 1, cfg.num_env_runners)
    with ray_session(address, num_cpus=cpus), _stop_on_signals() as stop:
        algo = algo_config(cfg, seed).build_algo()
        steps, iteration = 0, 0
        if found:
            steps, path = found[-1]
            algo.restore_from_path(str(path.resolve()))
            rec = json.loads((path / MANIFEST).read_text())
            iteration = int(rec["iteration"])
            print(f"cricket-gym train: resuming from {path} ({steps} steps)", file=sys.stderr)
        placement = _placement(algo)
        _replace_all([(rdir / "placement.json", json.dumps(placement, indent=2).encode())])
        writer = SummaryWriter(str(rdir / "tb" / "RLlib_PPO"))
        bar: Any = None
        if progress_bar:
            from tqdm import tqdm

            bar = tqdm(total=cfg.timesteps, initial=min(steps, cfg.timesteps), unit="step")
        last_save, last_saved_steps = time.monotonic(), steps
        t0, s0 = time.monotonic(), steps

        def save(name: str | None = None) -> Path:
            nonlocal last_save, last_saved_steps
            rec = {"steps": steps, "iteration": iteration, "env_id": env_id, "seed": seed}
            folder = rdir / "checkpoints" / (name or f"iter_{iteration:06d}_steps_{steps}")
            save_checkpoint(algo, folder, rec)
            last_save, last_saved_steps = time.monotonic(), steps
            return folder

        failed = False
        try:
            while steps < cfg.timesteps and not stop.requested:
                result = algo.train()
                iteration += 1
                new = _steps(result)
                if bar is not None:
                    bar.update(max(0, min(new, cfg.timesteps) - min(steps, cfg.timesteps)))
                steps = new
                for k, v in _scalars(result).items():
                    writer.add_scalar(k, v, steps)
                writer.add_scalar(
                    "throughput/env_steps_per_s", (steps - s0) / (time.monotonic() - t0), steps
                )
                every = cfg.checkpoint_every_s
                if iteration % cfg.checkpoint_every_iters == 0 or (
                    every > 0 and time.monotonic() - last_save >= every
                ):
                    save()
        except KeyboardInterrupt:
            stop.requested = True
        except Exception as e:
            from ray.exceptions import RayError

            failed = True
            if not isinstance(e, RayError):
                raise
            last = checkpoints(rdir)
            resume_from = f"{last[-1][1]} ({last[-1][0]} steps)" if last else "none yet"
            raise CricketGymError(
                f"training stopped at iteration {iteration + 1}: a Ray worker or node failed "
                f"({type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}); the last "
                f"checkpoint is {resume_from}; continue with --resume {rdir}"
            ) from e
        finally:
            if bar is not None:
                bar.close()
            writer.close()
            if not failed and (steps != last_saved_steps or not checkpoints(rdir)):
                save()  # also after Ctrl-C: the iteration under way has finished
        finished = steps >= cfg.timesteps
        if finished:
            final = rdir / "final"
            save_checkpoint(
                algo,
                final,
                {"steps": steps, "iteration": iteration, "env_id": env_id, "seed": seed},
            )
            info = {"env_id": env_id, "env_kwargs": cfg.env_kwargs, "seed": seed, "engine": "rllib"}
            _replace_all([(rdir / "final.json", json.dumps(info, indent=2).encode())])
        algo.stop()
    if not finished:
        print(f"interrupted at {steps} steps; resume with --resume {rdir}")
        raise KeyboardInterrupt
    return rdir


# --- evaluation ------------------------------------------------------------------------


def is_checkpoint(path: Path) -> bool:
    """Whether ``path`` is an RLlib checkpoint folder or an RLlib run folder."""
    return path.is_dir() and (
        (path / MANIFEST).is_file()
        or (path / "final" / MANIFEST).is_file()
        or bool(checkpoints(path))
    )


def resolve_checkpoint(path: Path) -> Path:
    """An RLlib run folder's ``final/`` (else its newest checkpoint), or the checkpoint."""
    if (path / MANIFEST).is_file():
        return path
    if (path / "final" / MANIFEST).is_file():
        return path / "final"
    found = checkpoints(path)
    if found:
        return found[-1][1]
    raise ConfigError(
        f"{path}: neither an RLlib checkpoint (no {MANIFEST}) nor a run folder with one"
    )


def checkpoint_policy(path: str | os.PathLike[str]) -> tuple[Any, dict[str, Any]]:
    """An RLlib checkpoint (or run folder) as a deterministic policy ``(obs, info) ->
    action`` (its observation filter applied), and its env id and keyword arguments. Needs
    Ray RLlib installed, not a running Ray."""
    require_ray()
    import torch
    from ray.rllib.core.rl_module.rl_module import RLModule

    ckpt = resolve_checkpoint(Path(path))
    run = ckpt.parent.parent if ckpt.parent.name == "checkpoints" else ckpt.parent
    rec = json.loads((ckpt / MANIFEST).read_text())
    env_kwargs: dict[str, Any] = {}
    cfg_file = run / "config.yml"
    if cfg_file.is_file():
        import yaml

        meta = yaml.safe_load(cfg_file.read_text())
        env_kwargs = dict(meta["hyperparameters"][meta["env_id"]].get("env_kwargs", {}))
    module_dir = ckpt / "learner_group" / "learner" / "rl_module" / "default_policy"
    module = RLModule.from_checkpoint(str(module_dir.resolve()))
    module.eval()
    filt = _obs_filter(ckpt)
    discrete = isinstance(module.action_space, gym.spaces.Discrete)

    def policy(obs: npt.NDArray[np.float32], info: Mapping[str, Any]) -> Any:
        o = np.asarray(obs, dtype=np.float32)
        if filt is not None:
            o = np.asarray(filt(o, update=False), dtype=np.float32)
        with torch.no_grad():
            out = module.forward_inference({"obs": torch.from_numpy(o[None])})
        logits = out["action_dist_inputs"][0].numpy()
        if discrete:
            return np.int64(np.argmax(logits))
        mean = logits[: logits.shape[0] // 2]
        return np.clip(mean, -1.0, 1.0).astype(np.float32)

    return policy, {"env_id": rec["env_id"], "env_kwargs": env_kwargs}


def _obs_filter(ckpt: Path) -> Any:
    """The env runners' MeanStdFilter from a checkpoint (None if the run had none)."""
    state_file = ckpt / "env_runner" / "env_to_module_connector"
    if not state_file.is_dir():
        return None
    from ray.rllib.connectors.env_to_module import MeanStdFilter
    from ray.rllib.connectors.env_to_module.env_to_module_pipeline import (
        EnvToModulePipeline,
    )

    pipe = EnvToModulePipeline.from_checkpoint(str(state_file.resolve()))
    for piece in pipe.connectors:
        if isinstance(piece, MeanStdFilter):
            if piece._filters is None:
                return None
            return next(iter(piece._filters.values()))
    return None
