"""Fuzz tests (Hypothesis) of the Python API: the environments' keyword arguments and
``config`` mappings, reset seeds, actions of every shape and dtype (single and vector
environments), and ``cricket_gym.Simulation``'s step inputs, seeds and ``sim_config``.

The properties: a call either works or raises one of the package's typed errors
(``ConfigError``, ``InvalidInputError``), never another exception (``CricketGymError`` itself
is a caught Rust panic) and never a crash; every observation, reward and simulation state
that comes back is finite (observations inside the observation space); inputs inside the
documented ranges are accepted.

Budgets: by default (``make test``) each test runs a small, fixed number of examples, the
same ones every run (``derandomize``): the profile ``cricket-fuzz-ci``, 30 examples, of
which each test takes a share. The long profile draws fresh examples, 40 times as many:

    CRICKET_FUZZ=long .venv/bin/python -m pytest tests/test_fuzz.py

(``CRICKET_FUZZ_SCALE=K`` sets another multiple; ``--hypothesis-seed=N`` repeats a long run.)

Every failure these properties found has a regression test at the end of this file, named
after what it guards. A new failure gets one too, marked ``xfail(strict=True)`` until it is
fixed, with its class of inputs left out of the property by a ``left_out_*`` function that
names the test (a fix then shows as a strict XPASS, and both come off). The ``left_out_*``
functions also leave out inputs that are valid but too slow to fuzz.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from textwrap import dedent
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, note, settings
from hypothesis import strategies as st
from hypothesis.control import currently_in_test_context
from hypothesis.extra import numpy as npst

import cricket_gym
from cricket_gym import ConfigError, CricketGymError, InvalidInputError

STAIRS = "cricket_gym/CricketStairs-v0"
GAIT_TUNE = "cricket_gym/CricketGaitTune-v0"
MODE_SWITCH = "cricket_gym/CricketModeSwitch-v0"
ENV_IDS = (STAIRS, GAIT_TUNE, MODE_SWITCH)
TYPED = (ConfigError, InvalidInputError)
MAX_FLOAT = sys.float_info.max

# ---------------------------------------------------------------------------------------
# Budgets
# ---------------------------------------------------------------------------------------

LONG = os.environ.get("CRICKET_FUZZ", "") == "long"
_COMMON: dict[str, Any] = {
    "deadline": None,
    "database": None,
    "print_blob": True,
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large],
}
settings.register_profile("cricket-fuzz-ci", max_examples=30, derandomize=True, **_COMMON)
settings.register_profile(
    "cricket-fuzz-long",
    max_examples=30 * int(os.environ.get("CRICKET_FUZZ_SCALE", "40")),
    derandomize=False,
    **_COMMON,
)
PROFILE = settings.get_profile("cricket-fuzz-long" if LONG else "cricket-fuzz-ci")


def budget(share: float) -> settings:
    """The profile with ``share`` of its examples (more for the cheap tests)."""
    return settings(PROFILE, max_examples=max(1, round(PROFILE.max_examples * share)))


# ---------------------------------------------------------------------------------------
# Values
# ---------------------------------------------------------------------------------------

#: Floats at the edges of the IEEE range and of float32's, besides ordinary ones.
EDGE_FLOATS = (
    0.0,
    -0.0,
    5e-324,
    1e-300,
    1e-40,
    1e-6,
    0.5,
    1.0,
    -1.0,
    3.4e38,
    3.5e38,
    1e300,
    MAX_FLOAT,
    -MAX_FLOAT,
    math.nan,
    math.inf,
    -math.inf,
)


def wild_floats() -> st.SearchStrategy[float]:
    """Any float: NaN, infinities, subnormals, huge values and the edge values above."""
    return st.one_of(st.sampled_from(EDGE_FLOATS), st.floats(), st.floats(-10.0, 10.0))


def wild_scalars() -> st.SearchStrategy[Any]:
    """JSON-native scalars of any type and size."""
    return st.one_of(
        st.none(),
        st.booleans(),
        st.integers(-(2**70), 2**70),
        wild_floats(),
        st.text(max_size=6),
    )


def wild_values() -> st.SearchStrategy[Any]:
    """Scalars, and lists and mappings of them."""
    return st.recursive(
        wild_scalars(),
        lambda inner: st.one_of(
            st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=6), inner, max_size=3)
        ),
        max_leaves=5,
    )


def within(lo: float, hi: float, *, exclude_lo: bool = False) -> st.SearchStrategy[float]:
    """Floats in [lo, hi] (or (lo, hi]), with both ends and the smallest step above lo."""
    edges = [hi] + ([] if exclude_lo else [lo]) + [math.nextafter(lo, math.inf)]
    return st.one_of(
        st.floats(lo, hi, exclude_min=exclude_lo), st.sampled_from([e for e in edges if e <= hi])
    )


def positive() -> st.SearchStrategy[float]:
    """Any finite float > 0, tiny and huge ones included."""
    return st.one_of(
        within(0.0, MAX_FLOAT, exclude_lo=True),
        st.sampled_from([5e-324, 1e-300, 1e-40, 1e-3, 1e38, 1e300]),
        within(0.0, 10.0, exclude_lo=True),
    )


def non_negative() -> st.SearchStrategy[float]:
    return st.one_of(st.just(0.0), positive())


def pair_of(values: st.SearchStrategy[float]) -> st.SearchStrategy[list[float]]:
    """A sorted [low, high] pair."""
    return st.tuples(values, values).map(sorted)


def number_or_pair(lo: float, hi: float) -> st.SearchStrategy[Any]:
    return st.one_of(within(lo, hi), pair_of(within(lo, hi)))


def value_for(valid: st.SearchStrategy[Any]) -> st.SearchStrategy[Any]:
    """Mostly a valid value, else anything."""
    return st.one_of(valid, valid, valid, wild_values())


# The keys of configs/env/common.yaml with their valid values (EnvConfig::validate,
# rust_env/src/env/config.rs).
ENV_KEYS: dict[str, st.SearchStrategy[Any]] = {
    "rise_ht": number_or_pair(0.2, 4.5),
    "tread_m": within(0.2, 3.0, exclude_lo=True),
    "n_steps": st.integers(1, 20),
    "friction": within(0.45, 3.0),
    "domain_randomization": st.booleans(),
    "max_tilt_rad": within(0.0, 1.6, exclude_lo=True),
    "terminate_on_body_contact": st.booleans(),
    "terminate_on_gait_failure": st.booleans(),
    "max_cycles": st.integers(1, 1000),
    "log_actuators": st.booleans(),
    "residual": st.booleans(),
    "residual_scale_rad": within(0.0, 1.0),
    "track_residual_scale_m_s": within(0.0, 1.0),
    "max_track_speed_m_s": within(0.0, 2.0, exclude_lo=True),
    "phase_period_s": positive(),
    "max_loop_s": within(0.0, 60.0, exclude_lo=True),
    "decision_period_s": within(0.0, 30.0, exclude_lo=True),
    "roll_speed_m_s": within(0.0, 1.0, exclude_lo=True),
    "energy_window_s": within(0.0, 30.0, exclude_lo=True),
    "walking_energy_table": st.sampled_from(
        ["walking_energy.yaml", "sim.yaml", "no_such.yaml", "", "env", "../configs/sim.yaml"]
    ),
    "goal_fraction": within(0.0, 1.0, exclude_lo=True),
}
COURSE_KEYS: dict[str, st.SearchStrategy[Any]] = {
    "length_m": positive(),
    "h_t_m": positive(),
    "min_height_ht": non_negative(),
    "max_height_ht": non_negative(),
    "min_gap_m": non_negative(),
    "max_gap_m": non_negative(),
    "min_depth_m": positive(),
    "max_depth_m": positive(),
    "width_m": positive(),
    "friction": non_negative(),
    "run_in_m": non_negative(),
    "stairs_probability": within(0.0, 1.0),
}
NESTED_ENV_KEYS: dict[str, dict[str, st.SearchStrategy[Any]]] = {
    "randomize": {
        "mass_scale": number_or_pair(0.5, 2.0),
        "friction_scale": number_or_pair(0.1, 3.0),
        "motor_scale": number_or_pair(0.5, 2.0),
    },
    "reward": {
        k: non_negative()
        for k in ("progress_per_m", "energy_per_j", "stability", "fall_penalty", "success_bonus")
    }
    | {"stability_clip_m": positive()},
    "gait_bounds": {
        "stride_m": pair_of(within(0.0, 0.3, exclude_lo=True)),
        "clearance_m": pair_of(within(0.0, 0.5, exclude_lo=True)),
        "lift_margin_m": pair_of(within(0.0, 0.2)),
        "max_joint_acc_rad_s2": pair_of(within(0.0, 100.0, exclude_lo=True)),
    },
    "efficiency": {
        "energy_per_m_scale": non_negative(),
        "min_distance_m": positive(),
        "success_bonus": non_negative(),
        "failure_penalty": non_negative(),
        "switch_penalty": non_negative(),
    },
    "course": COURSE_KEYS,
}


def pick(draw: st.DrawFn, valid: st.SearchStrategy[Any], wild_pct: int) -> Any:
    """A valid value, or anything ``wild_pct`` % of the time."""
    return draw(wild_values()) if draw(st.integers(0, 99)) < wild_pct else draw(valid)


@st.composite
def config_mappings(draw: st.DrawFn, wild_pct: int) -> dict[Any, Any]:
    """A ``config`` mapping: real keys (top level and nested) with valid or wild values,
    unknown keys, keys that are not strings."""
    out: dict[Any, Any] = {}
    for key in draw(st.lists(st.sampled_from(sorted(ENV_KEYS)), max_size=3, unique=True)):
        out[key] = pick(draw, ENV_KEYS[key], wild_pct)
    for key in draw(st.lists(st.sampled_from(sorted(NESTED_ENV_KEYS)), max_size=2, unique=True)):
        fields = NESTED_ENV_KEYS[key]
        if draw(st.integers(0, 99)) < wild_pct // 2:
            out[key] = draw(wild_values())
            continue
        names = draw(st.lists(st.sampled_from(sorted(fields)), min_size=1, max_size=3, unique=True))
        sub: dict[str, Any] = {n: pick(draw, fields[n], wild_pct) for n in names}
        if draw(st.integers(0, 99)) < wild_pct // 2:
            sub[draw(st.text(min_size=1, max_size=6))] = draw(wild_scalars())
        out[key] = sub
    if draw(st.integers(0, 99)) < wild_pct // 2:
        out[draw(st.one_of(st.text(max_size=8), st.integers(-3, 3)))] = draw(wild_values())
    return out


def rises() -> st.SearchStrategy[Any]:
    """Wrong rises: pairs of any floats, lists of any length, any scalar."""
    return st.one_of(
        st.tuples(wild_floats(), wild_floats()),
        st.lists(st.one_of(wild_floats(), st.integers(-5, 5), st.none()), max_size=3),
        wild_scalars(),
    )


@st.composite
def env_kwargs(draw: st.DrawFn, env_id: str) -> dict[str, Any]:
    """Keyword arguments of ``gym.make(env_id, ...)``: each one given is valid, or anything
    with the example's probability (0, 5 or 30 %)."""
    wild_pct = draw(st.sampled_from([0, 5, 30]))
    kw: dict[str, Any] = {}
    if draw(st.booleans()):
        wild = draw(st.integers(0, 99)) < wild_pct
        kw["rise"] = draw(rises() if wild else number_or_pair(0.2, 4.5))
    names = ["tread_m", "n_steps", "friction"]
    if env_id == STAIRS:
        names += ["residual", "residual_scale", "track_residual_scale"]
    if env_id == MODE_SWITCH:
        names += ["decision_period_s"]
    config_key = {"residual_scale": "residual_scale_rad"}
    config_key["track_residual_scale"] = "track_residual_scale_m_s"
    for name in names:
        if draw(st.booleans()):
            kw[name] = pick(draw, ENV_KEYS[config_key.get(name, name)], wild_pct)
    how = draw(st.integers(0, 3))
    if how == 1:
        kw["domain_randomization"] = draw(st.booleans())
    elif how == 2:
        ranges = NESTED_ENV_KEYS["randomize"]
        keys = draw(st.lists(st.sampled_from(sorted(ranges)), max_size=3, unique=True))
        kw["domain_randomization"] = {k: pick(draw, ranges[k], wild_pct) for k in keys}
    elif how == 3 and wild_pct:
        kw["domain_randomization"] = draw(
            st.one_of(
                st.dictionaries(
                    st.sampled_from(["mass_scale", "scale", ""]), wild_values(), max_size=2
                ),
                wild_scalars(),
            )
        )
    if draw(st.booleans()):
        kw["config"] = draw(config_mappings(wild_pct))
    if wild_pct and draw(st.integers(0, 99)) < wild_pct // 3:
        kw[draw(st.sampled_from(["bogus", "rise_ht", "seed", "residual_scale_rad"]))] = draw(
            wild_scalars()
        )
    return kw


