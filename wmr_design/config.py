"""Configuration: every number of the paper, and every design choice, in one place.

All settings are frozen dataclasses.  Each constant taken from the paper cites its
table or equation; each assumed constant says where it comes from.  A configuration
is loaded from and saved to TOML (:func:`load_config`, :func:`save_config`,
:func:`load_scenario`, :func:`save_scenario`); a file with a bad field raises
:class:`ConfigError` naming the file, the field and what was expected.

This module imports only the standard library (and ``tomli_w`` when saving), so the
runtime on the robot PC can use it.

Examples
--------
>>> cfg = Config()
>>> cfg.geometry.wheel_radius
0.0325
>>> cfg.hlc.pd_theta.kp
1.736
>>> from_toml_string(to_toml_string(cfg)) == cfg
True
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
import tomllib
import typing
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = [
    "ConfigError",
    "Geometry",
    "Markings",
    "MotorParams",
    "Motors",
    "Chassis",
    "PDGains",
    "PIGains",
    "FuzzySettings",
    "LeastSquaresSettings",
    "HighLevelSettings",
    "LowLevelSettings",
    "PSOSettings",
    "CameraSettings",
    "EncoderSettings",
    "VisionSettings",
    "PlanningSettings",
    "TrajectorySettings",
    "LinkSettings",
    "DeploySettings",
    "DisturbanceSettings",
    "SimulationSettings",
    "Config",
    "Pose",
    "Obstacle",
    "Scenario",
    "load_config",
    "save_config",
    "load_scenario",
    "save_scenario",
    "default_scenario",
    "default_scenario_path",
    "from_dict",
    "to_dict",
    "to_toml_string",
    "from_toml_string",
]


class ConfigError(ValueError):
    """A configuration value or file is invalid.

    The message names the file (when there is one), the dotted field path and
    what was expected, e.g.
    ``robot.toml: motors.left.resistance: expected a number > 0, got -1.0``.
    """


def _num(default: float, doc: str, *, gt: float | None = None, ge: float | None = None,
         le: float | None = None, lt: float | None = None) -> Any:
    """A float field with a docstring and bounds checked on construction."""
    return field(default=default, metadata={"doc": doc, "gt": gt, "ge": ge, "le": le, "lt": lt})


def _int(default: int, doc: str, *, ge: int | None = None) -> Any:
    return field(default=default, metadata={"doc": doc, "ge": ge})


def _validate(obj: Any) -> None:
    """Check the numeric bounds declared in field metadata (called by ``__post_init__``)."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        meta = f.metadata
        if not meta or not isinstance(value, (int, float)) or isinstance(value, bool):
            continue
        if not math.isfinite(value):
            raise ConfigError(f"{f.name}: expected a finite number, got {value!r}")
        for key, ok, word in (("gt", lambda a, b: a > b, ">"), ("ge", lambda a, b: a >= b, ">="),
                              ("lt", lambda a, b: a < b, "<"), ("le", lambda a, b: a <= b, "<=")):
            bound = meta.get(key)
            if bound is not None and not ok(value, bound):
                raise ConfigError(f"{f.name}: expected a number {word} {bound}, got {value!r}")


class _Checked:
    """Mixin: validate declared bounds after construction."""

    def __post_init__(self) -> None:
        _validate(self)


# --------------------------------------------------------------------------- robot

@dataclass(frozen=True)
class Geometry(_Checked):
    """Wheel geometry of the differential-drive robot (paper, section 3, eq 4).

    Attributes
    ----------
    wheel_radius : float
        R = 0.0325 m (paper, text above eq 3).
    track_width : float
        2L = 0.12 m, distance between the two wheels (paper, text above eq 3).
    robot_radius : float
        Radius of the disc that contains the robot, 0.08 m (DESIGN.md), used to
        grow obstacles.
    safety_margin : float
        Extra clearance added to ``robot_radius`` when growing obstacles [m].
    """

    wheel_radius: float = _num(0.0325, "R [m], paper section 3", gt=0)
    track_width: float = _num(0.12, "2L [m], paper section 3", gt=0)
    robot_radius: float = _num(0.08, "robot footprint radius [m], DESIGN.md", gt=0)
    safety_margin: float = _num(0.03, "clearance added when growing obstacles [m]", ge=0)

    @property
    def half_track(self) -> float:
        """L = track_width / 2 [m] (eq 4)."""
        return self.track_width / 2.0


@dataclass(frozen=True)
class Markings(_Checked):
    """The robot's top-plate markers seen by the overhead camera (DESIGN.md defaults).

    Attributes
    ----------
    plate_diameter : float
        Light top plate, a disc centred on the wheel-axle midpoint [m].
    red_diameter : float
        Red centroid marker at the plate centre [m] (paper 2.2: position marker).
    green_diameter : float
        Green heading marker [m] (paper 2.2: orientation marker).
    green_offset : float
        Distance of the green disc's centre ahead of the red one [m].
    """

    plate_diameter: float = _num(0.16, "top plate diameter [m]", gt=0)
    red_diameter: float = _num(0.05, "red marker diameter [m]", gt=0)
    green_diameter: float = _num(0.035, "green marker diameter [m]", gt=0)
    green_offset: float = _num(0.05, "green marker offset ahead of the red one [m]", gt=0)


