"""What the three environments share: keyword arguments, spaces, stepping and rendering.

Each environment is a batch of one :class:`cricket_gym._core.BatchEnv`: the simulation,
observation, reward and termination live in Rust (``rust_env/src/env/``); this class turns
keyword arguments into config overrides, checks actions, and draws frames.
"""

from __future__ import annotations

import json
import math
import numbers
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, SupportsFloat

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from gymnasium.utils import EzPickle

from .. import _core
from .._core import ConfigError, InvalidInputError

Obs = npt.NDArray[np.float32]


def _config_dir(config_dir: str | os.PathLike[str] | None) -> Path:
    from .. import CONFIG_DIR

    d = Path(config_dir) if config_dir is not None else CONFIG_DIR
    if not (d / "env" / "common.yaml").is_file():
        raise FileNotFoundError(
            f"cricket-gym configs not found at {d} (expected env/common.yaml there); install "
            "from the repository with `pip install -e .`, set CRICKET_GYM_CONFIG_DIR, or pass "
            "config_dir"
        )
    return d


def _is_number(x: object) -> bool:
    """A real number (Python's or NumPy's), not a bool."""
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))


def _is_integer(x: object) -> bool:
    """An integer (Python's or NumPy's), not a bool."""
    return isinstance(x, numbers.Integral) and not isinstance(x, (bool, np.bool_))


def _json_default(o: object) -> object:
    """NumPy numbers and arrays in keyword arguments and config mappings, as JSON values."""
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"{type(o).__name__} is not a number, string, list or mapping")


def _to_json(value: object, what: str) -> str:
    try:
        return json.dumps(value, default=_json_default)
    except (TypeError, ValueError, OverflowError) as e:
        raise ConfigError(f"{what}: not convertible to JSON: {e}") from e


def _rise(rise: object) -> float | list[float]:
    """The ``rise`` keyword as the config's ``rise_ht``; its range (0.2-4.5 h_t for the stairs
    tasks) is checked by the core, which names the field and the reason."""
    try:
        if _is_number(rise):
            value = float(rise)  # type: ignore[arg-type]
            if not math.isfinite(value):
                raise ConfigError(f"rise: must be a finite number of track heights, got {rise}")
            return value
        if isinstance(rise, (tuple, list, np.ndarray)) and len(rise) == 2:
            if not all(_is_number(v) for v in rise):
                raise ConfigError(f"rise: expected two numbers (low, high), got {rise!r}")
            lo, hi = (float(v) for v in rise)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ConfigError(
                    f"rise: a (low, high) range needs finite low <= high, got {rise!r}"
                )
            return [lo, hi]
    except OverflowError:
        raise ConfigError(f"rise: must be a finite number of track heights, got {rise!r}") from None
    raise ConfigError(f"rise: expected a number or a (low, high) pair in h_t, got {rise!r}")


#: The largest seed the core takes (its seeds are i64; -1 means the next of a stream).
MAX_SEED = 2**63 - 1


def core_seed(seed: object) -> int:
    """A reset seed as the core takes it, or :class:`InvalidInputError`."""
    if not _is_integer(seed):
        raise InvalidInputError(f"invalid input `seed`: expected an integer, got {seed!r}")
    value = int(seed)
    if not 0 <= value <= MAX_SEED:
        raise InvalidInputError(
            f"invalid input `seed`: must be an integer in [0, 2**63), got {value}"
        )
    return value


def _overrides(
    config: str | os.PathLike[str] | Mapping[str, Any] | None,
) -> tuple[str, str] | None:
    """The ``config`` argument as (name for error messages, YAML/JSON text)."""
    if config is None:
        return None
    if isinstance(config, Mapping):
        try:
            return "the config mapping", _to_json(dict(config), "config")
        except TypeError as e:
            raise ConfigError(f"config: not a mapping of config keys: {e}") from e
    path = Path(config)
    if not path.is_file():
        raise ConfigError(f"config: {path} is not a file (expected a YAML file or a mapping)")
    return str(path), path.read_text()


def as_array(action: Any) -> npt.NDArray[Any]:
    """``np.asarray(action)``, or :class:`InvalidInputError` for what is not an array (a
    ragged list, a string)."""
    try:
        return np.asarray(action)
    except (ValueError, TypeError) as e:
        raise InvalidInputError(f"invalid input `action`: not an array of numbers: {e}") from None


def render_frame(core: Any, index: int, title: str) -> Any:
    """The :class:`cricket_gym.render.Frame` of environment ``index`` of a ``BatchEnv``."""
    from ..render import Frame

    d = core.render_data(index)
    return Frame(
        link_poses=d["link_poses"],
        terrain_boxes=d["terrain_boxes"],
        com=d["com"],
        contact_points=d["contact_points"],
        track_contact=d["track_contact"],
        stability_margin_m=d["stability_margin_m"],
        title=f"{title}  t = {d['time_s']:.2f} s",
    )


#: The most environments one vector environment holds (the core's limit).
MAX_ENVS = 256


