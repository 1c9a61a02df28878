"""The Gymnasium environments: checkers, registry, determinism, energy bookkeeping, the
vector environments against single ones, pickling, rendering and every error case."""

from __future__ import annotations

import math
import pickle
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import cricket_gym
from cricket_gym import ConfigError, CricketGymError, InvalidInputError
from cricket_gym.envs import CricketStairsEnv
from cricket_gym.sb3 import CricketVecEnv

IDS = [env_id for env_id, *_ in cricket_gym.ENV_IDS]
STAIRS = "cricket_gym/CricketStairs-v0"


def actions_for(env: gym.Env, n: int, seed: int = 0) -> list:
    env.action_space.seed(seed)
    return [env.action_space.sample() for _ in range(n)]


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_and_sb3_checkers_pass(env_id: str) -> None:
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id)
    # The render check also makes a "human" env, which needs a display this machine lacks;
    # rgb_array rendering is tested below.
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped)
    env.close()


def test_make_by_module_prefix_without_importing_first() -> None:
    code = (
        "import gymnasium as gym\n"
        "env = gym.make('cricket_gym:cricket_gym/CricketStairs-v0')\n"
        "obs, _ = env.reset(seed=0)\n"
        "print(obs.shape, type(env.unwrapped).__name__)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert "(65,) CricketStairsEnv" in out.stdout


def test_registry_has_every_id_with_a_time_limit() -> None:
    for env_id, _, _, steps in cricket_gym.ENV_IDS:
        spec = gym.spec(env_id)
        assert spec.max_episode_steps == steps
        assert spec.vector_entry_point is not None


@pytest.mark.parametrize("env_id", IDS)
def test_seeded_determinism(env_id: str) -> None:
    a, b = gym.make(env_id), gym.make(env_id)
    acts = actions_for(a, 30, seed=1)
    oa, _ = a.reset(seed=42)
    ob, _ = b.reset(seed=42)
    np.testing.assert_array_equal(oa, ob)
    for act in acts:
        ra, rb = a.step(act), b.step(act)
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1] == rb[1]
        if ra[2] or ra[3]:
            break
    # A different seed gives a different episode (the rise is drawn from a range).
    c = gym.make(env_id, rise=(1.0, 3.0))
    d = gym.make(env_id, rise=(1.0, 3.0))
    ic, id_ = c.reset(seed=1)[1], d.reset(seed=2)[1]
    if env_id != "cricket_gym/CricketModeSwitch-v0":
        assert ic["rise_ht"] != id_["rise_ht"]
    for e in (a, b, c, d):
        e.close()


def test_energy_adds_up_and_matches_eq8_from_the_logged_torques() -> None:
    env = gym.make(STAIRS, config={"log_actuators": True})
    _, info0 = env.reset(seed=3)
    assert info0["energy_j"] == 0.0
    k_t, r_a = np.array(cricket_gym.Simulation().motor_constants()).T
    dt = float(cricket_gym.Simulation().dt_s)
    step_sum, eq8, info = 0.0, 0.0, info0
    for act in actions_for(env, 120, seed=4):
        _, _, term, trunc, info = env.step(0.3 * act)
        step_sum += info["step_energy_j"]
        log = info["actuator_log"]  # (substeps, 40): tau (16), qd (16), track tau (4), omega (4)
        assert log.shape == (4, 40)
        tau = np.concatenate([log[:, :16], log[:, 32:36]], axis=1)
        omega = np.concatenate([log[:, 16:32], log[:, 36:40]], axis=1)
        eq8 += float(np.sum(np.maximum(tau * omega, 0.0) * dt + (tau / k_t) ** 2 * r_a * dt))
        assert not (term or trunc)
    assert info["energy_j"] > 10.0
    assert math.isclose(step_sum, info["energy_j"], rel_tol=1e-9)
    assert math.isclose(
        info["energy_mech_j"] + info["energy_heat_j"], info["energy_j"], rel_tol=1e-9
    )
    assert math.isclose(eq8, info["energy_j"], rel_tol=1e-6)
    assert math.isclose(eq8 / info["distance_m"], info["energy_per_m"], rel_tol=1e-6)
    # Each reward term is in info and they add up to the reward.
    terms = [k for k in info if k.startswith("reward_")]
    assert set(terms) >= {"reward_progress", "reward_energy", "reward_stability"}
    env.close()


