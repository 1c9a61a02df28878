"""The native vector environment as a stable-baselines3 ``VecEnv``.

``CricketVecEnv("cricket_gym/CricketStairs-v0", n_envs=8)`` steps eight simulations in Rust in
one call (see :mod:`cricket_gym.vector`). It follows SB3's conventions: an episode that ends
is reset inside the same ``step_wait``, its last observation is ``info["terminal_observation"]``
and ``info["TimeLimit.truncated"]`` says whether the time limit ended it; ``seed(s)`` gives
environment i the seed ``s + i`` at the next ``reset()``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium.utils import EzPickle
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from .envs._base import CricketEnv, core_seed, make_core, render_frame, spaces_of
from .vector import batch_actions


class CricketVecEnv(VecEnv, EzPickle):
    """``n_envs`` environments of a registered cricket_gym id, stepped together in Rust.

    Keyword arguments are the environment's (``rise``, ``residual``, ``config``, ...);
    ``max_episode_steps`` defaults to the registration's. Pickling stores the constructor
    arguments (Gymnasium's ``EzPickle``): an unpickled copy holds fresh simulations and must
    be reset.
    """

    def __init__(
        self,
        env_id: str = "cricket_gym/CricketStairs-v0",
        n_envs: int = 1,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        EzPickle.__init__(self, env_id, n_envs, max_episode_steps, render_mode, **kwargs)
        spec = gym.spec(env_id)
        entry = spec.entry_point
        env_cls: type[CricketEnv] = (
            gym.envs.registration.load_env_creator(entry) if isinstance(entry, str) else entry
        )  # type: ignore[assignment]
        steps = max_episode_steps if max_episode_steps is not None else spec.max_episode_steps
        self._core = make_core(env_cls, n_envs, steps, True, **{**spec.kwargs, **kwargs})
        self._name = env_cls.__name__
        obs_space, act_space = spaces_of(self._core)
        super().__init__(n_envs, obs_space, act_space)
        self.render_mode = render_mode
        self._obs = np.zeros((n_envs, self._core.obs_dim), dtype=np.float32)
        self._rew = np.zeros(n_envs, dtype=np.float64)
        self._term = np.zeros(n_envs, dtype=bool)
        self._trunc = np.zeros(n_envs, dtype=bool)
        self._actions: Any = None
        self._rng = np.random.default_rng()
        self._renderer: Any = None
        self._seeded = False

    def reset(self) -> npt.NDArray[np.float32]:
        """Reset every environment, with the seeds of the last ``seed()`` call if any."""
        seeds = [
            core_seed(s)
            if s is not None
            else (-1 if self._seeded else int(self._rng.integers(0, 2**63 - 1)))
            for s in self._seeds
        ]
        infos = self._core.reset_into(seeds, self._obs)
        self._seeded = True
        self.reset_infos = list(infos)
        self._reset_seeds()
        self._reset_options()
        return self._obs.copy()

    def step_async(self, actions: npt.NDArray[Any]) -> None:
        """Keep the actions for :meth:`step_wait`."""
        self._actions = actions

    def step_wait(
        self,
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32], npt.NDArray[np.bool_], list[dict]]:
        """Step all environments in Rust; ended episodes are reset in the same call."""
        infos = self._core.step_into(
            batch_actions(self._core, self._actions),
            self._obs,
            self._rew,
            self._term,
            self._trunc,
        )
        dones = self._term | self._trunc
        for i in np.flatnonzero(dones):
            info = infos[i]
            info["terminal_observation"] = info.pop("final_obs")
            info["TimeLimit.truncated"] = bool(self._trunc[i] and not self._term[i])
        return self._obs.copy(), self._rew.astype(np.float32), dones, list(infos)

    def close(self) -> None:
        """Stop the environments and their helper threads; safe to call twice."""
        self._core.close()
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def get_images(self) -> Sequence[npt.NDArray[np.uint8] | None]:
        """One picture per environment."""
        from .render import Renderer

        if self._renderer is None:
            self._renderer = Renderer()
        return [
            self._renderer.render(render_frame(self._core, i, f"{self._name}[{i}]"))
            for i in range(self.num_envs)
        ]

    def _indices(self, indices: VecEnvIndices) -> Iterable[int]:
        return self._get_indices(indices)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The attribute of this vector environment, once per index (all envs share it)."""
        if attr_name in {"render_mode", "observation_space", "action_space", "spec"}:
            value = getattr(self, attr_name, None)
            return [value for _ in self._indices(indices)]
        raise AttributeError(
            f"CricketVecEnv.get_attr: {attr_name!r} is not available (the environments run "
            "in Rust; render_mode, observation_space and action_space are)"
        )

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Not supported: the environments' state lives in Rust."""
        raise AttributeError(
            f"CricketVecEnv.set_attr({attr_name!r}): the environments run in Rust; pass "
            "settings as keyword arguments when making the vector environment"
        )

    def env_method(
        self, method_name: str, *args: Any, indices: VecEnvIndices = None, **kwargs: Any
    ) -> list[Any]:
        """Not supported: the environments' state lives in Rust."""
        raise AttributeError(
            f"CricketVecEnv.env_method({method_name!r}): the environments run in Rust and "
            "have no per-environment Python methods"
        )

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        """No Python wrappers run inside: always False."""
        return [False for _ in self._indices(indices)]
