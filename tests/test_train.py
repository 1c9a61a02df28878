"""Training, resuming, evaluating and the benchmark's tables."""

from __future__ import annotations

import contextlib
import csv
import itertools
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import yaml

from cricket_gym import ConfigError
from cricket_gym.bench import read_log, tables_from_log, write_log, write_tables
from cricket_gym.evaluate import evaluate, fig7_rule, run_episodes, summarize, zero_policy
from cricket_gym.train import (
    CheckpointError,
    checkpoints,
    load_config,
    parse_config,
    train,
    verify_checkpoint,
)

STAIRS = "cricket_gym/CricketStairs-v0"
TOTAL = 2048  # n_timesteps of SMALL
SMALL = f"""
{STAIRS}:
  n_envs: 2
  n_timesteps: {TOTAL}
  policy: MlpPolicy
  normalize: true
  n_steps: 64
  batch_size: 64
  n_epochs: 1
  policy_kwargs: {{net_arch: [16, 16], activation_fn: tanh}}
  learning_rate: lin_3e-4
cricket_gym:
  {STAIRS}:
    env_kwargs: {{rise: 1.0, config: {{max_cycles: 2}}}}
    save_freq: 512
    checkpoint_every_s: 0
    eval_freq: 2048
    n_eval_episodes: 1
"""


def test_the_shipped_config_is_valid_for_every_env() -> None:
    from cricket_gym import CONFIG_DIR, ENV_IDS

    for env_id, *_ in ENV_IDS:
        cfg = load_config(CONFIG_DIR / "train" / "ppo.yml", env_id)
        assert cfg.n_timesteps > 0 and cfg.policy == "MlpPolicy"
        assert cfg.checkpoint_every_s == 300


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


@pytest.mark.parametrize("value", [-1, float("nan"), "300"])
def test_bad_checkpoint_every_s_names_the_key(value: object) -> None:
    doc = {STAIRS: {}, "cricket_gym": {STAIRS: {"checkpoint_every_s": value}}}
    with pytest.raises(ConfigError, match=f"cricket_gym.{STAIRS}.checkpoint_every_s"):
        parse_config(doc, STAIRS, "test")


def _train_cmd(cfg: Path | None, run: Path, *extra: str) -> list[str]:
    where = ["--config", str(cfg), "--run-dir", str(run)] if cfg is not None else []
    return [sys.executable, "-m", "cricket_gym.cli", "train", *where, "--no-progress", *extra]


@contextlib.contextmanager
def _training(cmd: list[str], log: Path) -> Iterator[subprocess.Popen[bytes]]:
    """A training process, with its output in ``log``; killed if the test leaves it running."""
    with log.open("wb") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT)
        try:
            yield proc
        finally:
            if proc.poll() is None:
                proc.kill()
            proc.wait(timeout=60)


def _wait_for_checkpoint(
    proc: subprocess.Popen[bytes], run: Path, log: Path, after: int = 0, count: int = 1
) -> list[int]:
    """Wait until the run has ``count`` checkpoints of more than ``after`` steps."""
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        steps = [s for s, _ in checkpoints(run) if s > after]
        if len(steps) >= count:
            return steps
        time.sleep(0.02)
    raise AssertionError(f"no checkpoint after {after} steps:\n{log.read_text()[-3000:]}")


def _rollout_log_steps(run: Path) -> list[list[int]]:
    """The steps at which each training process (oldest first) logged a rollout to
    TensorBoard (``time/fps``, written once per rollout)."""
    from tensorboard.backend.event_processing.event_file_loader import EventFileLoader

    files = sorted(
        (run / "tb" / "PPO_1").glob("events.out.tfevents.*"),
        key=lambda f: (int(f.name.split(".")[3]), f.stat().st_mtime),
    )
    tag = "time/fps"
    return [
        [e.step for e in EventFileLoader(str(f)).Load() for v in e.summary.value if v.tag == tag]
        for f in files
    ]


