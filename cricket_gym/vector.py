"""Native vector environments: N simulations stepped in Rust in one call.

:class:`CricketVectorEnv` is a Gymnasium ``VectorEnv`` (what ``gymnasium.make_vec`` returns
for the cricket_gym ids); :class:`cricket_gym.sb3.CricketVecEnv` is the same core as a
stable-baselines3 ``VecEnv``. Both step a :class:`cricket_gym._core.BatchEnv`: one call
hands the N actions to the calling thread and a helper thread per further core, which step
the simulations in parallel with the GIL released, and the results are written into arrays
allocated once. Episodes that end are
reset in the same step (``AutoresetMode.SAME_STEP``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium.utils import EzPickle
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ._core import InvalidInputError
from .envs import CricketGaitTuneEnv, CricketModeSwitchEnv, CricketStairsEnv
from .envs._base import CricketEnv, as_array, core_seed, make_core, render_frame, spaces_of


def batch_actions(core: Any, actions: Any) -> npt.NDArray[np.float64]:
    """Check a batch of actions and shape it (n, dim) float64 for the core."""
    kind, n = core.action_space
    a = as_array(actions)
    if kind == "discrete":
        if a.shape not in ((core.n_envs,), (core.n_envs, 1)) or not np.issubdtype(
            a.dtype, np.integer
        ):
            raise InvalidInputError(
                f"invalid input `action`: expected {core.n_envs} integers in [0, {n}), "
                f"got shape {a.shape} dtype {a.dtype}"
            )
        return a.reshape(core.n_envs, 1).astype(np.float64)
    if not (np.issubdtype(a.dtype, np.floating) or np.issubdtype(a.dtype, np.integer)):
        raise InvalidInputError(f"invalid input `action`: expected floats, got dtype {a.dtype}")
    if a.shape != (core.n_envs, n):
        raise InvalidInputError(
            f"invalid input `action`: expected shape ({core.n_envs}, {n}), got {a.shape}"
        )
    return np.ascontiguousarray(a, dtype=np.float64)


class CricketVectorEnv(VectorEnv[Any, Any, Any], EzPickle):
    """``num_envs`` environments of ``env_cls`` as one Gymnasium vector environment.

    Pickling stores the constructor arguments, as Gymnasium's ``EzPickle`` does for the single
    environments: an unpickled copy holds fresh simulations and must be reset (the episodes
    in progress are not carried).
    """

    metadata: dict[str, Any] = {  # noqa: RUF012 (Gymnasium's convention)
        "autoreset_mode": AutoresetMode.SAME_STEP,
        "render_modes": ["rgb_array"],
    }

    def __init__(
        self,
        env_cls: type[CricketEnv],
        num_envs: int,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        EzPickle.__init__(self, env_cls, num_envs, max_episode_steps, render_mode, **kwargs)
        self._core = make_core(env_cls, num_envs, max_episode_steps, True, **kwargs)
        self._name = env_cls.__name__
        self.num_envs = num_envs
        self.render_mode = render_mode
        self.single_observation_space, self.single_action_space = spaces_of(self._core)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._obs = np.zeros((num_envs, self._core.obs_dim), dtype=np.float32)
        self._rew = np.zeros(num_envs, dtype=np.float64)
        self._term = np.zeros(num_envs, dtype=bool)
        self._trunc = np.zeros(num_envs, dtype=bool)
        self._renderer: Any = None
        self._seeded = False

    def __setstate__(self, state: dict[str, Any]) -> None:
        """EzPickle's unpickling (a fresh environment from the constructor arguments), with
        the temporary copy it builds marked closed: some Gymnasium versions close a vector
        environment when it is garbage-collected, which would close the shared simulations."""
        out = type(self)(*state["_ezpickle_args"], **state["_ezpickle_kwargs"])
        self.__dict__.update(out.__dict__)
        out.closed = True

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        """Reset every environment; an int seed gives environment i the seed ``seed + i``."""
        super().reset(seed=seed if isinstance(seed, int) else None)
        if seed is None and self._seeded:
            seeds: list[int | None] = [-1] * self.num_envs  # next seeds of the streams
        elif seed is None:
            seeds = [int(s) for s in self.np_random.integers(0, 2**63 - 1, size=self.num_envs)]
        elif isinstance(seed, int):
            seeds = [core_seed(seed + i) for i in range(self.num_envs)]
        else:
            if len(seed) != self.num_envs:
                raise InvalidInputError(
                    f"invalid input `seed`: expected {self.num_envs} seeds, got {len(seed)}"
                )
            seeds = [core_seed(s) if s is not None else -1 for s in seed]
        self._seeded = True
        infos: dict[str, Any] = {}
        for i, info in enumerate(self._core.reset_into(seeds, self._obs)):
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
        """Step all environments; ended ones restart, with ``final_obs`` / ``final_info``."""
        list_infos = self._core.step_into(
            batch_actions(self._core, actions), self._obs, self._rew, self._term, self._trunc
        )
        infos: dict[str, Any] = {}
        final_obs = np.full(self.num_envs, None, dtype=object)
        final_info: dict[str, Any] = {}
        ended = np.zeros(self.num_envs, dtype=bool)
        for i, info in enumerate(list_infos):
            last = info.pop("final_obs", None)
            if last is not None:
                final_obs[i] = last
                ended[i] = True
                final_info = self._add_info(final_info, info, i)
            infos = self._add_info(infos, info, i)
        if ended.any():
            infos["final_obs"], infos["_final_obs"] = final_obs, ended
            infos["final_info"], infos["_final_info"] = final_info, ended
        return (
            self._obs.copy(),
            self._rew.copy(),
            self._term.copy(),
            self._trunc.copy(),
            infos,
        )

    def render(self) -> tuple[npt.NDArray[np.uint8], ...] | None:
        """One picture per environment (``render_mode="rgb_array"``)."""
        if self.render_mode != "rgb_array":
            return None
        from .render import Renderer

        if self._renderer is None:
            self._renderer = Renderer()
        return tuple(
            self._renderer.render(render_frame(self._core, i, f"{self._name}[{i}]"))
            for i in range(self.num_envs)
        )

    def close_extras(self, **kwargs: Any) -> None:
        """Stop the environments and their helper threads (also after a failed ``__init__``:
        some Gymnasium versions close a vector environment when it is garbage-collected)."""
        core = getattr(self, "_core", None)
        if core is not None:
            core.close()
        if getattr(self, "_renderer", None) is not None:
            self._renderer.close()
            self._renderer = None


def stairs_vector_env(num_envs: int, **kwargs: Any) -> CricketVectorEnv:
    """The vector entry point of ``cricket_gym/CricketStairs-v0``."""
    return CricketVectorEnv(CricketStairsEnv, num_envs, **kwargs)


def gait_tune_vector_env(num_envs: int, **kwargs: Any) -> CricketVectorEnv:
    """The vector entry point of ``cricket_gym/CricketGaitTune-v0``."""
    return CricketVectorEnv(CricketGaitTuneEnv, num_envs, **kwargs)


def mode_switch_vector_env(num_envs: int, **kwargs: Any) -> CricketVectorEnv:
    """The vector entry point of ``cricket_gym/CricketModeSwitch-v0``."""
    return CricketVectorEnv(CricketModeSwitchEnv, num_envs, **kwargs)
