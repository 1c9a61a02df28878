"""Episode recordings (cricket_gym.replay.record), the replay server and the live view
(cricket_gym.replay.viewer, .live), and both in a real headless Chromium."""

from __future__ import annotations

import json
import os
import re
import shutil
import threading
import time
import urllib.error
import urllib.request
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import cricket_gym  # noqa: F401  (registers the ids)
from cricket_gym import ConfigError, cli
from cricket_gym.evaluate import fig7_rule, run_episodes, zero_policy
from cricket_gym.replay import RecordEpisode, Recording, RecordingError, load_recording
from cricket_gym.replay.record import convex_hull, record_episode

STAIRS = "cricket_gym/CricketStairs-v0"
MODE = "cricket_gym/CricketModeSwitch-v0"


@pytest.fixture(scope="module")
def climb_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 2 h_t climb recorded by ``cricket-gym climb --record`` (a name without .npz: the
    file is written as given)."""
    d = tmp_path_factory.mktemp("climb")
    rc = cli.main(
        [
            "climb",
            "--rise",
            "2",
            "--sweep",
            "0",
            "--jobs",
            "2",
            "--out",
            str(d / "out"),
            "--record",
            str(d / "climb2"),
        ]
    )
    assert rc == 0
    return d / "climb2"


@pytest.fixture(scope="module")
def climb(climb_file: Path) -> Recording:
    return load_recording(climb_file)


@pytest.fixture(scope="module")
def course(tmp_path_factory: pytest.TempPathFactory) -> Recording:
    """A mode-switch course (seed 0: rolls, walks over its blocks, reaches the goal) under
    the Fig. 7 rule."""
    path = tmp_path_factory.mktemp("course") / "course.npz"
    record_episode(MODE, fig7_rule(), path, seed=0)
    return load_recording(path)


# --------------------------------------------------------------------------------------
# What a recording holds


def test_climb_recording_has_every_control_step(climb_file: Path, climb: Recording) -> None:
    assert climb_file.is_file() and not climb_file.with_suffix(".npz").exists()
    m = climb.meta
    assert m["env_id"] == STAIRS and m["complete"] and m["success"]
    assert m["termination"] == "success"
    assert m["env_kwargs"]["rise"] == 2.0
    n = climb.n_frames
    assert n > 1500  # a 2 h_t climb takes about 40 s of 20 ms steps
    assert np.allclose(np.diff(climb.time_s), 0.02, atol=1e-9)
    assert climb["link_pos"].shape == (n, 17, 3) and climb["link_quat"].shape == (n, 17, 4)
    # The body ends on the step (0.2 m up) after moving about 1 m forward.
    body = climb.link_names.index("body")
    assert climb["link_pos"][-1, body, 2] > climb["link_pos"][0, body, 2] + 0.15
    assert climb["link_pos"][-1, body, 0] > climb["link_pos"][0, body, 0] + 0.5
    # The terrain is the one step of 2 h_t (0.2 m) the climb ran on, and the URDF is there.
    assert climb.terrain.shape == (1, 7) and climb.terrain[0, 5] == pytest.approx(0.2)
    assert "<robot" in climb.urdf and climb.meta["urdf_path"].endswith("cricket.urdf")
    assert "rise_ht: 2.0" in climb.config_yaml


def test_joint_angles_and_belt_speeds_agree_with_the_observation(climb: Recording) -> None:
    names = climb.meta["obs_names"]
    q_obs = climb["obs"][:, [names.index(f"q_{i}") for i in range(16)]]
    # Recovered from the link poses through the URDF's joint frames (the impulse joints
    # have a few mm of play, hence a few mrad); the recording's angles are continuous in
    # time, the observation's wrapped into (-pi, pi].
    d = (climb["q"] - q_obs + np.pi) % (2 * np.pi) - np.pi
    assert np.abs(d).max() < 0.02
    belt_obs = climb["obs"][:, [names.index(f"track_speed_{i}") for i in range(4)]]
    assert np.array_equal(climb["belt_speed_m_s"], belt_obs)
    assert np.abs(belt_obs).max() > 0.1  # the climb drives its belts


def test_energy_by_leg_adds_up_to_the_total(climb: Recording) -> None:
    assert climb.meta["actuator_log_covers_steps"]
    assert climb.meta["actuator_energy_rel_error"] < 1e-9
    total = climb["energy_j"][-1]
    assert total > 100
    assert climb["leg_energy_j"][-1].sum() == pytest.approx(total, rel=1e-6)
    dt = np.diff(climb.time_s, prepend=climb.time_s[0])
    assert (climb["power_w"] * dt).sum() == pytest.approx(total, rel=1e-6)
    # Every leg works: its joints and its track.
    assert np.all(climb["leg_energy_j"][-1] > 0.1 * total / 4)
    leg = climb["joint_power_w"][:, 0:4].sum(axis=1) + climb["track_power_w"][:, 0]
    assert np.allclose(leg[1:], climb["leg_power_w"][1:, 0], rtol=1e-5)


def test_reward_terms_add_up_and_phase_is_recorded(climb: Recording) -> None:
    terms = [k for k in climb.arrays if k.startswith("info_reward_")]
    assert len(terms) == 5
    total = sum(climb[k] for k in terms)
    assert np.allclose(total[1:], climb["reward"][1:], atol=1e-9)
    assert set(np.unique(climb["info_phase"][1:])) >= {1.0, 2.0, 3.0}


def test_contacts_support_polygon_and_margin(climb: Recording) -> None:
    pts, which = climb["contact_points"], climb["contact_track"]
    has = ~np.isnan(pts[..., 0])
    assert np.array_equal(has, which >= 0)
    assert which.max() <= 3
    # A track with contact points is a track in contact, for most rows (the two come from
    # the same contacts; a point near two tracks can be assigned to either).
    agree = []
    for i in range(1, climb.n_frames, 25):
        tracks = set(which[i][which[i] >= 0].tolist())
        agree.append(tracks <= set(np.flatnonzero(climb["track_contact"][i]).tolist()))
    assert np.mean(agree) > 0.9
    # Where the margin is clearly positive the COM projects inside the support polygon.
    inside = []
    for i in np.flatnonzero(climb["stability_margin_m"] > 0.02)[::40]:
        poly = climb["support_polygon"][i]
        poly = poly[~np.isnan(poly[:, 0])].astype(np.float64)
        assert len(poly) >= 3
        assert np.allclose(convex_hull(poly), poly, atol=1e-6)  # counter-clockwise hull
        c = climb["com"][i, :2].astype(np.float64)
        edges = np.roll(poly, -1, axis=0) - poly
        cross = edges[:, 0] * (c[1] - poly[:, 1]) - edges[:, 1] * (c[0] - poly[:, 0])
        inside.append(bool(np.all(cross >= 0)))
    assert inside and all(inside)


def _static_rows(rec: Recording) -> np.ndarray:
    """The rows where the COM's vertical acceleration is under 0.5 m/s² (5 % of g)."""
    z = rec["com"][:, 2].astype(np.float64)
    az = np.abs(z[2:] - 2 * z[1:-1] + z[:-2]) / np.diff(rec.time_s)[1:] ** 2
    return 1 + np.flatnonzero(az < 0.5)


