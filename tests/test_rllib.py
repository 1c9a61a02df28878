"""Ray RLlib training (``cricket-gym train --engine rllib``, the ``distributed`` extra).

Every Ray process these tests start binds 127.0.0.1 only (checked from the listening sockets
of the processes, in /proc), sends no usage statistics and is stopped by the test. The budgets
are a few hundred environment steps: these tests check the plumbing, not learning.

Most tests run the command in a subprocess with a local Ray of its own. The tests that train
in this process share one local Ray (the ``local_ray`` fixture, started and stopped once),
which saves a Ray start per test.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

# Read by Ray when it is first imported, which may be in this process (the in-process tests):
# no usage statistics, and a local Ray binds 127.0.0.1.
os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")

import cricket_gym
from cricket_gym import ConfigError
from cricket_gym.rllib import (
    DEFAULT_CONFIG,
    NextStepVectorEnv,
    load_config,
    on_loopback,
    parse_config,
)

HAVE_RAY = importlib.util.find_spec("ray") is not None
needs_ray = pytest.mark.skipif(
    not HAVE_RAY, reason='Ray RLlib not installed (pip install -e ".[distributed]")'
)
STAIRS = "cricket_gym/CricketStairs-v0"
TUNE = "cricket_gym/CricketGaitTune-v0"
SWITCH = "cricket_gym/CricketModeSwitch-v0"
PRETRAINED = cricket_gym.CONFIG_DIR.parent / "training" / "pretrained"
ENV = {
    **os.environ,
    "RAY_USAGE_STATS_ENABLED": "0",
    "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0",
    "CRICKET_GYM_CONFIG_DIR": str(cricket_gym.CONFIG_DIR),
}
TINY = {
    STAIRS: {
        "timesteps": 200,
        "num_env_runners": 1,
        "envs_per_runner": 2,
        "normalize_obs": True,
        "env_kwargs": {"rise": 1.0},
        "train_batch_size": 100,
        "minibatch_size": 50,
        "num_epochs": 1,
        "model": {"fcnet_hiddens": [16, 16]},
        "checkpoint_every_iters": 1,
    }
}


def _cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "cricket_gym.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=ENV,
        check=False,
    )


def _tiny_config(tmp_path: Path, **over: Any) -> Path:
    import yaml

    doc = {STAIRS: {**TINY[STAIRS], **over}}
    path = tmp_path / "rllib_tiny.yml"
    path.write_text(yaml.safe_dump(doc))
    return path


# --- without Ray ----------------------------------------------------------------------


def test_nothing_of_ray_is_imported_unless_used() -> None:
    code = textwrap.dedent(
        """
        import sys
        import cricket_gym, cricket_gym.cli, cricket_gym.evaluate, cricket_gym.bench
        from cricket_gym.rllib import NextStepVectorEnv, load_config, DEFAULT_CONFIG
        load_config(DEFAULT_CONFIG, "cricket_gym/CricketStairs-v0")
        env = NextStepVectorEnv("cricket_gym/CricketStairs-v0", 2)
        env.reset(seed=0)
        env.step(env.action_space.sample())
        env.close()
        cricket_gym.cli.build_parser().parse_args(["train", "--engine", "rllib"])
        print(sorted(m for m in sys.modules if m == "ray" or m.startswith("ray.")))
        """
    )
    p = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=ENV, check=False
    )
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "[]"


def test_engine_rllib_without_ray_says_how_to_install(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    from cricket_gym.cli import main

    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    code = main(["train", "--engine", "rllib", "--run-dir", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 2
    assert "--engine rllib needs Ray RLlib" in err and 'pip install -e ".[distributed]"' in err
    assert not (tmp_path / "r").exists()


def test_rllib_flags_are_refused_with_the_sb3_engine(capsys: pytest.CaptureFixture[str]) -> None:
    from cricket_gym.cli import main

    assert main(["train", "--num-env-runners", "2"]) == 2
    assert "--num-env-runners is for --engine rllib" in capsys.readouterr().err


def test_the_committed_config_has_every_environment() -> None:
    for env_id, *_ in cricket_gym.ENV_IDS:
        cfg = load_config(DEFAULT_CONFIG, env_id)
        assert cfg.ppo["minibatch_size"] <= cfg.ppo["train_batch_size"]
        assert cfg.model["fcnet_hiddens"]


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ({"n_steps": 512}, r"unknown key `n_steps`.*expected one of .*train_batch_size"),
        ({"model": {"net_arch": [64]}}, r"unknown key `model.net_arch`.*fcnet_hiddens"),
        ({"lr": "fast"}, r"`lr` must be float, int, got 'fast'"),
        ({"num_epochs": True}, r"`num_epochs` must be int, got True"),
        ({"train_batch_size": 64, "minibatch_size": 128}, r"`minibatch_size` \(128\) must be <="),
        ({"gamma": 1.5}, r"`gamma` must be in \(0, 1\]"),
        ({"num_env_runners": -1}, r"`num_env_runners` must be >= 0"),
        ({"model": {"fcnet_activation": "sigmoid"}}, r"fcnet_activation` must be one of"),
        ({"model": {"fcnet_hiddens": [64, 0]}}, r"fcnet_hiddens` must be a list of layer sizes"),
    ],
)
def test_bad_config_keys_are_named(entry: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse_config({STAIRS: entry}, STAIRS, "rllib.yml")
    with pytest.raises(ConfigError, match=r"no RLlib hyperparameters for 'x'"):
        parse_config({STAIRS: {}}, "x", "rllib.yml")


def test_loopback_addresses() -> None:
    assert on_loopback(None) and on_loopback("127.0.0.1:6379") and on_loopback("localhost:1")
    assert not on_loopback("10.0.0.5:6379") and not on_loopback("head.cluster:6379")


def _replay(seed: int, actions: list[Any], **kwargs: Any) -> tuple[list[Any], list[float], str]:
    env = gym.make(STAIRS, **kwargs)
    obs, _ = env.reset(seed=seed)
    seen, rewards, end = [obs], [], ""
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        seen.append(obs)
        rewards.append(float(r))
        end = "terminated" if term else "truncated" if trunc else ""
    env.close()
    return seen, rewards, end


def test_next_step_env_gives_the_episodes_the_core_plays() -> None:
    """RLlib's NEXT_STEP convention on the native vector env: the ending step returns the last
    observation, the next one the new episode's first (reward 0, not ended); every episode
    replays identically in a single environment from its ``episode_seed``, terminations
    (absolute random actions end in body contact) and truncations alike."""
    kwargs = {"residual": False, "max_episode_steps": 30}
    env = NextStepVectorEnv(STAIRS, 3, **kwargs)
    obs, info = env.reset(seed=11)
    rng = np.random.default_rng(0)
    open_eps = [
        {"seed": int(info["episode_seed"][i]), "obs": [obs[i]], "acts": [], "rews": []}
        for i in range(3)
    ]
    done: list[dict[str, Any]] = []
    waiting = [False] * 3
    for _ in range(120):
        a = rng.uniform(-1, 1, size=(3, 20))
        obs, rew, term, trunc, info = env.step(a)
        for i in range(3):
            if waiting[i]:
                assert rew[i] == 0.0 and not term[i] and not trunc[i]
                open_eps[i] = {
                    "seed": int(info["episode_seed"][i]),
                    "obs": [obs[i]],
                    "acts": [],
                    "rews": [],
                }
                waiting[i] = False
                continue
            ep = open_eps[i]
            ep["acts"].append(a[i])
            ep["rews"].append(float(rew[i]))
            ep["obs"].append(obs[i])
            if term[i] or trunc[i]:
                ep["end"] = "terminated" if term[i] else "truncated"
                done.append(ep)
                waiting[i] = True
    env.close()
    assert {ep["end"] for ep in done} == {"terminated", "truncated"}
    assert len({ep["seed"] for ep in done}) == len(done)
    for ep in done:
        seen, rewards, end = _replay(ep["seed"], ep["acts"], **kwargs)
        assert end == ep["end"]
        assert rewards == ep["rews"]
        assert all(np.array_equal(x, y) for x, y in zip(seen, ep["obs"], strict=True))


# --- with Ray -------------------------------------------------------------------------


@needs_ray
def test_rllib_env_runner_sees_the_episodes_the_core_plays() -> None:
    """RLlib's own env runner over the native vector entry point (no Ray cluster needed):
    each finished episode it returns has the first observation, rewards and last observation
    of the same episode replayed in a single environment."""
    from cricket_gym.rllib import RLlibConfig, algo_config

    cfg = RLlibConfig(
        env_id=STAIRS,
        num_env_runners=0,
        envs_per_runner=2,
        normalize_obs=False,
        env_kwargs={"residual": False, "max_episode_steps": 40},
        model={"fcnet_hiddens": [8]},
    )
    from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner

    runner = SingleAgentEnvRunner(config=algo_config(cfg, seed=3))
    try:
        episodes = runner.sample(num_timesteps=400, random_actions=True)
        assert type(runner.env.unwrapped).__name__ == "NextStepVectorEnv"
    finally:
        runner.stop()
    finished = [e for e in episodes if e.is_done]
    assert len(finished) >= 4
    assert {bool(e.is_terminated) for e in finished} == {True, False}
    for e in finished:
        seed = int(e.get_infos(0)["episode_seed"])
        actions = [e.get_actions(k) for k in range(len(e))]
        seen, rewards, end = _replay(seed, actions, residual=False, max_episode_steps=40)
        assert end == ("terminated" if e.is_terminated else "truncated")
        assert np.allclose(rewards, e.get_rewards(), rtol=0, atol=1e-6)
        assert np.array_equal(seen[0], e.get_observations(0))
        assert np.array_equal(seen[-1], e.get_observations(-1))


def _tree(pids: set[int]) -> set[int]:
    """``pids`` and all their descendants, from /proc."""
    children: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(d.name))
    out, todo = set(), list(pids)
    while todo:
        p = todo.pop()
        if p not in out:
            out.add(p)
            todo += children.get(p, [])
    return out


def _listening(pids: set[int]) -> list[str]:
    """The local addresses of every listening TCP socket of ``pids`` (from /proc/net)."""
    inodes: set[str] = set()
    for pid in pids:
        with_fd = Path(f"/proc/{pid}/fd")
        try:
            for fd in with_fd.iterdir():
                target = os.readlink(fd)
                if target.startswith("socket:["):
                    inodes.add(target[8:-1])
        except OSError:
            continue
    found = []
    for table, v6 in (("/proc/net/tcp", False), ("/proc/net/tcp6", True)):
        for line in Path(table).read_text().splitlines()[1:]:
            f = line.split()
            if f[3] != "0A" or f[9] not in inodes:  # 0A: LISTEN
                continue
            host, port = f[1].split(":")
            if v6:
                words = [host[i : i + 8] for i in range(0, 32, 8)]
                raw = b"".join(bytes.fromhex(w)[::-1] for w in words)
                addr = (
                    ".".join(str(b) for b in raw[12:])
                    if raw[:12] == b"\0" * 10 + b"\xff\xff"
                    else raw.hex()
                )
            else:
                addr = ".".join(str(b) for b in bytes.fromhex(host)[::-1])
            found.append(f"{addr}:{int(port, 16)}")
    return found


CLUSTER = textwrap.dedent(
    """
    import json, sys
    from ray.cluster_utils import Cluster
    cluster = Cluster(initialize_head=True, head_node_args={
        "num_cpus": 1, "node_ip_address": "127.0.0.1", "include_dashboard": False,
        "object_store_memory": 100 * 2**20})
    worker = cluster.add_node(num_cpus=1, node_ip_address="127.0.0.1",
                              object_store_memory=100 * 2**20)
    cluster.wait_for_nodes()
    print(json.dumps({"address": cluster.address, "head": cluster.head_node.node_id,
                      "worker": worker.node_id}), flush=True)
    for line in sys.stdin:
        if line.strip() == "kill-worker":
            cluster.remove_node(worker, allow_graceful=False)
            print("killed", flush=True)
    cluster.shutdown()
    """
)


@pytest.fixture(scope="module")
def two_nodes() -> Iterator[dict[str, Any]]:
    """A two-node Ray cluster on this machine (``ray.cluster_utils.Cluster``: a head and a
    worker node of one CPU each, on 127.0.0.1), stopped at the end."""
    if not HAVE_RAY:
        pytest.skip("Ray RLlib not installed")
    tmp = tempfile.mkdtemp(prefix="cg-ray-", dir="/tmp")  # Ray's socket paths must be short
    proc = subprocess.Popen(
        [sys.executable, "-c", CLUSTER],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env={**ENV, "RAY_TMPDIR": tmp},
        start_new_session=True,
    )
    assert proc.stdout is not None and proc.stdin is not None
    line = proc.stdout.readline()
    assert line, "the cluster did not start"
    info = {**json.loads(line), "proc": proc}
    try:
        yield info
    finally:
        pids = _tree({proc.pid})
        proc.stdin.close()
        proc.stdout.close()
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
        for pid in pids:  # anything of this cluster still running
            try:
                os.kill(pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        subprocess.run(["rm", "-rf", tmp], check=False)


@pytest.fixture(scope="module")
def stairs_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny CricketStairs-v0 RLlib run (200 steps, a checkpoint per iteration), trained once
    by the command with a local Ray of its own."""
    if not HAVE_RAY:
        pytest.skip("Ray RLlib not installed")
    tmp = tmp_path_factory.mktemp("stairs")
    run = tmp / "run"
    cfg = _tiny_config(tmp)
    p = _cli(
        "train", "--engine", "rllib", "--config", str(cfg), "--run-dir", str(run), "--no-progress"
    )
    assert p.returncode == 0, p.stderr[-3000:]
    return run


