"""Offscreen pictures of the Cricket on its terrain: a side view (x-z) and a top view (x-y).

:class:`Renderer` draws a :class:`Frame` with matplotlib's Agg backend (no display, no GPU,
no pyplot) into an RGB array of shape ``(height, width, 3)``, dtype ``uint8``. It reuses one
figure and updates its artists in place, so one frame costs a single Agg draw.

The side view (top panel) shows the floor (z = 0) and the terrain boxes as grey rectangles,
the body box, the legs (lines joining consecutive link origins of each leg) and the tracks
(the track capsules, as thick rounded lines between their ends; darker when touching the
terrain), the centre of mass and the track-terrain contact points. The top view (bottom
panel) shows the same from above plus the support polygon, the convex hull of the contact
points, green when the stability margin is positive and red otherwise. The camera follows
the body: x spans body x ± 1 m in both panels, z spans -0.1 to 0.8 m (raised with the body
when it climbs higher than 0.4 m) and y spans body y ± 0.45 m, at equal aspect.

:class:`HumanWindow` shows such arrays in an interactive matplotlib window::

    sim = cricket_gym.Simulation()
    state = sim.reset(seed=0, sim_config={"terrain": {"kind": "stairs", "rise_ht": 2}})
    renderer = Renderer(640, 480)
    frame = Frame(
        link_poses=sim.link_poses(),
        terrain_boxes=sim.terrain_boxes(),
        com=state["com"],
        contact_points=state["contact_points"],
        track_contact=state["track_contact"],
        stability_margin_m=state["stability_margin_m"],
        title=f"t = {state['time_s']:.2f} s",
    )
    rgb = renderer.render(frame)  # (480, 640, 3) uint8

The link geometry (body box, track capsules) is the URDF's (``configs/robot/cricket.urdf``),
copied below as constants; ``tests/test_render.py`` checks that they still agree.
"""

from __future__ import annotations

import math
import os
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Self

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties, findfont, get_font
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon, Rectangle

from .geometry import convex_hull

__all__ = ["Frame", "HumanWindow", "Renderer"]

# Robot geometry, from configs/robot/cricket.urdf (checked by tests/test_render.py).
_BODY_LINK = "body"
_BODY_HALF_EXTENTS_M = (0.185, 0.1425, 0.075)  # half of the body box 0.37 x 0.285 x 0.15 m
# The track is link 4's capsule: its axis runs from (0, 0, b) to (a, 0, b) in the link frame.
_TRACK_LINK_INDEX = 4
_TRACK_A_M = 0.2196
_TRACK_B_M = 0.0285
_TRACK_RADIUS_M = 0.05
_LEG_LINE_WIDTH_M = 0.03  # drawn width of the leg lines (the link capsules are 0.05 m thick)
# Order of the legs in track_contact (configs/robot/cricket.yaml's `legs`); a leg of another
# name comes after these, in the order of link_poses.
_LEG_ORDER = ("fl", "fr", "rl", "rr")
_LEG_LINK_RE = re.compile(r"^(?P<leg>.+)_link(?P<index>\d+)$")

# View: metres around the body.
_HALF_SPAN_X_M = 1.0
_MAX_HALF_SPAN_X_M = 1.5  # wide pictures show up to +-1.5 m rather than white margins
_SPAN_Z_M = 0.9
_Z_LOW_M = -0.1
_BODY_Z_ABOVE_LOW_M = 0.5  # the side view rises with the body when it is higher than this
_HALF_SPAN_Y_M = 0.45

# Colours.
_BACKGROUND = "#ffffff"
_TEXT = "#000000"
_GRID = "#8a96a6"
_SKY = "#eef3f8"
_FLOOR = "#c9c2b8"
_TERRAIN = "#9a9a9a"
_TERRAIN_EDGE = "#555555"
_BODY = "#3b6fb6"
_BODY_EDGE = "#1f3f6e"
_LEG = "#404040"
_TRACK_CONTACT = "#c25e00"
_TRACK_FREE = "#f0b070"
_CONTACT_POINT = "#7b1fa2"
_COM_FACE = "#ffd600"
_COM_EDGE = "#000000"
_STABLE = "#2ca02c"
_UNSTABLE = "#d62728"
_SUPPORT_ALPHA = 0.35
_FAR_ALPHA = 0.45  # legs and tracks behind the body in the side view