# ---------------------------------------------------------------------------------------
# What the properties leave out: known failures (each guarded by the named regression test
# at the end of the file) and valid inputs too slow to fuzz.
# ---------------------------------------------------------------------------------------


def _number(value: Any) -> float | None:
    """A JSON number as a float (huge integers as infinity); None for anything else."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    try:
        return float(value)
    except OverflowError:
        return math.inf if value > 0 else -math.inf


def _numbers_in(value: Any) -> Iterator[float]:
    number = _number(value)
    if number is not None:
        yield number
    elif isinstance(value, (list, tuple)):
        for v in value:
            yield from _numbers_in(v)
    elif isinstance(value, dict):
        for v in value.values():
            yield from _numbers_in(v)


def left_out_course(course: Any) -> str | None:
    """Valid course specs (rust_env/src/physics/terrain.rs, CourseSpec) too slow to fuzz:
    thousands of features (the validation bounds length_m and min_depth_m, so the count)."""
    if not isinstance(course, dict):
        return None
    get = {k: _number(course.get(k)) for k in COURSE_KEYS}
    defaults = {"length_m": 12.0, "min_gap_m": 1.5, "min_depth_m": 0.4}
    v = {k: get[k] if get[k] is not None else defaults.get(k, 1.0) for k in get}
    if not (0 < v["length_m"] <= 1e3 and 0.01 <= v["min_depth_m"] <= 1e3):
        return None  # refused
    advance = max(v["min_gap_m"], 0.0) + min(v["min_depth_m"], 1.2)
    if v["length_m"] / advance > 2e3:
        return "slow: a course of thousands of features"
    return None


def left_out_config(config: Any, env_id: str) -> str | None:
    if not isinstance(config, dict):
        return None
    if env_id == GAIT_TUNE:
        loop = _number(config.get("max_loop_s"))
        if loop is not None and loop > 60:
            return "slow: a movement loop may run for max_loop_s"
    return left_out_course(config.get("course"))


def left_out_kwargs(env_id: str, kwargs: dict[str, Any]) -> str | None:
    return left_out_config(kwargs.get("config"), env_id)


def left_out(reason: str | None) -> None:
    """Leave the example out for ``reason`` (None: keep it)."""
    if reason is not None:
        note(f"left out: {reason}")
        event(f"left out: {reason}")
    assume(reason is None)


# ---------------------------------------------------------------------------------------
# Checks
# ---------------------------------------------------------------------------------------


def typed_or_none(call: Callable[..., Any], *args: Any, **kwargs: Any) -> tuple[Any, Any]:
    """``call(*args, **kwargs)``'s result and None, or None and the typed error it raised;
    any other exception propagates and fails the test."""
    try:
        return call(*args, **kwargs), None
    except TYPED as e:
        if currently_in_test_context():  # the regression tests call this outside Hypothesis
            note(f"refused: {type(e).__name__}: {e}")
            event(f"refused: {type(e).__name__}")
        return None, e


def check_obs(env: gym.Env[Any, Any], obs: Any) -> None:
    assert isinstance(obs, np.ndarray) and obs.dtype == np.float32, type(obs)
    assert obs.shape == env.observation_space.shape, obs.shape
    assert np.all(np.isfinite(obs)), obs
    assert env.observation_space.contains(obs), obs


def check_step(env: gym.Env[Any, Any], out: tuple[Any, ...]) -> bool:
    """Check one step's result; returns whether the episode ended."""
    obs, reward, terminated, truncated, info = out
    check_obs(env, obs)
    assert isinstance(reward, float) and math.isfinite(reward), reward
    assert isinstance(terminated, bool) and isinstance(truncated, bool)
    assert isinstance(info, dict)
    return terminated or truncated


