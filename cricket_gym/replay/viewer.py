"""The Cricket in 3D in a web browser, on viser: the replay of a recording and the live view.

Why viser: it is a maintained Python library (BSD-3) that serves its own three.js client from
the Python process, so a page on localhost shows a scene that Python updates frame by frame,
with GUI controls (sliders, buttons) and uPlot time-series charts in the same page; it needs
no display, no GPU driver and no separately installed web viewer. rerun-sdk would bring its
own timeline, but its page is a large WebAssembly viewer whose canvas is harder to check
pixel by pixel, and its SDK has usage analytics to switch off; meshcat has no charts and no
GUI widgets. The servers here bind 127.0.0.1 only, and viser's client needs nothing from
outside (its fonts, icons and environment maps are inside the package).

:class:`RobotScene` draws one state (terrain boxes, the links' URDF collision shapes, the
belts' marks moving at the belt speed, the contact points, one arrow per loaded track for its
contact force, the COM and its projection, the support polygon coloured by the stability
margin). :class:`ReplayServer` plays a
:class:`~cricket_gym.replay.record.Recording` with a timeline (play, pause, speed, a time
slider to scrub) and charts that follow it (power and cumulative energy per leg, the
stability margin, the gait phase and the reward terms). :class:`LiveViewer` shows an
environment as it runs (``render_mode="human", viewer="browser"``).
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Mapping, Sequence
from typing import Any, Self

import numpy as np
import numpy.typing as npt

from .record import LEGS, Recording, convex_hull, track_segment
from .urdf import UrdfModel, matrix_to_quat, rpy_matrix

__all__ = ["HOST", "LiveViewer", "ReplayServer", "RobotScene", "require_viser"]

HOST = "127.0.0.1"
"""The only address the servers listen on."""

# Colours (RGB 0-255).
BODY = (59, 111, 182)
LINK = (80, 80, 80)
TRACK = (40, 40, 40)
TRACK_CONTACT = (194, 94, 0)
BELT_MARK = (255, 214, 0)
TERRAIN = (154, 154, 154)
FLOOR = (201, 194, 184)
FLOOR_MARK = (120, 114, 106)
COM = (255, 214, 0)
CONTACT = (123, 31, 162)
FORCE = (214, 0, 110)
STABLE = (44, 160, 44)
UNSTABLE = (214, 39, 40)
LEG_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728")

#: Camera offset from the body (m) when a browser connects: behind, to the right, above.
CAMERA_OFFSET = np.array([-1.3, -1.5, 0.9])
_BELT_MARKS = 14  # marks per belt loop
_PLOT_POINTS = 400  # the charts show at most this many points (the episode, downsampled)
#: Force arrows: metres of arrow per newton (1 m per 200 N: a quarter of the robot's weight,
#: 55 N, is a 0.28 m arrow), and the least force (N) a track must carry to get one.
FORCE_SCALE_M_PER_N = 1.0 / 200.0
FORCE_MIN_N = 1.0
GUI_PERIOD_S = 0.5  # while playing, the panel (readout, slider, charts) follows this often


def require_viser() -> Any:
    """Import viser, or raise ImportError saying how to install it."""
    try:
        import viser
    except ImportError:
        raise ImportError(
            "the 3D browser view needs viser: `pip install viser` (the `replay` extra of "
            "cricket-gym, which `make test` installs)"
        ) from None
    return viser


def _capsule_mesh(radius: float, length: float) -> tuple[npt.NDArray[np.float32], ...]:
    import trimesh

    m = trimesh.creation.capsule(height=length, radius=radius, count=[12, 12])
    return np.asarray(m.vertices, dtype=np.float32), np.asarray(m.faces, dtype=np.uint32)


def _belt_points(
    a: npt.NDArray[np.float64], b: npt.NDArray[np.float64], r: float, offset: float
) -> npt.NDArray[np.float32]:
    """Marks on the belt loop around the track axis a-b (link frame, loop in the plane
    normal to the pulley axis z, counter-clockwise about +z: a positive pulley speed moves
    them forward along s), shifted by ``offset`` metres of belt travel."""
    ab = b - a
    length = float(np.linalg.norm(ab))
    ux = ab / max(length, 1e-9)
    uy = np.cross([0.0, 0.0, 1.0], ux)
    total = 2 * length + 2 * math.pi * r
    s = (np.arange(_BELT_MARKS) * total / _BELT_MARKS + offset) % total
    pts = np.empty((_BELT_MARKS, 3))
    for i, si in enumerate(s):
        if si < length:  # along -y, from a to b
            p = a + ux * si - uy * r
        elif si < length + math.pi * r:  # around b
            ang = -math.pi / 2 + (si - length) / r
            p = b + r * (math.cos(ang) * ux + math.sin(ang) * uy)
        elif si < 2 * length + math.pi * r:  # along +y, from b to a
            p = b - ux * (si - length - math.pi * r) + uy * r
        else:  # around a
            ang = math.pi / 2 + (si - 2 * length - math.pi * r) / r
            p = a + r * (math.cos(ang) * ux + math.sin(ang) * uy)
        pts[i] = p
    return pts.astype(np.float32)


def _margin_colour(margin: float) -> tuple[int, int, int]:
    """Green (margin >= 5 cm) through yellow (0) to red (negative or not finite)."""
    if not math.isfinite(margin) or margin <= 0:
        return UNSTABLE
    f = min(margin / 0.05, 1.0)
    return (
        int(240 * (1 - f) + STABLE[0] * f),
        int(200 * (1 - f) + STABLE[1] * f),
        int(30 * (1 - f) + STABLE[2] * f),
    )


class RobotScene:
    """The Cricket and its terrain in a viser scene, updated one state at a time."""

    def __init__(
        self,
        server: Any,
        model: UrdfModel,
        link_names: Sequence[str],
        track_links: Sequence[str],
        terrain: npt.NDArray[np.float64],
    ) -> None:
        self.server = server
        scene = server.scene
        self._links = list(link_names)
        self._track_links = list(track_links)
        scene.set_up_direction("+z")
        # Image-based lighting (viser's default environment map) and shadows cost about a
        # second per frame in a browser without a GPU (software WebGL, measured in headless
        # Chromium with SwiftShader: 0.3-1 frames/s with them, 50-60 without); the default
        # lights alone shade the shapes well enough.
        scene.configure_environment_map(hdri=None)
        scene.configure_default_lights(enabled=True, cast_shadow=False)
        scene.add_light_ambient("/ambient", intensity=0.6)
        scene.add_box(
            "/floor", color=FLOOR, dimensions=(60.0, 12.0, 0.02), position=(10.0, 0.0, -0.01)
        )
        # Floor marks every 0.5 m across the direction of travel, so that motion shows when
        # the camera follows: one instanced mesh (viser's grid shader halves the frame rate
        # of software WebGL).
        import trimesh

        mark = trimesh.creation.box(extents=(0.025, 12.0, 0.004))
        xs = np.arange(-10.0, 30.01, 0.5)
        scene.add_batched_meshes_simple(
            "/floor_marks",
            np.asarray(mark.vertices, dtype=np.float32),
            np.asarray(mark.faces, dtype=np.uint32),
            batched_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (len(xs), 1)).astype(np.float32),
            batched_positions=np.column_stack(
                [xs, np.zeros_like(xs), np.full_like(xs, 0.001)]
            ).astype(np.float32),
            batched_colors=FLOOR_MARK,
            cast_shadow=False,
            receive_shadow=False,
        )
        for i, b in enumerate(np.asarray(terrain, dtype=np.float64).reshape(-1, 7)):
            lo, hi = b[:3], b[3:6]
            scene.add_box(
                f"/terrain/box{i}",
                color=TERRAIN,
                dimensions=tuple(hi - lo),
                position=tuple((lo + hi) / 2),
            )
        self._frames: dict[str, Any] = {}
        self._track_meshes: dict[str, list[Any]] = {}
        for link in self._links:
            frame = scene.add_frame(f"/robot/{link}", show_axes=False)
            self._frames[link] = frame
            for k, s in enumerate(model.links.get(link, [])):
                name = f"/robot/{link}/shape{k}"
                wxyz = tuple(matrix_to_quat(rpy_matrix(s.rpy)))
                colour = BODY if link == "body" else (TRACK if link in self._track_links else LINK)
                if s.kind == "box":
                    h = scene.add_box(
                        name, color=colour, dimensions=s.size, position=s.xyz, wxyz=wxyz
                    )
                elif s.kind == "capsule":
                    v, f = _capsule_mesh(s.size[0], s.size[1])
                    h = scene.add_mesh_simple(name, v, f, color=colour, position=s.xyz, wxyz=wxyz)
                elif s.kind == "cylinder":
                    h = scene.add_cylinder(
                        name,
                        radius=s.size[0],
                        height=s.size[1],
                        color=colour,
                        position=s.xyz,
                        wxyz=wxyz,
                    )
                else:
                    h = scene.add_icosphere(name, radius=s.size[0], color=colour, position=s.xyz)
                if link in self._track_links:
                    self._track_meshes.setdefault(link, []).append(h)
        self._belt_axis: dict[str, tuple[npt.NDArray[np.float64], ...]] = {}
        self._belts: dict[str, Any] = {}
        for link in self._track_links:
            a, b = track_segment(model, link)
            radius = next(s.size[0] for s in model.links[link] if s.kind in ("capsule", "cylinder"))
            self._belt_axis[link] = (a, b, np.array([radius + 0.004]))
            self._belts[link] = scene.add_point_cloud(
                f"/robot/{link}/belt",
                points=_belt_points(a, b, radius + 0.004, 0.0),
                colors=BELT_MARK,
                point_size=0.022,
                point_shape="circle",
            )
        self._belt_offset = np.zeros(len(self._track_links))
        self._com = scene.add_icosphere("/com", radius=0.03, color=COM)
        self._com_ground = scene.add_icosphere("/com_ground", radius=0.02, color=(0, 0, 0))
        self._com_line = scene.add_line_segments(
            "/com_line",
            points=np.zeros((1, 2, 3), dtype=np.float32),
            colors=(0, 0, 0),
            thickness=2.0,
            thickness_units="screen",
        )
        self._contacts = scene.add_point_cloud(
            "/contacts",
            points=np.zeros((1, 3), dtype=np.float32),
            colors=CONTACT,
            point_size=0.03,
            point_shape="circle",
        )
        self._polygon = scene.add_line_segments(
            "/support_polygon",
            points=np.zeros((1, 2, 3), dtype=np.float32),
            colors=STABLE,
            thickness=4.0,
            thickness_units="screen",
        )
        # One arrow per track, from its centre of pressure along its contact force, hidden
        # while the track carries less than FORCE_MIN_N.
        self.force_arrows: list[Any] = [
            scene.add_arrows(
                f"/contact_forces/{link}",
                points=np.zeros((1, 2, 3), dtype=np.float32),
                colors=FORCE,
                shaft_radius=0.008,
                head_radius=0.02,
                head_length=0.04,
                visible=False,
            )
            for link in self._track_links
        ]
        self._contact_state = [None] * len(self._track_links)
        self.body_pos = np.zeros(3)

    def update(
        self,
        link_pos: npt.ArrayLike,
        link_quat: npt.ArrayLike,
        com: npt.ArrayLike,
        contact_points: npt.ArrayLike,
        track_contact: npt.ArrayLike,
        margin: float,
        belt_offset_m: npt.ArrayLike | None = None,
        track_force_n: npt.ArrayLike | None = None,
        track_cop_m: npt.ArrayLike | None = None,
    ) -> None:
        """Show one state: link poses (L, 3)/(L, 4 w x y z) in ``link_names`` order, the COM,
        contact points (k, 3; NaN rows are ignored), each track's contact flag, the
        stability margin, each belt's travel so far (m), and each track's contact force
        (4, 3; N) and centre of pressure (4, 3; m) for the force arrows (none without them)."""
        pos = np.asarray(link_pos, dtype=np.float64)
        quat = np.asarray(link_quat, dtype=np.float64)
        pts = np.asarray(contact_points, dtype=np.float64).reshape(-1, 3)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        contact = np.asarray(track_contact, dtype=bool)
        c = np.asarray(com, dtype=np.float64)
        with self.server.atomic():
            for i, link in enumerate(self._links):
                f = self._frames[link]
                f.position = tuple(pos[i])
                f.wxyz = tuple(quat[i])
            self.body_pos = pos[self._links.index("body")] if "body" in self._links else pos[0]
            for k, link in enumerate(self._track_links):
                on = bool(contact[k]) if k < len(contact) else False
                if self._contact_state[k] != on:
                    for h in self._track_meshes.get(link, []):
                        h.color = TRACK_CONTACT if on else TRACK
                    self._contact_state[k] = on
                if belt_offset_m is not None:
                    off = float(np.asarray(belt_offset_m)[k])
                    if math.isfinite(off):
                        a, b, r = self._belt_axis[link]
                        self._belts[link].points = _belt_points(a, b, float(r[0]), off)
            z = float(np.mean(pts[:, 2])) if len(pts) else 0.0
            self._com.position = tuple(c)
            self._com_ground.position = (c[0], c[1], z + 0.005)
            self._com_line.points = np.array([[c, [c[0], c[1], z + 0.005]]], dtype=np.float32)
            self._contacts.points = (pts if len(pts) else np.full((1, 3), -100.0)).astype(
                np.float32
            )
            hull = convex_hull(pts[:, :2]) if len(pts) else np.zeros((0, 2))
            if len(hull) >= 2:
                ring = np.column_stack([hull, np.full(len(hull), z + 0.006)])
                segs = np.stack([ring, np.roll(ring, -1, axis=0)], axis=1)
            else:
                segs = np.full((1, 2, 3), -100.0)
            self._polygon.points = segs.astype(np.float32)
            self._polygon.colors = np.broadcast_to(
                np.array(_margin_colour(margin), dtype=np.uint8), segs.shape
            ).copy()
            self._show_forces(track_force_n, track_cop_m)

    def _show_forces(self, force: npt.ArrayLike | None, cop: npt.ArrayLike | None) -> None:
        """Each track's arrow from its centre of pressure along its force, scaled by
        :data:`FORCE_SCALE_M_PER_N`; hidden below :data:`FORCE_MIN_N` (or with no data)."""
        n = len(self.force_arrows)
        nan = np.full((n, 3), np.nan)
        f = nan if force is None else np.asarray(force, dtype=np.float64).reshape(-1, 3)
        p = nan if cop is None else np.asarray(cop, dtype=np.float64).reshape(-1, 3)
        for k, arrow in enumerate(self.force_arrows):
            fk, pk = f[k], p[k]
            loaded = bool(np.isfinite(fk).all() and np.isfinite(pk).all())
            loaded = loaded and float(np.linalg.norm(fk)) >= FORCE_MIN_N
            if loaded:
                arrow.points = np.array([[pk, pk + fk * FORCE_SCALE_M_PER_N]], dtype=np.float32)
            if arrow.visible != loaded:
                arrow.visible = loaded

    def follow(self, previous_body: npt.NDArray[np.float64]) -> None:
        """Move every browser's camera by the body's displacement since ``previous_body``
        (keeping the angle and distance each viewer orbited to)."""
        d = self.body_pos - previous_body
        if not np.any(np.abs(d) > 1e-6):
            return
        for client in self.server.get_clients().values():
            # viser moves look_at with the position, keeping the orientation.
            client.camera.position = tuple(np.asarray(client.camera.position) + d)

    def aim(self, client: Any) -> None:
        """Point ``client``'s camera at the body from :data:`CAMERA_OFFSET`."""
        with client.atomic():
            client.camera.position = tuple(self.body_pos + CAMERA_OFFSET)
            client.camera.look_at = tuple(self.body_pos)
            client.camera.up_direction = (0.0, 0.0, 1.0)


