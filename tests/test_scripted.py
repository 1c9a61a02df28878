"""Tests of the scripted runs (run_climb, run_roll) and the ``cricket-gym climb`` command."""

from __future__ import annotations

import csv
import json
import math
import re
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import cricket_gym as cg
from cricket_gym import _core, scripted

CLIMB_KEYS = {
    "rise_ht",
    "rise_m",
    "success",
    "failure",
    "time_s",
    "energy_j",
    "energy_mech_j",
    "energy_heat_j",
    "distance_m",
    "energy_per_m",
    "min_stability_margin_m",
    "body_contact_steps",
    "cycles",
    "phase_time_s",
    "control_period_s",
    "settle_time_s",
}
CLIMB_TRACE = [
    "trace_time_s",
    "trace_step_j",
    "trace_step_mech_j",
    "trace_x_m",
    "trace_z_m",
    "trace_margin_m",
    "trace_phase",
]
ROLL_KEYS = {
    "rise_ht",
    "success",
    "stalled",
    "mounted",
    "failure",
    "time_s",
    "energy_j",
    "energy_mech_j",
    "energy_heat_j",
    "distance_m",
    "progress_m",
    "energy_per_m",
}
# Where run_climb puts the robot (rust_env/examples/climb.rs): the body centre this far before
# the riser at x = 1 m (StairsSpec's default run-in).
START_BEFORE_RISER_M = 0.47 + 0.05


def check_energies(r: dict[str, Any]) -> None:
    assert r["energy_j"] > 0.0
    assert r["energy_j"] == pytest.approx(r["energy_mech_j"] + r["energy_heat_j"], rel=1e-9)
    assert r["distance_m"] > 0.0
    assert r["energy_per_m"] == pytest.approx(r["energy_j"] / r["distance_m"], rel=1e-9)


@pytest.fixture(scope="module")
def climb() -> dict[str, Any]:
    return dict(scripted.run_climb(1.0))


def test_run_climb_keys_and_energies(climb: dict[str, Any]) -> None:
    r = climb
    assert CLIMB_KEYS <= r.keys()
    assert r["rise_ht"] == 1.0 and r["rise_m"] == pytest.approx(0.1, abs=1e-9)
    assert isinstance(r["success"], bool)
    # A failure is reported with its reason, never hidden.
    assert (r["failure"] is None) == r["success"] or (not r["success"] and r["failure"])
    check_energies(r)
    n = len(r["trace_time_s"])
    assert n > 0
    for key in CLIMB_TRACE:
        a = r[key]
        assert isinstance(a, np.ndarray) and a.dtype == np.float64 and a.shape == (n,), key
    dt = r["control_period_s"]
    np.testing.assert_allclose(np.diff(r["trace_time_s"]), dt, rtol=1e-6)
    # The trace is the climb after the settle: time_s covers exactly its steps.
    assert r["time_s"] == pytest.approx(n * dt, rel=1e-9)
    assert r["trace_time_s"][0] == pytest.approx(r["settle_time_s"] + dt, rel=1e-9)
    assert len(r["phase_time_s"]) == 3 and sum(r["phase_time_s"]) <= r["time_s"] + 1e-9
    assert set(np.unique(r["trace_phase"])) <= {0.0, 1.0, 2.0, 3.0}
    assert np.all(r["trace_step_j"] >= 0.0)
    assert np.all(r["trace_step_mech_j"] <= r["trace_step_j"] + 1e-12)
    assert r["min_stability_margin_m"] == pytest.approx(r["trace_margin_m"].min())
    # The nominal robot going up, climbed by the rule-based gait: no planner figures.
    assert r["direction"] == "up" and r["randomized"] is False
    assert (r["mass_scale"], r["friction_scale"], r["motor_scale"]) == (1.0, 1.0, 1.0)
    assert r["planner"] == "rules"
    for key in ("predicted_energy_j", "planning_s", "plans", "expansions"):
        assert r[key] is None, key