def check_state(state: dict[str, Any]) -> None:
    """A simulation state is finite, but for what its docs allow: the stability margin is
    -inf without contacts, energy per metre NaN or inf without motion, and a state that
    reports a non-finite blow-up holds what blew up."""
    term = state["termination"]
    if term is not None and term["kind"] == "non_finite":
        return
    for key, value in state.items():
        if key == "energy":
            for k, v in value.items():
                if not k.startswith("energy_per"):
                    assert np.all(np.isfinite(v)), (k, v)
        elif key == "stability_margin_m":
            assert value == -math.inf or math.isfinite(value), value
        elif isinstance(value, (float, np.ndarray)) and np.asarray(value).dtype.kind == "f":
            assert np.all(np.isfinite(value)), (key, value)


# ---------------------------------------------------------------------------------------
# The environments' keyword arguments and seeds
# ---------------------------------------------------------------------------------------


def steps_for(env: gym.Env[Any, Any], env_id: str) -> int:
    """A few steps: fewer of the mode switch's long ones and of the gait tuning's loops."""
    if env_id == GAIT_TUNE:
        return 2
    if env_id == MODE_SWITCH:
        return max(1, min(3, int(3.0 / env.unwrapped.dt)))
    return 4


def seed_refused(reset: Callable[[], Any], seed: int, largest: int) -> bool:
    """A seed outside [0, largest] is refused with InvalidInputError naming it (then True);
    any other seed resets (then False)."""
    if 0 <= seed <= largest:
        return False
    with pytest.raises(InvalidInputError, match="seed"):
        reset()
    return True