def make_core(
    env_cls: type[CricketEnv],
    n_envs: int,
    max_episode_steps: int | None,
    auto_reset: bool,
    config_dir: str | os.PathLike[str] | None = None,
    **kwargs: Any,
) -> Any:
    """A ``BatchEnv`` of ``n_envs`` environments of ``env_cls``'s task from its keyword
    arguments (rendering arguments are the caller's)."""
    for k in ("render_mode", "width", "height", "viewer"):
        kwargs.pop(k, None)
    if not (_is_integer(n_envs) and 1 <= n_envs <= MAX_ENVS):
        raise ConfigError(f"num_envs: must be an integer >= 1 and <= {MAX_ENVS}, got {n_envs!r}")
    if max_episode_steps is not None and not (
        _is_integer(max_episode_steps) and 1 <= max_episode_steps < 2**63
    ):
        raise ConfigError(
            "max_episode_steps: must be None or an integer in [1, 2**63), "
            f"got {max_episode_steps!r}"
        )
    n_envs = int(n_envs)
    max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
    sources = env_cls.config_docs(**kwargs)
    return _core.BatchEnv(
        env_cls._task,
        str(_config_dir(config_dir)),
        [text for _, text in sources],
        n_envs,
        max_episode_steps,
        auto_reset,
        [name for name, _ in sources],
    )


def spaces_of(core: Any) -> tuple[spaces.Box, spaces.Space[Any]]:
    """The single-environment observation and action spaces of a ``BatchEnv``."""
    kind, n = core.action_space
    bound = core.obs_bound
    obs = spaces.Box(-bound, bound, shape=(core.obs_dim,), dtype=np.float32)
    act: spaces.Space[Any] = (
        spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32) if kind == "box" else spaces.Discrete(n)
    )
    return obs, act


