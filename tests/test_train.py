"""Training, resuming, evaluating and the benchmark's tables."""

from __future__ import annotations

import csv
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cricket_gym import ConfigError
from cricket_gym.bench import read_log, tables_from_log, write_log, write_tables
from cricket_gym.evaluate import evaluate, fig7_rule, run_episodes, summarize, zero_policy
from cricket_gym.train import checkpoints, load_config, parse_config, train

STAIRS = "cricket_gym/CricketStairs-v0"
SMALL = f"""
{STAIRS}:
  n_envs: 2
  n_timesteps: 4096
  policy: MlpPolicy
  normalize: true
  n_steps: 64
  batch_size: 64
  n_epochs: 1
  policy_kwargs: {{net_arch: [16, 16], activation_fn: tanh}}
  learning_rate: lin_3e-4
cricket_gym:
  {STAIRS}:
    env_kwargs: {{rise: 1.0}}
    save_freq: 512
    eval_freq: 1024
    n_eval_episodes: 1
"""


def test_the_shipped_config_is_valid_for_every_env() -> None:
    from cricket_gym import CONFIG_DIR, ENV_IDS

    for env_id, *_ in ENV_IDS:
        cfg = load_config(CONFIG_DIR / "train" / "ppo.yml", env_id)
        assert cfg.n_timesteps > 0 and cfg.policy == "MlpPolicy"


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ({"n_envs": "two"}, "n_envs"),
        ({"bogus": 1}, "unknown key `bogus`"),
        ({"policy_kwargs": {"net_arch": [8], "activation_fn": "nn.ReLU"}}, "activation_fn"),
        ({"policy_kwargs": {"features_extractor_class": "x"}}, "features_extractor_class"),
        ({"policy_kwargs": "dict(net_arch=[8])"}, "policy_kwargs"),
        ({"learning_rate": "exp_1"}, "learning_rate"),
        ({"n_timesteps": 0}, "n_timesteps"),
        ({"policy": "CnnPolicy"}, "policy"),
        ({"env_kwargs": {"rise": 1}}, "ours go under"),
    ],
)
def test_bad_training_configs_name_the_key(entry: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse_config({STAIRS: entry}, STAIRS, "test")
    with pytest.raises(ConfigError, match="no hyperparameters"):
        parse_config({}, STAIRS, "test")


def _train_cmd(cfg: Path, run: Path) -> list[str]:
    return [
        sys.executable,
        "-m",
        "cricket_gym.cli",
        "train",
        "--config",
        str(cfg),
        "--run-dir",
        str(run),
        "--no-progress",
    ]


def test_train_interrupt_resume_and_evaluate(tmp_path: Path) -> None:
    cfg = tmp_path / "ppo.yml"
    cfg.write_text(SMALL)
    run = tmp_path / "run"
    proc = subprocess.Popen(_train_cmd(cfg, run), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 240
    while not checkpoints(run) and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
    assert checkpoints(run), proc.communicate()[1].decode()[-2000:]
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err.decode()[-2000:]
    before = checkpoints(run)
    last_steps = before[-1][0]
    assert 0 < last_steps < 4096
    assert (run / "config.yml").is_file() and (run / "tb").is_dir()
    for steps, path in before:
        assert path.with_name(path.stem + "_vecnormalize.pkl").is_file(), steps
    assert not list(run.rglob("*.tmp*")), "no half-written files"

    # Resume: continues from the newest checkpoint and loses none of the earlier ones.
    train(resume=run, progress_bar=False)
    after = checkpoints(run)
    assert {p for _, p in before} <= {p for _, p in after}
    assert after[-1][0] >= 4096
    assert (run / "final.zip").is_file() and (run / "final_vecnormalize.pkl").is_file()
    assert (run / "best" / "best_model.zip").is_file()

    summary, episodes = evaluate(run / "final.zip", episodes=2, seed=3)
    assert summary["episodes"] == 2 and len(episodes) == 2
    assert {"success_rate", "energy_per_m_mean", "energy_per_m_std", "time_s_mean"} <= set(summary)
    assert all(e.energy_j > 0 for e in episodes)
    # Evaluating a checkpoint finds the run's config above it.
    summary, _ = evaluate(after[0][1], episodes=1)
    assert summary["env_id"] == STAIRS

    with pytest.raises(ConfigError, match="already holds a run"):
        train(config=cfg, run_dir=run, progress_bar=False)


def test_evaluate_cli_json(tmp_path: Path) -> None:
    cfg = tmp_path / "ppo.yml"
    cfg.write_text(SMALL.replace("n_timesteps: 4096", "n_timesteps: 256"))
    run = tmp_path / "run"
    subprocess.run(_train_cmd(cfg, run), check=True, capture_output=True, timeout=300)
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "cricket_gym.cli",
            "evaluate",
            str(run / "final.zip"),
            "--episodes",
            "1",
            "--rise",
            "2",
            "--json",
        ],
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    )
    import json

    d = json.loads(out.stdout)
    assert d["episodes"] == 1 and d["episode_log"][0]["rise_ht"] == 2.0


