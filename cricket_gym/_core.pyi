"""Type stubs of the Rust extension module ``cricket_gym._core``."""

import os
from collections.abc import Mapping
from typing import Any, Final, Self, TypeAlias, TypedDict

import numpy as np
import numpy.typing as npt

__version__: Final[str]
N_JOINTS: Final[int]
N_TRACKS: Final[int]

FloatArray: TypeAlias = npt.NDArray[np.float64]
BoolArray: TypeAlias = npt.NDArray[np.bool_]
SimConfigArg: TypeAlias = Mapping[str, Any] | str | None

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

class Termination(TypedDict):
    kind: str
    message: str

class EnergyDict(TypedDict):
    total_j: float
    mech_j: float
    heat_j: float
    joint_mech_j: FloatArray
    joint_heat_j: FloatArray
    track_mech_j: FloatArray
    track_heat_j: FloatArray
    leg_j: FloatArray
    distance_m: float
    displacement_m: float
    energy_per_m: float
    energy_per_displacement_m: float
    step_j: float
    step_mech_j: float
    step_heat_j: float

class StateDict(TypedDict):
    time_s: float
    steps: int
    q: FloatArray
    qd: FloatArray
    tau: FloatArray
    q_target: FloatArray
    track_speed: FloatArray
    track_command: FloatArray
    track_tau: FloatArray
    track_omega: FloatArray
    track_load_n: FloatArray
    track_normal_n: FloatArray
    track_contact: BoolArray
    contact_points: FloatArray
    body_pos: FloatArray
    body_quat: FloatArray
    body_linvel: FloatArray
    body_angvel: FloatArray
    gravity_body: FloatArray
    com: FloatArray
    stability_margin_m: float
    body_contact: bool
    link_contact: bool
    max_penetration_m: float
    max_joint_separation_m: float
    height_scan: FloatArray
    height_above_terrain_m: float
    energy: EnergyDict
    termination: Termination | None

class TerrainBox(TypedDict):
    min: FloatArray
    max: FloatArray
    friction: float

class Simulation:
    """The simulated Cricket robot on its terrain."""

    def __new__(
        cls,
        config_dir: str | os.PathLike[str] | None = None,
        robot_yaml: str | os.PathLike[str] | None = None,
        sim_config: SimConfigArg = None,
    ) -> Self: ...
    def reset(self, seed: int = 0, sim_config: SimConfigArg = None) -> StateDict:
        """Start a new episode and return its first state."""
    def step(self, joint_targets: npt.ArrayLike, track_speeds: npt.ArrayLike) -> StateDict:
        """Advance one control period with 16 joint targets (rad) and 4 belt speeds (m/s)."""
    def state(self) -> StateDict:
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
    def link_poses(self) -> list[tuple[str, FloatArray, FloatArray]]:
        """World poses of every URDF link: (name, position (3,), quaternion w, x, y, z (4,))."""
    def terrain_boxes(self) -> list[TerrainBox]:
        """The terrain's boxes besides the floor."""
    def sim_config_yaml(self) -> str:
        """The sim config in force, as YAML text."""