def test_contact_forces_carry_the_weight(climb: Recording) -> None:
    from cricket_gym.replay.viewer import FORCE_MIN_N

    force = climb["track_force_n"].astype(np.float64)
    cop = climb["track_cop_m"].astype(np.float64)
    n = climb.n_frames
    assert force.shape == (n, 4, 3) and cop.shape == (n, 4, 3)
    assert np.isfinite(force).all() and np.isfinite(cop).all()
    mass = sum(float(m) for m in re.findall(r'<mass value="([^"]+)"', climb.urdf))
    assert mass == pytest.approx(22.6)
    # On static frames the loaded tracks' vertical forces carry the weight.
    static = _static_rows(climb)
    assert len(static) > n // 2
    loaded = np.linalg.norm(force, axis=2) >= FORCE_MIN_N
    fz = np.where(loaded, force[..., 2], 0.0)[static].sum(axis=1)
    assert np.abs(fz / (mass * 9.81) - 1).max() < 0.15
    # The terrain pushes: upward on every loaded track. The gait lifts each track at some
    # point; a track that carried nothing has zero force and its centre of pressure zeros.
    assert np.all(force[..., 2][loaded] > 0)
    unloaded = np.all(force == 0, axis=2)
    assert unloaded[1:].any(axis=0).all()
    assert np.all(cop[unloaded] == 0)
    # A loaded track's centre of pressure is where its contact points are.
    pts, which = climb["contact_points"], climb["contact_track"]
    dist = [
        np.linalg.norm(pts[i][which[i] == k] - cop[i, k], axis=1).min()
        for i in range(1, n, 10)
        for k in range(4)
        if loaded[i, k] and (which[i] == k).any()
    ]
    assert len(dist) > 100 and np.median(dist) < 0.01