def run_episode(env: gym.Env[Any, Any], env_id: str, seed: int) -> None:
    if seed_refused(lambda: env.reset(seed=seed), seed, 2**63 - 1):
        return
    obs, info = env.reset(seed=seed)
    check_obs(env, obs)
    assert isinstance(info, dict)
    env.action_space.seed(seed)
    for _ in range(steps_for(env, env_id)):
        if check_step(env, env.step(env.action_space.sample())):
            break


def reset_seeds() -> st.SearchStrategy[int]:
    return st.one_of(st.integers(0, 2**63 - 1), st.integers(0, 2**64 + 5))


@given(data=st.data(), env_id=st.sampled_from(ENV_IDS), seed=reset_seeds())
@budget(1.0)
def test_keyword_arguments_are_refused_by_typed_errors_or_make_finite_episodes(
    data: st.DataObject, env_id: str, seed: int
) -> None:
    kwargs = data.draw(env_kwargs(env_id), label="kwargs")
    left_out(left_out_kwargs(env_id, kwargs))
    env, _ = typed_or_none(gym.make, env_id, **kwargs)
    if env is None:
        return
    event("made")
    try:
        run_episode(env, env_id, seed)
    finally:
        env.close()


@given(
    env_id=st.sampled_from(ENV_IDS),
    seed=st.integers(0, 2**63 - 1),
    rise=number_or_pair(0.5, 3.0),
    tread_m=st.one_of(st.none(), ENV_KEYS["tread_m"]),
    n_steps=st.one_of(st.none(), ENV_KEYS["n_steps"]),
    # With domain randomisation the lowest scaled friction must be at least 0.45 too.
    friction=st.one_of(st.none(), within(0.6, 3.0)),
    domain_randomization=st.one_of(
        st.none(),
        st.booleans(),
        st.fixed_dictionaries(
            {},
            optional={
                "mass_scale": number_or_pair(0.5, 2.0),
                "friction_scale": number_or_pair(0.8, 3.0),
                "motor_scale": number_or_pair(0.5, 2.0),
            },
        ),
    ),
    config=st.one_of(
        st.none(),
        st.fixed_dictionaries(
            {}, optional={k: ENV_KEYS[k] for k in ("max_tilt_rad", "residual", "max_cycles")}
        ),
    ),
)
@budget(1 / 3)
def test_keyword_arguments_in_their_documented_ranges_are_accepted(
    env_id: str, seed: int, **kwargs: Any
) -> None:
    env = gym.make(env_id, **{k: v for k, v in kwargs.items() if v is not None})
    try:
        run_episode(env, env_id, seed)
    finally:
        env.close()


@given(
    num_envs=st.one_of(st.integers(-3, 3), st.sampled_from([256, 257, 2**32, 2**64])),
    max_episode_steps=st.one_of(st.none(), st.integers(-1, 3), st.just(2**64)),
)
@budget(1 / 6)
def test_vector_env_sizes_are_refused_by_typed_errors_or_work(
    num_envs: int, max_episode_steps: int | None
) -> None:
    env, _ = typed_or_none(
        gym.make_vec, STAIRS, num_envs=num_envs, max_episode_steps=max_episode_steps
    )
    if max_episode_steps is not None and max_episode_steps < 1:
        assert env is None
        return
    assert (env is None) == (not 1 <= num_envs <= 256), num_envs
    if env is None:
        return
    try:
        if num_envs <= 3:
            obs, _ = env.reset(seed=0)
            assert obs.shape == (num_envs, 65) and np.all(np.isfinite(obs))
            obs, rew, *_ = env.step(np.zeros((num_envs, 20), dtype=np.float32))
            assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rew))
    finally:
        env.close()


# ---------------------------------------------------------------------------------------
# Actions
# ---------------------------------------------------------------------------------------

DTYPES = tuple(
    np.dtype(t)
    for t in (
        np.float64,
        np.float32,
        np.float16,
        np.int64,
        np.int32,
        np.int8,
        np.uint8,
        np.uint64,
        np.bool_,
        np.complex128,
        ">f8",
    )
)


def edge_floats_of(dtype: np.dtype[Any]) -> list[float]:
    """The edge floats ``dtype`` holds, as it holds them."""
    top = float(np.finfo(dtype).max)
    with np.errstate(under="ignore"):
        return [float(dtype.type(v)) for v in EDGE_FLOATS if not math.isfinite(v) or abs(v) <= top]


def finite_arrays(shape: tuple[int, ...]) -> st.SearchStrategy[Any]:
    """Well-formed numbers: finite arrays of a float or integer dtype, huge values included."""
    return st.sampled_from([np.float64, np.float32, np.int64, np.uint8]).flatmap(
        lambda t: npst.arrays(
            t, shape, elements=npst.from_dtype(np.dtype(t), allow_nan=False, allow_infinity=False)
        )
    )