def _downsample(n: int) -> npt.NDArray[np.int64]:
    return np.unique(np.linspace(0, n - 1, min(n, _PLOT_POINTS)).round().astype(np.int64))


class _Charts:
    """uPlot charts of recorded series with a vertical line at the current time.

    uPlot draws nothing for a series that holds NaN (it takes null for a gap, which NumPy
    arrays cannot carry), so missing values are sent as 0 and the "now" line is a series of
    its own: the chart's lowest value everywhere, with three points at the current time
    (low, high, low) spliced into the x values (where the other series are interpolated)."""

    def __init__(
        self,
        gui: Any,
        t: npt.NDArray[np.float64],
        charts: Sequence[tuple[str, Sequence[tuple[str, npt.NDArray[Any], str]]]],
    ) -> None:
        idx = _downsample(len(t))
        self._t = np.asarray(t, dtype=np.float64)[idx]
        self._charts: list[tuple[Any, list[npt.NDArray[np.float64]], float, float]] = []
        for title, series in charts:
            ys = [
                np.nan_to_num(np.asarray(y, dtype=np.float64)[idx], nan=0.0, posinf=0.0, neginf=0.0)
                for _, y, _ in series
            ]
            lo = float(min(y.min() for y in ys))
            hi = float(max(y.max() for y in ys))
            if hi <= lo:
                hi = lo + 1.0
            cfg = (
                [{"label": "t (s)"}]
                + [{"label": label, "stroke": colour, "width": 1.5} for label, _, colour in series]
                + [{"label": "now", "stroke": "#000000", "width": 1.0}]
            )
            handle = gui.add_uplot(
                data=self._data(ys, lo, hi, 0.0),
                series=tuple(cfg),
                title=title,
                aspect=2.0,
                scales={"x": {"time": False, "auto": True}, "y": {"auto": True}},
                legend={"show": True, "live": False},
                cursor={"show": False},
            )
            self._charts.append((handle, ys, lo, hi))
        self._last = math.nan

    def _data(
        self, ys: Sequence[npt.NDArray[np.float64]], lo: float, hi: float, t_now: float
    ) -> tuple[npt.NDArray[np.float64], ...]:
        k = int(np.searchsorted(self._t, t_now))
        x = np.concatenate([self._t[:k], [t_now] * 3, self._t[k:]])
        out = [x]
        for y in ys:
            v = float(np.interp(t_now, self._t, y))
            out.append(np.concatenate([y[:k], [v] * 3, y[k:]]))
        marker = np.full(len(x), lo)
        marker[k + 1] = hi
        out.append(marker)
        return tuple(out)

    def mark(self, t_now: float) -> None:
        """Move the line to ``t_now`` (s from the start)."""
        if t_now == self._last:
            return
        self._last = t_now
        for handle, ys, lo, hi in self._charts:
            handle.data = self._data(ys, lo, hi, t_now)


