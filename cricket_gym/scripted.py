"""The scripted runs: the paper's climbing gait and the rolling controller, one call each.

Thin wrappers of :func:`cricket_gym._core.run_climb` and :func:`cricket_gym._core.run_roll`
that take the configs from :data:`cricket_gym.CONFIG_DIR` unless ``config_dir`` is given.
See those functions for what the returned dicts hold.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Literal

from . import CONFIG_DIR, _core

if TYPE_CHECKING:  # the result types exist only in the stub
    from ._core import _ClimbResult, _RollResult

__all__ = ["run_climb", "run_roll"]


def _config_dir(config_dir: str | os.PathLike[str] | None) -> str | os.PathLike[str]:
    return CONFIG_DIR if config_dir is None else config_dir


def run_climb(
    rise_ht: float,
    tread_m: float = 0.6,
    n_steps: int = 1,
    seed: int = 0,
    max_cycles: int = 40,
    config_dir: str | os.PathLike[str] | None = None,
    *,
    descending: bool = False,
    randomize: bool = False,
    planner: Literal["rules", "search"] | None = None,
) -> _ClimbResult:
    """Climb ``n_steps`` steps of rise ``rise_ht`` h_t and depth ``tread_m`` m with the
    scripted gait (:func:`cricket_gym._core.run_climb`); a failed climb returns
    ``success=False`` with its ``failure`` reason. ``descending`` climbs down the same steps
    (the robot starts on the top level); ``randomize`` draws the robot from ``seed`` as
    ``CricketStairs-v0`` with domain randomisation does. ``planner`` chooses the climber:
    ``"rules"`` the rule-based one, ``"search"`` the search-based planner, None (default)
    ``gait/climb.yaml``'s ``planner.enabled``; anything else raises
    :class:`~cricket_gym.InvalidInputError`."""
    return _core.run_climb(
        _config_dir(config_dir),
        rise_ht,
        tread_m,
        n_steps,
        seed,
        max_cycles,
        descending=descending,
        randomize=randomize,
        planner=planner,
    )


def run_roll(
    rise_ht: float,
    speed_m_s: float = 0.2,
    distance_m: float = 1.9,
    max_time_s: float = 30.0,
    seed: int = 0,
    config_dir: str | os.PathLike[str] | None = None,
) -> _RollResult:
    """Roll ``distance_m`` m at ``speed_m_s`` m/s on flat ground (``rise_ht`` 0) or into one
    step of ``rise_ht`` h_t (:func:`cricket_gym._core.run_roll`); a stall returns
    ``success=False, stalled=True``."""
    return _core.run_roll(_config_dir(config_dir), rise_ht, speed_m_s, distance_m, max_time_s, seed)