def test_climb_trace_sums_to_the_energy_after_the_settle(
    climb: dict[str, Any], tmp_path: Path
) -> None:
    # max_cycles=0 runs the settle alone: no trace, and its energy is what the trace misses.
    settle = scripted.run_climb(1.0, max_cycles=0)
    assert not settle["success"] and settle["failure"]
    assert len(settle["trace_time_s"]) == 0 and settle["time_s"] == pytest.approx(0.0)
    assert settle["energy_j"] > 0.0
    climbed = float(np.sum(climb["trace_step_j"]))
    assert climbed == pytest.approx(climb["energy_j"] - settle["energy_j"], rel=1e-6)
    assert float(np.sum(climb["trace_step_mech_j"])) == pytest.approx(
        climb["energy_mech_j"] - settle["energy_mech_j"], rel=1e-6
    )

    # The settle measured independently: the documented setup, held for 25 control steps.
    gait = (cg.CONFIG_DIR / "gait" / "climb.yaml").read_text()
    m = re.search(r"^climb_posture_fl:\s*(\[[^\]]*\])", gait, re.MULTILINE)
    assert m, "climb_posture_fl in climb.yaml"
    posture = json.loads(m.group(1))
    robot = (cg.CONFIG_DIR / "robot" / "cricket.yaml").read_text().splitlines()
    urdf = (cg.CONFIG_DIR / "robot" / "cricket.urdf").resolve()
    lines = [
        f"urdf: {urdf}"
        if line.startswith("urdf:")
        else (f"initial_posture_fl: {posture}" if line.startswith("initial_posture_fl:") else line)
        for line in robot
    ]
    assert f"initial_posture_fl: {posture}" in lines
    robot_yaml = tmp_path / "cricket.yaml"
    robot_yaml.write_text("\n".join(lines) + "\n")
    sim = cg.Simulation(
        robot_yaml=robot_yaml,
        sim_config={
            "terrain": {"kind": "stairs", "rise_ht": 1.0},
            "start_xy_m": [1.0 - START_BEFORE_RISER_M, 0.0],
        },
    )
    state = sim.reset(0)
    q0 = state["q_target"].copy()
    for _ in range(25):
        state = sim.step(q0, np.zeros(4))
    assert state["time_s"] == pytest.approx(climb["settle_time_s"])
    assert state["energy"]["total_j"] == pytest.approx(settle["energy_j"], rel=1e-6)


def test_run_roll_keys_and_energies() -> None:
    r = scripted.run_roll(0.0, distance_m=0.5, max_time_s=10.0)
    assert ROLL_KEYS <= r.keys()
    assert r["success"] and not r["stalled"] and r["failure"] is None
    assert r["progress_m"] >= 0.5
    check_energies(dict(r))
    n = len(r["trace_time_s"])
    assert n > 0 and r["time_s"] == pytest.approx(n * r["control_period_s"], rel=1e-9)
    for key in ("trace_time_s", "trace_step_j", "trace_x_m", "trace_z_m"):
        assert r[key].dtype == np.float64 and r[key].shape == (n,), key
    for key in ("trace_front_flipper", "trace_rear_flipper"):
        assert r[key].dtype == np.bool_ and not r[key].any(), key
    # The roll starts at the reset: the trace covers all of its energy.
    assert float(np.sum(r["trace_step_j"])) == pytest.approx(r["energy_j"], rel=1e-6)
    assert r["energy"]["total_j"] == pytest.approx(r["energy_j"], rel=1e-12)


def test_a_stalled_roll_is_a_failure_not_an_exception() -> None:
    r = scripted.run_roll(3.0, max_time_s=15.0)
    assert r["stalled"] and not r["success"] and not r["mounted"]
    assert "stalled" in (r["failure"] or "")
    assert float(np.sum(r["trace_step_j"])) == pytest.approx(r["energy_j"], rel=1e-6)


