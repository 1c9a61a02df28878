"""``cricket-gym soak``: a long run of random actions over every environment, to find crashes,
non-finite numbers and memory growth that short tests miss.

Four environments run side by side in one process, each made with random settings drawn from
``--seed``:

- ``CricketStairs-v0``: residual actions, ``rise`` drawn at every reset from the whole range a
  stairs task accepts (0.2-4.5 h_t), ``tread_m``, ``n_steps`` and ``friction`` drawn at make;
- ``CricketGaitTune-v0``: the same settings;
- ``CricketModeSwitch-v0``: its own random courses, ``friction`` drawn at make;
- a native vector environment (``gymnasium.make_vec``) of ``--vector-envs`` (4)
  ``CricketStairs-v0`` members, residual or absolute actions (drawn at make).

Domain randomisation is on everywhere. Actions are the action space's seeded ``sample()``.
Each environment is closed and made again with new settings after every
:data:`REMAKE_EPISODES` episodes, so making and closing are soaked too.

**How ``--steps N`` is split.** An environment's step costs very different amounts: a
``CricketStairs-v0`` step is one 20 ms control period, a ``CricketModeSwitch-v0`` step is a
1 s decision (50 control periods) and a ``CricketGaitTune-v0`` step is a whole movement loop
(about 450 periods with random parameters). ``N`` therefore counts **control periods of
simulated time** (20 ms each), summed over all simulations, and each of the four
environments gets an equal share, ``N / 4``: the same simulated time each (the vector
environment's share is shared by its members). A step's periods are measured from the
change of ``info["time_s"]``, rounded, and at least 1 (a step that simulated nothing still
counts once, so every run ends); the settling at a reset is not counted. The next step
always goes to the environment furthest behind in its share, so that the environments
advance together and the memory taken "in the middle" is the middle of every one of them.
The default ``N`` = 10^6 is 20 000 s of simulated time: 250 000 stairs steps, 62 500 vector
steps, about 5 000 mode-switch decisions and 500 movement loops, about 6 minutes of CPU
time (16 minutes of wall time on the 2-core machine of ``docs/performance.md`` while other
jobs were using it; its "Soak" section has the figures).

**What is checked.** Observations and rewards (and a vector environment's ``final_obs``)
must be finite; no exception may escape an environment's ``make``, ``reset`` or ``step`` (it
is caught and recorded with the environment and step, the environment is reset or made again,
and the run goes on); the resident memory (VmRSS of ``/proc/self/status``) may not grow by more
than :data:`MAX_RSS_GROWTH` from its value after the warm-up (the first
:data:`WARMUP_FRACTION` of every share) to the middle or the end. The report counts
steps, episodes by ``info["termination"]`` (and truncations), non-finite values and
exceptions; ``--json`` prints it as one JSON object on stdout. The command exits with 1
when a check fails, 130 when interrupted, 0 otherwise; the progress bar goes to stderr.

``python -m cricket_gym.soak [arguments]`` runs the same command.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import re
import resource
import sys
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

CONTROL_PERIOD_S = 0.02
"""One control period of simulated time (50 Hz control): the unit of ``--steps``."""

DEFAULT_STEPS = 1_000_000
"""Control periods of the default run (20 000 s of simulated time)."""

DEFAULT_VECTOR_ENVS = 4
"""Members of the vector environment."""

WARMUP_FRACTION = 0.05
"""The part of every share run before the first memory reading."""

MAX_RSS_GROWTH = 0.10
"""The largest growth of the resident memory allowed after the warm-up (10 %)."""

REMAKE_EPISODES = 20
"""An environment is closed and made again with new settings after this many episodes."""

MAX_EXCEPTIONS_PER_ENV = 20
"""An environment that raised this many exceptions is not stepped any more."""

RISE_RANGE_HT = (0.2, 4.5)
"""The rises a stairs or gait-tuning episode accepts (h_t); drawn at every reset."""

STAIRS = "cricket_gym/CricketStairs-v0"
GAIT_TUNE = "cricket_gym/CricketGaitTune-v0"
MODE_SWITCH = "cricket_gym/CricketModeSwitch-v0"

_KEPT_RECORDS = 50  # exception and non-finite records kept in full (all are counted)
_MESSAGE_CHARS = 500
_REASON_CHARS = 200


# --------------------------------------------------------------------------------------
# What is run


MakeFn = Callable[[np.random.Generator], tuple[Any, dict[str, Any]]]
"""Builds an environment from settings drawn from the generator; returns it and them."""


@dataclass(frozen=True)
class EnvSpec:
    """One environment of the soak: its name, how it is made, whether it is a vector
    environment, and its weight in the split of ``--steps``."""

    name: str
    make: MakeFn
    vector: bool = False
    weight: float = 1.0


def _draw(rng: np.random.Generator, low: float, high: float) -> float:
    return round(float(rng.uniform(low, high)), 3)


def _stairs_settings(rng: np.random.Generator) -> dict[str, Any]:
    return {
        "rise": RISE_RANGE_HT,
        "tread_m": _draw(rng, 0.6, 1.2),
        "n_steps": int(rng.integers(1, 4)),
        "friction": _draw(rng, 0.6, 1.0),
        "domain_randomization": True,
    }


def _make_stairs(rng: np.random.Generator) -> tuple[Any, dict[str, Any]]:
    import gymnasium as gym

    settings = _stairs_settings(rng)
    return gym.make(STAIRS, **settings), settings


def _make_gait_tune(rng: np.random.Generator) -> tuple[Any, dict[str, Any]]:
    import gymnasium as gym

    settings = _stairs_settings(rng)
    return gym.make(GAIT_TUNE, **settings), settings


def _make_mode_switch(rng: np.random.Generator) -> tuple[Any, dict[str, Any]]:
    import gymnasium as gym

    settings: dict[str, Any] = {"friction": _draw(rng, 0.6, 1.0), "domain_randomization": True}
    return gym.make(MODE_SWITCH, **settings), settings


def _vector_maker(num_envs: int) -> MakeFn:
    def make(rng: np.random.Generator) -> tuple[Any, dict[str, Any]]:
        import gymnasium as gym

        settings = _stairs_settings(rng)
        settings["residual"] = bool(rng.integers(0, 2))
        return gym.make_vec(STAIRS, num_envs=num_envs, **settings), settings

    return make


def default_specs(vector_envs: int = DEFAULT_VECTOR_ENVS) -> list[EnvSpec]:
    """The four environments of ``cricket-gym soak``, equal weights."""
    import cricket_gym  # noqa: F401  (registers the ids)

    return [
        EnvSpec(STAIRS, _make_stairs),
        EnvSpec(GAIT_TUNE, _make_gait_tune),
        EnvSpec(MODE_SWITCH, _make_mode_switch),
        EnvSpec(f"make_vec({STAIRS}, num_envs={vector_envs})", _vector_maker(vector_envs), True),
    ]


# --------------------------------------------------------------------------------------
# What is recorded


@dataclass
class ExceptionRecord:
    """An exception raised by an environment."""

    env: str
    step: int  # the environment's step count when it was raised (0: before the first step)
    during: str  # "make", "reset", "step" or "close"
    type: str
    message: str


@dataclass
class NonFiniteRecord:
    """A non-finite observation or reward."""

    env: str
    step: int
    what: str  # "observation", "final observation" or "reward"


@dataclass
class EnvStats:
    """What one environment did during the soak."""

    name: str
    budget_periods: int
    steps: int = 0  # step() calls
    member_steps: int = 0  # environment steps: steps x members for a vector environment
    periods: int = 0  # control periods counted against the budget
    simulated_s: float = 0.0
    episodes: Counter[str] = field(default_factory=Counter)
    reasons: Counter[str] = field(default_factory=Counter)
    nonfinite_obs: int = 0
    nonfinite_rewards: int = 0
    exceptions: int = 0
    makes: int = 0
    wall_s: float = 0.0
    stopped: str | None = None  # why the environment stopped before its budget

    @property
    def fraction(self) -> float:
        """How much of its budget is done (1 when it stopped early)."""
        if self.stopped is not None:
            return 1.0
        return self.periods / self.budget_periods

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["episodes"] = dict(sorted(self.episodes.items()))
        d["reasons"] = dict(sorted(self.reasons.items()))
        d["episodes_total"] = sum(self.episodes.values())
        d["simulated_s"] = round(self.simulated_s, 3)
        d["wall_s"] = round(self.wall_s, 3)
        return d


@dataclass
class SoakSummary:
    """The outcome of a soak."""

    steps: int
    seed: int
    envs: list[EnvStats]
    rss_mb: dict[str, float]
    peak_rss_mb: float | None
    wall_s: float
    exceptions: list[ExceptionRecord]
    nonfinite: list[NonFiniteRecord]
    interrupted: bool = False
    max_rss_growth: float = MAX_RSS_GROWTH

    @property
    def nonfinite_obs(self) -> int:
        return sum(e.nonfinite_obs for e in self.envs)

    @property
    def nonfinite_rewards(self) -> int:
        return sum(e.nonfinite_rewards for e in self.envs)

    @property
    def exception_count(self) -> int:
        return sum(e.exceptions for e in self.envs)

    def failures(self) -> list[str]:
        """Why the soak failed; empty when it passed."""
        return check(
            self.rss_mb,
            self.nonfinite_obs,
            self.nonfinite_rewards,
            self.exception_count,
            self.max_rss_growth,
        )

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (what ``--json`` prints)."""
        failures = self.failures()
        return {
            "ok": not failures and not self.interrupted,
            "failures": failures,
            "interrupted": self.interrupted,
            "steps": self.steps,
            "unit": f"control periods of {CONTROL_PERIOD_S} s simulated",
            "seed": self.seed,
            "wall_s": round(self.wall_s, 3),
            "rss_mb": {k: round(v, 1) for k, v in self.rss_mb.items()},
            "peak_rss_mb": None if self.peak_rss_mb is None else round(self.peak_rss_mb, 1),
            "max_rss_growth": self.max_rss_growth,
            "nonfinite_obs": self.nonfinite_obs,
            "nonfinite_rewards": self.nonfinite_rewards,
            "exception_count": self.exception_count,
            "envs": [e.to_json() for e in self.envs],
            "exceptions": [asdict(x) for x in self.exceptions],
            "nonfinite": [asdict(x) for x in self.nonfinite],
        }