_DPI = 100.0


@dataclass(frozen=True, eq=False)
class Frame:
    """Everything one picture needs; all positions are world-frame metres.

    ``eq=False``: frames hold numpy arrays, so they compare (and hash) by identity.
    """

    link_poses: list[tuple[str, np.ndarray, np.ndarray]]
    """(link name, position (3,), quaternion w, x, y, z (4,)) per link, as returned by
    :meth:`cricket_gym._core.Simulation.link_poses`; must contain the ``body`` link."""
    terrain_boxes: list[dict]
    """The terrain's boxes besides the floor (the plane z = 0), as returned by
    :meth:`cricket_gym._core.Simulation.terrain_boxes`: dicts with ``min`` and ``max``
    corners (3,) (and ``friction``, unused here)."""
    com: np.ndarray
    """Centre of mass of the robot (3,)."""
    contact_points: np.ndarray
    """Track-terrain contact points (k, 3); k may be 0."""
    track_contact: np.ndarray
    """Whether each track touches the terrain (4,) bool, in the order fl, fr, rl, rr."""
    stability_margin_m: float
    """Static stability margin (m): positive when the COM projects inside the support
    polygon; -inf (or any non-positive value) draws the polygon red."""
    title: str = ""
    """Text written at the top left of the picture."""


def _rotation_matrices(quats: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Rotation matrices (n, 3, 3) of quaternions (n, 4) w, x, y, z (normalised here)."""
    q = quats / np.linalg.norm(quats, axis=1, keepdims=True)
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


def _vector(value: Any, shape: tuple[int, ...], name: str) -> npt.NDArray[np.float64]:
    """``value`` as a finite float array of ``shape``; ValueError naming ``name`` otherwise."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr}")
    return arr


@dataclass
class _Robot:
    """A frame's robot geometry in world coordinates."""

    body_pos: npt.NDArray[np.float64]  # (3,)
    body_corners: npt.NDArray[np.float64]  # (8, 3)
    legs: list[npt.NDArray[np.float64]]  # per leg: link origins (m, 3), in link order
    tracks: list[npt.NDArray[np.float64] | None]  # per leg: track axis ends (2, 3)


def _robot_geometry(frame: Frame) -> tuple[_Robot, list[str]]:
    """The world geometry of the frame's links, and the leg names in track_contact order."""
    poses = frame.link_poses
    if len(poses) == 0:
        raise ValueError("link_poses is empty")
    names = [str(p[0]) for p in poses]
    pos = np.array([np.asarray(p[1], dtype=np.float64) for p in poses])
    quat = np.array([np.asarray(p[2], dtype=np.float64) for p in poses])
    if pos.shape != (len(poses), 3) or quat.shape != (len(poses), 4):
        raise ValueError(
            "link_poses must hold (name, position (3,), quaternion (4,)) tuples, got positions "
            f"of shape {pos.shape} and quaternions of shape {quat.shape}"
        )
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(quat))):
        raise ValueError("link_poses holds non-finite positions or quaternions")
    if np.any(np.linalg.norm(quat, axis=1) < 1e-9):
        raise ValueError("link_poses holds a zero quaternion")
    if _BODY_LINK not in names:
        raise ValueError(f"link_poses has no {_BODY_LINK!r} link (links: {names})")
    rot = _rotation_matrices(quat)

    ib = names.index(_BODY_LINK)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    corners = pos[ib] + (signs * np.array(_BODY_HALF_EXTENTS_M)) @ rot[ib].T

    links: dict[str, list[tuple[int, int]]] = {}
    for i, name in enumerate(names):
        m = _LEG_LINK_RE.match(name)
        if m:
            links.setdefault(m["leg"], []).append((int(m["index"]), i))
    order = [leg for leg in _LEG_ORDER if leg in links]
    order += [leg for leg in links if leg not in order]
    track_end = np.array([[0.0, 0.0, _TRACK_B_M], [_TRACK_A_M, 0.0, _TRACK_B_M]])
    legs: list[npt.NDArray[np.float64]] = []
    tracks: list[npt.NDArray[np.float64] | None] = []
    for leg in order:
        chain = sorted(links[leg])
        legs.append(pos[[i for _, i in chain]])
        track = [i for k, i in chain if k == _TRACK_LINK_INDEX]
        tracks.append(pos[track[0]] + track_end @ rot[track[0]].T if track else None)
    return _Robot(pos[ib], corners, legs, tracks), order