@pytest.mark.parametrize(
    ("func", "kwargs", "name"),
    [
        (_core.run_climb, {"rise_ht": -1.0}, "rise_ht"),
        (_core.run_climb, {"rise_ht": math.nan}, "rise_ht"),
        (_core.run_climb, {"rise_ht": 1.0, "n_steps": 0}, "n_steps"),
        (_core.run_climb, {"rise_ht": 1.0, "tread_m": 0.0}, "tread_m"),
        (_core.run_climb, {"rise_ht": 1.0, "max_cycles": -1}, "max_cycles"),
        (_core.run_climb, {"rise_ht": 1.0, "seed": -1}, "seed"),
        (_core.run_climb, {"rise_ht": 1.0, "planner": "nope"}, "planner"),
        (_core.run_roll, {"rise_ht": 0.0, "seed": -3}, "seed"),
        (_core.run_roll, {"rise_ht": -0.5}, "rise_ht"),
        (_core.run_roll, {"rise_ht": math.inf}, "rise_ht"),
        (_core.run_roll, {"rise_ht": 0.0, "speed_m_s": math.nan}, "speed_m_s"),
        (_core.run_roll, {"rise_ht": 0.0, "distance_m": 0.0}, "distance_m"),
        (_core.run_roll, {"rise_ht": 0.0, "max_time_s": -1.0}, "max_time_s"),
    ],
)
def test_bad_arguments_name_the_parameter(func: Any, kwargs: dict[str, Any], name: str) -> None:
    with pytest.raises(cg.InvalidInputError, match=f"`{name}`") as info:
        func(cg.CONFIG_DIR, **kwargs)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("func", [_core.run_climb, _core.run_roll])
def test_bad_config_dir(func: Any, tmp_path: Path) -> None:
    with pytest.raises(cg.ConfigError, match="`config_dir`") as info:
        func(tmp_path / "nowhere", 1.0)
    assert isinstance(info.value, ValueError)
    with pytest.raises(cg.ConfigError, match="cannot read"):
        func(tmp_path, 1.0)  # exists, but holds no configs


def test_runs_release_the_gil() -> None:
    # While a climb runs in a thread, this thread keeps running: the longest pause between
    # its loop iterations stays far below the climb's duration (with the GIL held it would
    # be all of it).
    done = threading.Event()
    span: list[float] = []

    def work() -> None:
        t0 = time.perf_counter()
        scripted.run_climb(1.0, max_cycles=1)
        span.append(time.perf_counter() - t0)
        done.set()

    t = threading.Thread(target=work)
    last, longest = time.perf_counter(), 0.0
    t.start()
    while not done.is_set():
        now = time.perf_counter()
        longest, last = max(longest, now - last), now
    t.join()
    assert span[0] > 0.05, "the climb is long enough to tell"
    assert longest < 0.5 * span[0], (longest, span[0])


def test_cli_climb_json_and_files(tmp_path: Path) -> None:
    out = tmp_path / "results"
    cmd = [sys.executable, "-m", "cricket_gym.cli", "climb", "--rise", "1", "--json"]
    p = subprocess.run(
        [*cmd, "--out", str(out)], check=False, capture_output=True, text=True, timeout=300
    )
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert len(lines) == 1, p.stdout
    row = json.loads(lines[0])
    for key in (
        "rise_ht",
        "success",
        "failure",
        "time_s",
        "energy_j",
        "energy_mech_j",
        "energy_heat_j",
        "energy_per_m",
        "min_stability_margin_m",
    ):
        assert key in row, key
    assert row["rise_ht"] == 1.0 and isinstance(row["success"], bool)
    assert row["energy_j"] == pytest.approx(row["energy_mech_j"] + row["energy_heat_j"])

    names = [
        "climb_table.md",
        "climb_table.csv",
        "fig5_energy_per_step.png",
        "fig6_power.png",
        "roll_vs_walk.png",
        "roll_vs_walk.csv",
    ]
    for name in names:
        f = out / name
        assert f.is_file() and f.stat().st_size > 0, name
        if name.endswith(".png"):
            assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    with (out / "climb_table.csv").open() as f:
        table = list(csv.DictReader(f))
    assert len(table) == 1 and table[0]["success"] == str(row["success"])
    assert float(table[0]["energy_j"]) == pytest.approx(row["energy_j"])
    md = (out / "climb_table.md").read_text()
    assert ("| yes |" in md) == row["success"]
    if not row["success"]:
        assert "**NO**" in md and row["failure"][:40].replace("|", "\\|") in md
    with (out / "roll_vs_walk.csv").open() as f:
        sweep = list(csv.DictReader(f))
    assert [float(s["obstacle_ht"]) for s in sweep] == [0.5 * i for i in range(9)]
    assert float(sweep[0]["walk_rise_ht"]) == 0.25
    for s in sweep:
        if s["roll_status"] != "ok":
            assert s["roll_effective_energy_per_m"] == "inf"

    script = Path(sys.executable).parent / "cricket-gym"
    assert script.is_file(), "the console script is installed"
    h = subprocess.run(
        [str(script), "climb", "--help"], check=False, capture_output=True, text=True
    )
    assert h.returncode == 0 and "--rise" in h.stdout