@needs_ray
def test_local_train_evaluate_and_resume(stairs_run: Path) -> None:
    """Without --address a local Ray starts and stops with the command; the run folder,
    evaluation with the same JSON keys as an SB3 model, and --resume to a larger total."""
    run = stairs_run
    meta = (run / "config.yml").read_text()
    assert "engine: rllib" in meta and "train_batch_size: 100" in meta
    assert list((run / "tb").rglob("events.out.tfevents.*"))
    assert sorted(c.name for c in (run / "checkpoints").iterdir()) == [
        "iter_000001_steps_100",
        "iter_000002_steps_200",
    ]
    placement = json.loads((run / "placement.json").read_text())
    assert [r["node_ip"] for r in placement] == ["127.0.0.1"]
    assert json.loads((run / "final.json").read_text())["engine"] == "rllib"

    e = _cli("evaluate", str(run), "--episodes", "1", "--json", "--rise", "1.0")
    assert e.returncode == 0, e.stderr[-3000:]
    summary = json.loads(e.stdout)
    from cricket_gym.evaluate import Episode, summarize

    assert set(summary) == {"model", "env_id", "episode_log", *summarize([])}
    assert set(summary["episode_log"][0]) == set(Episode.__dataclass_fields__)
    assert summary["env_id"] == STAIRS and summary["episodes"] == 1

    r = _cli(
        "train", "--engine", "rllib", "--resume", str(run), "--timesteps", "300", "--no-progress"
    )
    assert r.returncode == 0, r.stderr[-3000:]
    assert "resuming from" in r.stderr and "(200 steps)" in r.stderr
    assert (run / "checkpoints" / "iter_000003_steps_300").is_dir()