@dataclass(frozen=True)
class MotorParams(_Checked):
    """A small 6 V brushed DC gear motor driving one 65 mm wheel, with its PWM driver.

    The class of motor the paper's robot uses (65 mm wheels, 8-bit MCU, dual
    H-bridge) is the ubiquitous 1:48 "TT" gear motor.  Datasheet figures
    (Adafruit product 3777, "DC Gearbox Motor - TT Motor - 200RPM - 3 to 6VDC"):
    rated 3-6 V, gear ratio 1:48, no-load speed 200 rpm +-10 % at 6 V, no-load
    current 150 mA, stall torque 0.8 kg cm (0.0785 N m) at 6 V.

    The electrical constants are derived from those figures so that the model
    reproduces them (a test checks it):

    - no load: K = (V - I0 Ra) / (N w0) with w0 = 200 rpm = 20.94 rad/s at the wheel,
      and the friction at that speed, b N w0 + tau_c, equals K I0;
    - stall (wheel held, speed -> 0+, so only the Coulomb part tau_c is left):
      N eta (K V / Ra - tau_c) = 0.0785 N m.
    - With tau_c = 5.0e-4 N m and eta = 0.65 this gives Ra = 9.16 ohm,
      K = 4.60e-3 V s/rad and b = (K I0 - tau_c) / (N w0) = 1.9e-7 N m s/rad
      (the no-load friction K I0 = 6.9e-4 N m is 5.0e-4 Coulomb + 1.9e-4 viscous).
      The rounded values reproduce 200 rpm and 0.0784 N m
      (:func:`wmr_design.models.motor.no_load_speed`, ``stall_torque``).

    Assumed (no datasheet figure): armature inductance 1.0 mH (typical of
    130-size motors, electrical time constant La/Ra = 0.11 ms), rotor inertia
    1.0e-7 kg m^2 (130-size rotor), gearbox efficiency 0.65 (plastic spur train).

    The right motor is the left one with a 3 % weaker torque constant and 2 %
    higher resistance: the paper's Table 5 tunes the two wheels differently.

    Attributes
    ----------
    resistance : float
        Armature resistance Ra [ohm].
    inductance : float
        Armature inductance La [H].
    torque_constant : float
        Kt = Ke [N m / A] = [V s / rad] (SI units make them equal).
    rotor_inertia : float
        Rotor inertia Jm [kg m^2], motor side.
    viscous_friction : float
        b [N m s / rad], motor side.
    coulomb_friction : float
        tau_c [N m], motor side.
    gear_ratio : float
        N, motor revolutions per wheel revolution (1:48).
    gear_efficiency : float
        eta in (0, 1], applied to the torque delivered to the wheel.
    supply_voltage : float
        H-bridge supply [V] (6 V).
    pwm_max : int
        Full-scale PWM command: 255 for the 8-bit timer of the paper's MCU.
    friction_smoothing_speed : float
        Motor-side speed w_s [rad/s] of the smooth Coulomb friction
        tau_c tanh(w_m / w_s) used by the symbolic model (models.motor).  1 rad/s
        at the motor is 0.02 rad/s at the wheel, 0.1 % of the no-load speed: above
        3 w_s the friction is within 0.5 % of tau_c; the slope tau_c / w_s keeps the
        friction mode slower than the electrical pole (assumed, numerical choice).
    """

    resistance: float = _num(9.16, "Ra [ohm]", gt=0)
    inductance: float = _num(1.0e-3, "La [H]", gt=0)
    torque_constant: float = _num(4.60e-3, "Kt = Ke [N m/A]", gt=0)
    rotor_inertia: float = _num(1.0e-7, "Jm [kg m^2]", gt=0)
    viscous_friction: float = _num(1.9e-7, "b [N m s/rad]", ge=0)
    coulomb_friction: float = _num(5.0e-4, "tau_c [N m]", ge=0)
    gear_ratio: float = _num(48.0, "N", gt=0)
    gear_efficiency: float = _num(0.65, "eta", gt=0, le=1)
    supply_voltage: float = _num(6.0, "V_supply [V]", gt=0)
    pwm_max: int = _int(255, "full-scale PWM (8-bit)", ge=1)
    friction_smoothing_speed: float = _num(1.0, "w_s of tau_c tanh(w/w_s) [rad/s]", gt=0)


def _right_motor() -> MotorParams:
    left = MotorParams()
    return dataclasses.replace(left, torque_constant=round(left.torque_constant * 0.97, 7),
                               resistance=round(left.resistance * 1.02, 4))


@dataclass(frozen=True)
class Motors:
    """The left and right wheel motors (they differ by a few per cent, see MotorParams)."""

    left: MotorParams = field(default_factory=MotorParams)
    right: MotorParams = field(default_factory=_right_motor)


@dataclass(frozen=True)
class Chassis(_Checked):
    """Rigid chassis driven by the two wheels (paper silent; assumed values).

    Attributes
    ----------
    mass : float
        m [kg]: chassis, two TT motors with wheels, castor, 8-bit MCU board,
        dual H-bridge, radio and a 4xAA pack; about 0.6 kg.
    yaw_inertia : float
        I [kg m^2] about the vertical axis through the axle midpoint; a 0.6 kg
        body inside a 0.16 m disc, mass towards the centre: 1.5e-3 kg m^2.
    wheel_inertia : float
        Inertia of one wheel about its axle [kg m^2] (65 mm, ~25 g: 1.3e-5).
    payload_mass : float
        The paper's case B load, 0.25 kg (section 4); used only when a payload
        is switched on (it enters m and I, not the output).
    payload_radius_of_gyration : float
        Radius of gyration of the payload about the axle midpoint [m]; its yaw
        inertia is payload_mass * radius**2.
    """

    mass: float = _num(0.6, "m [kg]", gt=0)
    yaw_inertia: float = _num(1.5e-3, "I [kg m^2]", gt=0)
    wheel_inertia: float = _num(1.3e-5, "J_wheel [kg m^2]", ge=0)
    payload_mass: float = _num(0.25, "case B payload [kg], paper section 4", ge=0)
    payload_radius_of_gyration: float = _num(0.04, "payload radius of gyration [m]", ge=0)


# --------------------------------------------------------------------------- controllers