def test_cli_climb_without_out_writes_a_run_folder_not_the_repository(tmp_path: Path) -> None:
    """An exploratory ``cricket-gym climb`` writes to ``runs/climb-<time>/`` under the working
    directory; only ``--out`` sends the tables elsewhere (``--out docs/results`` regenerates
    the committed ones)."""
    cmd = [sys.executable, "-m", "cricket_gym.cli", "climb", "--rise", "1", "--sweep", "1"]
    p = subprocess.run(cmd, cwd=tmp_path, check=False, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    written = sorted(tmp_path.glob("runs/climb-*/climb_table.md"))
    assert len(written) == 1, (p.stderr, list(tmp_path.rglob("*")))
    assert not (tmp_path / "docs").exists()
    from cricket_gym.cli import build_parser

    assert build_parser().parse_args(["bench"]).out is None  # bench: runs/bench-<time>/ too


def test_cli_counts_read_in_the_singular() -> None:
    from cricket_gym.cli import _count

    assert _count(1, "episode") == "1 episode"
    assert _count(3, "episode") == "3 episodes"


# ---------------------------------------------------------------------------------------
# Domain-randomised robots, descents, the planner's figures, and their command-line flags


def _scales(r: dict[str, Any]) -> tuple[float, float, float]:
    return (r["mass_scale"], r["friction_scale"], r["motor_scale"])


def test_randomized_climbs_depend_on_the_seed_and_nothing_else() -> None:
    # One gait cycle after the settle is enough to tell robots apart, and cheap.
    a = scripted.run_climb(1.0, seed=3, max_cycles=1, randomize=True)
    again = scripted.run_climb(1.0, seed=3, max_cycles=1, randomize=True)
    b = scripted.run_climb(1.0, seed=4, max_cycles=1, randomize=True)
    nominal = scripted.run_climb(1.0, seed=3, max_cycles=1)
    assert a["randomized"] and a["seed"] == 3 and not nominal["randomized"]
    # The scales lie in configs/env/common.yaml's ranges, and differ between seeds.
    for r in (a, b):
        mass, friction, motor = _scales(r)
        assert 0.9 <= mass <= 1.1 and 0.8 <= friction <= 1.2 and 0.9 <= motor <= 1.1
    assert _scales(a) != _scales(b) and _scales(a) != (1.0, 1.0, 1.0)
    assert _scales(nominal) == (1.0, 1.0, 1.0)
    # The same seed climbs the same robot, step for step.
    assert _scales(again) == _scales(a)
    for key in ("energy_j", "energy_mech_j", "distance_m", "time_s", "min_stability_margin_m"):
        assert again[key] == a[key], key
    np.testing.assert_array_equal(again["trace_step_j"], a["trace_step_j"])
    np.testing.assert_array_equal(again["trace_x_m"], a["trace_x_m"])
    # Another seed, or no randomisation, is another robot: the randomisation reaches the
    # physics, not only the report.
    assert b["energy_j"] != a["energy_j"] and nominal["energy_j"] != a["energy_j"]
    assert not np.array_equal(b["trace_step_j"], a["trace_step_j"])


def test_randomized_robots_are_the_environments_draws() -> None:
    """`randomize` climbs the robot CricketStairs-v0 with domain_randomization draws at the
    same reset seed: with a zero residual the environment runs the same gait, so every
    control step spends the same energy."""
    import gymnasium as gym

    from cricket_gym.evaluate import zero_policy

    env_id, seed, n = "cricket_gym/CricketStairs-v0", 5, 60
    r = scripted.run_climb(1.0, seed=seed, max_cycles=1, randomize=True)
    assert len(r["trace_step_j"]) >= n
    env = gym.make(env_id, rise=1.0, domain_randomization=True)
    try:
        obs, info = env.reset(seed=seed)
        policy = zero_policy(env_id)
        steps = []
        for _ in range(n):
            obs, _, term, trunc, info = env.step(policy(obs, info))
            assert not (term or trunc)
            steps.append(info["step_energy_j"])
    finally:
        env.close()
    np.testing.assert_allclose(steps, r["trace_step_j"][:n], rtol=1e-12, atol=0.0)
    nominal = scripted.run_climb(1.0, seed=seed, max_cycles=1)
    assert not np.allclose(steps, nominal["trace_step_j"][:n], rtol=1e-6)


def test_a_descent_is_a_failure_naming_the_climber_and_its_reason() -> None:
    r = scripted.run_climb(0.5, n_steps=2, tread_m=0.8, descending=True)
    assert r["direction"] == "down" and r["success"] is False
    # Going down, the goal level (the floor) is below the start: 2 steps of 0.05 m.
    assert r["rise_m"] == pytest.approx(-0.1, abs=1e-9)
    failure = r["failure"]
    assert failure is not None
    assert failure.startswith("descent of 2 steps failed: the rule-based climber has no ")
    assert "it stopped with: " in failure and len(failure.split("it stopped with: ")[1]) > 10
    assert r["cycles"] == 0
    check_energies(r)  # it ran: the settle and whatever it tried are metered
    # The same steps going up are no failure of direction.
    up = scripted.run_climb(0.5, n_steps=2, tread_m=0.8, max_cycles=0)
    assert up["direction"] == "up" and "descent" not in (up["failure"] or "")


def test_planner_figures_when_the_search_planner_climbs() -> None:
    """``planner="search"`` climbs with the search planner whatever ``gait/climb.yaml``
    says (its ``planner.enabled`` is off): the result carries the planner's prediction and
    planning time."""
    r = scripted.run_climb(0.5, planner="search")
    assert r["planner"] == "search"
    assert r["plans"] >= 1 and r["expansions"] >= 1, r["failure"]
    assert r["predicted_energy_j"] is not None and r["predicted_energy_j"] > 0.0
    assert r["planning_s"] is not None and r["planning_s"] > 0.0
    rules = scripted.run_climb(0.5, planner="rules", max_cycles=1)
    assert rules["planner"] == "rules"
    for key in ("predicted_energy_j", "planning_s", "plans", "expansions"):
        assert rules[key] is None, key


def test_planner_none_keeps_the_config_and_rules_overrides_it(tmp_path: Path) -> None:
    """``planner=None`` climbs with the climber ``planner.enabled`` names, and ``"rules"``
    overrides a config that enables the search. A search that finds no plan (here: a
    descent, with a small search budget to fail fast) predicts nothing but still reports the
    time it searched."""
    import shutil

    cfg = tmp_path / "configs"
    shutil.copytree(cg.CONFIG_DIR, cfg)
    gait = cfg / "gait" / "climb.yaml"
    text, n = re.subn(r"(?m)^(\s+)enabled: false", r"\1enabled: true", gait.read_text())
    assert n == 1, "planner.enabled in gait/climb.yaml"
    text, n = re.subn(r"(?m)^(\s+)max_expansions: \d+", r"\1max_expansions: 50", text)
    assert n == 1, "planner.max_expansions in gait/climb.yaml"
    gait.write_text(text)
    down = scripted.run_climb(0.5, config_dir=cfg, descending=True)
    assert down["planner"] == "search" and not down["success"]
    assert down["failure"].startswith("descent of 1 step failed: the search planner"), down
    assert down["plans"] == 0 and down["predicted_energy_j"] is None
    assert down["planning_s"] is not None and down["planning_s"] > 0.0

    rules = scripted.run_climb(0.5, config_dir=cfg, descending=True, planner="rules")
    assert rules["planner"] == "rules" and not rules["success"]
    assert rules["failure"].startswith("descent of 1 step failed: the rule-based climber")
    assert rules["predicted_energy_j"] is None and rules["planning_s"] is None
    # The default config leaves planner.enabled off: None is the rule-based climber.
    assert scripted.run_climb(0.5, max_cycles=0)["planner"] == "rules"


def test_an_unknown_planner_names_the_value_and_the_accepted_ones() -> None:
    with pytest.raises(cg.InvalidInputError, match="`planner`") as info:
        scripted.run_climb(0.5, planner="nope")  # type: ignore[arg-type]
    message = str(info.value)
    assert '"nope"' in message and '"rules"' in message and '"search"' in message, message
    assert isinstance(info.value, ValueError)


def _cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "cricket_gym.cli", *args]
    return subprocess.run(cmd, cwd=cwd, check=False, capture_output=True, text=True, timeout=300)