@needs_ray
def test_bench_runs_an_rllib_stairs_model_beside_an_sb3_one(
    stairs_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``cricket-gym bench --models DIR`` with ``DIR/stairs/`` an RLlib run and
    ``DIR/gait_tune.zip`` the pretrained stable-baselines3 model, on the smallest budget the
    command takes (one seed per cell, one course): the RLlib policy's rows are in the episode
    log and the gait table at every rise, on the same seeded episodes and with the same keys
    as the SB3 model's."""
    from cricket_gym.bench import HELD_OUT_HT, RISES_HT, read_log
    from cricket_gym.cli import main

    models = tmp_path / "models"
    models.mkdir()
    (models / "stairs").symlink_to(stairs_run.resolve(), target_is_directory=True)
    for f in PRETRAINED.glob("gait_tune*"):
        (models / f.name).symlink_to(f.resolve())
    out = tmp_path / "bench"
    code = main(
        ["bench", "--models", str(models), "--seeds", "1", "--courses", "1", "--out", str(out)]
    )
    err = capsys.readouterr().err
    assert code == 0, err[-3000:]
    assert "residual PPO skipped" not in err and "gait-tuning PPO skipped" not in err

    log = read_log(out / "bench_episodes.csv")
    rllib = [r for r in log if r["policy"] == "residual PPO"]
    sb3 = [r for r in log if r["policy"] == "gait-tuning PPO"]
    assert len(rllib) == len(sb3) == len(RISES_HT + HELD_OUT_HT)
    assert {r["env_id"] for r in rllib} == {STAIRS}
    assert [(r["rise_ht"], r["seed"]) for r in rllib] == [(r["rise_ht"], r["seed"]) for r in sb3]
    assert all(set(r) == set(sb3[0]) for r in rllib + sb3)
    assert all(r["steps"] > 0 and r["time_s"] > 0 for r in rllib)

    with (out / "bench_gait.csv").open() as f:
        table = list(csv.DictReader(f))
    by_policy: dict[str, list[dict[str, str]]] = {}
    for row in table:
        by_policy.setdefault(row["policy"], []).append(row)
    assert set(by_policy) == {"scripted", "residual PPO", "gait-tuning PPO"}
    rises = sorted(RISES_HT + HELD_OUT_HT)
    for rows in by_policy.values():
        assert [float(r["rise_ht"]) for r in rows] == rises
        assert all(set(r) == set(by_policy["gait-tuning PPO"][0]) for r in rows)
        assert all(r["episodes"] == "1" for r in rows)
    assert "residual PPO" in (out / "bench_gait.md").read_text()


@needs_ray
def test_two_node_cluster_trains_on_both_nodes_on_loopback(
    two_nodes: dict[str, Any], tmp_path: Path
) -> None:
    run = tmp_path / "run"
    cfg = _tiny_config(tmp_path, num_env_runners=2, timesteps=400, train_batch_size=200)
    driver = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "cricket_gym.cli",
            "train",
            "--engine",
            "rllib",
            "--config",
            str(cfg),
            "--run-dir",
            str(run),
            "--address",
            two_nodes["address"],
            "--no-progress",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )
    # While it trains: every listening socket of the cluster and the driver is on loopback.
    deadline = time.monotonic() + 240
    while not (run / "placement.json").is_file() and driver.poll() is None:
        assert time.monotonic() < deadline, "no env runner started"
        time.sleep(0.5)
    addrs = _listening(_tree({two_nodes["proc"].pid, driver.pid}))
    _, err = driver.communicate(timeout=300)
    assert driver.returncode == 0, err[-3000:]
    assert addrs and all(a.startswith("127.0.0.1:") for a in addrs), addrs
    placement = json.loads((run / "placement.json").read_text())
    assert len(placement) == 2
    assert {r["node_id"] for r in placement} == {two_nodes["head"], two_nodes["worker"]}
    assert {r["node_ip"] for r in placement} == {"127.0.0.1"}
    print("two-node placement:", json.dumps(placement))
    assert (run / "checkpoints" / "iter_000002_steps_400").is_dir()
    e = _cli(
        "evaluate", str(run / "checkpoints" / "iter_000002_steps_400"), "--episodes", "1", "--json"
    )
    assert e.returncode == 0, e.stderr[-3000:]
    assert json.loads(e.stdout)["episodes"] == 1


