"""Tests of the Python bindings (cricket_gym._core) driven through the public package."""

from __future__ import annotations

from pathlib import Path
from typing import Any, cast

import numpy as np
import pytest

import cricket_gym as cg
from cricket_gym import _core

ARRAY_SHAPES: dict[str, tuple[int, ...]] = {
    "q": (16,),
    "qd": (16,),
    "tau": (16,),
    "q_target": (16,),
    "track_speed": (4,),
    "track_command": (4,),
    "track_tau": (4,),
    "track_omega": (4,),
    "track_load_n": (4,),
    "track_normal_n": (4,),
    "track_friction_n": (4, 3),
    "body_pos": (3,),
    "body_quat": (4,),
    "body_linvel": (3,),
    "body_angvel": (3,),
    "gravity_body": (3,),
    "com": (3,),
    "height_scan": (12,),
}
ENERGY_ARRAYS: dict[str, tuple[int, ...]] = {
    "joint_mech_j": (16,),
    "joint_heat_j": (16,),
    "track_mech_j": (4,),
    "track_heat_j": (4,),
    "leg_j": (4,),
}


@pytest.fixture(scope="module")
def sim() -> cg.Simulation:
    return cg.Simulation()


def run(sim: _core.Simulation, seed: int, n: int, speed: float = 0.2) -> list[dict[str, Any]]:
    """Reset with `seed`, then hold the initial targets for `n` steps at belt `speed`."""
    state = sim.reset(seed)
    targets = state["q_target"].copy()
    states = [cast(dict[str, Any], state)]
    for _ in range(n):
        states.append(cast(dict[str, Any], sim.step(targets, np.full(4, speed))))
    return states


def test_drive_forward_energy_and_shapes(sim: cg.Simulation) -> None:
    assert sim.n_joints == 16 and sim.n_tracks == 4
    assert len(sim.joint_names) == 16 and sim.joint_names[0] == "fl_joint1"
    states = run(sim, seed=0, n=100)
    first, last = states[0], states[-1]
    assert last["steps"] == 100
    assert last["time_s"] == pytest.approx(100 * sim.control_period_s)
    expected = 100 * sim.control_period_s * 0.2
    advance = last["body_pos"][0] - first["body_pos"][0]
    assert 0.85 * expected <= advance <= 1.05 * expected, (advance, expected)
    assert last["termination"] is None

    totals = np.array([s["energy"]["total_j"] for s in states])
    assert totals[-1] > 0.0
    assert np.all(np.diff(totals) >= 0.0)
    for s in states:
        e = s["energy"]
        assert e["total_j"] == pytest.approx(e["mech_j"] + e["heat_j"], rel=1e-9, abs=1e-12)

    for key, shape in ARRAY_SHAPES.items():
        a = last[key]
        assert isinstance(a, np.ndarray) and a.shape == shape and a.dtype == np.float64, key
    assert last["track_contact"].dtype == np.bool_ and last["track_contact"].shape == (4,)
    assert last["track_contact"].all()
    cp = last["contact_points"]
    assert cp.dtype == np.float64 and cp.ndim == 2 and cp.shape[1] == 3 and cp.shape[0] > 0
    for key, shape in ENERGY_ARRAYS.items():
        a = last["energy"][key]
        assert isinstance(a, np.ndarray) and a.shape == shape and a.dtype == np.float64, key
    assert isinstance(last["body_contact"], bool) and isinstance(last["steps"], int)
    np.testing.assert_allclose(last["track_command"], 0.2)


def test_same_seed_same_observations() -> None:
    noisy = {"init_joint_noise_rad": 0.05}
    a = run(cg.Simulation(sim_config=noisy), seed=7, n=20)
    b = run(cg.Simulation(sim_config=noisy), seed=7, n=20)
    for sa, sb in zip(a, b, strict=True):
        for key in [*ARRAY_SHAPES, "contact_points", "track_contact"]:
            assert np.array_equal(sa[key], sb[key]), key
    c = run(cg.Simulation(sim_config=noisy), seed=8, n=0)
    assert not np.array_equal(a[0]["q"], c[0]["q"])