def test_cli_climb_robots_json_is_one_clean_object_per_climb(tmp_path: Path) -> None:
    out = tmp_path / "results"
    p = _cli(
        "climb", "--rise", "0.5", "1", "--robots", "2", "--seed", "3", "--json",
        "--sweep", "0", "--out", str(out),
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    # stdout: exactly one JSON object per climb (2 rises x 2 robots), nothing else.
    rows = [json.loads(line) for line in p.stdout.splitlines()]
    assert len(rows) == 4 and all(isinstance(r, dict) for r in rows), p.stdout
    assert [(r["rise_ht"], r["seed"]) for r in rows] == [(0.5, 3), (0.5, 4), (1.0, 3), (1.0, 4)]
    for r in rows:
        assert r["direction"] == "up"
        assert r["planner"] == "rules"
        assert r["predicted_energy_j"] is None and r["planning_s"] is None
        assert 0.9 <= r["mass_scale"] <= 1.1 and 0.8 <= r["friction_scale"] <= 1.2
    # A robot is its seed's, whatever the rise; different seeds, different robots.
    assert rows[0]["mass_scale"] == rows[2]["mass_scale"] != rows[1]["mass_scale"]
    direct = scripted.run_climb(1.0, seed=4, randomize=True)
    assert rows[3]["energy_j"] == direct["energy_j"]
    # stderr: the progress, one counted line per run (4 climbs, 1 roll, 1 walk).
    counted = re.findall(r"^\[\s*(\d+)/6\] ", p.stderr, re.MULTILINE)
    assert counted == [str(i) for i in range(1, 7)], p.stderr
    assert "climb 1 h_t, seed 4: " in p.stderr
    with (out / "climb_table.csv").open() as f:
        table = list(csv.DictReader(f))
    assert [(t["rise_ht"], t["seed"], t["direction"]) for t in table] == [
        ("0.5", "3", "up"), ("0.5", "4", "up"), ("1.0", "3", "up"), ("1.0", "4", "up"),
    ]  # fmt: skip
    assert all(t["predicted_energy_j"] == "" and t["planning_s"] == "" for t in table)
    md = (out / "climb_table.md").read_text()
    assert "| direction | seed |" in md and "| 1 | 0.100 | 1 | up | 4 |" in md


def test_cli_climb_down_reports_each_descent_as_a_failure(tmp_path: Path) -> None:
    out = tmp_path / "results"
    p = _cli("climb", "--rise", "0.5", "--steps", "2", "--tread", "0.8", "--down", "--json",
             "--sweep", "0", "--out", str(out))  # fmt: skip
    assert p.returncode == 0, p.stderr
    (line,) = p.stdout.splitlines()
    row = json.loads(line)
    assert row["direction"] == "down" and row["success"] is False and row["seed"] is None
    assert row["failure"].startswith("descent of 2 steps failed: the rule-based climber")
    assert row["paper_time_s"] is None and row["cycles"] is None
    assert "climb 0.5 h_t down: FAILED (descent of 2 steps failed" in p.stderr
    md = (out / "climb_table.md").read_text()
    assert "| down | — | **NO** |" in md and "0 of 1 climbs succeeded." in md


def test_cli_climb_planner_search_climbs_and_walks_by_search(tmp_path: Path) -> None:
    out = tmp_path / "results"
    p = _cli("climb", "--rise", "0.5", "--planner", "search", "--json", "--sweep", "0",
             "--out", str(out))  # fmt: skip
    assert p.returncode == 0, p.stderr
    (line,) = p.stdout.splitlines()
    row = json.loads(line)
    assert row["planner"] == "search" and row["rise_ht"] == 0.5
    assert row["predicted_energy_j"] > 0.0 and row["planning_s"] > 0.0
    with (out / "climb_table.csv").open() as f:
        (table,) = list(csv.DictReader(f))
    assert table["planner"] == "search" and float(table["predicted_energy_j"]) > 0.0
    # The sweep's walk (0 h_t: a 0.25 h_t step) is climbed by the chosen climber too.
    md = (out / "climb_table.md").read_text()
    assert "| predicted (J) | planning (s) |" in md
    assert "walked by the search-based planner)" in md, md


def test_cli_climb_planner_option(capsys: pytest.CaptureFixture[str]) -> None:
    from cricket_gym import results
    from cricket_gym.cli import build_parser, main

    parse = build_parser().parse_args
    assert parse(["climb"]).planner is None  # the config's choice
    assert parse(["climb", "--planner", "rules"]).planner == "rules"
    jobs = results.climb_jobs([1.0], seeds=[2], planner="search")
    assert [(j.rise_ht, j.seed, j.planner) for j in jobs] == [(1.0, 2, "search")]
    with pytest.raises(SystemExit) as info:
        main(["climb", "--rise", "1", "--planner", "nope"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "argument --planner: invalid choice: 'nope'" in err and "'search'" in err, err


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--robots", "0"], "argument --robots: expected a number of robots >= 1, got 0"),
        (["--robots", "two"], "argument --robots: expected a whole number of robots >= 1"),
        (["--seed", "-1"], "argument --seed: expected a seed in [0, 2**63 - 1], got -1"),
        (["--seed", "1.5"], "argument --seed: expected a whole number >= 0, got '1.5'"),
    ],
)
def test_cli_climb_bad_robot_options_say_what_was_expected(
    args: list[str], expected: str, capsys: pytest.CaptureFixture[str]
) -> None:
    from cricket_gym.cli import main

    with pytest.raises(SystemExit) as info:
        main(["climb", "--rise", "1", *args])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert expected in err, err


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--robots", "2", "--seed", str(2**63 - 1)], "the last seed 9223372036854775808 is above"),
        (["--down", "--record", "x.npz"], "--record records an upward climb"),
        (["--planner", "search", "--record", "x.npz"], "--record records the rule-based gait"),
    ],
)
def test_cli_climb_refuses_option_combinations_before_running(
    args: list[str], expected: str, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    from cricket_gym.cli import main

    assert main(["climb", "--rise", "1", "--out", str(tmp_path / "o"), *args]) == 2
    assert expected in capsys.readouterr().err
    assert not (tmp_path / "o").exists()  # nothing ran


def test_climb_seeds_and_the_plain_progress_lines() -> None:
    from cricket_gym import results
    from cricket_gym.cli import _climb_seeds, build_parser

    parse = build_parser().parse_args
    assert _climb_seeds(parse(["climb"])) is None  # the nominal robot
    assert _climb_seeds(parse(["climb", "--seed", "7"])) == [7]
    assert _climb_seeds(parse(["climb", "--robots", "3"])) == [0, 1, 2]
    assert _climb_seeds(parse(["climb", "--robots", "3", "--seed", "10"])) == [10, 11, 12]
    with pytest.raises(ValueError, match="n_robots must be >= 1, got 0"):
        results.robot_seeds(0, 1)
    jobs = results.climb_jobs([1.0, 2.0], seeds=[5, 6], descending=True)
    assert [(j.rise_ht, j.seed, j.descending) for j in jobs] == [
        (1.0, 5, True), (1.0, 6, True), (2.0, 5, True), (2.0, 6, True),
    ]  # fmt: skip
    assert jobs[1].label() == "climb 1 h_t down, seed 6"

    lines: list[str] = []
    progress = results.Progress(3, lines.append)
    for i in range(3):
        progress.step(f"run {i}")
    progress.close()
    assert [line.split(" (")[0] for line in lines] == ["[1/3] run 0", "[2/3] run 1", "[3/3] run 2"]
    assert "left)" in lines[0] and "left" not in lines[2]