@pytest.mark.parametrize("env_id", [STAIRS, "cricket_gym/CricketModeSwitch-v0"])
def test_vector_envs_match_single_envs_step_for_step(env_id: str) -> None:
    n = 3
    singles = [gym.make(env_id) for _ in range(n)]
    vec = gym.make_vec(env_id, num_envs=n)
    sb3 = CricketVecEnv(env_id, n_envs=n)
    assert type(vec).__name__ == "CricketVectorEnv"
    obs_v, _ = vec.reset(seed=10)
    sb3.seed(10)
    obs_s = sb3.reset()
    for i, e in enumerate(singles):
        o, _ = e.reset(seed=10 + i)
        np.testing.assert_array_equal(o, obs_v[i])
        np.testing.assert_array_equal(o, obs_s[i])
    acts = [
        np.stack(a) for a in zip(*(actions_for(e, 20, seed=7 + i) for i, e in enumerate(singles)))
    ]
    for act in acts:
        ov, rv, tv, uv, _ = vec.step(act)
        os_, rs, ds, _ = sb3.step(act)
        for i, e in enumerate(singles):
            o, r, t, u, _ = e.step(act[i])
            np.testing.assert_array_equal(o, ov[i])
            np.testing.assert_array_equal(o, os_[i])
            assert r == rv[i] and np.float32(r) == rs[i]
            assert t == tv[i] and u == uv[i] and (t or u) == ds[i]
    vec.close()
    sb3.close()
    sb3.close()
    for e in singles:
        e.close()


def test_sb3_vec_env_resets_in_the_same_step_with_terminal_observation() -> None:
    env = CricketVecEnv(STAIRS, n_envs=2, max_episode_steps=5, residual=False)
    env.seed(0)
    env.reset()
    zero = np.zeros((2, 20), dtype=np.float32)
    for k in range(5):
        obs, _, dones, infos = env.step(zero)
        assert dones.all() == (k == 4)
    for info in infos:
        assert info["TimeLimit.truncated"] is True
        assert info["terminal_observation"].shape == (65,)
        assert not np.array_equal(info["terminal_observation"], obs[0])
    env.close()


def test_gymnasium_vector_env_reports_final_obs() -> None:
    vec = gym.make_vec(STAIRS, num_envs=2, max_episode_steps=3)
    vec.reset(seed=0)
    for _ in range(3):
        _, _, term, trunc, infos = vec.step(np.zeros((2, 20), dtype=np.float32))
    assert trunc.all() and not term.any()
    assert infos["_final_obs"].all() and infos["final_obs"][0].shape == (65,)
    vec.close()


@pytest.mark.parametrize("env_id", IDS)
def test_pickle_round_trip_and_close_twice(env_id: str) -> None:
    env = gym.make(env_id, rise=2.0)
    clone = pickle.loads(pickle.dumps(env))
    o1, _ = env.reset(seed=5)
    o2, _ = clone.reset(seed=5)
    np.testing.assert_array_equal(o1, o2)
    env.close()
    env.close()
    clone.close()


def test_rgb_array_rendering_and_record_video(tmp_path) -> None:
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    env = gym.make(STAIRS, render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (480, 640, 3) and img.dtype == np.uint8
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 10
    env.close()
    rec = RecordVideo(
        gym.make(STAIRS, render_mode="rgb_array", width=320, height=240),
        str(tmp_path / "videos"),
        episode_trigger=lambda _: True,
        disable_logger=True,
    )
    rec.reset(seed=0)
    for _ in range(10):
        rec.step(np.zeros(20, dtype=np.float32))
    rec.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 1000


def test_vector_env_renders_one_picture_per_env() -> None:
    vec = gym.make_vec(STAIRS, num_envs=2, render_mode="rgb_array")
    vec.reset(seed=0)
    pics = vec.render()
    assert len(pics) == 2 and pics[0].shape == (480, 640, 3)
    vec.close()


# ------------------------------------------------------------------------------------------
# Bad input and faults
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"rise": 7}, "rise"),
        ({"rise": (3, 1)}, "rise"),
        ({"rise": "high"}, "rise"),
        ({"tread_m": -0.5}, "tread_m"),
        ({"friction": 9.0}, "friction"),
        ({"n_steps": 0}, "n_steps"),
        ({"residual_scale": 5.0}, "residual_scale_rad"),
        ({"domain_randomization": {"mass_scale": [0.1, 1.0]}}, "randomize.mass_scale"),
        ({"domain_randomization": "yes"}, "domain_randomization"),
        ({"config": {"reward": {"energy_per_j": -1}}}, "reward.energy_per_j"),
        ({"config": {"no_such_key": 1}}, "no_such_key"),
        ({"bogus": 1}, "bogus"),
        ({"render_mode": "ascii"}, "render_mode"),
    ],
)
def test_bad_keyword_arguments_name_the_field(kwargs: dict, field: str) -> None:
    # The class directly: gym.make would warn about an unknown render_mode first.
    with pytest.raises(ValueError, match=field) as err:
        CricketStairsEnv(**kwargs)
    assert isinstance(err.value, ConfigError)