def test_array_likes_are_converted(sim: cg.Simulation) -> None:
    state = sim.reset(0)
    as_list = sim.step(state["q_target"].astype(np.float32).tolist(), [0.1, 0.1, 0.1, 0.1])
    assert as_list["steps"] == 1
    np.testing.assert_allclose(as_list["track_command"], 0.1)
    stepped = sim.step(state["q_target"][::-1][::-1], np.zeros(4, dtype=np.float32))
    assert stepped["steps"] == 2


def test_invalid_actions(sim: cg.Simulation) -> None:
    state = sim.reset(0)
    with pytest.raises(cg.InvalidInputError, match="joint_targets") as info:
        sim.step(np.zeros(15), np.zeros(4))
    assert isinstance(info.value, ValueError)
    bad = np.zeros(4)
    bad[2] = np.nan
    with pytest.raises(cg.InvalidInputError, match="track_speeds"):
        sim.step(state["q_target"], bad)
    with pytest.raises(cg.InvalidInputError, match="track_speeds"):
        sim.step(state["q_target"], [0.0, 0.0, np.inf, 0.0])
    with pytest.raises(cg.InvalidInputError, match="joint_targets"):
        sim.step(np.zeros((2, 8)), np.zeros(4))
    with pytest.raises(cg.InvalidInputError, match="joint_targets"):
        sim.step(["a"] * 16, np.zeros(4))
    # A rejected action leaves the simulation usable.
    assert sim.step(state["q_target"], np.zeros(4))["steps"] == 1


def test_unknown_and_impossible_sim_config() -> None:
    with pytest.raises(cg.ConfigError, match="`dt`"):
        cg.Simulation(sim_config={"dt": 0.01})
    with pytest.raises(cg.ConfigError, match="dt_s"):
        cg.Simulation(sim_config={"dt_s": -1})
    with pytest.raises(cg.ConfigError, match="dt_s"):
        cg.Simulation(sim_config="dt_s: -1\n")
    with pytest.raises(TypeError, match="sim_config"):
        cg.Simulation(sim_config=42)  # type: ignore[arg-type]


def test_sim_config_replaces_keys(sim: cg.Simulation) -> None:
    other = cg.Simulation(sim_config='{"substeps": 2}')
    assert other.control_period_s == pytest.approx(2 * other.dt_s)
    assert "substeps: 2" in other.sim_config_yaml()
    stairs = {"terrain": {"kind": "stairs", "n_steps": 2}}
    state = sim.reset(0, sim_config=stairs)
    assert len(sim.terrain_boxes()) >= 2
    box = sim.terrain_boxes()[0]
    assert box["min"].shape == (3,) and np.all(box["max"] > box["min"])
    assert state["height_scan"].max() > 0.0
    with pytest.raises(cg.ConfigError, match="mass_scale"):
        sim.reset(0, sim_config={"mass_scale": 0})
    # The failed reset kept the stairs; a reset with an override goes back to sim.yaml + it.
    assert len(sim.terrain_boxes()) >= 2
    sim.reset(0, sim_config={"friction_scale": 1.0})
    assert sim.terrain_boxes() == []


def test_termination_reported_then_step_refused() -> None:
    sim = cg.Simulation(sim_config={"max_linear_speed_m_s": 1e-9})
    state = sim.reset(0)
    state = sim.step(state["q_target"], np.zeros(4))
    assert state["termination"] is not None
    assert state["termination"]["kind"] == "runaway_velocity"
    assert "blow-up" in state["termination"]["message"]
    with pytest.raises(cg.InvalidInputError, match="reset"):
        sim.step(state["q_target"], np.zeros(4))
    assert sim.reset(0)["termination"] is None