class _TextStamps:
    """Strings rasterised once with FreeType and stamped onto the picture with numpy.

    Drawing matplotlib Text artists (tick labels above all) cost about 0.6 ms each, most of a
    frame; the geometry alone draws in a few ms. So the renderer draws no Text: it renders each
    string once with matplotlib's FreeType wrapper (``matplotlib.ft2font``, the font
    matplotlib itself would use), keeps the coverage bitmap (tick labels repeat from frame to
    frame) and alpha-blends it onto the RGB array after the Agg draw.
    """

    _MAX_CACHED = 512

    def __init__(self, size_pt: float) -> None:
        self._font = get_font(findfont(FontProperties()))
        self._size_pt = size_pt
        self._cache: dict[str, tuple[npt.NDArray[np.float32], float]] = {}
        bitmap, descent = self._bitmap("0")
        self.digit_px = bitmap.shape[0] - descent  # height of a digit above the baseline

    def _bitmap(self, text: str) -> tuple[npt.NDArray[np.float32], float]:
        """Coverage (h, w) in [0, 1] of ``text`` and its descent below the baseline (px)."""
        hit = self._cache.get(text)
        if hit is not None:
            return hit
        font = self._font
        font.clear()
        font.set_size(self._size_pt, _DPI)
        font.set_text(text, 0.0)
        font.draw_glyphs_to_bitmap(antialiased=True)
        bitmap = np.asarray(font.get_image(), dtype=np.float32) / 255.0
        entry = (bitmap, font.get_descent() / 64.0)
        if len(self._cache) >= self._MAX_CACHED:
            self._cache.pop(next(iter(self._cache)))
        self._cache[text] = entry
        return entry

    def stamp(
        self,
        img: npt.NDArray[np.uint8],
        text: str,
        x: float,
        y: float,
        color: npt.NDArray[np.float32],
        ha: str = "left",
        va: str = "baseline",
        vertical: bool = False,
    ) -> None:
        """Blend ``text`` onto ``img`` at pixel (x, y) (y down) with the given anchoring.

        ``va``: "top" or "center" place a digit's top or middle at y, "baseline" the baseline.
        ``vertical`` turns the text a quarter turn counter-clockwise, centred on (x, y).
        """
        if not text:
            return
        bitmap, descent = self._bitmap(text)
        if vertical:
            bitmap = np.rot90(bitmap)
            top, left = y - bitmap.shape[0] / 2.0, x - bitmap.shape[1] / 2.0
        else:
            baseline = {"top": y + self.digit_px, "center": y + self.digit_px / 2.0}.get(va, y)
            top = baseline - (bitmap.shape[0] - descent)
            left = x - bitmap.shape[1] * {"left": 0.0, "center": 0.5, "right": 1.0}[ha]
        r0, c0 = round(top), round(left)
        h, w = bitmap.shape
        ra, ca = max(r0, 0), max(c0, 0)
        rb, cb = min(r0 + h, img.shape[0]), min(c0 + w, img.shape[1])
        if rb <= ra or cb <= ca:
            return
        alpha = bitmap[ra - r0 : rb - r0, ca - c0 : cb - c0, None]
        region = img[ra:rb, ca:cb].astype(np.float32)
        img[ra:rb, ca:cb] = (region + (color - region) * alpha + 0.5).astype(np.uint8)


def _tick_step(span_px_per_m: float, min_gap_px: float) -> float:
    """The smallest of 0.1, 0.2, 0.25, 0.5, 1, 2 m whose ticks are min_gap_px apart or more."""
    for step in (0.1, 0.2, 0.25, 0.5, 1.0, 2.0):
        if step * span_px_per_m >= min_gap_px:
            return step
    return 5.0


def _ticks(lo: float, hi: float, step: float) -> npt.NDArray[np.float64]:
    """Multiples of ``step`` in [lo, hi]."""
    return np.arange(math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9) + 1) * step


def _tick_label(value: float, step: float) -> str:
    decimals = 0 if step >= 1.0 else (1 if round(step * 10) == step * 10 else 2)
    label = f"{value:.{decimals}f}"
    return label[1:] if label.startswith("-") and float(label) == 0.0 else label