def test_a_killed_run_resumes_from_its_checkpoint_and_the_step_count_adds_up(
    tmp_path: Path,
) -> None:
    """SIGKILL after the first checkpoint, resume, SIGTERM, resume to the end: each
    checkpoint holds every rollout before its step count (n_epochs 1: one update per
    rollout), each resumed process goes on from its checkpoint's step count, the total is
    reached, and the TensorBoard logs of the processes join up without a gap."""
    from stable_baselines3 import PPO

    rollout = 64 * 2  # n_steps * n_envs
    cfg = tmp_path / "ppo.yml"
    cfg.write_text(SMALL.replace("eval_freq: 2048", "eval_freq: 1024"))
    run = tmp_path / "run"
    log = tmp_path / "train.log"
    with _training(_train_cmd(cfg, run), log) as proc:
        _wait_for_checkpoint(proc, run, log)
        proc.kill()
        assert proc.wait(timeout=60) == -signal.SIGKILL
    first = checkpoints(run)
    k1 = first[-1][0]
    assert all(s % 512 == 0 for s, _ in first), first
    for _, path in first:
        verify_checkpoint(path, normalized=True)
    model = PPO.load(first[-1][1], device="cpu")
    # Its name, its step count and its updates agree: the rollout that ended at k1 was
    # trained on before the checkpoint was written.
    assert model.num_timesteps == k1 and model._n_updates == k1 // rollout

    # Resume in a new process, then SIGTERM it: it stops at the next step and saves.
    with _training(_train_cmd(None, run, "--resume", str(run)), log) as proc:
        _wait_for_checkpoint(proc, run, log, after=k1)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=120) == 130, log.read_text()[-3000:]
    second = checkpoints(run)
    assert {p for _, p in first} <= {p for _, p in second}
    assert second[len(first)][0] == k1 + 512, "the cadence goes on from the checkpoint"
    k2 = second[-1][0]
    assert k2 > k1 + 512 and k2 % 2 == 0
    model = PPO.load(second[-1][1], device="cpu")
    assert model.num_timesteps == k2
    assert model._n_updates == (k2 - 1) // rollout, "the interrupted rollout is not trained"
    assert not list(run.rglob("*.tmp*")), "no half-written files"
    assert (run / "config.yml").is_file()

    # Resume to the end in this process.
    train(resume=run, progress_bar=False)
    after = checkpoints(run)
    assert {p for _, p in second} <= {p for _, p in after}
    final = PPO.load(run / "final.zip", device="cpu")
    rollouts_left = -(-(TOTAL - k2) // rollout)
    assert final.num_timesteps == after[-1][0] == k2 + rollouts_left * rollout >= TOTAL
    assert final._n_updates == (k2 - 1) // rollout + rollouts_left
    cadence = {512 * i for i in range(1, TOTAL // 512 + 1)}
    assert cadence <= {s for s, _ in after} <= cadence | {k2, final.num_timesteps}
    # One TensorBoard event file per process: each logs every rollout from the checkpoint it
    # started from to past the checkpoint that the next one resumed from.
    logged = _rollout_log_steps(run)
    assert len(logged) == 3
    assert logged[0] == list(range(rollout, logged[0][-1] + 1, rollout))
    assert logged[0][-1] >= k1
    assert logged[1] == list(range(k1 + rollout, (k2 - 1) // rollout * rollout + 1, rollout))
    assert logged[2] == list(range(k2 + rollout, final.num_timesteps + 1, rollout))
    assert (run / "final.zip").is_file() and (run / "final_vecnormalize.pkl").is_file()
    # The evaluation log goes on across the resume, and best/ holds the best of all of it.
    with np.load(run / "eval" / "evaluations.npz") as evals:
        assert list(evals["timesteps"]) == [1024, 2048]
        best_at = int(evals["timesteps"][np.argmax(evals["results"].mean(axis=1))])
    best = verify_checkpoint(run / "best" / "best_model.zip", normalized=True)
    assert best["num_timesteps"] == best_at

    # Evaluating a checkpoint finds the run's config above it.
    summary, episodes = evaluate(after[0][1], episodes=1, seed=3)
    assert summary["env_id"] == STAIRS and summary["episodes"] == len(episodes) == 1
    assert {"success_rate", "energy_per_m_mean", "energy_per_m_std", "time_s_mean"} <= set(summary)
    assert all(e.energy_j > 0 for e in episodes)

    with pytest.raises(ConfigError, match="already holds a run"):
        train(config=cfg, run_dir=run, progress_bar=False)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished run of 640 steps with save_freq 200 (checkpoints mid-rollout), trained in
    this process; tests that change it work on a copy."""
    tmp = tmp_path_factory.mktemp("short_run")
    cfg = tmp / "ppo.yml"
    cfg.write_text(SMALL.replace("save_freq: 512", "save_freq: 200"))
    return train(config=cfg, run_dir=tmp / "run", timesteps=640, progress_bar=False)


def _copy_run(run: Path, to: Path) -> Path:
    shutil.copytree(run, to)
    return to


def test_step_checkpoints_stay_at_multiples_of_save_freq_after_resume(
    short_run: Path, tmp_path: Path
) -> None:
    """Resuming at 640 steps (save_freq 200) goes on at 800, 1000, ..., not at 640 + 2 and
    every 200 after that."""
    run = _copy_run(short_run, tmp_path / "run")
    assert [s for s, _ in checkpoints(run)] == [200, 400, 600, 640]
    train(resume=run, timesteps=1536, progress_bar=False)
    assert [s for s, _ in checkpoints(run)] == [200, 400, 600, 640, 800, 1000, 1200, 1400, 1536]
    meta = yaml.safe_load((run / "config.yml").read_text())
    assert meta["hyperparameters"][STAIRS]["n_timesteps"] == 1536, "--timesteps is the new total"


def test_a_truncated_checkpoint_is_refused_and_resume_falls_back_to_the_previous_one(
    short_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = _copy_run(short_run, tmp_path / "run")
    assert [s for s, _ in checkpoints(run)] == [200, 400, 600, 640]
    ckpt = run / "checkpoints"
    zip640 = ckpt / "ppo_640_steps.zip"
    zip640.write_bytes(zip640.read_bytes()[: zip640.stat().st_size // 2])  # a kill mid-write
    pkl600 = ckpt / "ppo_600_steps_vecnormalize.pkl"
    data = bytearray(pkl600.read_bytes())
    data[len(data) // 2] ^= 0xFF  # one corrupted byte in the statistics
    pkl600.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match="ppo_640_steps.zip: truncated or corrupt"):
        verify_checkpoint(zip640)
    with pytest.raises(CheckpointError, match="ppo_600_steps_vecnormalize.pkl: truncated"):
        verify_checkpoint(ckpt / "ppo_600_steps.zip")
    verify_checkpoint(ckpt / "ppo_400_steps.zip", normalized=True)
    capsys.readouterr()

    train(resume=run, progress_bar=False)
    err = capsys.readouterr().err
    assert "refusing" in err and str(zip640) in err and str(pkl600) in err
    assert f"resuming from the previous intact checkpoint {ckpt / 'ppo_400_steps.zip'}" in err
    assert (ckpt / "ppo_640_steps.zip.corrupt").is_file()
    assert (ckpt / "ppo_600_steps_vecnormalize.pkl.corrupt").is_file()
    # From 400 steps: two rollouts of 128 to reach 640, the 600 checkpoint written afresh.
    assert [s for s, _ in checkpoints(run)] == [200, 400, 600, 656]
    for _, path in checkpoints(run):
        verify_checkpoint(path, normalized=True)
    assert (run / "final.zip").is_file()

    for _, path in checkpoints(run):
        path.write_bytes(b"")
    with pytest.raises(CheckpointError, match="no intact checkpoint"):
        train(resume=run, progress_bar=False)


def test_wall_time_checkpoints_are_written_without_the_step_cadence(tmp_path: Path) -> None:
    """With no step checkpoint due for a long time (save_freq 10^9), a run still writes one
    every checkpoint_every_s seconds, between rollouts, so a SIGKILL loses at most that."""
    cfg = tmp_path / "ppo.yml"
    text = SMALL.replace(f"n_timesteps: {TOTAL}", "n_timesteps: 1000000")
    text = text.replace("save_freq: 512", "save_freq: 1000000000")
    cfg.write_text(text.replace("checkpoint_every_s: 0", "checkpoint_every_s: 0.5"))
    run = tmp_path / "run"
    log = tmp_path / "train.log"
    with _training(_train_cmd(cfg, run), log) as proc:
        _wait_for_checkpoint(proc, run, log, count=2)
        proc.kill()
    found = checkpoints(run)
    assert len(found) >= 2
    for steps, path in found:
        assert steps % (64 * 2) == 0, "between rollouts"
        verify_checkpoint(path, normalized=True)
    times = [path.stat().st_mtime for _, path in found]
    assert all(b - a >= 0.45 for a, b in itertools.pairwise(times)), times


def test_evaluate_cli_json(short_run: Path) -> None:
    run = short_run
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
    text = SMALL.replace(f"n_timesteps: {TOTAL}", "n_timesteps: 256")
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