def test_bench_tables_come_from_the_episode_log(tmp_path: Path) -> None:
    eps = run_episodes(
        STAIRS,
        zero_policy(STAIRS),
        [0, 1],
        name="scripted",
        env_kwargs={"rise": 1.0, "domain_randomization": True, "config": {"max_cycles": 2}},
    )
    eps += run_episodes(
        "cricket_gym/CricketModeSwitch-v0",
        fig7_rule(),
        [5],
        name="Fig. 7 rule",
        env_kwargs={"config": {"course": {"length_m": 3.0}}},
    )
    log = tmp_path / "bench_episodes.csv"
    write_log(log, eps)
    files = write_tables(tmp_path, log, tmp_path, "test")
    assert tmp_path / "bench_gait.csv" in files
    rows = read_log(log)
    gait, switch = tables_from_log(rows)
    with (tmp_path / "bench_gait.csv").open() as f:
        table = list(csv.DictReader(f))
    assert len(table) == 1 and table[0]["policy"] == "scripted"
    expect = summarize(eps[:2])
    assert math.isclose(float(table[0]["energy_per_m_mean"]), expect["energy_per_m_mean"])
    assert math.isclose(gait[0]["success_rate"], expect["success_rate"])
    assert switch[0]["policy"] == "Fig. 7 rule" and switch[0]["episodes"] == 1
    # Changing the log changes the table: nothing is typed in.
    rows[0]["energy_per_m"] *= 2
    gait2, _ = tables_from_log(rows)
    assert gait2[0]["energy_per_m_mean"] != gait[0]["energy_per_m_mean"]
    assert os.path.getsize(tmp_path / "bench_energy_by_rise.png") > 1000


def test_rl_zoo3_trains_a_cricket_gym_env(tmp_path: Path) -> None:
    """The README's zoo command, on a tiny config in the same format as configs/train/ppo.yml
    (without our activation-name shorthand, which the zoo does not know)."""
    cfg = tmp_path / "ppo.yml"
    text = SMALL.replace("n_timesteps: 4096", "n_timesteps: 256")
    cfg.write_text(text.replace(", activation_fn: tanh", ""))
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "rl_zoo3.train",
            "--algo",
            "ppo",
            "--env",
            STAIRS,
            "--gym-packages",
            "cricket_gym",
            "-conf",
            str(cfg),
            "-f",
            str(tmp_path / "logs"),
            "--eval-freq",
            "-1",
        ],
        check=False,
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert list((tmp_path / "logs" / "ppo").glob("*/*.zip"))


def test_evaluate_writes_a_video_of_a_pretrained_policy(tmp_path: Path) -> None:
    from cricket_gym import CONFIG_DIR

    model = CONFIG_DIR.parent / "training" / "pretrained" / "gait_tune.zip"
    video = tmp_path / "climb.mp4"
    summary, _ = evaluate(model, episodes=1, video=str(video))
    assert summary["env_id"] == "cricket_gym/CricketGaitTune-v0"
    assert video.is_file() and video.stat().st_size > 1000
    assert not (tmp_path / "climb_frames").exists()


def test_the_fig7_rule_starts_every_episode_afresh() -> None:
    """One rule object over several episodes (as the bench uses it): the same course gives
    the same episode the second time."""
    rule = fig7_rule()
    # The bench's fifth course: the rule switches to walking on it (on the first four it
    # rolls into a block and ends on body contact before any switch, or reaches the goal).
    a, b = run_episodes("cricket_gym/CricketModeSwitch-v0", rule, [10004, 10004], name="rule")
    assert a.switches >= 1
    assert (a.switches, a.energy_j, a.steps) == (b.switches, b.energy_j, b.steps)