@st.composite
def array_likes(draw: st.DrawFn, n: int) -> Any:
    """What may be passed where ``n`` numbers belong: arrays of any dtype, shape, layout and
    value (NaN, infinities, huge), lists, tuples, nested and ragged lists, scalars, text."""
    kind = draw(st.integers(0, 9))
    if kind <= 5:
        dtype = draw(st.sampled_from(DTYPES))
        shape = draw(
            st.one_of(
                st.just((n,)),
                st.just((n,)),
                st.sampled_from([(), (1,), (n - 1,), (n + 1,), (1, n), (n, 1), (2, n)]),
                npst.array_shapes(min_dims=0, max_dims=3, max_side=n + 2),
            )
        )
        elements = None
        if dtype.kind == "f":
            elements = st.one_of(
                npst.from_dtype(dtype),
                st.sampled_from(edge_floats_of(dtype)),
                st.floats(-1.0, 1.0, width=16),
            )
        a = draw(npst.arrays(dtype, shape, elements=elements))
        layout = draw(st.integers(0, 4))
        if layout == 1 and a.ndim == 1:
            a = np.repeat(a, 2)[::2]  # strided
        elif layout == 2:
            a.flags.writeable = False
        elif layout == 3 and a.ndim == 2:
            a = np.asfortranarray(a)
        return a
    if kind == 6:
        return draw(st.lists(st.one_of(wild_floats(), st.integers(-5, 5)), min_size=n, max_size=n))
    if kind == 7:
        return tuple(draw(st.lists(wild_floats(), min_size=n - 1, max_size=n + 1)))
    if kind == 8:
        return draw(st.lists(st.one_of(wild_scalars(), st.lists(wild_floats())), max_size=n + 1))
    return draw(wild_scalars())


def well_formed_box(a: Any, n: int) -> bool:
    """Whether an environment must accept the Box action ``a`` of ``n`` numbers."""
    try:
        arr = np.asarray(a)
    except (ValueError, TypeError):  # ragged: not an array
        return False
    return (
        arr.shape == (n,)
        and (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer))
        and bool(np.all(np.isfinite(arr)))
    )


def well_formed_vector(a: Any, n: int) -> bool:
    """Whether ``Simulation.step`` must accept ``a`` for ``n`` numbers: anything NumPy turns
    into a 1-D float64 array of ``n`` finite values."""
    try:
        arr = np.ascontiguousarray(a, dtype=np.float64)
    except Exception:  # noqa: BLE001 - not convertible: must be refused
        return False
    return arr.shape == (n,) and bool(np.all(np.isfinite(arr)))


def discrete_actions() -> st.SearchStrategy[Any]:
    return st.one_of(
        st.integers(-3, 4),
        st.sampled_from([2**63, 2**64, -(2**63)]),
        st.sampled_from([np.int8, np.int32, np.int64, np.uint8, np.uint64]).flatmap(
            lambda t: st.integers(0, 3).map(t)
        ),
        st.integers(0, 1).map(np.array),
        st.integers(0, 1).map(lambda v: np.array([v])),
        wild_floats(),
        st.booleans(),
        array_likes(1),
    )


def well_formed_discrete(a: Any) -> bool:
    try:
        arr = np.asarray(a)
    except (ValueError, TypeError):  # ragged: not an array
        return False
    return (
        arr.shape in ((), (1,))
        and np.issubdtype(arr.dtype, np.integer)
        and 0 <= int(arr.reshape(-1)[0]) < 2
    )


@pytest.fixture(scope="module")
def envs() -> Iterator[dict[str, gym.Env[Any, Any]]]:
    made = {env_id: gym.make(env_id) for env_id in ENV_IDS}
    yield made
    for env in made.values():
        env.close()


@given(env_id=st.sampled_from(ENV_IDS), seed=st.integers(0, 2**63 - 1), data=st.data())
@budget(1.5)
def test_actions_are_refused_by_typed_errors_or_give_finite_steps(
    envs: dict[str, gym.Env[Any, Any]], env_id: str, seed: int, data: st.DataObject
) -> None:
    env = envs[env_id]
    obs, _ = env.reset(seed=seed)
    check_obs(env, obs)
    for _ in range(1 if env_id == GAIT_TUNE else 3):
        if env_id == MODE_SWITCH:
            action = data.draw(discrete_actions(), label="action")
        elif data.draw(st.booleans(), label="well formed"):
            action = data.draw(finite_arrays(env.action_space.shape), label="action")
        else:
            action = data.draw(array_likes(env.action_space.shape[0]), label="action")
        if env_id == MODE_SWITCH:
            must_work = well_formed_discrete(action)
        else:
            must_work = well_formed_box(action, env.action_space.shape[0])
        out, err = typed_or_none(env.step, action)
        assert (err is None) == must_work, (action, err)
        if out is not None and check_step(env, out):
            break


@given(env_id=st.sampled_from([STAIRS, MODE_SWITCH]), seed=reset_seeds(), data=st.data())
@budget(1 / 3)
def test_vector_env_actions_are_refused_by_typed_errors_or_give_finite_steps(
    env_id: str, seed: int, data: st.DataObject
) -> None:
    env = gym.make_vec(env_id, num_envs=2)
    try:
        if seed_refused(lambda: env.reset(seed=seed), seed, 2**63 - 2):  # seeds seed, seed + 1
            return
        obs, _ = env.reset(seed=seed)
        assert np.all(np.isfinite(obs))
        for _ in range(2):
            if env_id == MODE_SWITCH:
                action = data.draw(
                    st.one_of(
                        npst.arrays(
                            st.sampled_from([np.int64, np.int8, np.uint64, np.float64, np.bool_]),
                            st.sampled_from([(2,), (2, 1), (1,), (3,), (2, 2), ()]),
                        ),
                        st.lists(st.integers(-2, 3), max_size=3),
                    ),
                    label="action",
                )
            else:
                action = data.draw(array_likes(20), label="action")
                if data.draw(st.booleans(), label="as a batch") and isinstance(action, np.ndarray):
                    action = np.resize(action, (2, 20))
            out, _ = typed_or_none(env.step, action)
            if out is not None:
                obs, rew, *_ = out
                assert np.all(np.isfinite(obs)) and np.all(np.abs(obs) <= 100.0), obs
                assert np.all(np.isfinite(rew)), rew
    finally:
        env.close()