def check(
    rss_mb: Mapping[str, float],
    nonfinite_obs: int,
    nonfinite_rewards: int,
    exceptions: int,
    max_rss_growth: float = MAX_RSS_GROWTH,
) -> list[str]:
    """The soak's verdict: one message per failed check, empty when all passed.

    ``rss_mb`` holds the resident memory after the warm-up (``"start"``) and later readings
    (``"middle"``, ``"end"``); a later reading more than ``max_rss_growth`` (a fraction) above
    the start fails, as does any non-finite observation or reward or any exception."""
    out = []
    start = rss_mb.get("start")
    if start is not None and start > 0:
        for when, value in rss_mb.items():
            if when == "start":
                continue
            growth = value / start - 1.0
            if value > start * (1.0 + max_rss_growth):
                out.append(
                    f"memory grew by {growth:.1%} after the warm-up (RSS {start:.1f} MB at the "
                    f"start, {value:.1f} MB at the {when}; at most {max_rss_growth:.0%} allowed)"
                )
    if nonfinite_obs:
        out.append(f"{nonfinite_obs} observation(s) with NaN or infinity")
    if nonfinite_rewards:
        out.append(f"{nonfinite_rewards} NaN or infinite reward(s)")
    if exceptions:
        out.append(f"{exceptions} exception(s) escaped an environment")
    return out