@dataclass(frozen=True)
class PDGains(_Checked):
    """Gains of one PD loop (eq 6)."""

    kp: float = _num(1.0, "proportional gain", ge=0)
    kd: float = _num(0.0, "derivative gain [s]", ge=0)


@dataclass(frozen=True)
class PIGains(_Checked):
    """Gains of one PI loop (eq 24)."""

    kp: float = _num(1.0, "proportional gain", ge=0)
    ki: float = _num(0.0, "integral gain [1/s]", ge=0)


@dataclass(frozen=True)
class FuzzySettings(_Checked):
    """Fuzzy gain tuners (Tables 2-4, eq 11-14; inference spelled out in DESIGN.md).

    The inputs of each tuner are normalised to [-1, 1] by dividing by a scale and
    saturating.  The tuner's output u in [0, 1] maps linearly to a gain:
    ``k = k_table * (gain_low + (gain_high - gain_low) * u)``, so u = 0.5 (the M
    centre) gives the Table 1 value when ``gain_low + gain_high = 2``.

    Attributes
    ----------
    position_error_scale : float
        |e_x|, |e_y| that maps to +-1 [m].
    position_rate_scale : float
        |de_x/dt|, |de_y/dt| that maps to +-1 [m/s].
    angle_error_scale : float
        |e_theta| that maps to +-1 [rad].
    angle_rate_scale : float
        |de_theta/dt| that maps to +-1 [rad/s].
    gain_low, gain_high : float
        Gain range, as multiples of the Table 1 value, for u = 0 and u = 1.
    fusion_error_scale : float
        |e_x|, |e_y| that maps to +-1 for the fusion tuner of Table 4 [m].
    """

    position_error_scale: float = _num(0.05, "[m]", gt=0)
    position_rate_scale: float = _num(0.2, "[m/s]", gt=0)
    angle_error_scale: float = _num(0.5, "[rad]", gt=0)
    angle_rate_scale: float = _num(2.0, "[rad/s]", gt=0)
    gain_low: float = _num(0.5, "gain multiple at u = 0", ge=0)
    gain_high: float = _num(1.5, "gain multiple at u = 1", ge=0)
    fusion_error_scale: float = _num(0.05, "[m]", gt=0)


@dataclass(frozen=True)
class LeastSquaresSettings(_Checked):
    """Recursive least-squares adaptation of the output centres (eq 15-20).

    Attributes
    ----------
    forgetting_factor : float
        lambda in (0, 1]; 1 gives the batch estimate of eq 20.
    initial_covariance : float
        P(0) = initial_covariance * identity.
    reference_time_constant : float
        Time constant of the reference model of the error decay [s], from
        which the target output u*(n) is derived (see runtime.least_squares).
    center_low, center_high : float
        Bounds of the adapted centres; they also stay ordered S <= M <= B.
    adaptation_gain : float
        alpha, the step of the target output u*(n) = u(n) +- alpha * s(n) of the
        reference-model (MIT-rule) target derived in runtime.least_squares (assumed:
        0.2, a fifth of the output range per unit mismatch).
    """

    forgetting_factor: float = _num(0.995, "lambda", gt=0, le=1)
    initial_covariance: float = _num(100.0, "P(0) scale", gt=0)
    reference_time_constant: float = _num(0.3, "[s]", gt=0)
    center_low: float = _num(0.0, "lowest centre", ge=0)
    center_high: float = _num(1.0, "highest centre", le=1)
    adaptation_gain: float = _num(0.2, "alpha of the LS target", ge=0)


@dataclass(frozen=True)
class HighLevelSettings(_Checked):
    """High-level (tracking) controller on the robot PC (section 3, eq 5-6, 21-23).

    Attributes
    ----------
    sample_time : float
        T_s = 1.0 ms (paper, "High-level controller").
    pd_x, pd_y, pd_theta : PDGains
        Table 1 gains of PD_x, PD_y and PD_theta (tuned by trial and error in the paper).
    fusion_k : float
        Fixed fusion weight k of eq 22, 0.5 for the paper's Fig 16(a) baseline.
    reference_mode : str
        "nearest" (default, DESIGN.md) or "timed".
    max_angular_velocity : float
        |omega_c| is saturated to this value [rad/s].
    adaptive_fusion : bool
        True: k of eq 22 from the Table 4 tuner; False: the fixed ``fusion_k``.
    reference_window : int
        "nearest" mode searches this many way-points at and ahead of the last one
        used (a step costs O(window), not O(N)).
    reference_min_speed : float
        "nearest" mode: until the last way-point, |v_D| is at least this on a drive
        and |omega_D| at least this / L in a turn in place (the same wheel creep
        speed, eq 4) [m/s], so a profile that starts at rest cannot stall the
        reference (assumed 0.02 m/s, a creep speed).
    fuzzy : FuzzySettings
    least_squares : LeastSquaresSettings
    """

    sample_time: float = _num(1.0e-3, "T_s [s], paper section 3", gt=0)
    pd_x: PDGains = field(default_factory=lambda: PDGains(kp=1.347, kd=7.881e-3))
    pd_y: PDGains = field(default_factory=lambda: PDGains(kp=1.361, kd=8.134e-3))
    pd_theta: PDGains = field(default_factory=lambda: PDGains(kp=1.736, kd=10.826e-3))
    fusion_k: float = _num(0.5, "k of eq 22, Fig 16(a)", ge=0, le=1)
    reference_mode: str = "nearest"
    max_angular_velocity: float = _num(3.0, "|omega_c| limit [rad/s]", gt=0)
    adaptive_fusion: bool = True
    reference_window: int = _int(50, "way-points searched ahead", ge=1)
    reference_min_speed: float = _num(0.02, "creep speed of nearest mode [m/s]", ge=0)
    fuzzy: FuzzySettings = field(default_factory=FuzzySettings)
    least_squares: LeastSquaresSettings = field(default_factory=LeastSquaresSettings)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.reference_mode not in ("nearest", "timed"):
            raise ConfigError(f"reference_mode: expected 'nearest' or 'timed', "
                              f"got {self.reference_mode!r}")