def robot_yaml_without(tmp_path: Path, joint: str, extra: str | None = None) -> Path:
    src = cg.CONFIG_DIR / "robot" / "cricket.yaml"
    urdf = (cg.CONFIG_DIR / "robot" / "cricket.urdf").resolve()
    lines = []
    for line in src.read_text().splitlines():
        if line.startswith("urdf:"):
            line = f"urdf: {urdf}"
        if line.strip().startswith(f"{joint}:"):
            if extra is None:
                continue
            line = line.replace(joint, extra)
        lines.append(line)
    out = tmp_path / "cricket.yaml"
    out.write_text("\n".join(lines) + "\n")
    return out


def test_robot_yaml_with_absolute_urdf_loads(tmp_path: Path) -> None:
    path = robot_yaml_without(tmp_path, "no_such_joint")
    assert len(cg.Simulation(robot_yaml=path).joint_names) == 16


def test_robot_yaml_missing_joint(tmp_path: Path) -> None:
    path = robot_yaml_without(tmp_path, "rr_joint3")
    with pytest.raises(cg.ConfigError, match="joints.rr_joint3") as info:
        cg.Simulation(robot_yaml=path)
    assert str(path) in str(info.value)
    # With the count right (the joint renamed), the error names the missing joint itself.
    path = robot_yaml_without(tmp_path, "rr_joint3", extra="rr_joint9")
    with pytest.raises(cg.ConfigError, match="rr_joint3"):
        cg.Simulation(robot_yaml=path)


def test_missing_files_are_config_errors(tmp_path: Path) -> None:
    with pytest.raises(cg.ConfigError, match="cannot read"):
        cg.Simulation(robot_yaml=tmp_path / "nope.yaml")
    with pytest.raises(cg.ConfigError, match="cannot read"):
        cg.Simulation(config_dir=tmp_path)


def test_link_poses(sim: cg.Simulation) -> None:
    state = sim.reset(0)
    poses = sim.link_poses()
    names = [p[0] for p in poses]
    assert "body" in names
    _, pos, quat = poses[names.index("body")]
    assert pos.shape == (3,) and quat.shape == (4,)
    np.testing.assert_allclose(pos, state["body_pos"])
    np.testing.assert_allclose(quat, state["body_quat"])
    assert np.linalg.norm(quat) == pytest.approx(1.0, abs=1e-6)


def test_exception_hierarchy() -> None:
    assert issubclass(cg.CricketGymError, Exception)
    for cls in (cg.ConfigError, cg.InvalidInputError, cg.UrdfError):
        assert issubclass(cls, cg.CricketGymError) and issubclass(cls, ValueError)
    for other in (cg.UnreachableError, cg.PhysicsError):
        assert issubclass(other, cg.CricketGymError) and not issubclass(other, ValueError)
    assert cg.ConfigError is _core.ConfigError
    assert cg.ConfigError.__module__ == "cricket_gym._core"
    assert cg.ConfigError.__doc__


def test_config_dir_constant() -> None:
    assert (cg.CONFIG_DIR / "sim.yaml").is_file()
    assert isinstance(cg.Simulation(), _core.Simulation)
    with pytest.raises(cg.ConfigError, match="config_dir"):
        _core.Simulation()


def test_a_rust_panic_becomes_a_python_exception() -> None:
    with pytest.raises(cg.CricketGymError, match="internal error: deliberate test panic"):
        cg._core._panic_for_test()


def test_committed_urdf_is_what_tools_gen_urdf_writes(tmp_path: Path) -> None:
    """configs/robot/cricket.urdf is regenerated byte for byte by tools/gen_urdf.py, so the
    generator and the committed robot (joint limits included) cannot drift apart."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parent.parent
    out = tmp_path / "cricket.urdf"
    subprocess.run(
        [sys.executable, str(root / "tools" / "gen_urdf.py"), str(out)],
        check=True,
        capture_output=True,
    )
    assert out.read_bytes() == (root / "configs" / "robot" / "cricket.urdf").read_bytes()