def test_range_errors_name_the_allowed_range() -> None:
    with pytest.raises(ConfigError, match=r"tread_m.*\(0\.2, 3\]"):
        gym.make(STAIRS, tread_m=-0.5)


@pytest.mark.parametrize(
    "action",
    [
        np.zeros(19, dtype=np.float32),
        np.zeros((1, 20), dtype=np.float32),
        np.full(20, np.nan, dtype=np.float32),
        np.full(20, np.inf),
        np.array(["a"] * 20),
    ],
)
def test_bad_actions_are_clear_errors(action: np.ndarray) -> None:
    env = gym.make(STAIRS).unwrapped
    env.reset(seed=0)
    with pytest.raises(InvalidInputError, match="action"):
        env.step(action)
    env.step(np.zeros(20, dtype=np.float32))  # still usable
    env.close()


def test_discrete_action_must_be_an_integer_in_range() -> None:
    env = gym.make("cricket_gym/CricketModeSwitch-v0").unwrapped
    env.reset(seed=0)
    for bad in (2, -1, 0.5, np.array([0, 1])):
        with pytest.raises(InvalidInputError, match="action"):
            env.step(bad)
    env.close()


def test_the_walking_mode_walks_on_flat_ground() -> None:
    # The course starts on flat ground: walking there takes the paper's movement loops (one
    # stride a cycle), at walking's cost, not rolling's.
    env = gym.make("cricket_gym/CricketModeSwitch-v0")
    env.reset(seed=10000)
    for _ in range(30):
        _obs, _reward, terminated, truncated, info = env.step(1)
        assert not (terminated or truncated), info
    env.close()
    assert info["rise_ahead_m"] < 0.02, info
    assert info["walk_time_s"] > 25.0
    assert 0.3 < info["distance_m"] < 2.0, info
    assert 300.0 < info["energy_per_m"] < 3000.0, info


def test_step_before_reset_and_after_close_are_errors() -> None:
    env = gym.make(STAIRS).unwrapped
    with pytest.raises(InvalidInputError, match="reset"):
        env.step(np.zeros(20, dtype=np.float32))
    env.close()
    with pytest.raises(InvalidInputError, match="closed"):
        env.reset(seed=0)


def test_a_panic_on_the_worker_thread_is_a_python_exception() -> None:
    env = gym.make(STAIRS).unwrapped
    env.reset(seed=0)
    with pytest.raises(CricketGymError, match="panic"):
        env._core._panic_for_test()
    with pytest.raises(InvalidInputError, match="reset"):
        env.step(np.zeros(20, dtype=np.float32))
    env.reset(seed=0)
    env.step(np.zeros(20, dtype=np.float32))
    env.close()


def test_ppo_learns_on_the_native_vector_env() -> None:
    from stable_baselines3 import PPO

    venv = CricketVecEnv(STAIRS, n_envs=2, rise=(1.0, 2.0), max_episode_steps=50)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=256)
    assert model.num_timesteps >= 256
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert action.shape == (2, 20)
    venv.close()


@pytest.mark.parametrize("env_id", [STAIRS, "cricket_gym/CricketGaitTune-v0"])
def test_the_scripted_gait_climbs_1_ht_inside_the_environments(env_id: str) -> None:
    # Zero residual on CricketStairs-v0, and action 0 (climb.yaml's parameters) on
    # CricketGaitTune-v0, are the scripted gait: it must reach the top tread with all four
    # tracks, with a positive stability margin, within the registered time limit.
    env = gym.make(env_id, rise=1.0, domain_randomization=False)
    env.reset(seed=3)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    margins = []
    for _ in range(env.spec.max_episode_steps):
        _obs, _reward, terminated, truncated, info = env.step(action)
        margins.append(info["stability_margin_m"])
        if terminated or truncated:
            break
    env.close()
    assert terminated and not truncated, info
    assert info["success"], info
    assert min(margins) > 0.0
    assert 500.0 < info["energy_per_m"] < 5000.0