@dataclass(frozen=True)
class LowLevelSettings(_Checked):
    """Low-level controller on the 8-bit MCU (section 3.1, eq 24-26, Table 5).

    Attributes
    ----------
    sample_time : float
        T_s = 1.0 ms (paper, section 3.1).
    pi_left, pi_right, pi_offset : PIGains
        Table 5 (tuned by Ziegler-Nichols in the paper).  Wheel PIs map a
        wheel-speed error in rad/s to PWM counts.
    use_offset : bool
        Run PI_offset (eq 25-26).  Default **False**, a measured departure from
        the paper's Fig 5: on our motor model the Table 5 PI_offset gains make the
        LLC chatter in both readings of eq 26 (``offset_output``), with the true
        wheel speeds as well as with the encoder estimate (straight run at
        1.8 rad/s: the wheels average 0.31 rad/s in "error" mode; the true
        wheel-speed difference RMSE rises from 0.06 to 1.3 rad/s in "pwm" mode),
        so a default with it would not drive the robot.  Table 6 runs both; set
        it true to run the paper's LLC.
    offset_limit : float
        |Delta omega_wh| of eq 26 is saturated to this wheel speed [rad/s]
        (assumed: about half the TT motor's 20.9 rad/s no-load speed); "error"
        mode only, in "pwm" mode the offset is limited to the PWM range.
    offset_output : str
        Where PI_offset's output enters (runtime.llc): "error" adds it to the wheel
        errors as eq 26 is printed (then it passes through PI_left/PI_right);
        "pwm" adds it to their PWM outputs, the reading under which the Table 5
        gains have the wheel PIs' units (PWM counts per rad/s).
    """

    sample_time: float = _num(1.0e-3, "T_s [s], paper section 3.1", gt=0)
    pi_left: PIGains = field(default_factory=lambda: PIGains(kp=21.283, ki=1.483e4))
    pi_right: PIGains = field(default_factory=lambda: PIGains(kp=22.655, ki=1.434e4))
    pi_offset: PIGains = field(default_factory=lambda: PIGains(kp=6.668, ki=4.153e4))
    use_offset: bool = False
    offset_limit: float = _num(10.0, "|Delta omega_wh| limit [rad/s]", gt=0)
    offset_output: str = "error"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.offset_output not in ("error", "pwm"):
            raise ConfigError(f"offset_output: expected 'error' or 'pwm', "
                              f"got {self.offset_output!r}")


@dataclass(frozen=True)
class PSOSettings(_Checked):
    """Particle swarm optimiser (eq 7-10).

    Attributes
    ----------
    n_particles, n_iterations : int
        Swarm size and d_max of eq 10.
    w_max, w_min : float
        Inertia weight of eq 10 goes from w_max to w_min; the paper says "from 1 to 0".
    cognitive, social : float
        b_1 and b_2 of eq 7 (paper silent; 2.0 is Kennedy and Eberhart's value).
    lower, upper : float
        Search space per coefficient, [0, 2] (paper, section 3.A).
    velocity_clamp : float
        |V| <= velocity_clamp * (upper - lower).
    seed : int
        Seed of the random numbers r_1, r_2 and of the initial swarm.
    online_every : int
        Online mode: re-tune every M samples (DESIGN.md).
    online_horizon : float
        Online mode: short-horizon prediction length [s].
    online_particles, online_iterations : int
        Online mode: the small swarm of each re-tune (assumed 10 x 10).
    online_steps : int
        Online mode: Euler steps of the prediction over the horizon (10: h = 20 ms,
        2 mm of travel at 0.1 m/s; the re-tune cost is linear in it).
    """

    n_particles: int = _int(30, "swarm size", ge=1)
    n_iterations: int = _int(50, "d_max", ge=1)
    w_max: float = _num(1.0, "eq 10", ge=0)
    w_min: float = _num(0.0, "eq 10", ge=0)
    cognitive: float = _num(2.0, "b_1", ge=0)
    social: float = _num(2.0, "b_2", ge=0)
    lower: float = _num(0.0, "search space lower bound")
    upper: float = _num(2.0, "search space upper bound")
    velocity_clamp: float = _num(0.2, "fraction of the range", gt=0)
    seed: int = _int(0, "random seed", ge=0)
    online_every: int = _int(100, "M samples", ge=1)
    online_horizon: float = _num(0.2, "[s]", gt=0)
    online_particles: int = _int(10, "online swarm size", ge=1)
    online_iterations: int = _int(10, "online iterations", ge=1)
    online_steps: int = _int(10, "prediction steps", ge=1)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.upper <= self.lower:
            raise ConfigError(f"upper: expected a number > lower ({self.lower}), got {self.upper}")
        if self.w_min > self.w_max:
            raise ConfigError(f"w_min: expected a number <= w_max ({self.w_max}), got {self.w_min}")


# --------------------------------------------------------------------------- sensors