def _proc_status_mb(key: str) -> float | None:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(key + ":"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return None


def rss_mb() -> float:
    """This process's resident memory (MB): VmRSS of ``/proc/self/status``, or the peak from
    ``resource`` where there is no ``/proc``."""
    rss = _proc_status_mb("VmRSS")
    return rss if rss is not None else _peak_rss_mb()


def _peak_rss_mb() -> float:
    """The peak resident memory (MB): VmHWM, or ``resource``'s ``ru_maxrss``."""
    peak = _proc_status_mb("VmHWM")
    if peak is not None:
        return peak
    maxrss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # kB on Linux
    return maxrss / (1024.0 * 1024.0) if sys.platform == "darwin" else maxrss / 1024.0


_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def reason_key(termination: Any, detail: Any = None) -> str:
    """``info["termination"]``, followed by ``detail`` (``info["gait_failure"]``, the gait's
    reason) when there is one, with numbers masked (``#``), so that the same reason with
    other positions or margins counts as one."""
    text = str(termination) if termination is not None else "none"
    if detail is not None and str(detail) and str(detail) != text:
        text = f"{text}: {detail}"
    return _NUMBER.sub("#", text)[:_REASON_CHARS]


def reason_class(termination: Any) -> str:
    """The kind of ending: ``info["termination"]`` up to its first colon ("success",
    "tipped", "body_contact", "gait_failure", "gait", a blow-up's kind ...)."""
    text = str(termination) if termination is not None else "none"
    return text.split(":", 1)[0].strip() or "none"


# --------------------------------------------------------------------------------------
# Running one environment


class _Runner:
    """Steps one environment (single or vector) with random actions and records it."""

    def __init__(
        self,
        spec: EnvSpec,
        budget: int,
        rng: np.random.Generator,
        exceptions: list[ExceptionRecord],
        nonfinite: list[NonFiniteRecord],
    ) -> None:
        self.spec = spec
        self.stats = EnvStats(spec.name, budget)
        self._rng = rng
        self._exceptions = exceptions
        self._nonfinite = nonfinite
        self._env: Any = None
        self._since_make = 0  # episodes since the environment was made
        self._prev_t: Any = None  # time_s after the last step (array for a vector env)

    # -- recording ---------------------------------------------------------------------
    def _exception(self, during: str, e: BaseException) -> None:
        self.stats.exceptions += 1
        if len(self._exceptions) < _KEPT_RECORDS:
            self._exceptions.append(
                ExceptionRecord(
                    self.spec.name,
                    self.stats.steps,
                    during,
                    type(e).__name__,
                    str(e)[:_MESSAGE_CHARS],
                )
            )
        if self.stats.exceptions >= MAX_EXCEPTIONS_PER_ENV:
            self.stats.stopped = f"{self.stats.exceptions} exceptions"

    def _bad(self, what: str) -> None:
        if what == "reward":
            self.stats.nonfinite_rewards += 1
        else:
            self.stats.nonfinite_obs += 1
        if len(self._nonfinite) < _KEPT_RECORDS:
            self._nonfinite.append(NonFiniteRecord(self.spec.name, self.stats.steps, what))

    def _episode(self, terminated: bool, termination: Any, detail: Any = None) -> None:
        if terminated:
            self.stats.episodes[reason_class(termination)] += 1
            self.stats.reasons[reason_key(termination, detail)] += 1
        else:
            self.stats.episodes["truncated"] += 1
            self.stats.reasons["truncated"] += 1
        self._since_make += 1

    # -- the environment's life ----------------------------------------------------------
    def start(self) -> bool:
        """(Re)make the environment and reset it; False when that failed."""
        self._close()
        try:
            self._env, _ = self.spec.make(self._rng)
        except Exception as e:  # noqa: BLE001 (whatever an environment raises is recorded)
            self._exception("make", e)
            self.stats.stopped = f"make failed: {type(e).__name__}"
            return False
        self.stats.makes += 1
        self._since_make = 0
        self._env.action_space.seed(int(self._rng.integers(0, 2**31 - 1)))
        return self._reset(int(self._rng.integers(0, 2**31 - 1)))

    def _reset(self, seed: int | None = None) -> bool:
        try:
            obs, info = self._env.reset(seed=seed)
        except Exception as e:  # noqa: BLE001 (whatever an environment raises is recorded)
            self._exception("reset", e)
            return False
        self._check_obs(obs, "observation")
        self._prev_t = self._time(info)
        return True

    def _close(self) -> None:
        if self._env is None:
            return
        env, self._env = self._env, None
        try:
            env.close()
        except Exception as e:  # noqa: BLE001 (whatever an environment raises is recorded)
            self._exception("close", e)

    def close(self) -> None:
        """Close the environment."""
        self._close()

    def _recover(self) -> None:
        """After an exception: reset, or make the environment again if that fails too."""
        if self.stats.stopped is not None:
            self._close()
            return
        if not self._reset() and self.stats.stopped is None:
            self.start()

    # -- stepping ------------------------------------------------------------------------
    def _time(self, info: Mapping[str, Any]) -> Any:
        t = info.get("time_s")
        if t is None:
            return None
        return np.array(t, dtype=np.float64) if self.spec.vector else float(t)

    def _check_obs(self, obs: Any, what: str) -> None:
        a = np.asarray(obs, dtype=np.float64)
        if self.spec.vector and a.ndim >= 2:
            for _ in range(int(np.count_nonzero(~np.isfinite(a).reshape(len(a), -1).all(1)))):
                self._bad(what)
        elif not np.isfinite(a).all():
            self._bad(what)

    def advance(self) -> int:
        """One step with a random action; the control periods it counts (at least 1)."""
        self.stats.steps += 1
        try:
            action = self._env.action_space.sample()
            out = self._env.step(action)
        except Exception as e:  # noqa: BLE001 (whatever an environment raises is recorded)
            self._exception("step", e)
            self._recover()
            return self._count(1, 0.0)
        if self.spec.vector:
            return self._after_vector_step(*out)
        return self._after_step(*out)

    def _count(self, periods: int, simulated_s: float) -> int:
        self.stats.periods += periods
        self.stats.simulated_s += simulated_s
        return periods

    def _after_step(
        self, obs: Any, reward: Any, terminated: Any, truncated: Any, info: dict[str, Any]
    ) -> int:
        self.stats.member_steps += 1
        self._check_obs(obs, "observation")
        if not math.isfinite(float(reward)):
            self._bad("reward")
        t = self._time(info)
        dt = t - self._prev_t if t is not None and self._prev_t is not None else 0.0
        dt = dt if math.isfinite(dt) else 0.0
        self._prev_t = t
        periods = max(1, round(dt / CONTROL_PERIOD_S))
        if terminated or truncated:
            self._episode(bool(terminated), info.get("termination"), info.get("gait_failure"))
            if self._since_make >= REMAKE_EPISODES:
                self.start()
            elif not self._reset():
                self._recover()
        return self._count(periods, max(dt, 0.0))

    def _after_vector_step(
        self, obs: Any, rewards: Any, terminated: Any, truncated: Any, info: dict[str, Any]
    ) -> int:
        n = len(rewards)
        self.stats.member_steps += n
        self._check_obs(obs, "observation")
        for _ in range(int(np.count_nonzero(~np.isfinite(np.asarray(rewards, np.float64))))):
            self._bad("reward")
        ended = np.asarray(terminated, bool) | np.asarray(truncated, bool)
        t = self._time(info)
        if t is None or self._prev_t is None:
            dt = np.zeros(n)
        else:
            end_t = t.copy()
            final_info = info.get("final_info", {})
            if ended.any() and "time_s" in final_info:
                end_t[ended] = np.asarray(final_info["time_s"], np.float64)[ended]
            dt = np.nan_to_num(end_t - self._prev_t, nan=0.0, posinf=0.0, neginf=0.0)
            t = t.copy()
            t[ended] = 0.0  # the automatic reset starts a new episode at time 0
        self._prev_t = t
        if ended.any():
            final_obs = info.get("final_obs")
            final_info = info.get("final_info", {})
            term = _masked(final_info, "termination", n)
            detail = _masked(final_info, "gait_failure", n)
            for i in np.flatnonzero(ended):
                if final_obs is not None and final_obs[i] is not None:
                    self._check_obs(final_obs[i], "final observation")
                self._episode(bool(terminated[i]), term[i], detail[i])
        periods = int(sum(max(1, round(d / CONTROL_PERIOD_S)) for d in dt))
        if self._since_make >= REMAKE_EPISODES:
            self.start()
        return self._count(periods, float(np.clip(dt, 0.0, None).sum()))


def _masked(info: Mapping[str, Any], key: str, n: int) -> list[Any]:
    """A vector environment's ``info[key]`` for each of its ``n`` members, None where the
    member has no such key."""
    values = info.get(key)
    if values is None:
        return [None] * n
    mask = info.get("_" + key, np.ones(n, bool))
    return [v if m else None for v, m in zip(values, mask, strict=True)]


# --------------------------------------------------------------------------------------
# The soak


def run_soak(
    steps: int = DEFAULT_STEPS,
    seed: int = 0,
    specs: Sequence[EnvSpec] | None = None,
    progress: bool = True,
    max_rss_growth: float = MAX_RSS_GROWTH,
) -> SoakSummary:
    """Run the soak: ``steps`` control periods split over ``specs`` (default
    :func:`default_specs`) by weight; see the module's docstring."""
    if steps < 1:
        raise ValueError(f"steps: must be >= 1, got {steps}")
    specs = list(default_specs() if specs is None else specs)
    total_w = sum(s.weight for s in specs)
    seeds = np.random.SeedSequence(seed).spawn(len(specs))
    exceptions: list[ExceptionRecord] = []
    nonfinite: list[NonFiniteRecord] = []
    runners = [
        _Runner(
            s,
            max(1, math.ceil(steps * s.weight / total_w)),
            np.random.default_rng(ss),
            exceptions,
            nonfinite,
        )
        for s, ss in zip(specs, seeds, strict=True)
    ]
    bar = _progress_bar(sum(r.stats.budget_periods for r in runners), progress)
    readings: dict[str, float] = {}
    interrupted = False
    t0 = time.perf_counter()
    try:
        for r in runners:
            t = time.perf_counter()
            r.start()
            r.stats.wall_s += time.perf_counter() - t
        n = 0
        while True:
            r = min(runners, key=lambda x: x.stats.fraction)
            lowest = r.stats.fraction
            if "start" not in readings and lowest >= WARMUP_FRACTION:
                readings["start"] = _reading()
            if "middle" not in readings and lowest >= 0.5:
                readings["middle"] = _reading()
            if lowest >= 1.0:
                break
            t = time.perf_counter()
            before = r.stats.periods
            r.advance()
            r.stats.wall_s += time.perf_counter() - t
            if bar is not None:
                # the bar's total is the sum of the budgets: the last step of a share counts
                # only up to its budget
                budget = r.stats.budget_periods
                bar.update(min(r.stats.periods, budget) - min(before, budget))
                n += 1
                if n % 256 == 0:
                    bar.set_postfix_str(
                        " ".join(f"{x.stats.steps}" for x in runners) + " steps", refresh=False
                    )
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if bar is not None:
            bar.close()
        readings.setdefault("start", readings.get("middle") or _reading())
        readings["end"] = _reading()  # with the environments still open
        for r in runners:
            r.close()
    return SoakSummary(
        steps=steps,
        seed=seed,
        envs=[r.stats for r in runners],
        rss_mb=readings,
        peak_rss_mb=max(_peak_rss_mb(), *readings.values()),
        wall_s=time.perf_counter() - t0,
        exceptions=exceptions,
        nonfinite=nonfinite,
        interrupted=interrupted,
        max_rss_growth=max_rss_growth,
    )


def _reading() -> float:
    gc.collect()
    return rss_mb()


def _progress_bar(total: int, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(
        total=total,
        unit="period",
        unit_scale=True,
        file=sys.stderr,
        mininterval=1.0,
        desc="soak",
        dynamic_ncols=True,
    )


# --------------------------------------------------------------------------------------
# The report


def report_text(summary: SoakSummary) -> str:
    """The human-readable report printed at the end."""
    lines = [
        f"soak: {summary.steps} control periods ({summary.steps * CONTROL_PERIOD_S:g} s "
        f"simulated), seed {summary.seed}, {summary.wall_s:.0f} s wall"
        + (" (interrupted)" if summary.interrupted else ""),
        "",
        (
            "| environment | steps | env steps | control periods | simulated s | episodes | "
            "makes | wall s |"
        ),
        "|---|---|---|---|---|---|---|---|",
    ]
    for e in summary.envs:
        lines.append(
            f"| {e.name} | {e.steps} | {e.member_steps} | {e.periods} | {e.simulated_s:.1f} | "
            f"{sum(e.episodes.values())} | {e.makes} | {e.wall_s:.0f} |"
            + (f" stopped: {e.stopped}" if e.stopped else "")
        )
    lines.append("")
    lines.append("episodes by termination:")
    for e in summary.envs:
        ends = ", ".join(f"{k} {v}" for k, v in e.episodes.most_common()) or "none"
        lines.append(f"  {e.name}: {ends}")
    lines.append("termination reasons (numbers masked as #):")
    for e in summary.envs:
        for k, v in e.reasons.most_common():
            lines.append(f"  {e.name}: {v} x {k}")
    lines.append("")
    lines.append(
        f"non-finite: {summary.nonfinite_obs} observation(s), {summary.nonfinite_rewards} reward(s)"
    )
    for x in summary.nonfinite:
        lines.append(f"  {x.env} step {x.step}: {x.what}")
    lines.append(f"exceptions: {summary.exception_count}")
    for ex in summary.exceptions:
        lines.append(f"  {ex.env} step {ex.step} ({ex.during}): {ex.type}: {ex.message}")
    rss = ", ".join(f"{k} {v:.1f} MB" for k, v in summary.rss_mb.items())
    peak = f"; peak {summary.peak_rss_mb:.1f} MB" if summary.peak_rss_mb is not None else ""
    lines.append(f"RSS after warm-up: {rss}{peak}")
    failures = summary.failures()
    lines.append("")
    if failures:
        lines.extend(f"FAILED: {f}" for f in failures)
    elif summary.interrupted:
        lines.append("interrupted: no verdict")
    else:
        lines.append("passed")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------
# The command


def _positive_int(text: str) -> int:
    try:
        n = int(text.replace("_", ""))
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text}")
    return n


_DESCRIPTION = (
    "Random actions (seeded) in CricketStairs-v0, CricketGaitTune-v0, CricketModeSwitch-v0 "
    "and a native vector environment of CricketStairs-v0, with random settings (rise drawn at "
    "every reset over 0.2-4.5 h_t, tread, steps, friction, residual or absolute actions) and "
    "domain randomisation. --steps counts control periods of 20 ms of simulated time, summed "
    "over all simulations, split equally over the four environments: a CricketStairs-v0 step "
    "is 1 period, a CricketModeSwitch-v0 step 50 and a CricketGaitTune-v0 step (a movement "
    "loop) a few hundred, measured from info['time_s']. Reports steps, episodes by "
    "termination, non-finite observations and rewards, exceptions and the resident memory "
    "after the warm-up, in the middle and at the end; fails (exit 1) on any non-finite value, "
    "any exception from an environment, or memory growth above 10 %. The default 10^6 periods "
    "take about 6 minutes of CPU time (16 minutes of wall time on a busy 2-core machine)."
)


def _add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--steps",
        type=_positive_int,
        default=DEFAULT_STEPS,
        metavar="N",
        help="control periods (20 ms of simulated time) over all environments, a quarter "
        f"each (default {DEFAULT_STEPS})",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of everything random (default 0)")
    p.add_argument(
        "--vector-envs",
        type=_positive_int,
        default=DEFAULT_VECTOR_ENVS,
        metavar="K",
        help=f"members of the vector environment (default {DEFAULT_VECTOR_ENVS})",
    )
    p.add_argument(
        "--json", action="store_true", help="print the summary as one JSON object on stdout"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def add_subcommand(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``soak`` in the ``cricket-gym`` command's subparsers."""
    p = sub.add_parser(
        "soak",
        help="random actions over every environment for a long time; fail on NaN, exceptions "
        "or memory growth",
        description=_DESCRIPTION,
    )
    _add_arguments(p)
    p.set_defaults(func=_soak)


def _soak(args: argparse.Namespace) -> int:
    summary = run_soak(
        steps=args.steps,
        seed=args.seed,
        specs=default_specs(args.vector_envs),
        progress=not args.no_progress,
    )
    failures = summary.failures()
    if args.json:
        print(json.dumps(summary.to_json(), allow_nan=False))
        for f in failures:
            print(f"cricket-gym soak: FAILED: {f}", file=sys.stderr)
    else:
        print(report_text(summary))
        if failures:
            print(f"cricket-gym soak: FAILED ({len(failures)} check(s))", file=sys.stderr)
    if summary.interrupted:
        return 130
    return 1 if failures else 0


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``python -m cricket_gym.soak``."""
    p = argparse.ArgumentParser(prog="cricket-gym soak", description=_DESCRIPTION)
    _add_arguments(p)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m cricket_gym.soak [arguments]``: the same as ``cricket-gym soak``."""
    return _soak(build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