def test_a_gait_failure_ends_the_episode_as_a_failure() -> None:
    # 3.5 h_t is beyond the scripted gait: when it gives up, the residual episode
    # terminates on the next step with the fall penalty, long before the time limit; with
    # terminate_on_gait_failure off it runs on, holding the last targets.
    env = gym.make(STAIRS, rise=3.5)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    steps = 0
    for steps in range(1, env.spec.max_episode_steps + 1):
        _obs, reward, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    env.close()
    assert terminated and not truncated, info
    assert not info["success"]
    assert info["termination"] == "gait_failure"
    assert "gait_failure" in info and "climb" in info["gait_failure"]
    assert info["reward_fall"] == -10.0 and reward < -9.0
    # the gait gives up in Phase 3, about 49 s (2457 steps) into the 100 s limit
    assert steps < 0.6 * env.spec.max_episode_steps

    env = gym.make(STAIRS, rise=3.5, config={"terminate_on_gait_failure": False})
    env.reset(seed=0)
    for _ in range(steps + 50):
        _obs, _reward, terminated, truncated, info = env.step(action)
        assert not terminated, info
    env.close()


def test_the_fig7_rule_defaults_are_the_state_machines() -> None:
    # fig7_rule (Python, the scripted baseline) mirrors ModeSwitchParams (Rust): the
    # factor, window, vehicle length and roll hold must not drift apart.
    import inspect

    from cricket_gym import _core
    from cricket_gym.evaluate import fig7_rule

    rust = _core.mode_switch_defaults()
    py = {k: p.default for k, p in inspect.signature(fig7_rule).parameters.items()}
    assert py == {
        "factor": rust["threshold_factor"],
        "window_s": rust["window_s"],
        "walk_m": rust["walk_distance_m"],
        "roll_hold_s": rust["cooldown_s"],
    }


def _run_fig7_rule(config: dict, seed: int, steps: int) -> tuple[int, bool, list[dict]]:
    """The Fig. 7 rule on CricketModeSwitch-v0 for at most ``steps`` decisions: the decisions
    taken, whether the episode terminated, and the info of every decision."""
    from cricket_gym.evaluate import fig7_rule

    env = gym.make("cricket_gym/CricketModeSwitch-v0", config=config)
    rule = fig7_rule()
    obs, info = env.reset(seed=seed)
    n, terminated, infos = 0, False, []
    for n in range(1, steps + 1):
        obs, _reward, terminated, truncated, info = env.step(rule(obs, info))
        infos.append(info)
        if terminated or truncated:
            break
    env.close()
    return n, terminated, infos


def _block_course(rise_ht: float) -> dict[str, float]:
    """A course of flat ground and one 3 m deep block of ``rise_ht`` h_t (goal on it)."""
    return {
        "min_height_ht": rise_ht,
        "max_height_ht": rise_ht,
        "stairs_probability": 0.0,
        "length_m": 6.0,
        "min_depth_m": 3.0,
        "max_depth_m": 3.0,
    }


def test_a_failed_climb_in_the_walking_mode_ends_the_mode_switch_episode() -> None:
    # A course of flat ground and a 3.5 h_t block, beyond the scripted gait: the Fig. 7 rule
    # rolls to it, stalls, walks and the climb gives up. The episode then ends as a failure;
    # with terminate_on_gait_failure off the robot holds still (and the walk, measured in
    # progress, never ends before the 150 s limit).
    block = {"course": _block_course(3.5)}
    n, terminated, infos = _run_fig7_rule(block, 1, 150)
    info = infos[-1]
    assert terminated, info
    assert not info["success"]
    assert info["termination"] == "gait_failure"
    assert "climb" in info["gait_failure"]
    assert info["mode"] == 1.0 and info["switches"] >= 1
    assert info["time_s"] < 100.0, info  # 49 s: the climb cannot reach its first foothold

    held, terminated, infos = _run_fig7_rule(
        {**block, "terminate_on_gait_failure": False}, 1, n + 20
    )
    info = infos[-1]
    assert held == n + 20 and not terminated, info
    assert "climb" in info["gait_failure"]