@dataclass(frozen=True)
class CameraSettings(_Checked):
    """Overhead camera (paper 2.1: a web-cam 12 ft up covering 3.0 m x 2.4 m).

    Attributes
    ----------
    width, height : int
        Image size [px]; the default mapping spans the arena (DESIGN.md).
    fps : float
        Frame rate [1/s].
    latency : float
        Capture-to-pose delay [s].
    centroid_noise_px : float
        Standard deviation of a marker centroid [px].
    centroid_quantum_px : float
        The simulated camera (``sim.sensors.OverheadCamera``) reports each marker
        centroid on a grid of this step [px]: 1 is the whole-pixel quantisation the
        simulation issue names (heading error RMS 0.059 rad on random poses); our
        detector's sub-pixel centroids on rendered frames reach 0.0029 rad RMS, so a
        smaller step models a camera closer to it.
    homography : list
        Optional 3x3 image->floor homography (row-major, 9 numbers); empty for
        the default mapping.
    """

    width: int = _int(640, "[px]", ge=1)
    height: int = _int(480, "[px]", ge=1)
    fps: float = _num(30.0, "[1/s]", gt=0)
    latency: float = _num(0.05, "[s]", ge=0)
    centroid_noise_px: float = _num(0.3, "[px]", ge=0)
    centroid_quantum_px: float = _num(1.0, "[px]", gt=0)
    homography: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        if len(self.homography) not in (0, 9):
            raise ConfigError(f"homography: expected 9 numbers (3x3 row-major) or none, "
                              f"got {len(self.homography)}")


@dataclass(frozen=True)
class EncoderSettings(_Checked):
    """Wheel encoders on the motor shafts (paper 2.1) and the MCU's speed estimate.

    Attributes
    ----------
    counts_per_wheel_rev : int
        Quadrature counts per wheel revolution: 12-pole magnetic disc on the
        motor shaft, x4 decoding, x48 gearbox: 2304.
    speed_window : float
        The MCU estimates N_l, N_r as counts over this moving window [s].
        2 ms (two LLC samples).  The window's lag sits inside the wheel PI loops:
        with the Table 5 gains (rad/s -> PWM counts) the simulated wheel loops are
        stable for windows up to 3 ms and limit-cycle from 4 ms on (20 ms gives
        +-2 rad/s oscillations; measured with ``wmr_design.sim.closed_loop.run_loop``,
        straight run at 1.8 rad/s, PI_offset off); 2 ms keeps a margin.  Its
        resolution is one count per window, 1.36 rad/s.
    estimator : str
        How the MCU turns counts into N_l, N_r (``sim.sensors.WheelEncoders``):
        "window" = counts over ``speed_window``; "edge_timing" = the M/T method of
        a timer input capture, counts between the first and the last encoder edge
        inside ``speed_window`` (or the last two edges, up to
        ``standstill_timeout``) divided by their time difference (assumed; the
        paper does not say how its MCU estimates speed).
    timer_resolution : float
        Tick of the input-capture timer that time-stamps the edges [s]
        ("edge_timing" only): 1 us (assumed: a 16-bit timer of an 8-bit MCU at
        16 MHz with prescaler 16).
    standstill_timeout : float
        "edge_timing": with no edge for this long the speed is reported as 0 [s].
        50 ms (assumed): the slowest speed it sees is one count per 50 ms,
        0.055 rad/s with the default encoder.
    edge_decay : bool
        "edge_timing": bound |N| by one count over the time since the last edge
        (less one timer tick), so a slowing wheel is seen before its next edge
        (else the estimate is held up to ``standstill_timeout``).  Default True
        (assumed, a common M/T refinement; in the Table 6 run without PI_offset it
        lowers the true wheel-speed difference RMSE from 0.087 to 0.073 rad/s).
    """

    counts_per_wheel_rev: int = _int(2304, "counts per wheel revolution", ge=1)
    speed_window: float = _num(0.002, "[s]", gt=0)
    estimator: str = "window"
    timer_resolution: float = _num(1.0e-6, "input-capture tick [s]", gt=0)
    standstill_timeout: float = _num(0.05, "[s]", gt=0)
    edge_decay: bool = True

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.estimator not in ("window", "edge_timing"):
            raise ConfigError(f"encoder.estimator: expected 'window' or 'edge_timing', "
                              f"got {self.estimator!r}")


@dataclass(frozen=True)
class VisionSettings(_Checked):
    """Thresholds of the detection pipeline (paper 2.2), all in HSV (OpenCV ranges).

    Attributes
    ----------
    foreground_value_max : int
        Pixels darker than this (V channel) are obstacle candidates.
    red_hue_tolerance : int
        Hue distance from 0/180 counted as red.
    green_hue_low, green_hue_high : int
        Hue range counted as green.
    min_saturation : int
        Minimum saturation of a marker pixel.
    red_area_tolerance : float
        Accepted relative deviation of the red marker's area from its expected
        area (paper 2.2: the marker is told from other red regions by its area).
    approx_epsilon_px : float
        cv2.approxPolyDP tolerance [px].
    min_obstacle_area_px : int
        Smaller dark blobs are noise.
    min_marker_value : int
        Minimum V of a marker pixel (a marker is bright; dark noisy pixels have
        random hues and must not count as red or green).
    morph_kernel_px : int
        Side of the square kernel of the morphological opening/closing that
        cleans the thresholded masks [px] (1 switches the morphology off).
    green_offset_tolerance : float
        Accepted relative deviation of the red-to-green distance from
        ``Markings.green_offset``; the green blob nearest that distance wins.
    robot_exclusion_scale : float
        Dark pixels within ``robot_exclusion_scale * plate_diameter / 2`` of the
        red marker belong to the robot (its chassis rim and wheels) and are removed
        from the obstacles (paper 2.2: the robot is not an obstacle).
    """

    foreground_value_max: int = _int(90, "V threshold", ge=0)
    red_hue_tolerance: int = _int(10, "hue", ge=0)
    green_hue_low: int = _int(40, "hue", ge=0)
    green_hue_high: int = _int(85, "hue", ge=0)
    min_saturation: int = _int(100, "S threshold", ge=0)
    red_area_tolerance: float = _num(0.5, "relative", gt=0)
    approx_epsilon_px: float = _num(2.0, "[px]", gt=0)
    min_obstacle_area_px: int = _int(60, "[px^2]", ge=0)
    min_marker_value: int = _int(90, "V threshold of a marker pixel", ge=0)
    morph_kernel_px: int = _int(3, "[px]", ge=1)
    green_offset_tolerance: float = _num(0.5, "relative", gt=0)
    robot_exclusion_scale: float = _num(1.3, "multiple of the plate radius", gt=0)