class CricketEnv(gym.Env[Obs, Any], EzPickle):
    """Base class of the cricket-gym environments (see the subclasses for their docs)."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array", "human"], "render_fps": 50}
    _task: ClassVar[str]

    def __init__(
        self,
        *,
        rise: float | tuple[float, float] | None = None,
        tread_m: float | None = None,
        n_steps: int | None = None,
        friction: float | None = None,
        domain_randomization: bool | Mapping[str, Any] | None = None,
        config: str | os.PathLike[str] | Mapping[str, Any] | None = None,
        config_dir: str | os.PathLike[str] | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        viewer: str = "matplotlib",
        **task_overrides: Any,
    ) -> None:
        env_kwargs = dict(
            rise=rise,
            tread_m=tread_m,
            n_steps=n_steps,
            friction=friction,
            domain_randomization=domain_randomization,
            config=config,
            **task_overrides,
        )
        EzPickle.__init__(
            self,
            config_dir=config_dir,
            render_mode=render_mode,
            width=width,
            height=height,
            viewer=viewer,
            **env_kwargs,
        )
        if viewer not in ("matplotlib", "browser"):
            raise ConfigError(
                f"viewer: expected 'matplotlib' (a window) or 'browser' (a 3D view on "
                f"http://127.0.0.1:PORT/, cricket_gym.replay.live), got {viewer!r}"
            )
        self._viewer = viewer
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(
                f"render_mode: expected one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        self._width, self._height = width, height
        self._core = make_core(type(self), 1, None, False, config_dir, **env_kwargs)
        self.observation_space, self.action_space = spaces_of(self._core)
        self._obs = np.zeros((1, self._core.obs_dim), dtype=np.float32)
        self._rew = np.zeros(1, dtype=np.float64)
        self._term = np.zeros(1, dtype=bool)
        self._trunc = np.zeros(1, dtype=bool)
        self._renderer: Any = None
        self._window: Any = None
        self._live: Any = None
        self._last_info: dict[str, Any] | None = None
        self._seeded = False

    # ----------------------------------------------------------------------------------
    @classmethod
    def task_overrides(cls, **task_kwargs: Any) -> dict[str, Any]:
        """Config overrides from the subclass's own keyword arguments."""
        if task_kwargs:
            raise ConfigError(
                f"{cls.__name__}(): unknown keyword argument(s) {sorted(task_kwargs)}; expected "
                "rise, tread_m, n_steps, friction, domain_randomization, config, config_dir, "
                "render_mode, width, height or the environment's own (see its docstring)"
            )
        return {}

    @classmethod
    def config_docs(
        cls,
        *,
        rise: float | tuple[float, float] | None = None,
        tread_m: float | None = None,
        n_steps: int | None = None,
        friction: float | None = None,
        domain_randomization: bool | Mapping[str, Any] | None = None,
        config: str | os.PathLike[str] | Mapping[str, Any] | None = None,
        **task_kwargs: Any,
    ) -> list[tuple[str, str]]:
        """The YAML/JSON documents merged over ``configs/env/``, in order: ``config``, then
        the keyword arguments, each as (name for error messages, text)."""
        over: dict[str, Any] = {} if rise is None else {"rise_ht": _rise(rise)}
        for name, value in (("tread_m", tread_m), ("n_steps", n_steps), ("friction", friction)):
            if value is not None:
                over[name] = value
        # True and False switch the ranges of configs/env/common.yaml's `randomize` on and
        # off; a mapping overrides those ranges key by key and switches them on; None keeps
        # the config's `domain_randomization`.
        if isinstance(domain_randomization, bool):
            over["domain_randomization"] = domain_randomization
        elif isinstance(domain_randomization, Mapping):
            over["domain_randomization"] = True
            over["randomize"] = dict(domain_randomization)
        elif domain_randomization is not None:
            raise ConfigError(
                "domain_randomization: expected True, False, None or a mapping of "
                f"mass_scale/friction_scale/motor_scale ranges, got {domain_randomization!r}"
            )
        over.update(cls.task_overrides(**task_kwargs))
        docs = [d for d in (_overrides(config),) if d is not None]
        docs.append(("the keyword arguments", _to_json(over, "keyword arguments")))
        return docs

    @property
    def config_yaml(self) -> str:
        """The resolved environment config, as YAML."""
        return self._core.config_yaml

    @property
    def dt(self) -> float:
        """Simulated seconds per step (0.02 s for the stairs; the decision period for the
        mode switch; NaN for gait tuning, whose movement loops vary in length)."""
        return float(self._core.step_s)

    @property
    def obs_names(self) -> list[str]:
        """The name of each observation entry."""
        return list(self._core.obs_names)

    # ----------------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Obs, dict[str, Any]]:
        """Start an episode; ``seed`` draws the rise, the randomisation and the course.

        Without a seed, the episode takes the next seed of the stream the last seeded reset
        started (as the vector environments' automatic resets do, so that a single
        environment and a vector environment's member run the same episodes)."""
        super().reset(seed=seed)
        if seed is not None:
            episode_seed = core_seed(seed)
        elif not self._seeded:
            episode_seed = int(self.np_random.integers(0, 2**63 - 1))
        else:
            episode_seed = -1
        infos = self._core.reset_into([episode_seed], self._obs)
        self._last_info = infos[0]
        self._seeded = True
        return self._obs[0].copy(), infos[0]

    def _action_row(self, action: Any) -> npt.NDArray[np.float64]:
        if isinstance(self.action_space, spaces.Discrete):
            a = as_array(action)
            if a.shape not in ((), (1,)) or not np.issubdtype(a.dtype, np.integer):
                raise InvalidInputError(
                    f"invalid input `action`: expected an integer in [0, {self.action_space.n}), "
                    f"got {action!r}"
                )
            return a.reshape(1, 1).astype(np.float64)
        a = as_array(action)
        if not (np.issubdtype(a.dtype, np.floating) or np.issubdtype(a.dtype, np.integer)):
            raise InvalidInputError(
                f"invalid input `action`: expected a float array, got dtype {a.dtype}"
            )
        if a.shape != self.action_space.shape:
            raise InvalidInputError(
                f"invalid input `action`: expected shape {self.action_space.shape}, got {a.shape}"
            )
        if not np.all(np.isfinite(a)):
            raise InvalidInputError("invalid input `action`: contains NaN or infinity")
        return a.astype(np.float64).reshape(1, -1)

    def step(self, action: Any) -> tuple[Obs, SupportsFloat, bool, bool, dict[str, Any]]:
        """One step; see the subclass for what a step is."""
        infos = self._core.step_into(
            self._action_row(action), self._obs, self._rew, self._term, self._trunc
        )
        self._last_info = infos[0]
        if self.render_mode == "human":
            self.render()
        return (
            self._obs[0].copy(),
            float(self._rew[0]),
            bool(self._term[0]),
            bool(self._trunc[0]),
            infos[0],
        )

    def render(self) -> npt.NDArray[np.uint8] | None:
        """``rgb_array``: an (H, W, 3) picture, side and top views; ``human``: a window, or with
        ``viewer="browser"`` the live 3D view on http://127.0.0.1:PORT/ (its address printed
        on the first call; :mod:`cricket_gym.replay.live`)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode; pass render_mode='rgb_array'")
            return None
        if self.render_mode == "human" and self._viewer == "browser":
            if self._live is None:
                from ..replay.live import LiveView

                self._live = LiveView(self)
            self._live.show(self)
            return None
        from ..render import HumanWindow, Renderer

        if self._renderer is None:
            self._renderer = Renderer(self._width, self._height)
        frame = render_frame(self._core, 0, type(self).__name__)
        rgb = self._renderer.render(frame)
        if self.render_mode == "human":
            if self._window is None:
                self._window = HumanWindow(type(self).__name__)
            self._window.show(rgb)
            return None
        return rgb

    def close(self) -> None:
        """Stop the simulation and close any window; safe to call twice."""
        core = getattr(self, "_core", None)
        if core is not None:
            core.close()
        for attr in ("_renderer", "_window", "_live"):
            obj = getattr(self, attr, None)
            if obj is not None:
                obj.close()
                setattr(self, attr, None)
