"""What the 3D views need from a URDF: each link's collision shapes and each revolute joint's
frame, read with the standard library's XML parser (the Cricket's URDF has boxes and
capsules only; cylinders and spheres are read too).

:func:`joint_angles` recovers the joint angles from world link poses
(:meth:`cricket_gym._core.Simulation.link_poses` or a ``BatchEnv``'s render data): for a
revolute joint, ``R_child = R_parent · R_origin · Rot(axis, θ)``, so θ is the angle of
``(R_parent · R_origin)ᵀ · R_child`` about the axis.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

__all__ = ["Joint", "Shape", "UrdfModel", "joint_angles", "parse_urdf", "quat_to_matrix"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Shape:
    """One collision shape in its link's frame."""

    kind: str
    """``box``, ``capsule``, ``cylinder`` or ``sphere``."""
    size: tuple[float, ...]
    """Box: (x, y, z) extents; capsule and cylinder: (radius, length); sphere: (radius,)."""
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]


@dataclass(frozen=True)
class Joint:
    """A joint: its parent and child links, origin and axis."""

    name: str
    kind: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]


@dataclass
class UrdfModel:
    """The links (with their collision shapes) and joints of a URDF."""

    name: str
    links: dict[str, list[Shape]] = field(default_factory=dict)
    joints: list[Joint] = field(default_factory=list)


def _floats(text: str | None, n: int, what: str, default: str) -> tuple[float, ...]:
    parts = (text if text is not None else default).split()
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise ValueError(f"{what}: expected {n} numbers, got {text!r}") from None
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise ValueError(f"{what}: expected {n} finite numbers, got {text!r}")
    return values


def _origin(el: ET.Element, what: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    o = el.find("origin")
    if o is None:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    return (
        _floats(o.get("xyz"), 3, f"{what} origin xyz", "0 0 0"),
        _floats(o.get("rpy"), 3, f"{what} origin rpy", "0 0 0"),
    )


def _shape(geom: ET.Element, xyz: tuple[float, ...], rpy: tuple[float, ...], what: str) -> Shape:
    for child in geom:
        tag = child.tag
        if tag == "box":
            size = _floats(child.get("size"), 3, f"{what} box size", "")
        elif tag in ("capsule", "cylinder"):
            size = (
                _floats(child.get("radius"), 1, f"{what} {tag} radius", "")[0],
                _floats(child.get("length"), 1, f"{what} {tag} length", "")[0],
            )
        elif tag == "sphere":
            size = _floats(child.get("radius"), 1, f"{what} sphere radius", "")
        else:
            raise ValueError(
                f"{what}: unsupported geometry <{tag}> (expected box, capsule, cylinder or sphere)"
            )
        return Shape(tag, size, xyz, rpy)  # type: ignore[arg-type]
    raise ValueError(f"{what}: <geometry> is empty")


def parse_urdf(text: str, source: str = "the URDF") -> UrdfModel:
    """The links and joints of URDF ``text``; ValueError naming ``source`` and what is wrong."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as e:
        raise ValueError(f"{source}: not valid XML ({e})") from None
    if root.tag != "robot":
        raise ValueError(f"{source}: expected a <robot> root element, got <{root.tag}>")
    model = UrdfModel(name=root.get("name", "robot"))
    for link in root.findall("link"):
        name = link.get("name")
        if not name:
            raise ValueError(f"{source}: a <link> has no name")
        shapes = []
        for col in link.findall("collision"):
            geom = col.find("geometry")
            if geom is None:
                raise ValueError(f"{source}: link {name}: <collision> without <geometry>")
            xyz, rpy = _origin(col, f"{source}: link {name}")
            shapes.append(_shape(geom, xyz, rpy, f"{source}: link {name}"))
        model.links[name] = shapes
    for j in root.findall("joint"):
        name = j.get("name", "")
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            raise ValueError(f"{source}: joint {name!r} needs <parent> and <child>")
        xyz, rpy = _origin(j, f"{source}: joint {name}")
        ax = j.find("axis")
        axis = _floats(
            None if ax is None else ax.get("xyz"), 3, f"{source}: joint {name} axis", "1 0 0"
        )
        model.joints.append(
            Joint(
                name,
                j.get("type", "fixed"),
                parent.get("link", ""),
                child.get("link", ""),
                xyz,  # type: ignore[arg-type]
                rpy,  # type: ignore[arg-type]
                axis,  # type: ignore[arg-type]
            )
        )
    return model


def read_urdf(path: str | Path) -> UrdfModel:
    """:func:`parse_urdf` of a file."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"URDF {p}: no such file")
    return parse_urdf(p.read_text(), str(p))


def rpy_matrix(rpy: Sequence[float]) -> FloatArray:
    """URDF's fixed-axis roll-pitch-yaw: Rz(yaw) · Ry(pitch) · Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def quat_to_matrix(quats: npt.ArrayLike) -> FloatArray:
    """Rotation matrices (..., 3, 3) of quaternions (..., 4) ordered w, x, y, z."""
    q = np.asarray(quats, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def matrix_to_quat(m: FloatArray) -> FloatArray:
    """Quaternion (w, x, y, z) of one rotation matrix."""
    t = float(np.trace(m))
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    return np.array(q)


def joint_angles(
    model: UrdfModel,
    link_names: Sequence[str],
    link_quat: npt.ArrayLike,
    joint_names: Sequence[str],
) -> FloatArray:
    """Angles (..., J) of the revolute joints ``joint_names`` from world link orientations
    ``link_quat`` (..., L, 4) (w, x, y, z) of the links ``link_names``."""
    quat = np.asarray(link_quat, dtype=np.float64)
    rot = quat_to_matrix(quat)
    index = {n: i for i, n in enumerate(link_names)}
    by_name = {j.name: j for j in model.joints}
    out = np.zeros(quat.shape[:-2] + (len(joint_names),))
    for k, name in enumerate(joint_names):
        j = by_name.get(name)
        if j is None:
            raise ValueError(f"joint {name!r} is not in the URDF (joints: {sorted(by_name)})")
        if j.parent not in index or j.child not in index:
            raise ValueError(f"joint {name!r}: links {j.parent!r}/{j.child!r} have no pose")
        frame = rot[..., index[j.parent], :, :] @ rpy_matrix(j.rpy)
        rel = np.swapaxes(frame, -1, -2) @ rot[..., index[j.child], :, :]
        # For a rotation by θ about the unit axis a: vee((R - Rᵀ)/2) = a·sin θ and
        # (trace R - 1)/2 = cos θ.
        axis = np.asarray(j.axis) / np.linalg.norm(j.axis)
        sin = (
            np.stack(
                [
                    rel[..., 2, 1] - rel[..., 1, 2],
                    rel[..., 0, 2] - rel[..., 2, 0],
                    rel[..., 1, 0] - rel[..., 0, 1],
                ],
                -1,
            )
            @ axis
            / 2.0
        )
        cos = (np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0
        out[..., k] = np.arctan2(sin, cos)
    return out