@dataclass(frozen=True)
class PlanningSettings(_Checked):
    """Obstacle growing and merging before the visibility graph (paper 2.2).

    Obstacles are grown by ``Geometry.robot_radius + Geometry.safety_margin``
    (paper 2.2: "grown considering the maximum dimensions of the robot").

    Attributes
    ----------
    merge_gap : float
        Grown obstacles closer than this are merged into one (paper 2.2: "the
        obstacles close to each other are merged") [m].  Assumed 0.05 m: a
        corridor narrower than that between grown obstacles leaves no room for
        the tracking errors the paper reports (Table 8: 0.01-0.08 m).
    mitre_limit : float
        Growing uses mitred corners (as many vertices as the obstacle, so the
        visibility graph stays small); a corner whose mitre would reach further
        than ``mitre_limit`` times the growing radius is bevelled.  Any limit
        >= 1 keeps the grown polygon a superset of the exact (round) grown
        obstacle, so a path clear of it is clear of the robot's disc.
    """

    merge_gap: float = _num(0.05, "[m]", ge=0)
    mitre_limit: float = _num(2.0, "multiple of the growing radius", ge=1)


@dataclass(frozen=True)
class TrajectorySettings(_Checked):
    """Timing law that turns the poly-line into way-points (paper section 3).

    The robot drives each straight segment with a trapezoidal speed profile
    (0 -> cruise -> 0) and turns in place at the vertices with a trapezoidal
    turn-rate profile, so it stays exactly on the planned poly-line (see
    :mod:`wmr_design.planning.trajectory`).  The paper gives no speeds; these
    defaults are sized for this robot:

    Attributes
    ----------
    cruise_speed : float
        v_max = 0.12 m/s: wheels at 3.7 rad/s, about 18 % of the TT motor's
        20.9 rad/s no-load speed, so the correction of eq 23 (|omega_c| up to
        ``HighLevelSettings.max_angular_velocity``) still has wheel-speed room;
        at 30 fps the robot moves 4 mm (about one pixel) per frame.  The paper's
        straight-line test (section 4) runs the wheels at 1.8 rad/s, 0.06 m/s.
    acceleration : float
        a_max = 0.2 m/s^2 (cruise reached in 0.6 s over 36 mm); the wheel
        acceleration 6 rad/s^2 is far below what the motors deliver, so the
        PI loops track it and the wheels do not slip on carpet.
    turn_rate : float
        Peak in-place turn rate 1.0 rad/s: the wheels at L*omega/R = 1.85 rad/s,
        the speed of the paper's own tests.
    angular_acceleration : float
        Turn-rate ramp 3.0 rad/s^2 (a quarter turn takes about 1.9 s).
    max_wheel_speed : float
        Limit on |omega_l|, |omega_r| of eq 4 [rad/s]; 18 rad/s, 86 % of the
        no-load speed.  A trajectory that needs more raises an error.
    """

    cruise_speed: float = _num(0.12, "v_max [m/s]", gt=0)
    acceleration: float = _num(0.2, "a_max [m/s^2]", gt=0)
    turn_rate: float = _num(1.0, "omega_max in place [rad/s]", gt=0)
    angular_acceleration: float = _num(3.0, "[rad/s^2]", gt=0)
    max_wheel_speed: float = _num(18.0, "|omega_l|, |omega_r| limit [rad/s]", gt=0)


@dataclass(frozen=True)
class LinkSettings(_Checked):
    """Serial link between the robot PC and the MCU (paper 2.1: wireless serial).

    Attributes
    ----------
    port : str
        pyserial URL or device (``/dev/ttyUSB0``, ``loop://``, ``socket://...``).
    baudrate : int
        Line rate [bit/s].
    watchdog : float
        The MCU stops the motors when no valid command arrived for this long [s].
    command_rate : float
        DRIVE messages per second sent by the PC.
    telemetry_rate : float
        TELEMETRY messages per second sent by the MCU.
    """

    port: str = "/dev/ttyUSB0"
    baudrate: int = _int(115200, "[bit/s]", ge=1)
    watchdog: float = _num(0.25, "[s]", gt=0)
    command_rate: float = _num(100.0, "[1/s]", gt=0)
    telemetry_rate: float = _num(100.0, "[1/s]", gt=0)


