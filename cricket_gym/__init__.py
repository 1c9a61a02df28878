"""cricket-gym: a leg-tracked quadruped robot (the Cricket) on stairs, simulated with rapier3d.

Importing the package registers its Gymnasium environments under the ``cricket_gym/``
namespace: ``CricketStairs-v0``, ``CricketGaitTune-v0`` and ``CricketModeSwitch-v0``
(``gymnasium.make("cricket_gym/CricketStairs-v0")``; ``gymnasium.make_vec`` gives the native
Rust vector environment; :class:`cricket_gym.sb3.CricketVecEnv` is the same for SB3).

The simulation core is the Rust extension :mod:`cricket_gym._core`. This package adds the
location of the configuration files: :data:`CONFIG_DIR` is ``$CRICKET_GYM_CONFIG_DIR`` when
set, else the repository's ``configs/`` folder next to this package (``../configs`` from
``cricket_gym/``), which is where it is after an editable install (``pip install -e .``).
Wheels do not contain the configs: set ``CRICKET_GYM_CONFIG_DIR`` or pass ``config_dir``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Self

from . import _core
from ._core import (
    N_JOINTS,
    N_TRACKS,
    ConfigError,
    CricketGymError,
    GaitError,
    InvalidInputError,
    PhysicsError,
    UnreachableError,
    UrdfError,
)

__all__ = [
    "CONFIG_DIR",
    "ENV_IDS",
    "N_JOINTS",
    "N_TRACKS",
    "ConfigError",
    "CricketGymError",
    "GaitError",
    "InvalidInputError",
    "PhysicsError",
    "Simulation",
    "UnreachableError",
    "UrdfError",
    "__version__",
    "default_config_dir",
]

__version__: str = _core.__version__

#: (id, environment class, vector entry point, time limit in steps).
ENV_IDS: tuple[tuple[str, str, str, int], ...] = (
    (
        "cricket_gym/CricketStairs-v0",
        "cricket_gym.envs.stairs:CricketStairsEnv",
        "cricket_gym.vector:stairs_vector_env",
        5000,  # 100 s of 50 Hz control: the scripted 1 h_t climb takes about 80 s
    ),
    (
        "cricket_gym/CricketGaitTune-v0",
        "cricket_gym.envs.gait_tune:CricketGaitTuneEnv",
        "cricket_gym.vector:gait_tune_vector_env",
        200,  # movement loops: a climb takes 20-80
    ),
    (
        "cricket_gym/CricketModeSwitch-v0",
        "cricket_gym.envs.mode_switch:CricketModeSwitchEnv",
        "cricket_gym.vector:mode_switch_vector_env",
        150,  # 1 s decisions: the 12 m course takes about 60 s of rolling
    ),
)


def _register() -> None:
    import gymnasium

    for env_id, entry, vector_entry, steps in ENV_IDS:
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point=entry,
                vector_entry_point=vector_entry,
                max_episode_steps=steps,
            )


_register()


def default_config_dir() -> Path:
    """The configs directory: ``$CRICKET_GYM_CONFIG_DIR`` or the repository's ``configs/``."""
    env = os.environ.get("CRICKET_GYM_CONFIG_DIR")
    if env:
        return Path(env).expanduser().resolve()
    return Path(__file__).resolve().parent.parent / "configs"


CONFIG_DIR: Path = default_config_dir()
"""Where :class:`Simulation` finds ``robot/cricket.yaml`` and ``sim.yaml`` by default."""


class Simulation(_core.Simulation):
    """The simulated Cricket robot; :class:`cricket_gym._core.Simulation` with default configs.

    ``config_dir`` defaults to :data:`CONFIG_DIR`; ``robot_yaml`` replaces
    ``config_dir/robot/cricket.yaml``; ``sim_config`` (a mapping or YAML/JSON text) replaces
    the values of ``config_dir/sim.yaml`` key by key. Raises :class:`FileNotFoundError` when the
    default configs directory does not exist, :class:`ConfigError` for a bad config.
    """

    def __new__(
        cls,
        config_dir: str | os.PathLike[str] | None = None,
        robot_yaml: str | os.PathLike[str] | None = None,
        sim_config: Mapping[str, Any] | str | None = None,
    ) -> Self:
        if config_dir is None:
            config_dir = CONFIG_DIR
            if not (CONFIG_DIR / "sim.yaml").is_file():
                raise FileNotFoundError(
                    f"cricket-gym configs not found at {CONFIG_DIR} (expected sim.yaml and "
                    "robot/cricket.yaml there); install from the repository with "
                    "`pip install -e .`, set CRICKET_GYM_CONFIG_DIR, or pass config_dir"
                )
        return super().__new__(cls, config_dir, robot_yaml, sim_config)
