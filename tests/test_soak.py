"""``cricket-gym soak``: a tiny soak of every environment, and its checks failing when they
should (fabricated numbers, and fake environments that return NaN, raise or leak memory)."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
import pytest
from gymnasium import spaces

from cricket_gym.soak import (
    DEFAULT_STEPS,
    GAIT_TUNE,
    MODE_SWITCH,
    STAIRS,
    EnvSpec,
    add_subcommand,
    check,
    main,
    reason_class,
    reason_key,
    rss_mb,
    run_soak,
)

ROOT = Path(__file__).resolve().parent.parent
TINY = 300  # control periods: 75 for each of the four environments


@pytest.fixture(scope="module")
def tiny_json() -> dict[str, Any]:
    """``python -m cricket_gym.soak --steps 300 --json`` in its own interpreter."""
    done = subprocess.run(
        [sys.executable, "-m", "cricket_gym.soak", "--steps", str(TINY), "--json"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    lines = done.stdout.strip().splitlines()
    assert len(lines) == 1, "--json prints one line on stdout (progress goes to stderr)"
    out: dict[str, Any] = json.loads(lines[0])
    return out


def test_tiny_soak_json_reports_every_env(tiny_json: dict[str, Any]) -> None:
    s = tiny_json
    assert s["ok"] is True and s["failures"] == []
    assert s["steps"] == TINY
    names = [e["name"] for e in s["envs"]]
    assert names[:3] == [STAIRS, GAIT_TUNE, MODE_SWITCH]
    assert names[3].startswith("make_vec(") and STAIRS in names[3]
    for e in s["envs"]:
        assert e["steps"] >= 1, e["name"]
        assert e["periods"] >= e["budget_periods"] == TINY // 4, e["name"]
        assert e["makes"] == 1 and e["stopped"] is None
        assert sum(e["episodes"].values()) == e["episodes_total"]
    assert s["nonfinite_obs"] == s["nonfinite_rewards"] == s["exception_count"] == 0
    assert s["exceptions"] == [] and s["nonfinite"] == []
    assert set(s["rss_mb"]) == {"start", "middle", "end"}
    assert all(v > 0 for v in s["rss_mb"].values())


def test_tiny_soak_splits_by_control_periods(tiny_json: dict[str, Any]) -> None:
    """A stairs step is 1 control period, a mode-switch step 50, a gait-tuning step a whole
    movement loop; a vector step is one period per member."""
    envs = {e["name"]: e for e in tiny_json["envs"]}
    stairs, gait, mode = envs[STAIRS], envs[GAIT_TUNE], envs[MODE_SWITCH]
    vec = tiny_json["envs"][3]
    assert stairs["steps"] == stairs["periods"] == TINY // 4
    assert mode["periods"] == 50 * mode["steps"]
    assert gait["periods"] > 20 * gait["steps"]
    assert vec["member_steps"] == 4 * vec["steps"] == vec["periods"]


def test_text_report_and_exit_code(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--steps", "120", "--seed", "3", "--no-progress", "--vector-envs", "2"]) == 0
    out = capsys.readouterr().out
    for name in (STAIRS, GAIT_TUNE, MODE_SWITCH, "num_envs=2"):
        assert name in out
    assert "episodes by termination" in out and "RSS after warm-up: start" in out
    assert out.rstrip().endswith("passed")


def test_add_subcommand_registers_soak() -> None:
    parser = argparse.ArgumentParser(prog="cricket-gym")
    add_subcommand(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["soak", "--steps", "5", "--json"])
    assert args.steps == 5 and args.json and args.seed == 0 and callable(args.func)
    assert parser.parse_args(["soak"]).steps == DEFAULT_STEPS
    with pytest.raises(SystemExit):
        parser.parse_args(["soak", "--steps", "0"])


# --------------------------------------------------------------------------------------
# The checks, with fabricated numbers


def test_check_passes_clean_numbers() -> None:
    assert check({"start": 100.0, "middle": 104.0, "end": 110.0}, 0, 0, 0) == []
    assert check({"start": 100.0, "middle": 90.0, "end": 95.0}, 0, 0, 0) == []


@pytest.mark.parametrize(
    "rss",
    [
        {"start": 100.0, "middle": 105.0, "end": 110.5},
        {"start": 100.0, "middle": 130.0, "end": 101.0},
        {"start": 50.0, "middle": 80.0, "end": 120.0},
    ],
)
def test_check_fails_on_memory_growth(rss: dict[str, float]) -> None:
    failures = check(rss, 0, 0, 0)
    assert failures and all("memory grew" in f for f in failures)
    assert check(rss, 0, 0, 0, max_rss_growth=2.0) == []


def test_check_fails_on_nonfinite_and_exceptions() -> None:
    rss = {"start": 100.0, "middle": 100.0, "end": 100.0}
    assert check(rss, 1, 0, 0) == ["1 observation(s) with NaN or infinity"]
    assert check(rss, 0, 2, 0) == ["2 NaN or infinite reward(s)"]
    assert check(rss, 0, 0, 3) == ["3 exception(s) escaped an environment"]
    assert len(check({"start": 10.0, "end": 20.0}, 1, 1, 1)) == 4


def test_reason_keys() -> None:
    msg = "gait: phase 3: leg rl: tip at [-0.435, 0.227] is 0.5624 m away (reach 5.6e-1 m)"
    assert reason_key(msg) == "gait: phase #: leg rl: tip at [#, #] is # m away (reach # m)"
    assert reason_class(msg) == "gait"
    assert reason_class("body_contact") == "body_contact" and reason_class(None) == "none"


# --------------------------------------------------------------------------------------
# Fake environments through the real soak loop


class _FakeEnv(gym.Env[npt.NDArray[np.float32], npt.NDArray[np.float32]]):
    """Episodes of 7 steps of zeros; at the given steps (counted over the environment's life)
    the observation is NaN, the reward infinite, step() raises, or 30 % of the process's
    memory is allocated and kept."""

    def __init__(
        self,
        nan_obs_at: int = -1,
        inf_reward_at: int = -1,
        raise_at: int = -1,
        leak_at: int = -1,
    ) -> None:
        self.observation_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.nan_obs_at, self.inf_reward_at = nan_obs_at, inf_reward_at
        self.raise_at, self.leak_at = raise_at, leak_at
        self.n = 0
        self.t = 0
        self.kept: list[npt.NDArray[np.uint8]] = []

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(3, np.float32), {}

    def step(
        self, action: npt.NDArray[np.float32]
    ) -> tuple[npt.NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        self.n += 1
        self.t += 1
        if self.n == self.raise_at:
            raise RuntimeError("fake failure")
        if self.n == self.leak_at:
            self.kept.append(np.ones(int(0.3 * rss_mb() * 2**20), np.uint8))
        obs = np.zeros(3, np.float32)
        if self.n == self.nan_obs_at:
            obs[1] = np.nan
        reward = np.inf if self.n == self.inf_reward_at else 0.0
        done = self.t >= 7
        return obs, reward, done, False, {"termination": "fake end" if done else None}


def _fake_spec(**kwargs: int) -> EnvSpec:
    return EnvSpec("fake", lambda rng: (_FakeEnv(**kwargs), {}))


def test_fake_env_soak_passes_and_counts_episodes() -> None:
    s = run_soak(steps=70, seed=0, specs=[_fake_spec()], progress=False)
    assert s.failures() == []
    (e,) = s.envs
    assert e.steps == e.periods == 70
    assert e.episodes == {"fake end": 10}
    assert e.makes == 1


def test_nan_and_inf_fail_the_soak() -> None:
    s = run_soak(
        steps=40, seed=0, specs=[_fake_spec(nan_obs_at=12, inf_reward_at=30)], progress=False
    )
    assert s.nonfinite_obs == 1 and s.nonfinite_rewards == 1
    assert [(x.env, x.step, x.what) for x in s.nonfinite] == [
        ("fake", 12, "observation"),
        ("fake", 30, "reward"),
    ]
    failures = s.failures()
    assert any("observation" in f for f in failures) and any("reward" in f for f in failures)
    assert s.to_json()["ok"] is False


def test_exception_is_caught_recorded_and_fails_the_soak() -> None:
    s = run_soak(steps=30, seed=0, specs=[_fake_spec(raise_at=4)], progress=False)
    (e,) = s.envs
    assert e.steps == 30, "the soak goes on after the exception"
    assert e.exceptions == 1
    (x,) = s.exceptions
    assert (x.env, x.step, x.during, x.type, x.message) == (
        "fake",
        4,
        "step",
        "RuntimeError",
        "fake failure",
    )
    assert s.failures() == ["1 exception(s) escaped an environment"]


def test_memory_growth_fails_the_soak() -> None:
    """30 % of the process's memory allocated (and touched) after the warm-up."""
    s = run_soak(steps=100, seed=0, specs=[_fake_spec(leak_at=60)], progress=False)
    assert s.rss_mb["end"] > 1.2 * s.rss_mb["start"]
    failures = s.failures()
    assert failures and all("memory grew" in f for f in failures)
    assert "end" in failures[0]


def test_json_summary_is_strict_json() -> None:
    s = run_soak(steps=20, seed=0, specs=[_fake_spec(nan_obs_at=5)], progress=False)
    d = json.loads(json.dumps(s.to_json(), allow_nan=False))
    assert d["nonfinite_obs"] == 1 and d["envs"][0]["name"] == "fake"
