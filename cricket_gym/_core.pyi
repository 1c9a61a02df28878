"""Type stubs of the Rust extension module ``cricket_gym._core``."""

import os
from collections.abc import Mapping
from typing import Any, Final, Literal, Self, TypeAlias, TypedDict

import numpy as np
import numpy.typing as npt
from typing_extensions import disjoint_base

__all__ = [
    "N_JOINTS",
    "N_TRACKS",
    "ConfigError",
    "CricketGymError",
    "GaitError",
    "InvalidInputError",
    "PhysicsError",
    "Simulation",
    "UnreachableError",
    "UrdfError",
    "__version__",
    "run_climb",
    "run_roll",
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

class GaitError(CricketGymError):
    """The scripted gait cannot go on (a refused lift, no foothold or body position, a stall);
    scripted runs report it as a failure, not as this exception."""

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
    gravity_torque_nm: _FloatArray
    track_speed: _FloatArray
    track_command: _FloatArray
    track_tau: _FloatArray
    track_omega: _FloatArray
    track_load_n: _FloatArray
    track_normal_n: _FloatArray
    track_friction_n: _FloatArray
    track_force_n: _FloatArray
    track_cop_m: _FloatArray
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

class _ClimbResult(TypedDict):
    """What :func:`run_climb` returns."""

    rise_ht: float
    rise_m: float
    tread_m: float
    n_steps: int
    direction: Literal["up", "down"]
    seed: int
    randomized: bool
    mass_scale: float
    friction_scale: float
    motor_scale: float
    planner: Literal["rules", "search"]
    predicted_energy_j: float | None
    planning_s: float | None
    plans: int | None
    expansions: int | None
    success: bool
    failure: str | None
    time_s: float
    settle_time_s: float
    control_period_s: float
    energy_j: float
    energy_mech_j: float
    energy_heat_j: float
    distance_m: float
    displacement_m: float
    energy_per_m: float
    min_stability_margin_m: float
    body_contact_steps: int
    cycles: int
    phase_time_s: list[float]
    energy: _EnergyDict
    trace_time_s: _FloatArray
    trace_step_j: _FloatArray
    trace_step_mech_j: _FloatArray
    trace_x_m: _FloatArray
    trace_z_m: _FloatArray
    trace_margin_m: _FloatArray
    trace_phase: _FloatArray

class _RollResult(TypedDict):
    """What :func:`run_roll` returns."""

    rise_ht: float
    rise_m: float
    speed_m_s: float
    seed: int
    success: bool
    mounted: bool
    stalled: bool
    met_unmountable: bool
    failure: str | None
    time_s: float
    control_period_s: float
    energy_j: float
    energy_mech_j: float
    energy_heat_j: float
    distance_m: float
    progress_m: float
    energy_per_m: float
    body_contact_steps: int
    energy: _EnergyDict
    trace_time_s: _FloatArray
    trace_step_j: _FloatArray
    trace_x_m: _FloatArray
    trace_z_m: _FloatArray
    trace_front_flipper: _BoolArray
    trace_rear_flipper: _BoolArray

def run_climb(
    config_dir: str | os.PathLike[str],
    rise_ht: float,
    tread_m: float = 0.6,
    n_steps: int = 1,
    seed: int = 0,
    max_cycles: int = 40,
    descending: bool = False,
    randomize: bool = False,
    planner: Literal["rules", "search"] | None = None,
) -> _ClimbResult:
    """Run the scripted climbing gait (Section III, Fig. 4) on a staircase and report it.

    The robot stands in the climbing posture (``gait/climb.yaml``'s ``climb_posture_fl``),
    its body centre 0.52 m before the first riser of ``n_steps`` steps of rise ``rise_ht``
    h_t and depth ``tread_m`` (m), holds it for 25 control steps (the settle), then climbs
    for at most ``max_cycles`` gait cycles (0: settle only). Configs come from ``config_dir``
    (``robot/cricket.yaml``, ``gait/climb.yaml``, ``sim.yaml``; the terrain and start point
    of ``sim.yaml`` are replaced). Runs with the GIL released.

    A climb that stops short is not an exception: ``success`` is False and ``failure`` says
    why. A bad argument (non-finite or non-positive ``rise_ht``/``tread_m``, ``n_steps`` < 1,
    ``max_cycles`` outside [0, 10000], ``planner`` not ``"rules"``, ``"search"`` or None)
    raises :class:`InvalidInputError`, a missing ``config_dir`` or bad config file
    :class:`ConfigError`; both are ``ValueError`` subclasses whose message names the argument
    or field.

    Energies (``energy_j`` = ``energy_mech_j`` + ``energy_heat_j``, J), ``distance_m`` (the
    body's path length) and ``energy_per_m`` (eq. 8, J/m; NaN without motion) are the energy
    meter's totals since reset, the settle included. ``time_s``, ``phase_time_s`` (phases
    1-3) and the trace (``trace_*``, one entry per control step; ``trace_phase`` 0-3 as
    floats) cover the climb after the settle: ``sum(trace_step_j)`` is ``energy_j`` less the
    settle's energy (``run_climb(..., max_cycles=0)["energy_j"]``).

    ``descending``: the same steps going down (``direction`` ``"down"``; ``rise_m``, the goal
    level less the start level, is then negative): the robot starts on the top level and the
    goal is the floor past the last edge. Neither climber descends yet, so such a climb is a
    failure whose ``failure`` names the climber and its reason. ``randomize``: the robot's
    ``mass_scale``, ``friction_scale`` and ``motor_scale`` are those ``CricketStairs-v0`` with
    ``domain_randomization`` draws at a reset with ``seed`` (``configs/env/``'s ``randomize``
    ranges); without it they are 1. ``planner`` chooses the climber: ``"rules"`` the
    rule-based one, ``"search"`` the search-based planner, None what ``gait/climb.yaml``'s
    ``planner.enabled`` says. The result's ``planner`` names the climber that ran; the search
    planner reports its ``predicted_energy_j`` (J), ``planning_s`` (wall s), ``plans`` and
    ``expansions``, the rule-based climber (``"rules"``) has them None.
    """

def mode_switch_defaults() -> dict[str, float]:
    """The defaults of the Fig. 7 rule's state machine (``rust_env/src/locomotion/mode_switch.rs``'s
    ``ModeSwitchParams``), by field name: ``threshold_factor``, ``window_s``,
    ``energy_window_s``, ``walk_distance_m``, ``min_rise_m`` and ``cooldown_s``.
    ``cricket_gym.evaluate.fig7_rule`` mirrors them."""

def run_roll(
    config_dir: str | os.PathLike[str],
    rise_ht: float,
    speed_m_s: float = 0.2,
    distance_m: float = 1.9,
    max_time_s: float = 30.0,
    seed: int = 0,
) -> _RollResult:
    """Roll on the tracks (the legs as flippers to mount a step) and report it.

    The robot starts in the rolling posture (``robot/cricket.yaml``'s initial posture) at
    the origin, on flat ground when ``rise_ht`` is 0, else 1 m before a single step of rise
    ``rise_ht`` h_t, and rolls at ``speed_m_s`` (m/s, parameters ``gait/roll.yaml``) until
    the body has advanced ``distance_m`` (m), the roll stalls, or ``max_time_s`` (s) passes.
    Runs with the GIL released.

    A stall or time-out is not an exception: ``success`` is False, ``stalled`` tells which,
    ``failure`` says why; ``mounted`` is whether all four tracks ended on higher ground.
    A bad argument (negative or non-finite ``rise_ht``, zero or non-finite ``speed_m_s``,
    ``distance_m`` <= 0 or NaN, non-positive ``max_time_s``) raises
    :class:`InvalidInputError`, a missing ``config_dir`` :class:`ConfigError`.

    ``energy_j`` (= ``energy_mech_j`` + ``energy_heat_j``) is the roll's energy,
    ``distance_m`` the body's path length, ``energy_per_m`` their ratio (eq. 8; infinite
    without motion), ``progress_m`` the advance along the starting heading, ``rise_m`` the
    largest rise the controller sensed. The trace has one entry per control step of the roll:
    ``sum(trace_step_j)`` is ``energy_j``.
    """