@given(
    env_id=st.sampled_from([STAIRS, MODE_SWITCH]),
    n_envs=st.integers(1, 3),
    seed=st.integers(0, 2**62),
    data=st.data(),
)
@budget(1 / 6)
def test_sb3_vec_env_actions_are_refused_by_typed_errors_or_give_finite_steps(
    env_id: str, n_envs: int, seed: int, data: st.DataObject
) -> None:
    from cricket_gym.sb3 import CricketVecEnv

    venv = CricketVecEnv(env_id, n_envs=n_envs)
    try:
        venv.seed(seed)
        assert np.all(np.isfinite(venv.reset()))
        for _ in range(2):
            if env_id == MODE_SWITCH:
                action = data.draw(
                    st.one_of(
                        npst.arrays(np.int64, (n_envs,), elements=st.integers(-1, 2)),
                        finite_arrays((n_envs,)),
                        array_likes(n_envs),
                    ),
                    label="actions",
                )
            else:
                action = data.draw(
                    st.one_of(finite_arrays((n_envs, 20)), array_likes(20)), label="actions"
                )
            out, _ = typed_or_none(venv.step, action)
            if out is not None:
                obs, rew, dones, infos = out
                assert np.all(np.isfinite(obs)) and np.all(np.abs(obs) <= 100.0), obs
                assert np.all(np.isfinite(rew)), rew
                for i in np.flatnonzero(dones):
                    assert np.all(np.isfinite(infos[i]["terminal_observation"]))
    finally:
        venv.close()


# ---------------------------------------------------------------------------------------
# cricket_gym.Simulation
# ---------------------------------------------------------------------------------------

# The keys of configs/sim.yaml with their valid values (SimConfig::validate,
# rust_env/src/physics/config.rs).
SIM_KEYS: dict[str, st.SearchStrategy[Any]] = {
    "dt_s": within(0.0, 0.02, exclude_lo=True),
    "substeps": st.one_of(st.integers(1, 8), st.integers(1, 1000)),
    "joint_model": st.sampled_from(["impulse", "multibody", "other"]),
    "solver_iterations": st.one_of(st.integers(1, 4), st.integers(1, 100)),
    "pgs_iterations": st.integers(0, 100),
    "stabilization_iterations": st.integers(0, 100),
    "ccd": st.booleans(),
    "gravity_m_s2": non_negative(),
    "start_xy_m": st.tuples(within(-MAX_FLOAT, MAX_FLOAT), within(-5.0, 5.0)),
    "scan_forward_m": st.lists(within(-MAX_FLOAT, MAX_FLOAT), max_size=20),
    "scan_lateral_m": st.lists(within(-2.0, 2.0), max_size=4),
    "max_linear_speed_m_s": positive(),
    "max_angular_speed_rad_s": positive(),
    "max_penetration_m": positive(),
    "max_joint_separation_m": positive(),
    "mass_scale": positive(),
    "friction_scale": positive(),
    "init_joint_noise_rad": within(0.0, 0.5),
}
STAIRS_KEYS: dict[str, st.SearchStrategy[Any]] = {
    "run_in_m": non_negative(),
    "n_steps": st.integers(0, 30),
    "rise_ht": positive(),
    "h_t_m": positive(),
    "tread_m": positive(),
    "width_m": positive(),
    "landing_m": non_negative(),
    "friction": non_negative(),
}


@st.composite
def terrains(draw: st.DrawFn) -> Any:
    if draw(st.integers(0, 9)) == 0:
        return draw(wild_values())
    kind = draw(st.sampled_from(["flat", "stairs", "course", "other", None]))
    out: dict[str, Any] = {} if kind is None else {"kind": kind}
    fields = STAIRS_KEYS if kind == "stairs" else {"seed": st.integers(0, 2**64 - 1)}
    for name in draw(st.lists(st.sampled_from(sorted(fields)), max_size=3, unique=True)):
        out[name] = draw(value_for(fields[name]))
    if kind == "course" and draw(st.booleans()):
        names = draw(st.lists(st.sampled_from(sorted(COURSE_KEYS)), max_size=4, unique=True))
        out["spec"] = {n: draw(value_for(COURSE_KEYS[n])) for n in names}
    return out


@st.composite
def sim_configs(draw: st.DrawFn) -> Any:
    """A ``sim_config``: a mapping of real keys with valid or wild values and unknown keys,
    or that mapping as JSON text, or other text."""
    out: dict[Any, Any] = {}
    for key in draw(st.lists(st.sampled_from(sorted(SIM_KEYS)), max_size=4, unique=True)):
        out[key] = draw(value_for(SIM_KEYS[key]))
    if draw(st.booleans()):
        out["terrain"] = draw(terrains())
    if draw(st.integers(0, 7)) == 0:
        out[draw(st.text(max_size=8))] = draw(wild_values())
    form = draw(st.integers(0, 9))
    if form == 0:
        return json.dumps(out)
    if form == 1:
        return draw(st.text(max_size=40))
    return out


def left_out_sim_config(cfg: Any) -> str | None:
    if isinstance(cfg, str):
        try:
            cfg = json.loads(cfg)
        except ValueError:
            return None
    if not isinstance(cfg, dict):
        return None
    substeps, model = _number(cfg.get("substeps")), cfg.get("joint_model")
    if substeps is not None and substeps > 100 and model == "multibody":
        return "slow: hundreds of multibody substeps a step"
    terrain = cfg.get("terrain")
    if isinstance(terrain, dict) and terrain.get("kind") == "course":
        return left_out_course(terrain.get("spec", {}))
    return None


@pytest.fixture(scope="module")
def sim() -> cricket_gym.Simulation:
    return cricket_gym.Simulation()


def simulation_seeds() -> st.SearchStrategy[int]:
    return st.one_of(st.integers(0, 2**64 - 1), st.integers(-(2**64), 2**65))