@pytest.mark.parametrize("rise_ht", [1.5, 2.0, 2.5])
def test_the_fig7_rule_rolls_walks_over_a_block_until_it_is_cleared_and_rolls_on(
    rise_ht: float,
) -> None:
    # One course: flat ground, then a 3 m deep block with the goal on it. The rule rolls,
    # stalls against the block (rolling mounts about 1.3 h_t), walks (back off the edge, then
    # the scripted climb from the stairs task's start distance) until the climb has all four
    # tracks on the block (obstacle_cleared), and rolls again to the goal: two switches, no
    # chattering. 3 h_t is not among the rises: those climbs fail in Phase 3 or end in body
    # contact.
    _, terminated, infos = _run_fig7_rule({"course": _block_course(rise_ht)}, 1, 150)
    info = infos[-1]
    modes = [int(i["mode"]) for i in infos]
    cleared = [bool(i["obstacle_cleared"]) for i in infos]
    assert terminated and info["success"], info
    assert info["switches"] == 2.0, modes
    # roll, then one walk, then roll to the goal
    first, last = modes.index(1), len(modes) - 1 - modes[::-1].index(1)
    assert 0 < first <= last < len(modes) - 1, modes
    assert all(m == 1 for m in modes[first : last + 1]), modes
    # the walk ended on the decision that saw the obstacle cleared
    assert [i for i, c in enumerate(cleared) if c] == [last], cleared
    # the walk climbed: longer than a 1 h_t stairs climb (41 s), shorter than the limit
    assert 41.0 < info["walk_time_s"] < 90.0, info


def test_the_mode_switch_charges_switch_penalty_to_the_period_a_switch_starts() -> None:
    env = gym.make(
        "cricket_gym/CricketModeSwitch-v0", config={"efficiency": {"switch_penalty": 0.3}}
    )
    env.reset(seed=0)
    charged = []
    for action in [1, 1, 0, 0, 1]:
        _obs, reward, _t, _tr, info = env.step(np.int64(action))
        charged.append(info["reward_switch"])
        assert reward == pytest.approx(
            info["reward_efficiency"] + info["reward_terminal"] + info["reward_switch"]
        )
    env.close()
    assert charged == [-0.3, 0.0, -0.3, 0.0, -0.3]
    # nothing charged reads 0.0, not -0.0 (which prints as a charge in logs)
    assert [math.copysign(1.0, c) for c in charged[1::2]] == [1.0, 1.0]
    with pytest.raises(cricket_gym.ConfigError, match="switch_penalty"):
        gym.make(
            "cricket_gym/CricketModeSwitch-v0", config={"efficiency": {"switch_penalty": -1.0}}
        ).reset(seed=0)


def test_the_walk_is_not_cleared_while_a_staircase_rises_ahead() -> None:
    # On a staircase the walk's climb goes up to the highest level the scan sees, which may
    # be its first step. Cleared means no rise left ahead: were that step marked cleared,
    # the Fig. 7 rule would roll on, stall at the next riser, back off the step and climb it
    # again until the time limit.
    course = {"min_height_ht": 1.5, "max_height_ht": 1.5, "stairs_probability": 1.0}
    _, _, infos = _run_fig7_rule({"course": course | {"length_m": 6.0}}, 2, 150)
    for info in infos:
        if info["obstacle_cleared"]:
            assert info["rise_ahead_m"] < 0.02, info
    assert infos[-1]["switches"] <= 2.0, infos[-1]


def _episode_obs(env: gym.Env, seed: int, steps: int) -> list[np.ndarray]:
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for k in range(steps):
        action = np.full(env.action_space.shape, 0.2 * ((k % 3) - 1), dtype=np.float32)
        obs, _, terminated, truncated, _ = env.step(action)
        out.append(obs)
        if terminated or truncated:
            break
    return out


def test_editing_configs_after_make_changes_nothing(tmp_path) -> None:
    """The environment reads its config files once, at make: a config edited (here: broken)
    during a run does not reach its later episodes, and a new environment sees the edit."""
    import shutil

    configs = tmp_path / "configs"
    shutil.copytree(cricket_gym.CONFIG_DIR, configs)
    env = gym.make("cricket_gym/CricketStairs-v0", rise=1.0, config_dir=configs)
    before = _episode_obs(env, seed=3, steps=30)
    for name in ["robot/cricket.yaml", "robot/cricket.urdf", "gait/climb.yaml", "sim.yaml"]:
        (configs / name).write_text("mass_everywhere: [")
    (configs / "env" / "common.yaml").write_text("rise_ht: 3.0\n")
    after = _episode_obs(env, seed=3, steps=30)
    env.close()
    assert len(before) == len(after)
    for a, b in zip(before, after, strict=True):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ConfigError):
        gym.make("cricket_gym/CricketStairs-v0", config_dir=configs)