@dataclass(frozen=True)
class DeploySettings(_Checked):
    """The robot-PC loop of ``wmr-design deploy`` (paper silent; assumed values).

    Attributes
    ----------
    camera : str
        Camera source: a device index ("0"), a video file or a URL
        (``http://.../stream.mjpg``, ``rtsp://...``); ``--camera`` overrides it.
    controller : str
        High-level controller when no ``--controller`` file is given: "aftpd"
        (the paper's proposal), "fixed" (Table 1 PD) or "psopd" (Table 1 gains as
        PSO's start; tune offline and pass the file for real PSO gains).
    run_root : str
        Folder under which each run gets its own time-stamped folder.
    lost_marker_timeout : float
        Stop when the camera has not seen the robot for this long [s]; 1.0 s
        (30 frames at 30 fps) tolerates a hand passing over the marker.
    goal_tolerance : float
        The goal is reached when the estimated position is this close to it
        and the reference is at the last way-point [m].
    time_margin : float
        Stop (timeout) when the run lasts this much longer than the trajectory [s].
    camera_timeout : float
        The first frame must arrive within this time [s].
    max_line_share : float
        Refuse a configuration whose DRIVE or TELEMETRY traffic needs more than
        this share of the serial line (8N1) [-].
    hlc_budget_share : float
        Refuse a configuration whose measured median HLC step takes more than this
        share of ``hlc.sample_time`` (the rest is for telemetry, vision and I/O) [-].
    arena_width, arena_height : float
        The floor rectangle the camera image spans (default mapping, DESIGN.md)
        and the planner's walls [m]; the paper's 3.0 m x 2.4 m (paper 2.1).
    """

    camera: str = "0"
    controller: str = "aftpd"
    run_root: str = "runs"
    lost_marker_timeout: float = _num(1.0, "[s]", gt=0)
    goal_tolerance: float = _num(0.05, "[m]", gt=0)
    time_margin: float = _num(20.0, "[s]", ge=0)
    camera_timeout: float = _num(10.0, "[s]", gt=0)
    max_line_share: float = _num(0.8, "share of the line", gt=0, le=1)
    hlc_budget_share: float = _num(0.5, "share of the HLC period", gt=0, le=1)
    arena_width: float = _num(3.0, "[m], paper 2.1", gt=0)
    arena_height: float = _num(2.4, "[m], paper 2.1", gt=0)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.controller not in ("aftpd", "fixed", "psopd"):
            raise ConfigError(f"controller: expected 'aftpd', 'fixed' or 'psopd', "
                              f"got {self.controller!r}")


@dataclass(frozen=True)
class DisturbanceSettings(_Checked):
    """The paper's test cases (section 4).

    Attributes
    ----------
    perturbation_bound : float
        Case C: bounded perturbation added to the angular-velocity command [rad/s].
    perturbation_hold : float
        Case C: each random perturbation value is held this long [s].
    initial_offset : float
        Fig 16: the robot starts displaced sideways from the path start [m].
    seed : int
        Seed of the perturbations and sensor noise.
    """

    perturbation_bound: float = _num(0.5, "[rad/s]", ge=0)
    perturbation_hold: float = _num(0.2, "[s]", gt=0)
    initial_offset: float = _num(0.1, "[m]")
    seed: int = _int(1, "random seed", ge=0)


@dataclass(frozen=True)
class SimulationSettings(_Checked):
    """Closed-loop simulation (``wmr_design.sim``) and the set-up of the paper's tests.

    The paper gives the wheel speed of Table 6 and the step of Table 7; the run
    lengths and tolerances are ours (assumed, each chosen as stated).

    Attributes
    ----------
    settle_time : float
        A path run lasts the trajectory's duration plus this [s], so a robot that
        lags the timing law still arrives.
    goal_tolerance : float
        ``reached_goal``: the robot ends within this of the goal [m] (a quarter
        of the 0.16 m top plate).
    path_tolerance : float
        Time to return to the path counts the time farther than this from the
        poly-line [m]; 0.02 m is about four camera pixels of the default mapping.
    straight_wheel_speed : float
        Table 6: both wheels commanded at 1.8 rad/s (paper section 4).
    straight_duration : float
        Table 6: length of the straight run [s].
    step_angle : float
        Table 7: the 1.0 rad step on the orientation loop (paper section 4).
    step_duration : float
        Table 7: length of the step response [s].
    steady_state_window : float
        Table 7: the steady-state error band is max |e| over the last this many
        seconds (DESIGN.md: the last second).
    pso_path_duration : float
        PSO of PD_x and PD_y: each particle tracks the default path from the Fig 16
        displaced start for this long [s] (the recovery the two loops govern; kept
        short so the report stays within its time budget).
    pso_path_iterations : int
        PSO of PD_x and PD_y: iterations d_max (the swarm size is ``pso.n_particles``);
        50 as stage 1: at 20 the swarm had not converged (best J still falling).
    """

    settle_time: float = _num(3.0, "[s]", ge=0)
    goal_tolerance: float = _num(0.04, "[m]", gt=0)
    path_tolerance: float = _num(0.02, "[m]", gt=0)
    straight_wheel_speed: float = _num(1.8, "Table 6 [rad/s], paper section 4")
    straight_duration: float = _num(10.0, "[s]", gt=0)
    step_angle: float = _num(1.0, "Table 7 [rad], paper section 4")
    step_duration: float = _num(4.0, "[s]", gt=0)
    steady_state_window: float = _num(1.0, "[s], DESIGN.md", gt=0)
    pso_path_duration: float = _num(3.0, "[s]", gt=0)
    pso_path_iterations: int = _int(50, "d_max of the PD_x, PD_y swarm", ge=1)


@dataclass(frozen=True)
class Config:
    """The whole configuration of robot, controllers, sensors and link."""

    geometry: Geometry = field(default_factory=Geometry)
    markings: Markings = field(default_factory=Markings)
    motors: Motors = field(default_factory=Motors)
    chassis: Chassis = field(default_factory=Chassis)
    hlc: HighLevelSettings = field(default_factory=HighLevelSettings)
    llc: LowLevelSettings = field(default_factory=LowLevelSettings)
    pso: PSOSettings = field(default_factory=PSOSettings)
    camera: CameraSettings = field(default_factory=CameraSettings)
    encoder: EncoderSettings = field(default_factory=EncoderSettings)
    vision: VisionSettings = field(default_factory=VisionSettings)
    planning: PlanningSettings = field(default_factory=PlanningSettings)
    trajectory: TrajectorySettings = field(default_factory=TrajectorySettings)
    link: LinkSettings = field(default_factory=LinkSettings)
    deploy: DeploySettings = field(default_factory=DeploySettings)
    disturbance: DisturbanceSettings = field(default_factory=DisturbanceSettings)
    sim: SimulationSettings = field(default_factory=SimulationSettings)


