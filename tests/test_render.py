"""Tests of the offscreen renderer (cricket_gym.render)."""

from __future__ import annotations

import dataclasses
import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterator

import numpy as np
import numpy.typing as npt
import pytest

import cricket_gym as cg
from cricket_gym import render
from cricket_gym.render import Frame, HumanWindow, Renderer

STAIRS = {"terrain": {"kind": "stairs", "rise_ht": 2}}


def make_frame(sim: cg.Simulation, state: dict, title: str = "") -> Frame:
    return Frame(
        link_poses=sim.link_poses(),
        terrain_boxes=sim.terrain_boxes(),
        com=state["com"],
        contact_points=state["contact_points"],
        track_contact=state["track_contact"],
        stability_margin_m=state["stability_margin_m"],
        title=title,
    )


@pytest.fixture(scope="module")
def frames() -> tuple[Frame, Frame]:
    """(the first state on the stairs terrain, the state after settling 40 steps on it)."""
    sim = cg.Simulation()
    state = sim.reset(seed=0, sim_config=STAIRS)
    first = make_frame(sim, dict(state), "reset")
    for _ in range(40):
        state = sim.step(state["q_target"], np.zeros(4))
    settled = make_frame(sim, dict(state), f"t = {state['time_s']:.2f} s")
    assert settled.track_contact.all() and settled.stability_margin_m > 0
    assert len(settled.terrain_boxes) == 1
    return first, settled


@pytest.fixture
def renderer() -> Iterator[Renderer]:
    r = Renderer()
    yield r
    r.close()


def color_mask(img: npt.NDArray[np.uint8], color: str) -> npt.NDArray[np.bool_]:
    """Pixels of exactly ``color`` (#rrggbb)."""
    rgb = np.array([int(color[i : i + 2], 16) for i in (1, 3, 5)], dtype=np.uint8)
    return np.all(img == rgb, axis=-1)


def shifted(frame: Frame, offset: tuple[float, float, float]) -> Frame:
    """The frame with the robot (links, COM, contacts) moved by ``offset``; terrain kept."""
    d = np.array(offset)
    return dataclasses.replace(
        frame,
        link_poses=[(name, pos + d, quat) for name, pos, quat in frame.link_poses],
        com=frame.com + d,
        contact_points=frame.contact_points + d,
    )


def test_shape_and_dtype(frames: tuple[Frame, Frame], renderer: Renderer) -> None:
    for frame in frames:
        img = renderer.render(frame)
        assert img.shape == (480, 640, 3) and img.dtype == np.uint8
    small = Renderer(width=321, height=203)
    try:
        assert small.render(frames[1]).shape == (203, 321, 3)
    finally:
        small.close()


def test_result_is_a_fresh_array(frames: tuple[Frame, Frame], renderer: Renderer) -> None:
    a = renderer.render(frames[1])
    kept = a.copy()
    b = renderer.render(shifted(frames[1], (0.0, 0.0, 0.1)))
    assert a.flags.c_contiguous and a.flags.writeable
    np.testing.assert_array_equal(a, kept)  # the second render did not overwrite the first
    assert not np.array_equal(a, b)
    np.testing.assert_array_equal(renderer.render(frames[1]), a)  # deterministic


def test_image_is_not_blank(frames: tuple[Frame, Frame], renderer: Renderer) -> None:
    img = renderer.render(frames[1])
    assert len(np.unique(img.reshape(-1, 3), axis=0)) >= 20
    # The body, the terrain, the COM marker and tracks in contact are all visible.
    for color in (render._BODY, render._TERRAIN, render._COM_FACE, render._TRACK_CONTACT):
        assert color_mask(img, color).sum() >= 20, color
    # No support polygon and no contact-colored tracks when nothing touches the ground.
    first = renderer.render(frames[0])
    assert color_mask(first, render._TRACK_FREE).sum() >= 20
    assert color_mask(first, render._TRACK_CONTACT).sum() == 0


def test_support_polygon_color_follows_margin(
    frames: tuple[Frame, Frame], renderer: Renderer
) -> None:
    stable = renderer.render(dataclasses.replace(frames[1], stability_margin_m=0.1))
    unstable = renderer.render(dataclasses.replace(frames[1], stability_margin_m=-0.1))
    changed = np.any(stable != unstable, axis=-1)
    assert changed.sum() > 2000  # the polygon's area, not just the margin text
    green_minus_red = lambda img: float(
        np.mean(img[changed][:, 1].astype(float) - img[changed][:, 0])
    )
    assert green_minus_red(stable) > 20.0
    assert green_minus_red(unstable) < -20.0
    # -inf (no support at all) is drawn as unstable too.
    no_support = renderer.render(dataclasses.replace(frames[1], stability_margin_m=-np.inf))
    assert green_minus_red(no_support) < -20.0


def test_robot_moves_relative_to_the_stairs(
    frames: tuple[Frame, Frame], renderer: Renderer
) -> None:
    base = renderer.render(frames[1])
    moved = renderer.render(shifted(frames[1], (0.3, 0.0, 0.0)))
    assert not np.array_equal(base, moved)

    def body_col(img: npt.NDArray[np.uint8]) -> float:
        return float(np.nonzero(color_mask(img, render._BODY))[1].mean())

    def riser_col(img: npt.NDArray[np.uint8]) -> int:
        # The first column with a run of terrain (antialiased text has a few such greys).
        return int(np.nonzero(color_mask(img, render._TERRAIN).sum(axis=0) >= 20)[0].min())

    # The camera follows the body, so the body stays put and the stairs come 0.3 m closer.
    assert abs(body_col(base) - body_col(moved)) < 2.0
    closer_px = (riser_col(base) - body_col(base)) - (riser_col(moved) - body_col(moved))
    assert 0.06 * renderer.width < closer_px < 0.2 * renderer.width

    # Upwards the camera stays (z from -0.1 m), so the body itself rises in the picture.
    raised = renderer.render(shifted(frames[1], (0.0, 0.0, 0.1)))

    def body_row(img: npt.NDArray[np.uint8]) -> float:
        return float(np.nonzero(color_mask(img, render._BODY))[0].mean())

    rise_px = body_row(base) - body_row(raised)
    assert 0.4 * closer_px / 3.0 < rise_px < 2.0 * closer_px / 3.0  # ~ a third of 0.3 m
    assert riser_col(raised) == riser_col(base)