def test_mode_switch_course_has_one_row_per_decision(course: Recording) -> None:
    m = course.meta
    assert m["env_id"] == MODE and m["complete"]
    steps = np.diff(course.time_s)
    assert np.allclose(steps[:-1], 1.0, atol=1e-6) and 0 < steps[-1] <= 1.0 + 1e-6  # goal
    assert len(course.terrain) >= 2  # the course's blocks
    assert set(np.unique(course["info_mode"])) == {0.0, 1.0}  # it rolled and walked
    # The actuator log covers only the last control step of each 1 s decision: power per
    # leg (of that step) is there, cumulative energy per leg is not.
    assert not m["actuator_log_covers_steps"]
    assert course.get("leg_energy_j") is None and course.get("leg_power_w") is not None
    assert course["energy_j"][-1] > course["energy_j"][1] > 0
    assert np.isfinite(course["track_force_n"]).all() and np.isfinite(course["track_cop_m"]).all()
    # Total power is each decision's energy over its second, so it adds up to the total.
    dt = np.diff(course.time_s, prepend=course.time_s[0])
    assert (course["power_w"] * dt).sum() == pytest.approx(course["energy_j"][-1], rel=1e-6)
    # Belt speeds from the track motors' pulley speed: about 0.2 m/s while rolling.
    rolling = course["info_mode"] == 0
    assert np.median(np.abs(course["belt_speed_m_s"][rolling][1:])) == pytest.approx(0.2, abs=0.05)


def test_size_per_simulated_minute(climb_file: Path, climb: Recording) -> None:
    per_minute = climb_file.stat().st_size / (climb.duration_s / 60)
    assert per_minute < 5e6  # measured 3.3 MB (docs/replay.md)


# --------------------------------------------------------------------------------------
# Writing and reading