class Renderer:
    """Draws :class:`Frame` s offscreen (matplotlib Agg, no pyplot) into RGB arrays.

    One figure of ``width`` x ``height`` pixels is made once; each frame updates its artists
    and costs one Agg draw. Text (tick labels, axis labels, title, margin) is stamped onto the
    array afterwards from cached glyph bitmaps (see ``_TextStamps``). Not thread-safe: use one
    renderer per thread.
    """

    def __init__(self, width: int = 640, height: int = 480) -> None:
        """Make the figure of ``width`` x ``height`` pixels.

        Raises ValueError naming the argument unless 64 <= width, height <= 4096, TypeError
        naming it when it is not an integer.
        """
        for name, value in (("width", width), ("height", height)):
            if isinstance(value, bool) or not isinstance(value, int | np.integer):
                raise TypeError(f"{name} must be an integer in [64, 4096], got {value!r}")
            if not 64 <= value <= 4096:
                raise ValueError(f"{name} must be in [64, 4096] pixels, got {value}")
        self.width = int(width)
        self.height = int(height)
        self._closed = False
        # The extra 0.01 px keeps Agg's int() of the figure size from losing a pixel.
        self._fig = Figure(
            figsize=((self.width + 0.01) / _DPI, (self.height + 0.01) / _DPI),
            dpi=_DPI,
            facecolor=_BACKGROUND,
        )
        self._canvas = FigureCanvasAgg(self._fig)
        self._layout()
        self._build()

    # -- layout and artists --------------------------------------------------------------

    def _layout(self) -> None:
        """Pixel geometry of the two panels (same metres per pixel, equal aspect)."""
        w, h = self.width, self.height
        self._fs = max(4.0, min(14.0, 8.0 * min(w / 640.0, h / 480.0)))  # font size, points
        em = self._fs * _DPI / 72.0  # the font size in pixels
        self._em = em
        self._labels = min(w, h) >= 160  # tick and axis labels; too cramped below
        if self._labels:
            left, right, top, bottom, gap = 4.6 * em, 1.2 * em, 2.0 * em, 3.0 * em, 2.0 * em
        else:
            left, right, top, bottom, gap = 2.0, 2.0, 1.6 * em, 2.0, 3.0
        avail_w = max(8.0, w - left - right)
        avail_h = max(8.0, h - top - bottom - gap)
        span_v = (_SPAN_Z_M, 2.0 * _HALF_SPAN_Y_M)
        scale = min(avail_w / (2.0 * _HALF_SPAN_X_M), avail_h / sum(span_v))  # px per metre
        # Wider pictures show more x (at most +-1.5 m) rather than white margins.
        self._half_x = min(_MAX_HALF_SPAN_X_M, max(_HALF_SPAN_X_M, avail_w / (2.0 * scale)))
        self._scale = scale
        aw = 2.0 * self._half_x * scale
        x0 = left + (avail_w - aw) / 2.0
        side_h, top_h = span_v[0] * scale, span_v[1] * scale
        y0 = top + (avail_h - side_h - top_h) / 2.0  # top edge of the side view, px from top
        # Panel rectangles in pixels from the top left: (left, top, width, height).
        self._side_px = (x0, y0, aw, side_h)
        self._top_px = (x0, y0 + side_h + gap, aw, top_h)
        self._x_step = _tick_step(scale, 3.6 * em)
        self._v_step = _tick_step(scale, 1.8 * em)

    def _build(self) -> None:
        w, h = self.width, self.height
        pt_per_m = self._scale * 72.0 / _DPI  # points per metre, for line widths in metres
        self._text = _TextStamps(self._fs)

        def axes(rect_px: tuple[float, float, float, float], face: str) -> Axes:
            left, top, aw, ah = rect_px
            ax = self._fig.add_axes((left / w, 1.0 - (top + ah) / h, aw / w, ah / h))
            ax.set_facecolor(face)
            ax.set_autoscale_on(False)
            ax.xaxis.set_visible(False)  # ticks and labels are stamped by render()
            ax.yaxis.set_visible(False)
            for spine in ax.spines.values():
                spine.set_linewidth(0.8)
            return ax

        self._side = axes(self._side_px, _SKY)
        self._top = axes(self._top_px, _FLOOR)

        track_lw = 2.0 * _TRACK_RADIUS_M * pt_per_m
        leg_lw = max(0.8, _LEG_LINE_WIDTH_M * pt_per_m)
        dot = max(1.5, 0.5 * self._fs)

        def lines(ax: Axes, lw: float, color: str, z: float, alpha: float = 1.0) -> LineCollection:
            lc = LineCollection(
                [], linewidths=lw, colors=color, capstyle="round", joinstyle="round", zorder=z
            )
            lc.set_alpha(alpha)
            ax.add_collection(lc)
            return lc

        def points(ax: Axes, face: str, size: float, z: float, edge: str | None = None) -> Line2D:
            (line,) = ax.plot(
                [],
                [],
                linestyle="none",
                marker="o",
                markersize=size,
                markerfacecolor=face,
                markeredgecolor=edge or face,
                markeredgewidth=0.8 if edge else 0.0,
                zorder=z,
            )
            return line

        def terrain(ax: Axes) -> PolyCollection:
            pc = PolyCollection(
                [], facecolors=_TERRAIN, edgecolors=_TERRAIN_EDGE, linewidths=0.6, zorder=1
            )
            ax.add_collection(pc)
            return pc

        def body(ax: Axes) -> Polygon:
            patch = Polygon(
                np.zeros((3, 2)), closed=True, fc=_BODY, ec=_BODY_EDGE, lw=0.8, zorder=3
            )
            ax.add_patch(patch)
            return patch

        # Side view, back to front: floor, grid, terrain, far legs and tracks, body, near ones.
        ax = self._side
        ax.add_patch(Rectangle((-1e4, -1e3), 2e4, 1e3, facecolor=_FLOOR, lw=0, zorder=0.5))
        self._side_grid = lines(ax, 0.5, _GRID, 0.7, 0.6)
        self._side_terrain = terrain(ax)
        self._side_far_tracks = lines(ax, track_lw, _TRACK_FREE, 2, _FAR_ALPHA)
        self._side_far_legs = lines(ax, leg_lw, _LEG, 2.1, _FAR_ALPHA)
        self._side_body = body(ax)
        self._side_near_legs = lines(ax, leg_lw, _LEG, 4)
        self._side_near_tracks = lines(ax, track_lw, _TRACK_FREE, 4.1)
        self._side_contacts = points(ax, _CONTACT_POINT, dot, 5)
        self._side_com = points(ax, _COM_FACE, 1.6 * dot + 2, 6, _COM_EDGE)

        # Top view, bottom to top: grid, terrain, tracks, legs, body, support polygon, points.
        ax = self._top
        self._top_grid = lines(ax, 0.5, _GRID, 0.7, 0.6)
        self._top_terrain = terrain(ax)
        self._top_tracks = lines(ax, track_lw, _TRACK_FREE, 2)
        self._top_legs = lines(ax, leg_lw, _LEG, 2.1)
        self._top_body = body(ax)
        self._support = Polygon(np.zeros((3, 2)), closed=True, lw=1.2, zorder=4)
        ax.add_patch(self._support)
        self._top_contacts = points(ax, _CONTACT_POINT, dot, 5)
        self._top_com = points(ax, _COM_FACE, 1.6 * dot + 2, 6, _COM_EDGE)

    # -- drawing -----------------------------------------------------------------------------

    def render(self, frame: Frame) -> np.ndarray:
        """Draw ``frame`` and return the picture, shape (height, width, 3), dtype uint8.

        Raises ValueError (naming the field) for a malformed frame and RuntimeError after
        :meth:`close`.
        """
        if self._closed:
            raise RuntimeError("Renderer.render called after close()")
        robot, leg_names = _robot_geometry(frame)
        com = _vector(frame.com, (3,), "com")
        contacts = np.asarray(frame.contact_points, dtype=np.float64)
        if contacts.size == 0:
            contacts = np.zeros((0, 3))
        if contacts.ndim != 2 or contacts.shape[1] != 3:
            raise ValueError(f"contact_points must have shape (k, 3), got {contacts.shape}")
        in_contact = np.asarray(frame.track_contact, dtype=bool).reshape(-1)
        if in_contact.shape != (len(leg_names),):
            raise ValueError(
                f"track_contact must have one entry per leg ({len(leg_names)}: "
                f"{', '.join(leg_names)}), got shape {in_contact.shape}"
            )
        margin = float(frame.stability_margin_m)
        lo, hi = _terrain_corners(frame.terrain_boxes)

        # Camera: x and y centred on the body; z from -0.1 m unless the body is high.
        bx, by, bz = (float(v) for v in robot.body_pos)
        z_low = max(_Z_LOW_M, bz - _BODY_Z_ABOVE_LOW_M)
        xlim = (bx - self._half_x, bx + self._half_x)
        side_ylim = (z_low, z_low + _SPAN_Z_M)
        top_ylim = (by - _HALF_SPAN_Y_M, by + _HALF_SPAN_Y_M)
        self._side.set_xlim(xlim)
        self._side.set_ylim(side_ylim)
        self._top.set_xlim(xlim)
        self._top.set_ylim(top_ylim)
        x_ticks = _ticks(*xlim, self._x_step)
        z_ticks = _ticks(*side_ylim, self._v_step)
        y_ticks = _ticks(*top_ylim, self._v_step)
        self._side_grid.set_segments(_grid(x_ticks, z_ticks, xlim, side_ylim))
        self._top_grid.set_segments(_grid(x_ticks, y_ticks, xlim, top_ylim))

        # Terrain: boxes as rectangles; in the top view the higher ones over the lower ones.
        self._side_terrain.set_verts(_rectangles(lo[:, [0, 2]], hi[:, [0, 2]]))
        by_height = np.argsort(hi[:, 2], kind="stable")
        self._top_terrain.set_verts(_rectangles(lo[by_height, :2], hi[by_height, :2]))

        # Body: the outline of its box's projection is the hull of the projected corners.
        self._side_body.set_xy(convex_hull(robot.body_corners[:, [0, 2]]))
        self._top_body.set_xy(convex_hull(robot.body_corners[:, :2]))

        # Legs and tracks; the side view looks along +y, so legs at larger y are behind.
        far_legs, near_legs, far_tracks, near_tracks = [], [], [], []
        far_colors, near_colors, top_tracks, top_colors = [], [], [], []
        for leg, track, touching in zip(robot.legs, robot.tracks, in_contact, strict=True):
            color = _TRACK_CONTACT if touching else _TRACK_FREE
            far = float(np.mean(leg[:, 1])) > by
            (far_legs if far else near_legs).append(leg[:, [0, 2]])
            if track is not None:
                (far_tracks if far else near_tracks).append(track[:, [0, 2]])
                (far_colors if far else near_colors).append(color)
                top_tracks.append(track[:, :2])
                top_colors.append(color)
        self._side_far_legs.set_segments(far_legs)
        self._side_near_legs.set_segments(near_legs)
        _set_tracks(self._side_far_tracks, far_tracks, far_colors)
        _set_tracks(self._side_near_tracks, near_tracks, near_colors)
        self._top_legs.set_segments([leg[:, :2] for leg in robot.legs])
        _set_tracks(self._top_tracks, top_tracks, top_colors)

        # Support polygon (green: stable, red: not), contact points, COM.
        hull = convex_hull(contacts[:, :2])
        margin_color = _STABLE if margin > 0.0 else _UNSTABLE
        self._support.set_visible(len(hull) > 0)
        if len(hull) > 0:
            self._support.set_xy(hull)
        self._support.set_facecolor((*_rgb(margin_color), _SUPPORT_ALPHA))
        self._support.set_edgecolor((*_rgb(margin_color), 0.9))
        self._side_contacts.set_data(contacts[:, 0], contacts[:, 2])
        self._top_contacts.set_data(contacts[:, 0], contacts[:, 1])
        self._side_com.set_data([com[0]], [com[2]])
        self._top_com.set_data([com[0]], [com[1]])

        self._canvas.draw()
        rgba = np.asarray(self._canvas.buffer_rgba())
        img = np.array(rgba[: self.height, : self.width, :3])  # a copy: the buffer is reused

        # Text, stamped onto the array (see _TextStamps).
        em, text = self._em, self._text
        black = _rgb_array(_TEXT)
        text.stamp(img, frame.title, 0.5 * em, 0.45 * em, black, va="top")
        if math.isfinite(margin):
            margin_str = f"{margin:+.3f} m"
        else:  # -inf: no contacts at all
            margin_str = "-inf (no support)" if margin < 0.0 else str(margin)
        text.stamp(
            img,
            f"stability margin {margin_str}",
            self.width - 0.5 * em,
            0.45 * em,
            _rgb_array(margin_color),
            ha="right",
            va="top",
        )
        if self._labels:
            for (left, top, _, _), label in (
                (self._side_px, "side (x-z)"),
                (self._top_px, "top (x-y)"),
            ):
                text.stamp(img, label, left + 0.3 * em, top + 0.3 * em, black, va="top")
        if self._labels:
            self._stamp_axes(img, x_ticks, z_ticks, y_ticks, xlim, side_ylim, top_ylim)
        return img

    def _stamp_axes(
        self,
        img: npt.NDArray[np.uint8],
        x_ticks: npt.NDArray[np.float64],
        z_ticks: npt.NDArray[np.float64],
        y_ticks: npt.NDArray[np.float64],
        xlim: tuple[float, float],
        side_ylim: tuple[float, float],
        top_ylim: tuple[float, float],
    ) -> None:
        """Tick marks, tick labels and axis labels of both panels."""
        em, text, scale = self._em, self._text, self._scale
        black = _rgb_array(_TEXT)
        tick = max(2, round(0.35 * em))
        for (left, top, _, height), v_ticks, ylim, v_label in (
            (self._side_px, z_ticks, side_ylim, "z [m]"),
            (self._top_px, y_ticks, top_ylim, "y [m]"),
        ):
            bottom = top + height
            row = round(bottom)
            for x in x_ticks.tolist():
                col = left + (x - xlim[0]) * scale
                img[row : row + tick, max(0, round(col)) : max(0, round(col) + 1)] = 0
                label = _tick_label(x, self._x_step)
                text.stamp(img, label, col, bottom + tick + 0.25 * em, black, "center", "top")
            col0 = round(left)
            for v in v_ticks.tolist():
                y = bottom - (v - ylim[0]) * scale
                img[max(0, round(y)) : max(0, round(y) + 1), max(0, col0 - tick) : col0] = 0
                label = _tick_label(v, self._v_step)
                text.stamp(img, label, left - tick - 0.3 * em, y, black, "right", "center")
            text.stamp(img, v_label, left - 3.7 * em, top + height / 2.0, black, vertical=True)
        left, top, width, height = self._top_px
        text.stamp(
            img, "x [m]", left + width / 2.0, top + height + 1.6 * em, black, "center", "top"
        )

    def close(self) -> None:
        """Release the figure; calling it again does nothing."""
        if self._closed:
            return
        self._closed = True
        self._fig.clear()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _terrain_corners(
    boxes: Sequence[Any],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The boxes' lower and upper corners (n, 3); ValueError naming terrain_boxes if bad."""
    try:
        lo = np.array([np.asarray(b["min"], dtype=np.float64) for b in boxes]).reshape(-1, 3)
        hi = np.array([np.asarray(b["max"], dtype=np.float64) for b in boxes]).reshape(-1, 3)
    except (KeyError, TypeError, ValueError) as err:
        raise ValueError(
            f"terrain_boxes must hold dicts with 'min' and 'max' corners of shape (3,): {err}"
        ) from err
    if lo.shape != hi.shape or not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ValueError("terrain_boxes must hold finite 'min' and 'max' corners of shape (3,)")
    return lo, hi


def _grid(
    xs: npt.NDArray[np.float64],
    vs: npt.NDArray[np.float64],
    xlim: tuple[float, float],
    vlim: tuple[float, float],
) -> list[npt.NDArray[np.float64]]:
    """Grid lines at the ticks ``xs`` (vertical) and ``vs`` (horizontal)."""
    return [np.array([[x, vlim[0]], [x, vlim[1]]]) for x in xs] + [
        np.array([[xlim[0], v], [xlim[1], v]]) for v in vs
    ]


def _rectangles(
    lo: npt.NDArray[np.float64], hi: npt.NDArray[np.float64]
) -> list[npt.NDArray[np.float64]]:
    """Axis-aligned rectangles (4, 2) between the 2-D corners ``lo`` and ``hi`` (n, 2)."""
    return [
        np.array([[a[0], a[1]], [b[0], a[1]], [b[0], b[1]], [a[0], b[1]]])
        for a, b in zip(lo, hi, strict=True)
    ]


def _set_tracks(
    lc: LineCollection, segments: list[npt.NDArray[np.float64]], colors: list[str]
) -> None:
    lc.set_segments(segments)
    if colors:
        lc.set_color(colors)


_RGB_CACHE: dict[str, tuple[float, float, float]] = {}


def _rgb_array(color: str) -> npt.NDArray[np.float32]:
    """``#rrggbb`` as a float32 array of 0-255 values."""
    return np.array(_rgb(color), dtype=np.float32) * 255.0


def _rgb(color: str) -> tuple[float, float, float]:
    """``#rrggbb`` as floats in [0, 1]."""
    if color not in _RGB_CACHE:
        h = color.lstrip("#")
        _RGB_CACHE[color] = (int(h[0:2], 16) / 255, int(h[2:4], 16) / 255, int(h[4:6], 16) / 255)
    return _RGB_CACHE[color]


_NON_INTERACTIVE_BACKENDS = frozenset({"agg", "cairo", "pdf", "pgf", "ps", "svg", "template"})


class HumanWindow:
    """Shows frames in a matplotlib window (pyplot, interactive) where a display exists.

    Raises a RuntimeError naming the missing display when none exists: on Linux when neither
    ``DISPLAY`` nor ``WAYLAND_DISPLAY`` is set, and anywhere when pyplot's backend is not an
    interactive one (e.g. ``MPLBACKEND=Agg``). The window opens on the first :meth:`show`.
    """

    def __init__(self, title: str = "cricket-gym") -> None:
        """Check for a display and an interactive backend; RuntimeError when there is none."""
        if sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
        ):
            raise RuntimeError(
                "HumanWindow needs a display, but neither DISPLAY nor WAYLAND_DISPLAY is set; "
                "use Renderer for offscreen rgb arrays"
            )
        import matplotlib.pyplot as plt  # only here: pyplot picks a GUI backend on import

        backend = str(plt.get_backend()).lower()
        if backend in _NON_INTERACTIVE_BACKENDS or not _is_interactive_backend(backend):
            raise RuntimeError(
                f"HumanWindow needs a display, but matplotlib's backend {backend!r} is not "
                "interactive (no display found, or MPLBACKEND/matplotlib.use chose it); use "
                "Renderer for offscreen rgb arrays"
            )
        self._plt = plt
        self._title = title
        self._fig: Any = None
        self._image: Any = None
        self._closed = False

    def show(self, rgb: np.ndarray) -> None:
        """Display ``rgb`` (height, width, 3) uint8, opening or reopening the window."""
        arr = np.asarray(rgb)
        if arr.ndim != 3 or arr.shape[2] != 3 or arr.dtype != np.uint8:
            raise ValueError(
                f"rgb must be a (height, width, 3) uint8 array, got {arr.shape} {arr.dtype}"
            )
        if self._closed:
            raise RuntimeError("HumanWindow.show called after close()")
        plt = self._plt
        if self._fig is None or not plt.fignum_exists(self._fig.number):
            h, w = arr.shape[:2]
            self._fig = plt.figure(figsize=(w / _DPI, h / _DPI), dpi=_DPI)
            manager = self._fig.canvas.manager
            if manager is not None:
                manager.set_window_title(self._title)
            ax = self._fig.add_axes((0.0, 0.0, 1.0, 1.0))
            ax.set_axis_off()
            self._image = ax.imshow(arr, interpolation="nearest")
            plt.show(block=False)
        elif self._image.get_array().shape != arr.shape:
            h, w = arr.shape[:2]
            self._image.set_data(arr)
            self._image.set_extent((-0.5, w - 0.5, h - 0.5, -0.5))
        else:
            self._image.set_data(arr)
        self._fig.canvas.draw_idle()
        self._fig.canvas.flush_events()

    def close(self) -> None:
        """Close the window; calling it again does nothing."""
        if self._closed:
            return
        self._closed = True
        if self._fig is not None:
            self._plt.close(self._fig)
            self._fig = None
            self._image = None


def _is_interactive_backend(backend: str) -> bool:
    """Whether matplotlib knows ``backend`` as an interactive (GUI) one."""
    try:  # matplotlib >= 3.9
        from matplotlib.backends import BackendFilter, backend_registry

        names: Sequence[str] = backend_registry.list_builtin(BackendFilter.INTERACTIVE)
    except ImportError:  # older matplotlib
        from matplotlib import rcsetup

        names = rcsetup.interactive_bk  # type: ignore[attr-defined]
    if backend.startswith("module://"):
        # A third-party backend: trust it, except Jupyter's inline one (pictures, no window).
        return "inline" not in backend
    return backend in {n.lower() for n in names}
