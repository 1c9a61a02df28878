"""Type stubs of the Rust extension module ``cricket_gym._core``."""

import os
from collections.abc import Mapping
from typing import Any, Final, Self, TypeAlias, TypedDict

import numpy as np
import numpy.typing as npt
from typing_extensions import disjoint_base

__all__ = [
    "N_JOINTS",
    "N_TRACKS",
    "ConfigError",
    "CricketGymError",
    "InvalidInputError",
    "PhysicsError",
    "Simulation",
    "UnreachableError",
    "UrdfError",
    "__version__",
]

__version__: Final[str]
N_JOINTS: Final[int]
N_TRACKS: Final[int]

_FloatArray: TypeAlias = npt.NDArray[np.float64]
_BoolArray: TypeAlias = npt.NDArray[np.bool_]
_SimConfigArg: TypeAlias = Mapping[str, Any] | str | None

class CricketGymError(Exception):
    """Base class of every cricket-gym error; raised itself for internal errors."""

class ConfigError(CricketGymError, ValueError):
    """A configuration file or value is wrong; the message names the field's dotted path."""

class InvalidInputError(CricketGymError, ValueError):
    """An argument of an API call is wrong; the message names the argument."""

class UnreachableError(CricketGymError):
    """Inverse kinematics found no solution inside the joint limits."""

class UrdfError(CricketGymError, ValueError):
    """The URDF file is unreadable or does not describe the robot the config expects."""

class PhysicsError(CricketGymError):
    """The physics simulation failed."""

class _Termination(TypedDict):
    kind: str
    message: str

class _EnergyDict(TypedDict):
    total_j: float
    mech_j: float
    heat_j: float
    joint_mech_j: _FloatArray
    joint_heat_j: _FloatArray
    track_mech_j: _FloatArray
    track_heat_j: _FloatArray
    leg_j: _FloatArray
    distance_m: float
    displacement_m: float
    energy_per_m: float
    energy_per_displacement_m: float
    step_j: float
    step_mech_j: float
    step_heat_j: float

class _StateDict(TypedDict):
    time_s: float
    steps: int
    q: _FloatArray
    qd: _FloatArray
    tau: _FloatArray
    q_target: _FloatArray
    track_speed: _FloatArray
    track_command: _FloatArray
    track_tau: _FloatArray
    track_omega: _FloatArray
    track_load_n: _FloatArray
    track_normal_n: _FloatArray
    track_friction_n: _FloatArray
    track_contact: _BoolArray
    contact_points: _FloatArray
    contact_legs: npt.NDArray[np.int64]
    body_pos: _FloatArray
    body_quat: _FloatArray
    body_linvel: _FloatArray
    body_angvel: _FloatArray
    gravity_body: _FloatArray
    com: _FloatArray
    stability_margin_m: float
    body_contact: bool
    link_contact: bool
    max_penetration_m: float
    max_joint_separation_m: float
    height_scan: _FloatArray
    height_above_terrain_m: float
    energy: _EnergyDict
    termination: _Termination | None

class _TerrainBox(TypedDict):
    min: _FloatArray
    max: _FloatArray
    friction: float

@disjoint_base
class Simulation:
    """The simulated Cricket robot on its terrain."""

    def __new__(
        cls,
        config_dir: str | os.PathLike[str] | None = None,
        robot_yaml: str | os.PathLike[str] | None = None,
        sim_config: _SimConfigArg = None,
    ) -> Self: ...
    def reset(self, seed: int = 0, sim_config: _SimConfigArg = None) -> _StateDict:
        """Start a new episode and return its first state."""
    def step(self, joint_targets: npt.ArrayLike, track_speeds: npt.ArrayLike) -> _StateDict:
        """Advance one control period with 16 joint targets (rad) and 4 belt speeds (m/s)."""
    def state(self) -> _StateDict:
        """The state after the last reset or step."""
    @property
    def joint_names(self) -> list[str]:
        """Names of the 16 joints in API order."""
    @property
    def dt_s(self) -> float:
        """Physics time step (s)."""
    @property
    def control_period_s(self) -> float:
        """Simulated seconds per step() call."""
    @property
    def n_joints(self) -> int:
        """Number of leg joints (16)."""
    @property
    def n_tracks(self) -> int:
        """Number of tracks (4)."""
    @property
    def h_t_m(self) -> float:
        """Track height h_t (m)."""
    def link_poses(self) -> list[tuple[str, _FloatArray, _FloatArray]]:
        """World poses of every URDF link: (name, position (3,), quaternion w, x, y, z (4,))."""
    def terrain_boxes(self) -> list[_TerrainBox]:
        """The terrain's boxes besides the floor."""
    def sim_config_yaml(self) -> str:
        """The sim config in force, as YAML text."""

def _panic_for_test() -> None:
    """Test hook: raises CricketGymError from a deliberate Rust panic."""