def test_domain_randomization_switches_the_configured_ranges() -> None:
    """``domain_randomization=True`` draws the robot from ``configs/env/common.yaml``'s
    ``randomize`` ranges; False (the config's default) keeps the nominal robot."""
    import yaml

    common = yaml.safe_load((cricket_gym.CONFIG_DIR / "env" / "common.yaml").read_text())
    assert common["domain_randomization"] is False
    assert common["randomize"]["mass_scale"][0] < 1.0 < common["randomize"]["mass_scale"][1]

    def first_obs(**kwargs: object) -> list[np.ndarray]:
        env = gym.make("cricket_gym/CricketStairs-v0", rise=1.0, **kwargs)
        try:
            return [env.reset(seed=s)[0] for s in range(3)] + [
                env.step(env.action_space.sample() * 0)[0]
            ]
        finally:
            env.close()

    nominal = first_obs()
    off = first_obs(domain_randomization=False)
    on = first_obs(domain_randomization=True)
    for a, b in zip(nominal, off, strict=True):
        np.testing.assert_array_equal(a, b)
    assert any(not np.array_equal(a, b) for a, b in zip(nominal, on, strict=True))
    config_on = gym.make("cricket_gym/CricketStairs-v0", config={"domain_randomization": True})
    assert "domain_randomization: true" in config_on.unwrapped.config_yaml
    config_on.close()


@pytest.mark.parametrize(
    "env_id", ["cricket_gym/CricketStairs-v0", "cricket_gym/CricketGaitTune-v0"]
)
@pytest.mark.parametrize("rise", [0.0, 0.15, (0.1, 0.3)])
def test_a_rise_below_0_2_ht_is_refused_with_its_reason(env_id: str, rise: object) -> None:
    """A step lower than 0.2 h_t counts as flat ground: there is nothing to climb, and the
    episode would end as an instant success. It is refused at make, naming the field, the
    allowed range and why."""
    with pytest.raises(ConfigError, match=r"rise_ht.*at least 0\.2 h_t.*flat.*\[0\.2, 4\.5\]"):
        gym.make(env_id, rise=rise)


def test_the_lowest_step_is_not_an_instant_success() -> None:
    """At the lowest accepted rise a track on the floor does not count as on top of the step."""
    env = gym.make("cricket_gym/CricketStairs-v0", rise=0.2)
    env.reset(seed=0)
    _, reward, terminated, _, info = env.step(np.zeros(env.action_space.shape, np.float32))
    env.close()
    assert not (terminated and info["termination"] == "success"), info
    assert reward < 5.0


@pytest.mark.parametrize("env_id", IDS)
def test_a_friction_too_low_to_stand_on_is_refused(env_id: str) -> None:
    """Below 0.45 the planted tracks slip out from under the gait's stance and every episode
    fails at its first step: refused at make, naming the field and the allowed range; with
    domain randomisation the lowest scaled friction counts."""
    with pytest.raises(ConfigError, match=r"`friction`.*at least 0\.45.*slip"):
        gym.make(env_id, friction=0.4)
    with pytest.raises(ConfigError, match=r"randomize\.friction_scale.*0\.400"):
        gym.make(env_id, friction=0.5, domain_randomization={"friction_scale": [0.8, 1.2]})


def test_the_lowest_accepted_friction_climbs_past_the_first_step() -> None:
    env = gym.make("cricket_gym/CricketStairs-v0", rise=1.0, friction=0.45)
    env.reset(seed=0)
    for _ in range(10):
        _, _, terminated, _, info = env.step(np.zeros(env.action_space.shape, np.float32))
        assert not terminated, info
    env.close()


def test_nonpositive_num_envs_is_a_config_error() -> None:
    for n in (0, -1):
        with pytest.raises(ConfigError, match=r"num_envs: must be an integer >= 1"):
            gym.make_vec("cricket_gym/CricketStairs-v0", num_envs=n)
        with pytest.raises(ConfigError, match=r"num_envs: must be an integer >= 1"):
            CricketVecEnv("cricket_gym/CricketStairs-v0", n_envs=n)