# --------------------------------------------------------------------------- scenario

@dataclass(frozen=True)
class Pose(_Checked):
    """A planar pose: x, y [m] in the world frame, theta [rad] CCW from +x."""

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0


@dataclass(frozen=True)
class Obstacle:
    """An obstacle polygon, vertices [(x, y), ...] in metres (at least three)."""

    points: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        if len(self.points) < 3:
            raise ConfigError(f"points: expected at least 3 vertices, got {len(self.points)}")
        for p in self.points:
            if len(p) != 2:
                raise ConfigError(f"points: expected [x, y] pairs, got {list(p)!r}")


@dataclass(frozen=True)
class Arena(_Checked):
    """The rectangle the camera sees, origin at the bottom-left corner [m]."""

    width: float = _num(3.0, "[m], paper 2.1", gt=0)
    height: float = _num(2.4, "[m], paper 2.1", gt=0)


@dataclass(frozen=True)
class Goal(_Checked):
    """The destination point [m]."""

    x: float = 0.0
    y: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """A navigation scenario: ``[arena]``, ``[[obstacles]]``, ``[start]``, ``[goal]`` (DESIGN.md)."""

    arena: Arena = field(default_factory=Arena)
    obstacles: tuple[Obstacle, ...] = ()
    start: Pose = field(default_factory=Pose)
    goal: Goal = field(default_factory=Goal)

    def __post_init__(self) -> None:
        for name, (x, y) in (("start", (self.start.x, self.start.y)),
                             ("goal", (self.goal.x, self.goal.y))):
            if not (0.0 <= x <= self.arena.width and 0.0 <= y <= self.arena.height):
                raise ConfigError(f"{name}: ({x}, {y}) lies outside the arena "
                                  f"[0, {self.arena.width}] x [0, {self.arena.height}]")


# --------------------------------------------------------------------------- (de)serialisation

def _convert(tp: Any, value: Any, path: str) -> Any:
    """Convert a TOML value to the annotated type ``tp``, raising ConfigError on mismatch."""
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{path}: expected a table, got {value!r}")
        return from_dict(tp, value, path)
    origin = typing.get_origin(tp)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{path}: expected an array, got {value!r}")
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{path}[{i}]") for i, v in enumerate(value))
        if len(args) != len(value):
            raise ConfigError(f"{path}: expected {len(args)} values, got {len(value)}")
        return tuple(_convert(a, v, f"{path}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{path}: expected a number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{path}: expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{path}: expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{path}: expected a string, got {value!r}")
        return value
    raise TypeError(f"unsupported field type {tp!r} at {path}")  # a bug, not bad input


def from_dict(cls: type, data: dict[str, Any], path: str = "") -> Any:
    """Build dataclass ``cls`` from a (TOML) dict; missing keys take their defaults.

    Raises
    ------
    ConfigError
        On an unknown key, a value of the wrong type or out of bounds; the
        message names the dotted field path.
    """
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    prefix = f"{path}." if path else ""
    if unknown:
        raise ConfigError(f"{prefix}{unknown[0]}: unknown field (expected one of "
                          f"{', '.join(sorted(names))})")
    kwargs = {k: _convert(hints[k], v, prefix + k) for k, v in data.items()}
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        msg = str(exc)
        raise ConfigError(prefix + msg if path and not msg.startswith(prefix) else msg) from None


def to_dict(obj: Any) -> dict[str, Any]:
    """A dataclass as a plain dict of TOML-compatible values (tuples become lists)."""
    def plain(v: Any) -> Any:
        if dataclasses.is_dataclass(v):
            return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, (tuple, list)):
            return [plain(x) for x in v]
        return v
    return plain(obj)


def to_toml_string(obj: Any) -> str:
    """Serialise a Config or Scenario to TOML text."""
    import tomli_w

    return tomli_w.dumps(to_dict(obj))


def from_toml_string(text: str, cls: type = Config, source: str = "<string>") -> Any:
    """Parse TOML text into ``cls``; errors name ``source``."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML: {exc}") from None
    try:
        return from_dict(cls, data)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None


def _read(path: str | Path, cls: type) -> Any:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the file: {exc.strerror}") from None
    return from_toml_string(text, cls, str(path))


def _write(obj: Any, path: str | Path) -> None:
    """Write ``obj`` as TOML to ``path`` atomically.

    The text goes to a uniquely named temporary file in the same directory, is
    flushed to disk and then renamed over ``path`` (``os.replace`` is atomic on
    POSIX and Windows), so a reader sees the old file or the new one, never a
    half-written one; on any failure the temporary file is removed.
    """
    path = Path(path)
    text = to_toml_string(obj)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, path.stat().st_mode & 0o777 if path.exists() else 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_config(path: str | Path) -> Config:
    """Load a :class:`Config` from a TOML file (missing fields take defaults)."""
    return _read(path, Config)


def save_config(config: Config, path: str | Path) -> None:
    """Write ``config`` to ``path`` as TOML (atomically)."""
    _write(config, path)


def load_scenario(path: str | Path) -> Scenario:
    """Load a :class:`Scenario` from a TOML file of DESIGN.md's format."""
    return _read(path, Scenario)


def save_scenario(scenario: Scenario, path: str | Path) -> None:
    """Write ``scenario`` to ``path`` as TOML (atomically)."""
    _write(scenario, path)


def default_scenario_path() -> Path:
    """Path of the built-in default scenario shipped with the package."""
    return Path(str(resources.files("wmr_design") / "data" / "default_scenario.toml"))


def default_scenario() -> Scenario:
    """The built-in default scenario: the paper's 3.0 m x 2.4 m arena with obstacles."""
    return load_scenario(default_scenario_path())