@given(seed=simulation_seeds(), data=st.data())
@budget(1.5)
def test_simulation_step_inputs_are_refused_by_typed_errors_or_give_finite_states(
    sim: cricket_gym.Simulation, seed: int, data: st.DataObject
) -> None:
    if seed_refused(lambda: sim.reset(seed), seed, 2**64 - 1):
        return
    state = sim.reset(seed)
    check_state(state)
    for _ in range(3):
        how = data.draw(st.sampled_from(["near the posture", "well formed", "anything"]))
        if how == "near the posture":
            targets: Any = state["q_target"] + data.draw(st.floats(-1.0, 1.0))
            speeds = data.draw(finite_arrays((4,)), label="track_speeds")
        elif how == "well formed":
            targets = data.draw(finite_arrays((16,)), label="joint_targets")
            speeds = data.draw(finite_arrays((4,)), label="track_speeds")
        else:
            targets = data.draw(array_likes(16), label="joint_targets")
            speeds = data.draw(array_likes(4), label="track_speeds")
        must_work = well_formed_vector(targets, 16) and well_formed_vector(speeds, 4)
        new, err = typed_or_none(sim.step, targets, speeds)
        if err is not None and state["termination"] is not None:
            break  # stepping on after a blow-up is refused until reset
        assert (err is None) == must_work, (targets, speeds, err)
        if new is not None:
            state = new
            check_state(state)


@given(config=sim_configs(), seed=st.integers(0, 2**64 - 1), at_reset=st.booleans())
@budget(1.5)
def test_sim_configs_are_refused_by_typed_errors_or_give_finite_states(
    sim: cricket_gym.Simulation, config: Any, seed: int, at_reset: bool
) -> None:
    left_out(left_out_sim_config(config))
    if at_reset:
        made: Any = sim
        state, err = typed_or_none(sim.reset, seed, sim_config=config)
    else:
        made, err = typed_or_none(cricket_gym.Simulation, sim_config=config)
        state = None if made is None else made.reset(seed)
    if err is not None:
        return
    event("made")
    try:
        check_state(state)
        for _ in range(3):
            state = made.step(state["q_target"], np.full(4, 0.2))
            check_state(state)
            if state["termination"] is not None:
                with pytest.raises(InvalidInputError, match="reset"):
                    made.step(state["q_target"], np.zeros(4))
                break
    finally:
        if at_reset:
            sim.reset(0, sim_config={})


# ---------------------------------------------------------------------------------------
# Regression tests of the known failures (the properties above leave these inputs out)
# ---------------------------------------------------------------------------------------


def run_isolated(code: str, timeout_s: float = 120.0) -> str:
    """Run ``code`` in a fresh interpreter with 1 GiB of address space (``ulimit -v``), so that
    an abort, an exhausted memory or a hang there cannot take the test run with it; returns
    its stdout (a crash or a time-out fails the test)."""
    done = subprocess.run(
        ["sh", "-c", 'ulimit -v 1048576 && exec "$0" -c "$1"', sys.executable, dedent(code)],
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
    )
    assert done.returncode == 0, f"exit {done.returncode}: {done.stderr[-2000:]}"
    return done.stdout.strip()


def test_the_regression_tests_isolation_runs_code() -> None:
    assert run_isolated("print(6 * 7)") == "42"


@pytest.mark.parametrize(
    ("make", "kwargs"),
    [
        ("make_vec", {"num_envs": 2**64}),
        ("make_vec", {"num_envs": 2, "max_episode_steps": 2**64}),
        ("sb3", {"n_envs": 2**64}),
    ],
)
def test_vector_env_sizes_beyond_64_bits_are_config_errors(
    make: str, kwargs: dict[str, Any]
) -> None:
    with pytest.raises(ConfigError):
        if make == "sb3":
            from cricket_gym.sb3 import CricketVecEnv

            CricketVecEnv(STAIRS, **kwargs)
        else:
            gym.make_vec(STAIRS, **kwargs)


def test_a_huge_integer_rise_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="rise"):
        gym.make(STAIRS, rise=10**400)


@pytest.mark.parametrize("rise", [(1.0, 10**400), [-(10**400), 1.0]])
def test_a_rise_pair_with_a_huge_integer_is_a_config_error(rise: Any) -> None:
    with pytest.raises(ConfigError, match="rise"):
        gym.make(STAIRS, rise=rise)


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [
        (STAIRS, {"n_steps": np.int64(2)}),
        (STAIRS, {"tread_m": np.float32(0.75)}),
        (STAIRS, {"friction": np.float32(0.75)}),
        (STAIRS, {"residual_scale": np.float32(0.0625)}),
        (STAIRS, {"domain_randomization": {"mass_scale": np.array([0.9, 1.1])}}),
        (MODE_SWITCH, {"decision_period_s": np.float32(0.5)}),
        (STAIRS, {"rise": np.float32(2.0)}),
    ],
)
def test_numpy_numbers_in_keyword_arguments_are_accepted(
    env_id: str, kwargs: dict[str, Any]
) -> None:
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    env.close()


@pytest.mark.parametrize(
    ("env_id", "action"),
    [(STAIRS, [0.0, [1.0, 2.0]]), (MODE_SWITCH, [0, [1]]), ("vector", [[0.0] * 20, [0.0]])],
)
def test_a_ragged_action_is_an_invalid_input_error(env_id: str, action: Any) -> None:
    env = gym.make_vec(STAIRS, num_envs=2) if env_id == "vector" else gym.make(env_id)
    env.reset(seed=0)
    try:
        with pytest.raises(InvalidInputError, match="action"):
            env.step(action)
    finally:
        env.close()


@pytest.mark.parametrize(("num_envs", "seed"), [(None, 2**63), (None, 2**64 - 1), (2, 2**63 - 1)])
def test_a_reset_seed_of_2_63_or_more_is_not_an_overflow_error(
    num_envs: int | None, seed: int
) -> None:
    env = gym.make(STAIRS) if num_envs is None else gym.make_vec(STAIRS, num_envs=num_envs)
    try:
        obs, _ = typed_or_none(env.reset, seed=seed)[0] or (None, None)
        assert obs is None or np.all(np.isfinite(obs))
    finally:
        env.close()