def test_camera_rises_with_a_high_body(frames: tuple[Frame, Frame], renderer: Renderer) -> None:
    high = renderer.render(shifted(frames[1], (0.0, 0.0, 1.5)))
    assert color_mask(high, render._BODY).sum() >= 20  # still in view


def test_bad_size_raises() -> None:
    with pytest.raises(ValueError, match="width"):
        Renderer(width=63)
    with pytest.raises(ValueError, match="width"):
        Renderer(width=4097, height=480)
    with pytest.raises(ValueError, match="height"):
        Renderer(height=10)
    with pytest.raises(TypeError, match="width"):
        Renderer(width=640.0)  # type: ignore[arg-type]
    for w, h in ((64, 64), (4096, 64)):
        r = Renderer(w, h)
        r.close()


def test_close_twice_and_render_after_close(frames: tuple[Frame, Frame]) -> None:
    r = Renderer(128, 96)
    assert r.render(frames[1]).shape == (96, 128, 3)
    r.close()
    r.close()
    with pytest.raises(RuntimeError, match="close"):
        r.render(frames[1])
    with Renderer(100, 80) as r2:
        assert r2.render(frames[0]).shape == (80, 100, 3)


def test_malformed_frames_raise(frames: tuple[Frame, Frame], renderer: Renderer) -> None:
    frame = frames[1]
    no_body = [p for p in frame.link_poses if p[0] != "body"]
    with pytest.raises(ValueError, match="link_poses"):
        renderer.render(dataclasses.replace(frame, link_poses=no_body))
    with pytest.raises(ValueError, match="track_contact"):
        renderer.render(dataclasses.replace(frame, track_contact=np.ones(3, dtype=bool)))
    with pytest.raises(ValueError, match="com"):
        renderer.render(dataclasses.replace(frame, com=np.zeros(2)))
    with pytest.raises(ValueError, match="contact_points"):
        renderer.render(dataclasses.replace(frame, contact_points=np.zeros((2, 2))))
    with pytest.raises(ValueError, match="terrain_boxes"):
        renderer.render(dataclasses.replace(frame, terrain_boxes=[{"lo": np.zeros(3)}]))
    # After those errors the renderer still works.
    assert renderer.render(frame).shape == (480, 640, 3)


def test_convex_hull() -> None:
    pts = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [0.5, 0], [1, 1], [0, 0]])
    hull = render.convex_hull(pts.astype(float))
    assert hull.tolist() == [[0, 0], [1, 0], [1, 1], [0, 1]]  # counter-clockwise, no extras
    assert render.convex_hull(np.zeros((0, 2))).shape == (0, 2)
    assert render.convex_hull(np.array([[1.0, 2.0], [1.0, 2.0]])).tolist() == [[1.0, 2.0]]


def test_geometry_matches_the_urdf() -> None:
    root = ET.parse(cg.CONFIG_DIR / "robot" / "cricket.urdf").getroot()
    links = {link.get("name"): link for link in root.iter("link")}
    box = links["body"].find("collision/geometry/box")
    assert box is not None
    size = [float(v) for v in box.get("size", "").split()]
    np.testing.assert_allclose(np.array(size) / 2.0, render._BODY_HALF_EXTENTS_M)
    for leg in render._LEG_ORDER:
        collision = links[f"{leg}_link{render._TRACK_LINK_INDEX}"].find("collision")
        assert collision is not None
        capsule = collision.find("geometry/capsule")
        origin = collision.find("origin")
        assert capsule is not None and origin is not None
        xyz = [float(v) for v in origin.get("xyz", "").split()]
        rpy = [float(v) for v in origin.get("rpy", "").split()]
        assert float(capsule.get("radius", "nan")) == pytest.approx(render._TRACK_RADIUS_M)
        assert float(capsule.get("length", "nan")) == pytest.approx(render._TRACK_A_M)
        # The capsule lies along the link's x axis, from x = 0 to x = length, at z = b.
        assert rpy == pytest.approx([0.0, np.pi / 2.0, 0.0])
        assert xyz == pytest.approx([render._TRACK_A_M / 2.0, 0.0, render._TRACK_B_M])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="DISPLAY is a Linux thing")
def test_human_window_without_display(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match="DISPLAY"):
        HumanWindow()


def test_human_window_with_a_non_interactive_backend(monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib.pyplot as plt

    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(plt, "get_backend", lambda: "agg")
    with pytest.raises(RuntimeError, match="agg"):
        HumanWindow()


def test_human_window_rejects_bad_arrays(monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib.pyplot as plt

    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(plt, "get_backend", lambda: "tkagg")
    window = HumanWindow()  # no window opens before the first show()
    with pytest.raises(ValueError, match="rgb"):
        window.show(np.zeros((4, 4), dtype=np.uint8))
    window.close()
    window.close()