class ReplayServer:
    """Serves a recording on http://127.0.0.1:``port``/ (``port`` 0: any free port; a busy
    port: the next free one) with a timeline and synchronised charts.

    Use :meth:`serve` to block until stopped, or :meth:`close`. ``fps``: scene updates per
    second while playing."""

    def __init__(
        self, recording: Recording, port: int = 8080, fps: float = 30.0, verbose: bool = False
    ) -> None:
        viser = require_viser()
        if not (0 <= int(port) <= 65535):
            raise ValueError(f"port: expected 0-65535, got {port}")
        if not (math.isfinite(fps) and 1 <= fps <= 120):
            raise ValueError(f"fps: expected 1-120, got {fps}")
        self.rec = recording
        self.server = viser.ViserServer(
            host=HOST, port=int(port), verbose=verbose, label="cricket-gym replay"
        )
        self.port = int(self.server.get_port())
        self.url = f"http://{HOST}:{self.port}/"
        r = recording
        self.scene = RobotScene(
            self.server,
            r.model,
            r.link_names,
            r.meta.get("track_links", [f"{leg}_link4" for leg in LEGS]),
            r.terrain,
        )
        t = r.time_s
        self.t0, self.t1 = float(t[0]), float(t[-1])
        belt = np.nan_to_num(np.asarray(r["belt_speed_m_s"], dtype=np.float64))
        dt = np.diff(t, prepend=t[0])
        self._belt_travel = np.cumsum(belt * dt[:, None], axis=0)
        self._fps = float(fps)
        self._lock = threading.Lock()
        self._time = self.t0
        self._playing = False
        self._speed = 1.0
        self._follow = True
        self._shown = -1
        self._gui_shown = -1
        self._gui_at = 0.0
        self._stop = threading.Event()
        self.frames_shown = 0
        """Scene updates sent so far (for measuring the replay's frame rate)."""
        self._build_gui()
        self._show(0)
        self.server.on_client_connect(self.scene.aim)
        self._thread = threading.Thread(target=self._loop, name="cricket-gym-replay", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui, r = self.server.gui, self.rec
        m = r.meta
        gui.configure_theme(
            control_width="large", dark_mode=False, show_logo=False, show_share_button=False
        )
        gui.add_markdown(
            f"**{m.get('env_id')}** · seed {m.get('seed')} · {r.n_frames} frames · "
            f"{r.duration_s:.1f} s · ended: {m.get('termination') or 'cut short'}"
        )
        step = float(np.median(np.diff(r.time_s))) if r.n_frames > 1 else 0.02
        self._slider = gui.add_slider(
            "time (s)",
            min=0.0,
            max=round(max(self.t1 - self.t0, step), 3),
            step=max(step, 1e-3),
            initial_value=0.0,
        )
        # The last value the loop wrote into the slider: its own update comes back through
        # on_update, possibly after a later seek, and must not move the time back.
        self._slider_set: float | None = None
        self._slider.on_update(lambda _: self._scrub(float(self._slider.value)))
        self._buttons = gui.add_button_group("playback", ("play", "pause", "start", "end"))
        self._buttons.on_click(lambda ev: self._button(str(ev.target.value)))
        self._speed_dd = gui.add_dropdown(
            "speed", ("0.25", "0.5", "1", "2", "4", "8"), initial_value="1"
        )
        self._speed_dd.on_update(lambda _: self._set_speed(float(self._speed_dd.value)))
        self._follow_cb = gui.add_checkbox("camera follows the robot", initial_value=True)
        self._follow_cb.on_update(lambda _: setattr(self, "_follow", bool(self._follow_cb.value)))
        self._readout = gui.add_markdown("")
        t = r.time_s - self.t0
        legs = m.get("legs", list(LEGS))
        charts: list[tuple[str, list[tuple[str, npt.NDArray[Any], str]]]] = []
        if r.get("leg_power_w") is not None:
            lp = r["leg_power_w"]
            charts.append(
                (
                    "power (W)",
                    [("total", r["power_w"], "#000000")]
                    + [(leg, lp[:, k], LEG_COLOURS[k % 4]) for k, leg in enumerate(legs)],
                )
            )
        else:
            charts.append(("power (W)", [("total", r["power_w"], "#000000")]))
        energy: list[tuple[str, npt.NDArray[Any], str]] = [("total", r["energy_j"], "#000000")]
        if r.get("leg_energy_j") is not None:
            le = r["leg_energy_j"]
            energy += [(leg, le[:, k], LEG_COLOURS[k % 4]) for k, leg in enumerate(legs)]
        else:
            energy += [
                ("heat", r["energy_heat_j"], "#d62728"),
                ("mech", r["energy_mech_j"], "#1f77b4"),
            ]
        charts.append(("cumulative energy (J)", energy))
        charts.append(
            (
                "stability margin (m)",
                [("margin", np.clip(r["stability_margin_m"], -0.5, 0.5), "#2ca02c")],
            )
        )
        phase = r.get("info_phase")
        extra = [("phase", phase, "#9467bd")] if phase is not None else []
        mode = r.get("info_mode")
        if mode is not None:
            extra.append(("mode (0 roll, 1 walk)", mode, "#8c564b"))
        if extra:
            charts.append(("gait phase / mode", extra))
        rewards = [
            (k[len("info_reward_") :], r[k], LEG_COLOURS[i % 4])
            for i, k in enumerate(sorted(a for a in r.arrays if a.startswith("info_reward_")))
        ]
        if rewards:
            charts.append(("reward terms", rewards))
        self._charts = _Charts(gui, t, charts)

    def _button(self, which: str) -> None:
        with self._lock:
            if which == "play":
                if self._time >= self.t1:
                    self._time = self.t0
                self._playing = True
            elif which == "pause":
                self._playing = False
            elif which == "start":
                self._time, self._playing = self.t0, False
            elif which == "end":
                self._time, self._playing = self.t1, False

    def _set_speed(self, speed: float) -> None:
        with self._lock:
            self._speed = speed

    def _scrub(self, offset_s: float) -> None:
        half = 0.5 * self._slider.step
        with self._lock:
            if self._slider_set is not None and abs(offset_s - self._slider_set) <= half:
                return  # the echo of the loop's own update, not a user's scrub
            if abs(offset_s - (self._time - self.t0)) > half:
                self._time = self.t0 + offset_s
                self._playing = False

    # ------------------------------------------------------------------------------
    @property
    def frame(self) -> int:
        """The row shown now."""
        return self._shown

    @property
    def playing(self) -> bool:
        return self._playing

    def seek(self, t_s: float) -> None:
        """Show simulated time ``t_s`` from the start (and pause)."""
        with self._lock:
            self._time = self.t0 + float(np.clip(t_s, 0.0, self.t1 - self.t0))
            self._playing = False

    def play(self, speed: float | None = None) -> None:
        if speed is not None:
            self._set_speed(speed)
        self._button("play")

    def pause(self) -> None:
        self._button("pause")

    def _show(self, i: int) -> None:
        r = self.rec
        previous = self.scene.body_pos.copy()
        self.scene.update(
            r["link_pos"][i],
            r["link_quat"][i],
            r["com"][i],
            r["contact_points"][i],
            r["track_contact"][i],
            float(r["stability_margin_m"][i]),
            self._belt_travel[i],
            r["track_force_n"][i],
            r["track_cop_m"][i],
        )
        if self._follow and self._shown >= 0:
            self.scene.follow(previous)
        self._shown = i
        self.frames_shown += 1

    def _update_gui(self, i: int, t: float) -> None:
        """The readout, the slider and the charts' time line for row ``i`` at time ``t``."""
        r = self.rec
        offset = t - self.t0
        self._charts.mark(offset)
        if abs(float(self._slider.value) - offset) > 0.5 * self._slider.step:
            value = round(offset, 3)
            with self._lock:
                self._slider_set = value
            self._slider.value = value
        lines = [
            f"t = {r.time_s[i] - self.t0:.2f} s · frame {i + 1}/{r.n_frames}",
            (
                f"margin {r['stability_margin_m'][i]:+.3f} m · power {r['power_w'][i]:.0f} W"
                f" · energy {r['energy_j'][i]:.0f} J"
            ),
        ]
        if r.get("info_phase") is not None:
            lines.append(f"phase {r['info_phase'][i]:.0f}")
        self._readout.content = "  \n".join(lines)

    def _loop(self) -> None:
        last = time.monotonic()
        period = 1.0 / self._fps
        while not self._stop.wait(period):
            now = time.monotonic()
            with self._lock:
                if self._playing:
                    self._time = min(self._time + (now - last) * self._speed, self.t1)
                    if self._time >= self.t1:
                        self._playing = False
                t, playing = self._time, self._playing
            last = now
            i = self.rec.frame_at(t)
            try:
                if i != self._shown:
                    self._show(i)
                # The panel (charts above all) re-renders in the browser on each change: at
                # most every GUI_PERIOD_S while playing, at once when paused or scrubbed.
                if i != self._gui_shown and (not playing or now - self._gui_at >= GUI_PERIOD_S):
                    self._update_gui(i, t)
                    self._gui_shown, self._gui_at = i, now
            except Exception:  # a client that went away mid-update
                if self._stop.is_set():
                    return
                raise

    def serve(self, max_idle_s: float | None = None, max_s: float | None = None) -> str:
        """Block until Ctrl-C, ``max_s`` seconds, or ``max_idle_s`` seconds without a
        browser connected; returns why it stopped. Stops the server either way."""
        start = idle_from = time.monotonic()
        try:
            while True:
                time.sleep(0.2)
                now = time.monotonic()
                if self.server.get_clients():
                    idle_from = now
                if max_s is not None and now - start >= max_s:
                    return f"stopped after {max_s:g} s"
                if max_idle_s is not None and now - idle_from >= max_idle_s:
                    return f"stopped: no browser connected for {max_idle_s:g} s"
        except KeyboardInterrupt:
            return "stopped (interrupted)"
        finally:
            self.close()

    def close(self) -> None:
        """Stop the playback thread and the server; safe to call twice."""
        if self._stop.is_set():
            return
        self._stop.set()
        self._thread.join(timeout=5)
        self.server.stop()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class LiveViewer:
    """The live 3D view of an environment (``render_mode="human", viewer="browser"``): the
    server starts on the first :meth:`show`, prints its address, and stops at :meth:`close`
    (the environment's ``close()``) or when the process ends. Charts of the last
    ``history`` steps: power, energy, margin."""

    def __init__(
        self,
        title: str = "cricket-gym",
        port: int = 8080,
        history: int = 500,
        verbose: bool = False,
    ) -> None:
        self._title = title
        self._port = port
        self._verbose = verbose
        self._history: deque[tuple[float, float, float, float]] = deque(maxlen=history)
        self.server: Any = None
        self.scene: RobotScene | None = None
        self.url: str | None = None
        self._terrain_key: Any = None
        self._belt = np.zeros(4)
        self._last_t: float | None = None

    def _start(
        self,
        model: UrdfModel,
        link_names: Sequence[str],
        track_links: Sequence[str],
        terrain: npt.NDArray[np.float64],
    ) -> None:
        viser = require_viser()
        if self.server is None:
            self.server = viser.ViserServer(
                host=HOST, port=int(self._port), verbose=self._verbose, label=self._title
            )
            self.url = f"http://{HOST}:{self.server.get_port()}/"
            print(f"{self._title}: live 3D view at {self.url}", flush=True)
            gui = self.server.gui
            gui.configure_theme(
                control_width="large", dark_mode=False, show_logo=False, show_share_button=False
            )
            gui.add_markdown(f"**{self._title}** (live)")
            self._readout = gui.add_markdown("")
            self._follow_cb = gui.add_checkbox("camera follows the robot", initial_value=True)
            self._plot = gui.add_uplot(
                data=(np.zeros(2), np.zeros(2), np.zeros(2)),
                series=(
                    {"label": "t (s)"},
                    {"label": "power (W)", "stroke": "#000000"},
                    {"label": "margin (mm)", "stroke": "#2ca02c"},
                ),
                title="power and stability margin",
                aspect=2.0,
                scales={"x": {"time": False, "auto": True}, "y": {"auto": True}},
            )
            self.server.on_client_connect(lambda c: self.scene.aim(c) if self.scene else None)
        else:
            self.server.scene.reset()
        self.scene = RobotScene(self.server, model, link_names, track_links, terrain)
        self._terrain_key = terrain.tobytes()

    def show(
        self,
        model: UrdfModel,
        track_links: Sequence[str],
        data: Mapping[str, Any],
        info: Mapping[str, Any] | None = None,
        belt_speed: npt.ArrayLike | None = None,
    ) -> None:
        """Show one state from a ``BatchEnv``'s render data (and the step's info)."""
        names = [str(p[0]) for p in data["link_poses"]]
        terrain = np.array(
            [[*b["min"], *b["max"], b["friction"]] for b in data["terrain_boxes"]], dtype=np.float64
        ).reshape(-1, 7)
        if self.scene is None or terrain.tobytes() != self._terrain_key:
            self._start(model, names, track_links, terrain)
        assert self.scene is not None
        t = float(data["time_s"])
        if self._last_t is None or t < self._last_t:
            self._belt = np.zeros(len(track_links))
            self._history.clear()
        elif belt_speed is not None:
            self._belt = self._belt + np.nan_to_num(np.asarray(belt_speed, dtype=np.float64)) * (
                t - self._last_t
            )
        self._last_t = t
        previous = self.scene.body_pos.copy()
        self.scene.update(
            np.array([p[1] for p in data["link_poses"]]),
            np.array([p[2] for p in data["link_poses"]]),
            data["com"],
            data["contact_points"],
            data["track_contact"],
            float(data["stability_margin_m"]),
            self._belt,
            data.get("track_force_n"),
            data.get("track_cop_m"),
        )
        if self._follow_cb.value:
            self.scene.follow(previous)
        info = info or {}
        power = float(info.get("step_energy_j", math.nan))
        margin = float(data["stability_margin_m"])
        self._history.append((t, power, margin, float(info.get("energy_j", math.nan))))
        self._readout.content = (
            f"t = {t:.2f} s · margin {margin:+.3f} m · energy "
            f"{float(info.get('energy_j', math.nan)):.0f} J"
        )
        if len(self._history) >= 2 and len(self._history) % 5 == 0:
            h = np.array(self._history)
            dt = np.diff(h[:, 0], prepend=h[0, 0])
            p = np.divide(h[:, 1], dt, out=np.zeros(len(h)), where=dt > 0)
            self._plot.data = (h[:, 0], p, np.clip(h[:, 2], -0.5, 0.5) * 1000)

    def close(self) -> None:
        """Stop the server; safe to call twice."""
        if self.server is not None:
            self.server.stop()
            self.server = None
            self.scene = None