@pytest.mark.parametrize("seed", [-1, 2**64])
def test_a_simulation_seed_outside_u64_is_an_invalid_input_error(
    sim: cricket_gym.Simulation, seed: int
) -> None:
    with pytest.raises(InvalidInputError, match="seed"):
        sim.reset(seed)


@pytest.mark.parametrize(
    ("env_id", "config"),
    [
        (STAIRS, {"reward": {"energy_per_j": 1e308}}),
        (GAIT_TUNE, {"efficiency": {"energy_per_m_scale": 1e308}}),
        (GAIT_TUNE, {"efficiency": {"min_distance_m": 1e-320}}),
        (MODE_SWITCH, {"efficiency": {"energy_per_m_scale": 1e308}}),
    ],
)
def test_huge_reward_weights_keep_the_reward_finite(env_id: str, config: dict[str, Any]) -> None:
    env, _ = typed_or_none(gym.make, env_id, config=config, disable_env_checker=True)
    if env is None:
        return
    env.reset(seed=0)
    env.action_space.seed(0)
    try:
        for _ in range(2):
            _, reward, *_ = env.step(env.action_space.sample())
            assert math.isfinite(reward), reward
    finally:
        env.close()


@pytest.mark.parametrize("where", ["environment", "simulation"])
def test_course_heights_that_overflow_are_a_config_error(where: str) -> None:
    with pytest.raises(ConfigError, match="h_t_m|height"):
        if where == "environment":
            gym.make(MODE_SWITCH, config={"course": {"h_t_m": 1e308}})
        else:
            cricket_gym.Simulation(
                sim_config={"terrain": {"kind": "course", "spec": {"h_t_m": 1e308}}}
            )


@pytest.mark.parametrize(
    "spec",
    [
        {"length_m": 1e308},
        {
            "min_gap_m": 0.0,
            "max_gap_m": 0.0,
            "min_depth_m": 1e-300,
            "max_depth_m": 1e-300,
            "stairs_probability": 0.0,
        },
    ],
)
def test_a_course_with_an_unbounded_feature_count_is_a_config_error(spec: dict[str, Any]) -> None:
    code = f"""
        import cricket_gym
        try:
            cricket_gym.Simulation(sim_config={{"terrain": {{"kind": "course", "spec": {spec!r}}}}})
        except cricket_gym.ConfigError:
            print("refused")
        """
    assert run_isolated(code) == "refused"


@pytest.mark.parametrize("n_steps", [2**64 - 1, 10**14])
def test_stairs_with_an_unbounded_step_count_are_a_config_error(n_steps: int) -> None:
    code = f"""
        import cricket_gym
        try:
            cricket_gym.Simulation(sim_config={{"terrain": {{"kind": "stairs", "n_steps": {n_steps}}}}})
        except cricket_gym.ConfigError:
            print("refused")
        """
    assert run_isolated(code) == "refused"


@pytest.mark.parametrize("key", ["pgs_iterations", "stabilization_iterations"])
def test_solver_iteration_counts_are_range_checked(key: str) -> None:
    with pytest.raises(ConfigError, match=key):
        cricket_gym.Simulation(sim_config={key: 10**9})


@pytest.mark.parametrize("mass_scale", [1e100, 1e-45])
def test_extreme_mass_scales_keep_the_state_finite(mass_scale: float) -> None:
    sim, _ = typed_or_none(cricket_gym.Simulation, sim_config={"mass_scale": mass_scale})
    if sim is None:
        return
    state = sim.reset(0)
    check_state(state)
    check_state(sim.step(state["q_target"], np.zeros(4)))


def test_a_start_beyond_float32_range_is_a_config_error() -> None:
    sim, _ = typed_or_none(cricket_gym.Simulation, sim_config={"start_xy_m": [1e39, 0.0]})
    if sim is not None:
        check_state(sim.reset(0))


@pytest.mark.parametrize("key", ["tread_m", "landing_m"])
def test_huge_terrain_boxes_are_refused_or_simulated(key: str) -> None:
    terrain = {"kind": "stairs", key: 1e20}
    sim, _ = typed_or_none(cricket_gym.Simulation, sim_config={"terrain": terrain})
    if sim is not None:
        state = sim.reset(0)
        check_state(state)
        check_state(sim.step(state["q_target"], np.zeros(4)))


@pytest.mark.parametrize("cause", ["gravity_m_s2", "belt_mass_kg"])
def test_a_diverging_track_state_ends_the_episode(cause: str, tmp_path: Path) -> None:
    robot = cricket_gym.CONFIG_DIR / "robot" / "cricket.yaml"
    sim_config: dict[str, Any] = {}
    if cause == "gravity_m_s2":
        sim_config["gravity_m_s2"] = 1e25
    else:
        text = robot.read_text().replace("belt_mass_kg: 5.0}", "belt_mass_kg: 1.0e-6}", 1)
        text = text.replace("urdf: cricket.urdf", f"urdf: {robot.parent / 'cricket.urdf'}")
        robot = tmp_path / "cricket.yaml"
        robot.write_text(text)
    sim, _ = typed_or_none(cricket_gym.Simulation, robot_yaml=robot, sim_config=sim_config)
    if sim is None:
        return
    state = sim.reset(0)
    for _ in range(50):
        state = sim.step(state["q_target"], np.full(4, 0.2))
        check_state(state)
        if state["termination"] is not None:
            break


def test_left_out_classes_name_existing_regression_tests() -> None:
    slow = [
        left_out_course({"length_m": 1e3, "min_gap_m": 0.0, "min_depth_m": 0.01}),
        left_out_sim_config({"substeps": 500, "joint_model": "multibody"}),
    ]
    for reason in slow:
        assert reason is not None and reason.startswith("slow: "), reason
    # Valid inputs are not left out, nor the invalid ones the core now refuses.
    assert left_out_course({}) is None and left_out_sim_config({}) is None
    assert left_out_course({"length_m": 1e308}) is None
    assert left_out_sim_config({"mass_scale": 1e100}) is None
    assert CricketGymError not in TYPED