@needs_ray
def test_killing_a_worker_node_mid_training(two_nodes: dict[str, Any], tmp_path: Path) -> None:
    """The worker node dies after the first checkpoint: training goes on with the runner that
    is left or stops with a message naming the failure; either way the last checkpoint
    restores and training finishes on a local Ray."""
    run = tmp_path / "run"
    cfg = _tiny_config(tmp_path, num_env_runners=2, timesteps=1000, train_batch_size=200)
    driver = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "cricket_gym.cli",
            "train",
            "--engine",
            "rllib",
            "--config",
            str(cfg),
            "--run-dir",
            str(run),
            "--address",
            two_nodes["address"],
            "--no-progress",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )
    deadline = time.monotonic() + 240
    while not list((run / "checkpoints").glob("iter_*")) and driver.poll() is None:
        assert time.monotonic() < deadline, "no checkpoint written"
        time.sleep(0.2)
    proc = two_nodes["proc"]
    proc.stdin.write("kill-worker\n")
    proc.stdin.flush()
    assert proc.stdout.readline().strip() == "killed"
    try:
        _, err = driver.communicate(timeout=300)
    except subprocess.TimeoutExpired:
        driver.kill()
        _, err = driver.communicate()
        pytest.fail(f"training neither went on nor stopped after the node died: {err[-2000:]}")
    print("after the kill: exit", driver.returncode, err.strip().splitlines()[-1:])
    if driver.returncode != 0:
        assert "cricket-gym train:" in err, err[-3000:]
    r = _cli(
        "train",
        "--engine",
        "rllib",
        "--resume",
        str(run),
        "--num-env-runners",
        "1",
        "--no-progress",
    )
    assert r.returncode == 0, r.stderr[-3000:]
    assert (run / "final.json").is_file()