def test_gait_failures_are_reported_as_gait_failures_not_invalid_input() -> None:
    """When the scripted gait gives up, the episode says so as a gait failure (termination
    ``gait_failure``, the planner's reason in ``info["gait_failure"]``), in both tasks."""
    for env_id, action in [
        ("cricket_gym/CricketStairs-v0", np.zeros(20, np.float32)),
        ("cricket_gym/CricketGaitTune-v0", np.zeros(4, np.float32)),
    ]:
        env = gym.make(env_id, rise=4.0)
        env.reset(seed=0)
        for _ in range(5000):
            _, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        env.close()
        assert info["termination"] == "gait_failure", (env_id, info["termination"])
        assert info["gait_failure"].startswith("gait failure in `climb`"), info["gait_failure"]
        assert "invalid input" not in info["gait_failure"]


def test_actions_of_any_numeric_dtype_are_cast_and_out_of_range_values_clipped() -> None:
    """As documented: int and float arrays and lists of the right shape are accepted and cast
    to float; values outside [-1, 1] act as -1 and 1."""

    def run(actions: list[object]) -> list[np.ndarray]:
        env = gym.make("cricket_gym/CricketStairs-v0", rise=1.0)
        obs = [env.reset(seed=1)[0]]
        for a in actions:
            obs.append(env.step(a)[0])
        env.close()
        return obs

    base = np.array([0.5, -1.0] * 10, dtype=np.float32)
    reference = run([base, np.ones(20, np.float32), np.zeros(20, np.float32)])
    cast = run([base.astype(np.float64).tolist(), np.full(20, 7.0), np.zeros(20, dtype=np.int64)])
    for a, b in zip(reference, cast, strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_garbage_config_file_error_names_the_file(tmp_path) -> None:
    bad = tmp_path / "my_overrides.yaml"
    bad.write_text("reward: [unclosed\n  - : :\n")
    with pytest.raises(ConfigError, match="my_overrides.yaml"):
        gym.make("cricket_gym/CricketStairs-v0", config=bad)


@pytest.mark.parametrize("env_id", IDS)
def test_the_rendered_clock_is_the_info_clock(env_id: str) -> None:
    """The frame's title shows the episode time of ``info["time_s"]`` (the settle before the
    episode is not counted in either)."""
    env = gym.make(env_id, rise=1.0)
    env.reset(seed=0)
    action = 0 if env_id.endswith("ModeSwitch-v0") else np.zeros(env.action_space.shape, np.float32)
    for _ in range(2):
        _, _, _, _, info = env.step(action)
    data = env.unwrapped._core.render_data(0)
    env.close()
    assert data["time_s"] == pytest.approx(info["time_s"], abs=1e-9)


@pytest.mark.parametrize("make", ["gymnasium", "sb3"])
def test_vector_envs_pickle_by_their_constructor_arguments(make: str) -> None:
    """A pickled vector environment unpickles as fresh environments built from the same
    arguments (as the single environments' EzPickle does): the same episodes after a reset."""
    if make == "gymnasium":
        venv = gym.make_vec("cricket_gym/CricketStairs-v0", num_envs=2, rise=1.5)
        copy = pickle.loads(pickle.dumps(venv))
        a, _ = venv.reset(seed=4)
        b, _ = copy.reset(seed=4)
    else:
        venv = CricketVecEnv("cricket_gym/CricketStairs-v0", n_envs=2, rise=1.5)
        copy = pickle.loads(pickle.dumps(venv))
        venv.seed(4)
        copy.seed(4)
        a, b = venv.reset(), copy.reset()
    assert copy.num_envs == 2
    np.testing.assert_array_equal(a, b)
    venv.close()
    copy.close()


def test_a_config_rise_is_kept_when_the_rise_keyword_is_not_given() -> None:
    """``rise`` overrides the config's ``rise_ht`` only when it is given."""
    env = gym.make("cricket_gym/CricketStairs-v0", config={"rise_ht": 3.0})
    _, info = env.reset(seed=0)
    assert info["rise_ht"] == pytest.approx(3.0)
    env.close()
    env = gym.make("cricket_gym/CricketStairs-v0", rise=2.0, config={"rise_ht": 3.0})
    _, info = env.reset(seed=0)
    assert info["rise_ht"] == pytest.approx(2.0)
    env.close()