def test_record_episode_wrapper_writes_the_first_episode(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "short.rec"
    env = RecordEpisode(gym.make(STAIRS, rise=1.0, max_episode_steps=30), path)
    env.reset(seed=3)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(np.zeros(20))
        done = term or trunc
    assert path.is_file()
    first = path.read_bytes()
    env.reset(seed=4)  # a second episode is not recorded
    for _ in range(5):
        env.step(np.zeros(20))
    env.close()
    assert path.read_bytes() == first
    rec = load_recording(path)
    assert rec.n_frames == 31 and rec.meta["complete"] and rec.meta["seed"] == 3
    assert rec.meta["termination"] is None  # truncated by the time limit
    assert rec.get("leg_power_w") is None  # made without the actuator log
    assert np.isfinite(rec["belt_speed_m_s"]).all()  # from the observation instead


def test_an_episode_cut_short_is_written_at_close(tmp_path: Path) -> None:
    path = tmp_path / "cut.npz"
    env = RecordEpisode(gym.make(STAIRS, rise=1.0), path)
    env.reset(seed=0)
    for _ in range(10):
        env.step(np.zeros(20))
    assert not path.exists()
    env.close()
    rec = load_recording(path)
    assert rec.n_frames == 11 and not rec.meta["complete"]


def test_run_episodes_records_the_first_episode(tmp_path: Path) -> None:
    path = tmp_path / "eval.npz"
    eps = run_episodes(
        STAIRS,
        zero_policy(STAIRS),
        [5, 6],
        name="zero",
        env_kwargs={"rise": 1.0, "max_episode_steps": 40},
        record=path,
    )
    rec = load_recording(path)
    assert len(eps) == 2 and rec.meta["seed"] == 5 and rec.n_frames == eps[0].steps + 1
    assert rec.get("leg_energy_j") is not None  # the actuator log was switched on
    args = cli.build_parser().parse_args(["evaluate", "m.zip", "--record", "x.npz"])
    assert args.record == Path("x.npz")


def test_recording_a_foreign_environment_is_refused() -> None:
    with pytest.raises(RecordingError, match="expected a cricket-gym environment"):
        RecordEpisode(gym.make("CartPole-v1"), "x.npz").reset(seed=0)


def _resave(rec_path: Path, out: Path, **changes: Any) -> None:
    with np.load(rec_path, allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    meta = json.loads(str(data["meta"]))
    for k, v in changes.items():
        if k == "drop":
            data.pop(v)
        elif k == "rows":
            data["com"] = data["com"][:v]
        else:
            meta[k] = v
    data["meta"] = np.array(json.dumps(meta))
    with out.open("wb") as f:
        np.savez_compressed(f, **data)


def test_bad_recordings_are_refused_by_name(tmp_path: Path, climb_file: Path) -> None:
    missing = tmp_path / "nope.npz"
    with pytest.raises(RecordingError, match=r"nope\.npz: no such file"):
        load_recording(missing)
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(climb_file.read_bytes()[:50_000])
    with pytest.raises(RecordingError, match=r"truncated\.npz: not a readable cricket-gym"):
        load_recording(truncated)
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    with pytest.raises(RecordingError, match="expected a compressed NumPy"):
        load_recording(text)
    other = tmp_path / "other.npz"
    np.savez(other, a=np.zeros(3))
    with pytest.raises(RecordingError, match="not a cricket-gym recording: missing"):
        load_recording(other)
    for change, pattern in (
        ({"version": 99}, "format version 99"),
        ({"version": 1}, "format version 1, this cricket-gym reads version 2"),
        ({"drop": "track_force_n"}, r"missing \['track_force_n'\]"),
        ({"format": "something"}, "meta.format"),
        ({"drop": "link_pos"}, r"missing \['link_pos'\]"),
        ({"rows": 5}, r"com has shape \(5, 3\)"),
    ):
        bad = tmp_path / "bad.npz"
        _resave(climb_file, bad, **change)
        with pytest.raises(RecordingError, match=pattern):
            load_recording(bad)
    with zipfile.ZipFile(climb_file) as z:
        assert all(not n.endswith(".pkl") for n in z.namelist())


def test_replay_command_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["replay", str(tmp_path / "missing.npz")]) == 2
    err = capsys.readouterr().err
    assert "cricket-gym replay" in err and "missing.npz: no such file" in err
    with pytest.raises(SystemExit):
        cli.main(["replay", "x.npz", "--port", "70000"])
    assert "must be a port in 0-65535" in capsys.readouterr().err


def test_replay_command_serves_and_stops_by_itself(
    climb_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    t0 = time.monotonic()
    assert cli.main(["replay", str(climb_file), "--port", "0", "--max-time", "1"]) == 0
    assert time.monotonic() - t0 < 20
    captured = capsys.readouterr()
    assert f"replay of {climb_file} at http://127.0.0.1:" in captured.out
    assert re.search(r"CricketStairs-v0: \d+ frames over [\d.]+ s simulated, success", captured.err)
    assert "stopped after 1 s" in captured.err


def test_viewer_keyword_is_checked() -> None:
    with pytest.raises(ConfigError, match="viewer: expected 'matplotlib'.*got 'vr'"):
        gym.make(STAIRS, render_mode="human", viewer="vr")


# --------------------------------------------------------------------------------------
# Servers (no browser)


def _get(url: str) -> str:
    with urllib.request.urlopen(url, timeout=10) as r:
        return r.read().decode("utf-8", "replace")


def test_replay_server_serves_on_loopback_and_stops(climb: Recording) -> None:
    from cricket_gym.replay.viewer import HOST, ReplayServer

    before = set(threading.enumerate())
    srv = ReplayServer(climb, port=0)
    try:
        assert srv.url.startswith(f"http://{HOST}:") and HOST == "127.0.0.1"
        assert "<html" in _get(srv.url).lower()
        srv.seek(20.0)
        deadline = time.monotonic() + 5
        while srv.frame != climb.frame_at(climb.time_s[0] + 20.0) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert srv.frame == 1000
        srv.play(speed=8.0)
        time.sleep(0.6)
        assert srv.frame > 1000 and srv.playing
        assert srv.serve(max_s=0.3) == "stopped after 0.3 s"
    finally:
        srv.close()
    with pytest.raises(urllib.error.URLError):
        _get(srv.url)
    time.sleep(0.2)
    assert {t for t in threading.enumerate() if t.is_alive()} <= before


def test_force_arrows_in_the_replay_scene(climb: Recording) -> None:
    from cricket_gym.replay.viewer import FORCE_MIN_N, FORCE_SCALE_M_PER_N, ReplayServer

    force = climb["track_force_n"].astype(np.float64)
    cop = climb["track_cop_m"].astype(np.float64)
    loaded = np.linalg.norm(force, axis=2) >= FORCE_MIN_N
    # A static row with one track lifted (no force at all), and the reset (all four down).
    static = _static_rows(climb)
    lifted = static[(loaded[static].sum(axis=1) == 3) & (force[static] == 0).all(2).any(1)]
    frames = [int(lifted[0]), 0]
    srv = ReplayServer(climb, port=0)
    try:
        arrows = srv.scene.force_arrows
        links = climb.meta["track_links"]
        assert [a.name for a in arrows] == [f"/contact_forces/{link}" for link in links]
        for i in frames:
            assert loaded[i].sum() == (3 if i else 4)
            srv.seek(float(climb.time_s[i] - climb.time_s[0]))
            deadline = time.monotonic() + 5
            while srv.frame != i and time.monotonic() < deadline:
                time.sleep(0.05)
            assert srv.frame == i
            assert [a.visible for a in arrows] == loaded[i].tolist()
            for k in np.flatnonzero(loaded[i]):
                start, end = np.asarray(arrows[k].points, dtype=np.float64)[0]
                assert np.allclose(start, cop[i, k], atol=1e-5)
                assert np.allclose(end - start, force[i, k] / 200.0, atol=1e-5)
                assert end[2] > start[2] + 0.02  # the terrain pushes the track up
            # 1 m per 200 N (docs/replay.md): the arrows' heights add up to the weight.
            assert FORCE_SCALE_M_PER_N == 1 / 200
            height = sum(float(np.ptp(np.asarray(a.points)[0, :, 2])) for a in arrows if a.visible)
            assert height * 200 == pytest.approx(22.6 * 9.81, rel=0.15)
    finally:
        srv.close()


def test_live_view_starts_on_first_render_and_stops_at_close(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("CRICKET_GYM_VIEWER_PORT", "0")
    before = set(threading.enumerate())
    env = gym.make(STAIRS, rise=1.0, render_mode="human", viewer="browser")
    try:
        env.reset(seed=0)
        env.step(np.zeros(20))
        live = env.unwrapped._live
        assert live is not None and live.url.startswith("http://127.0.0.1:")
        assert f"live 3D view at {live.url}" in capsys.readouterr().out
        assert "<html" in _get(live.url).lower()
        body0 = live.viewer.scene.body_pos.copy()
        for _ in range(50):
            env.step(np.zeros(20))
        assert not np.allclose(live.viewer.scene.body_pos, body0)
        # The force arrows of the tracks on the ground carry the weight (1 m per 200 N).
        arrows = [a for a in live.viewer.scene.force_arrows if a.visible]
        lengths = [float(np.diff(np.asarray(a.points)[0], axis=0)[0, 2]) for a in arrows]
        assert len(arrows) >= 3 and sum(lengths) * 200 == pytest.approx(22.6 * 9.81, rel=0.15)
        url = live.url
    finally:
        env.close()
    with pytest.raises(urllib.error.URLError):
        _get(url)
    time.sleep(0.2)
    assert {t for t in threading.enumerate() if t.is_alive()} <= before


# --------------------------------------------------------------------------------------
# In a real browser: headless Chromium (Debian's chromium and chromium-driver)


def _chromium() -> tuple[str, str]:
    browser = next(
        (shutil.which(b) for b in ("chromium", "chromium-browser") if shutil.which(b)), None
    )
    driver = shutil.which("chromedriver")
    if browser is None or driver is None:
        message = (
            "headless Chromium and chromedriver are not installed (Debian: apt-get "
            "install chromium chromium-driver; `make test` installs them as root)"
        )
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    try:
        import selenium  # noqa: F401
    except ImportError:
        pytest.skip("selenium is not installed (the test extra)")
    return browser, driver


@pytest.fixture
def browser() -> Iterator[Any]:
    path, driver_path = _chromium()
    # Selenium Manager stays offline (the browser and driver are given).
    os.environ.setdefault("SE_OFFLINE", "true")
    os.environ.setdefault("SE_AVOID_STATS", "true")
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    opts = Options()
    opts.binary_location = path
    for a in (
        "--headless=new",
        "--no-sandbox",
        "--disable-dev-shm-usage",
        # No GPU here: WebGL through ANGLE on SwiftShader (software).
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--window-size=1000,700",
        "--force-device-scale-factor=1",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-sync",
        "--disable-component-update",
        "--disable-default-apps",
    ):
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"performance": "ALL"})
    drv = webdriver.Chrome(options=opts, service=Service(driver_path))
    drv.set_page_load_timeout(60)
    try:
        yield drv
    finally:
        drv.quit()


def _shot(drv: Any) -> np.ndarray:
    from io import BytesIO

    from matplotlib.image import imread

    return (imread(BytesIO(drv.get_screenshot_as_png()), format="png")[..., :3] * 255).astype(
        np.int16
    )


def _centre(img: np.ndarray, half: int = 30) -> np.ndarray:
    """The pixels around the middle of the 3D view (the page minus the control panel on the
    right), where the camera puts the body."""
    cx, cy = _view_centre(img)
    return img[cy - half : cy + half, cx - half : cx + half]


def _view_centre(img: np.ndarray) -> tuple[int, int]:
    h, w = img.shape[:2]
    return w // 2, h // 2


def _blue_fraction(region: np.ndarray) -> float:
    """Share of pixels coloured like the body (blue: B well above R and G); the floor,
    terrain, sky, tracks and legs are grey, white, black or orange."""
    r, g, b = region[..., 0], region[..., 1], region[..., 2]
    return float(np.mean((b > r + 50) & (b > g + 25)))


def _wait(cond: Any, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return
        time.sleep(0.25)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def _requests(drv: Any) -> list[str]:
    urls = []
    for entry in drv.get_log("performance"):
        msg = json.loads(entry["message"])["message"]
        if msg.get("method") in ("Network.requestWillBeSent", "Network.webSocketCreated"):
            p = msg["params"]
            urls.append(p.get("request", {}).get("url") or p.get("url", ""))
    return urls


def _replay_in_browser(drv: Any, rec: Recording) -> dict[str, float]:
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    from cricket_gym.replay.viewer import ReplayServer

    srv = ReplayServer(rec, port=0)
    try:
        t0 = time.monotonic()
        drv.get(srv.url)
        _wait(lambda: len(srv.server.get_clients()) == 1, 60, "the page to connect")
        _wait(
            lambda: _blue_fraction(_centre(_shot(drv))) > 0.3,
            90,
            "the robot's body at the middle of the 3D view",
        )
        loaded_s = time.monotonic() - t0
        first = _shot(drv)
        assert _blue_fraction(_centre(first)) > 0.3
        # The view is not all body: the floor and sky are around it.
        assert _blue_fraction(first[:, : first.shape[1] // 2 - 200]) < 0.05
        # Scrub with the page's own time slider: focus its thumb, press End.
        thumb = drv.find_element(By.CSS_SELECTOR, "[role='slider']")
        for attempt in range(3):  # a page drawing 1 frame/s can miss a key press
            thumb.send_keys(Keys.END)
            try:
                _wait(lambda: srv.frame == rec.n_frames - 1, 20, "the slider's last frame")
                break
            except AssertionError:
                if attempt == 2:
                    raise
        _wait(
            lambda: f"frame {rec.n_frames}/{rec.n_frames}" in drv.page_source,
            30,
            "the readout of the last frame",
        )
        time.sleep(1.0)
        last = _shot(drv)
        # The robot moved: the view around it changed, and the camera followed the body.
        diff = np.abs(_centre(last, 120) - _centre(first, 120)).sum(axis=-1)
        assert np.mean(diff > 60) > 0.05
        assert _blue_fraction(_centre(last, 60)) > 0.1
        # Play from the start with the page's button; measure the page's frame rate.
        buttons = [
            b
            for b in drv.find_elements(By.TAG_NAME, "button")
            if b.text.strip() in ("start", "play")
        ]
        next(b for b in buttons if b.text.strip() == "start").click()
        _wait(lambda: srv.frame == 0, 20, "the start button")
        next(b for b in buttons if b.text.strip() == "play").click()
        _wait(lambda: srv.playing, 20, "the play button")
        shown0, s0 = srv.frames_shown, time.monotonic()
        fps = drv.execute_script(
            "return new Promise(done => { let n = 0; const t0 = performance.now();"
            " function f() { n++; if (performance.now() - t0 < 3000)"
            " requestAnimationFrame(f); else done(n / ((performance.now() - t0) / 1000)); }"
            " requestAnimationFrame(f); });"
        )
        server_fps = (srv.frames_shown - shown0) / (time.monotonic() - s0)
        assert srv.frame > 0
        urls = _requests(drv)
        assert urls and all(
            u.startswith(("http://127.0.0.1:", "ws://127.0.0.1:", "data:", "blob:")) for u in urls
        ), urls
        return {"load_s": loaded_s, "browser_fps": float(fps), "server_fps": server_fps}
    finally:
        srv.close()


def test_climb_replays_in_headless_chromium(browser: Any, climb: Recording) -> None:
    stats = _replay_in_browser(browser, climb)
    print(
        f"climb replay: page ready in {stats['load_s']:.1f} s, browser "
        f"{stats['browser_fps']:.1f} frames/s, scene updates {stats['server_fps']:.1f}/s"
    )


def test_mode_switch_course_replays_in_headless_chromium(browser: Any, course: Recording) -> None:
    stats = _replay_in_browser(browser, course)
    print(
        f"course replay: page ready in {stats['load_s']:.1f} s, browser "
        f"{stats['browser_fps']:.1f} frames/s, scene updates {stats['server_fps']:.1f}/s"
    )


def test_live_view_in_headless_chromium(browser: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CRICKET_GYM_VIEWER_PORT", "0")
    env = gym.make(STAIRS, rise=2.0, render_mode="human", viewer="browser")
    try:
        env.reset(seed=0)
        env.step(np.zeros(20))
        live = env.unwrapped._live
        browser.get(live.url)
        _wait(lambda: len(live.viewer.server.get_clients()) == 1, 60, "the page to connect")
        env.step(np.zeros(20))  # the first state after the page connected
        _wait(
            lambda: _blue_fraction(_centre(_shot(browser))) > 0.3,
            90,
            "the robot's body at the middle of the live view",
        )
        first = _shot(browser)
        for _ in range(400):  # 8 s of the climb
            env.step(np.zeros(20))
        time.sleep(2.0)
        later = _shot(browser)
        diff = np.abs(_centre(later, 120) - _centre(first, 120)).sum(axis=-1)
        assert np.mean(diff > 60) > 0.05
        assert _blue_fraction(_centre(later, 60)) > 0.1  # the camera followed
        assert "t = 8.0" in browser.page_source  # the readout of the running episode
        urls = _requests(browser)
        assert urls and all(
            u.startswith(("http://127.0.0.1:", "ws://127.0.0.1:", "data:", "blob:")) for u in urls
        ), urls
    finally:
        env.close()