# --- in this process, on one shared local Ray -----------------------------------------


#: RLlib registers its env wrapper with Gymnasium once per algorithm built in the process.
rllib_again = pytest.mark.filterwarnings(
    "ignore:.*Overriding environment rllib-single-agent-env-v0:UserWarning"
)


def _loopback_only() -> None:
    """Every listening socket of this process and its descendants is on 127.0.0.1."""
    addrs = _listening(_tree({os.getpid()}))
    assert addrs and all(a.startswith("127.0.0.1:") for a in addrs), addrs


@pytest.fixture(scope="module")
def local_ray() -> Iterator[Any]:
    """A local Ray in this process (``ray_session``: bound to 127.0.0.1, no dashboard, no
    usage statistics), which the commands run here join instead of starting their own;
    stopped at the end of the module."""
    if not HAVE_RAY:
        pytest.skip("Ray RLlib not installed")
    from cricket_gym.rllib import ray_session, require_ray

    require_ray(local=True)
    from ray._private import ray_constants

    if ray_constants.ENABLE_RAY_CLUSTER:
        pytest.fail(
            "Ray was imported before RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0 was set; a local Ray "
            "would bind the machine's address"
        )
    with ray_session(None, num_cpus=2) as ray:
        yield ray


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


@needs_ray
@rllib_again
def test_ctrl_c_saves_a_checkpoint_that_resume_continues_from(
    local_ray: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Ctrl-C (SIGINT to the command's process group, as a terminal sends it) once the first
    iteration of a run with a far larger budget has finished, with a remote env runner: the
    iteration under way finishes, its checkpoint is written, the command's local Ray stops
    with it and it exits with 130 within a minute; the checkpoint loads as a policy and
    ``--resume`` continues from its step count."""
    from cricket_gym.cli import main
    from cricket_gym.rllib import checkpoint_policy, checkpoints

    run = tmp_path / "run"
    budget = 1_000_000
    cfg = _tiny_config(
        tmp_path, timesteps=budget, checkpoint_every_iters=budget, checkpoint_every_s=0
    )
    err_path = tmp_path / "stderr.txt"
    with err_path.open("w") as err_file:
        driver = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "cricket_gym.cli",
                "train",
                "--engine",
                "rllib",
                "--config",
                str(cfg),
                "--run-dir",
                str(run),
            ],
            stdout=subprocess.PIPE,
            stderr=err_file,
            text=True,
            env=ENV,
            start_new_session=True,
        )
    try:
        started = re.compile(rf"\b[1-9]\d*/{budget}\b")  # the progress bar past 0 steps
        deadline = time.monotonic() + 240
        while not started.search(err_path.read_text()):
            assert driver.poll() is None, err_path.read_text()[-3000:]
            assert time.monotonic() < deadline, "no training iteration finished"
            time.sleep(0.2)
        ray_pids = _tree({driver.pid}) - {driver.pid}
        os.killpg(driver.pid, signal.SIGINT)
        out, _ = driver.communicate(timeout=60)
    finally:
        if driver.poll() is None:
            os.killpg(driver.pid, signal.SIGKILL)
            driver.wait()
    err = err_path.read_text()
    assert driver.returncode == 130, err[-3000:]
    assert "SIGINT: stopping at the next step" in err and "Traceback" not in err, err[-3000:]
    found = checkpoints(run)
    assert len(found) == 1, found
    steps, ckpt = found[0]
    assert 100 <= steps < budget and ckpt.name.endswith(f"_steps_{steps}")
    assert f"interrupted at {steps} steps; resume with --resume {run}" in out
    assert not (run / "final").exists() and not (run / "final.json").exists()
    assert not list((run / "checkpoints").glob(".*.tmp"))
    deadline = time.monotonic() + 30
    while alive := [p for p in ray_pids if _running(p)]:
        assert time.monotonic() < deadline, f"processes of the command's Ray left: {alive}"
        time.sleep(0.5)

    policy, side = checkpoint_policy(ckpt)
    assert side == {"env_id": STAIRS, "env_kwargs": {"rise": 1.0}}
    env = gym.make(STAIRS, rise=1.0)
    obs, info = env.reset(seed=0)
    assert env.action_space.contains(policy(obs, info))
    env.close()

    code = main(
        [
            "train",
            "--engine",
            "rllib",
            "--resume",
            str(run),
            "--timesteps",
            str(steps + 100),
            "--num-env-runners",
            "0",
            "--no-progress",
        ]
    )
    err = capsys.readouterr().err
    assert code == 0, err[-3000:]
    assert f"resuming from {ckpt} ({steps} steps)" in err
    assert [s for s, _ in checkpoints(run)] == [steps, steps + 100]
    assert (run / "final.json").is_file()
    _loopback_only()


@needs_ray
@rllib_again
@pytest.mark.parametrize("env_id", [TUNE, SWITCH])
def test_every_other_environment_trains_and_evaluates(
    env_id: str, local_ray: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``train --engine rllib --env ID`` for the ids other than CricketStairs-v0, on the
    smallest budget: one iteration of one step of the two-simulation native vector
    environment (sampled in the driver), then ``evaluate`` on one episode."""
    import yaml

    from cricket_gym.cli import main
    from cricket_gym.evaluate import Episode, summarize

    entry = {
        "timesteps": 2,
        "num_env_runners": 0,
        "envs_per_runner": 2,
        "normalize_obs": True,
        "train_batch_size": 2,
        "minibatch_size": 2,
        "num_epochs": 1,
        "model": {"fcnet_hiddens": [8]},
        "checkpoint_every_iters": 1,
    }
    cfg = tmp_path / "rllib_one.yml"
    cfg.write_text(yaml.safe_dump({env_id: entry}))
    run = tmp_path / "run"
    code = main(
        [
            "train",
            "--engine",
            "rllib",
            "--env",
            env_id,
            "--config",
            str(cfg),
            "--run-dir",
            str(run),
            "--no-progress",
        ]
    )
    assert code == 0, capsys.readouterr().err[-3000:]
    assert [c.name for c in (run / "checkpoints").iterdir()] == ["iter_000001_steps_2"]
    assert json.loads((run / "final.json").read_text())["env_id"] == env_id
    capsys.readouterr()

    code = main(["evaluate", str(run), "--episodes", "1", "--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err[-3000:]
    summary = json.loads(captured.out)
    assert summary["env_id"] == env_id and summary["episodes"] == 1
    assert set(summary) == {"model", "env_id", "episode_log", *summarize([])}
    assert set(summary["episode_log"][0]) == set(Episode.__dataclass_fields__)
    assert summary["episode_log"][0]["steps"] > 0
    _loopback_only()
