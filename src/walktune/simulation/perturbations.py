"""Perturbations for validation and robust tuning: model errors, sensing errors and pushes.

A ``PerturbationSpec`` gives the *size* of each kind of error, parsed from text such as
``mass=0.1,friction=0.3,latency=0.01,noise=0.01,push=40``. ``Perturbation.draw`` turns a spec into
one random realisation (seeded); ``simulate(..., perturbation=p)`` runs an episode under it through
three hooks:

* ``apply_model(robot) -> MjModel`` (once per episode): a *copy* of the robot's model with the
  drawn mass and friction errors; the nominal model is never touched. The controller keeps the
  nominal model (its QP, its robot mass): the error is between the controller's model and the plant.
* ``corrupt(measurement, t) -> Measurement`` (every 10 ms control tick): latency, then noise.
* ``before_step(data, t)`` (before the physics steps of each tick): the push, through
  ``data.xfrc_applied``. A push is an external disturbance, applied on purpose; nothing else
  touches the physics (the base floats freely, torque limits are unchanged).

How each size is drawn (one independent random stream per kind, see ``Perturbation.draw``):

========  =====================================================================================
mass      every body's mass *and* rotational inertia scaled by its own factor ``1 + U(-s, s)``
          (relative error, ``s < 0.9``); the model's derived constants are recomputed
          (``mj_setConst``).
friction  every geom's friction coefficients (so the floor/sole contact) scaled by one factor
          ``1 + U(-s, s)`` (relative, ``s < 0.9``); nominal floor friction is the profile's 1.0.
latency   the controller reads the measurement of ``d = U(0, s)`` seconds ago (``s <= 0.5``). The
          stream is delayed by ``d / dt`` control ticks (``dt`` = 10 ms), *linearly interpolated*
          between the two neighbouring past ticks (rotations by their quaternions, normalised),
          so a non-integer delay is honoured. Before the stream has ``d`` s of history the oldest
          sample is held (the robot starts at rest). The clock (``time_s``) is not delayed.
noise     white Gaussian noise of std ``s`` (in metres, ``s <= 0.1``) added every tick after the
          delay: CoM position, ZMP and torso height ``s`` m; torso and pelvis orientation a random
          rotation of ``s`` rad per axis (1 rad per metre); foot forces ``s * m g / 1 m`` N per
          component (0.01 -> 3.2 N on iCub); CoM velocity ``s / 1 s`` m/s and angular momentum
          ``s / 1 s * m * z_com`` (the log reads both, the measured-state MPC the angular momentum and,
          without the estimator, the velocity). Each
          field gets independent noise; the ZMP is not recomputed from the noisy forces.
push      a horizontal force of exactly ``s`` N (``s <= 2000``) on the torso (the ``torso_frame``
          body, at its centre of mass) for 0.1 s (``Perturbation.draw(..., push_duration_s=)`` for
          others), in a direction ``U(0, 2 pi)`` and starting at a time ``U`` over the walking phase (first lift-off to last touch-down, 10 ms ticks; for
          a trajectory without steps, over the run less 0.5 s at each end).
========  =====================================================================================

Each kind draws from its own stream of the trial's seed, so ``Perturbation.draw(spec.only("mass"),
..., seed)`` has the very mass errors of ``Perturbation.draw(spec, ..., seed)``: the per-kind
trials of ``validate`` and its combined trials share their random numbers (common random numbers),
which makes the per-kind success rates an attribution of the combined one.

``robust_episode`` is the robust objective for tuning (the mean over K perturbed episodes); the
validation experiment that runs and summarises trials is ``walktune.validation``, on the executors.
"""

from __future__ import annotations

import copy
import math
import re
import threading
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from walktune.control.measurement import Measurement
from walktune.errors import ConfigurationError
from walktune.robot.builder import GRAVITY_MPS2
from walktune.robot.model import Robot
from walktune.simulation.result import EpisodeResult, combine_results

# The first five kinds are the original ones; the real robot's error model (``walktune.simulation.error_model``)
# added the others after them, so each kind keeps its random stream (stream i of KINDS[i]) and every stored
# draw of the first five is unchanged.
KINDS: tuple[str, ...] = ("mass", "friction", "latency", "noise", "push", "encoder", "ft", "imu", "actuation",
                          "com_offset", "joint_friction", "joint_damping", "stiffness", "tilt")
UNITS = {"mass": "relative", "friction": "relative", "latency": "s", "noise": "m", "push": "N", "encoder": "rad",
         "ft": "N", "imu": "rad", "actuation": "s", "com_offset": "m", "joint_friction": "N m",
         "joint_damping": "N m s/rad", "stiffness": "relative", "tilt": "rad"}
LIMITS = {"mass": 0.9, "friction": 0.9, "latency": 0.5, "noise": 0.1, "push": 2000.0, "encoder": 0.05, "ft": 100.0,
          "imu": 0.2, "actuation": 0.1, "com_offset": 0.05, "joint_friction": 10.0, "joint_damping": 10.0,
          "stiffness": 0.9, "tilt": 0.2}
FT_TORQUE_ARM_M = 0.02  # FT torque noise = ft noise (N) * this lever (N m)
ENCODER_VELOCITY_TIME_S = 0.05  # joint-velocity noise = encoder noise / this (a 50 ms differentiating filter)
PUSH_DURATION_S = 0.1
CONTROL_PERIOD_S = 0.01
NOISE_TIME_S = 1.0  # velocity noise = noise / NOISE_TIME_S
NOISE_FORCE_LENGTH_M = 1.0  # force noise = noise * m g / NOISE_FORCE_LENGTH_M
NOISE_RAD_PER_M = 1.0
DEFAULT_SPEC_TEXT = "mass=0.1,friction=0.3,latency=0.01,noise=0.01,push=40"


# --------------------------------------------------------------------------------------------
# The spec
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PerturbationSpec:
    """Sizes of each kind of error; 0 means that kind is off. See the module docstring."""

    mass: float = 0.0
    friction: float = 0.0
    latency: float = 0.0
    noise: float = 0.0
    push: float = 0.0
    encoder: float = 0.0
    ft: float = 0.0
    imu: float = 0.0
    actuation: float = 0.0
    com_offset: float = 0.0
    joint_friction: float = 0.0
    joint_damping: float = 0.0
    stiffness: float = 0.0
    tilt: float = 0.0

    def __post_init__(self) -> None:
        for kind in KINDS:
            value = getattr(self, kind)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise ConfigurationError(f"perturbation {kind!r} must be a number, got {value!r}")
            value = float(value)
            if not math.isfinite(value):
                raise ConfigurationError(f"perturbation {kind!r} must be finite, got {value}")
            if value < 0:
                raise ConfigurationError(f"perturbation {kind!r} must be >= 0, got {value:g}")
            if value > LIMITS[kind]:
                raise ConfigurationError(
                    f"perturbation {kind!r} = {value:g} {UNITS[kind]} is too large (at most {LIMITS[kind]:g})"
                )
            object.__setattr__(self, kind, value)

    @classmethod
    def parse(cls, text: str | PerturbationSpec | None) -> PerturbationSpec:
        """``"mass=0.1,friction=0.3,latency=0.01,noise=0.01,push=40"``; ``""``/``"none"``: no error."""
        if isinstance(text, PerturbationSpec):
            return text
        if text is None:
            return cls()
        if not isinstance(text, str):
            raise ConfigurationError(f"a perturbation spec must be text like {DEFAULT_SPEC_TEXT!r}, got {text!r}")
        stripped = text.strip()
        if stripped.lower() in ("", "none", "nominal"):
            return cls()
        from walktune.simulation.error_model import named_error_model

        items = stripped.split(",")
        base: dict[str, float] = {}
        named = named_error_model(items[0]) if "=" not in items[0] else None
        if named is not None:  # a named error model, then KEY=VALUE pairs that change its sizes: real,stiffness=0.2
            base = {k: v for k, v in cls.parse(named).to_dict().items() if v > 0}
            items = items[1:]
        values: dict[str, float] = {}
        for item in items:
            item = item.strip()
            match = re.fullmatch(r"([A-Za-z_]+)\s*=\s*(\S+)", item)
            if not match:
                raise ConfigurationError(
                    f"bad perturbation spec {text!r}: expected KEY=VALUE pairs separated by commas, "
                    f"e.g. {DEFAULT_SPEC_TEXT!r}; got {item!r}"
                )
            key, raw = match.group(1).lower(), match.group(2)
            if key not in KINDS:
                raise ConfigurationError(f"unknown perturbation {key!r} in {text!r}; valid: {', '.join(KINDS)}")
            if key in values:
                raise ConfigurationError(f"perturbation {key!r} given twice in {text!r}")
            try:
                number = float(raw)
            except ValueError:
                raise ConfigurationError(f"perturbation {key!r} must be a number, got {raw!r}") from None
            values[key] = number
        return cls(**(base | values))

    @property
    def kinds(self) -> tuple[str, ...]:
        """The kinds switched on, in ``KINDS`` order."""
        return tuple(k for k in KINDS if getattr(self, k) > 0)

    @property
    def is_nominal(self) -> bool:
        return not self.kinds

    def only(self, kind: str) -> PerturbationSpec:
        if kind not in KINDS:
            raise ConfigurationError(f"unknown perturbation {kind!r}; valid: {', '.join(KINDS)}")
        return PerturbationSpec(**{kind: getattr(self, kind)})

    def to_dict(self) -> dict[str, float]:
        return {k: getattr(self, k) for k in KINDS}

    def __str__(self) -> str:
        return ",".join(f"{k}={getattr(self, k):g}" for k in self.kinds) or "none"


def _push_duration(value: Any) -> float:
    """A push lasts whole control ticks, from one tick to 1 s."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ConfigurationError(f"push duration must be a number of seconds, got {value!r}")
    value = float(value)
    ticks = value / CONTROL_PERIOD_S
    if not math.isfinite(value) or not 1 - 1e-9 <= ticks <= 100 + 1e-9 or abs(ticks - round(ticks)) > 1e-6:
        raise ConfigurationError(f"push duration must be whole 10 ms ticks from 0.01 to 1 s, got {value:g} s")
    return round(ticks) * CONTROL_PERIOD_S


# --------------------------------------------------------------------------------------------
# One drawn perturbation: the simulate() hooks
# --------------------------------------------------------------------------------------------
def _rotation_from_vector(w: np.ndarray) -> np.ndarray:
    """The rotation of angle |w| about w (Rodrigues' formula, through the unit quaternion and MuJoCo's C
    conversion: a few microseconds, it runs every control tick under IMU or orientation noise)."""
    x, y, z = float(w[0]), float(w[1]), float(w[2])
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-12:
        return np.eye(3)
    s = math.sin(0.5 * angle) / angle
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, np.array([math.cos(0.5 * angle), s * x, s * y, s * z]))
    return out.reshape(3, 3)


def _delayed_pair(history: deque, ticks: float) -> tuple[Any, Any, float]:
    """The two samples ``ticks`` control ticks back from the newest of ``history`` (the oldest held before the
    stream is that long) and the weight of the older one: (1 - f) a + f b is the delayed sample."""
    k = int(math.floor(ticks + 1e-9))
    f = ticks - k if ticks - k > 1e-9 else 0.0
    newest = len(history) - 1
    return history[max(newest - k, 0)], history[max(newest - k - 1, 0)], f


def _world_fixed(per_body: np.ndarray) -> np.ndarray:
    """Per-body values with the world body's (row 0) zeroed: the world has no mass to misplace."""
    per_body = np.array(per_body, dtype=float)
    per_body[0] = 0.0
    return per_body


def _blend_rotation(a: np.ndarray, b: np.ndarray, f: float) -> np.ndarray:
    """The rotation a fraction ``f`` of the way from ``a`` to ``b``: the normalised linear blend of their unit
    quaternions (nlerp, the short way round). For the 0-10 ms delays here the two are degrees apart, where nlerp
    and slerp agree to 1e-6 rad; MuJoCo's C conversions keep it to microseconds a tick."""
    qa, qb = np.empty(4), np.empty(4)
    mujoco.mju_mat2Quat(qa, np.ascontiguousarray(a, dtype=float).reshape(9))
    mujoco.mju_mat2Quat(qb, np.ascontiguousarray(b, dtype=float).reshape(9))
    if qa @ qb < 0.0:
        qb = -qb
    q = (1.0 - f) * qa + f * qb
    q /= math.sqrt(q @ q)
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, q)
    return out.reshape(3, 3)


def _blend(a: Any, b: Any, f: float, rotation: bool = False) -> Any:
    """(1 - f) a + f b; None-aware (the nearer sample wins), rotations blended as rotations."""
    if a is None or b is None:
        return a if f < 0.5 else b
    if f == 0.0:
        return a
    if rotation:
        return _blend_rotation(a, b, f)
    if isinstance(a, float):
        return (1.0 - f) * a + f * b
    value = (1.0 - f) * np.asarray(a) + f * np.asarray(b)
    return float(value) if np.ndim(value) == 0 else value


# The plant's model: one copy of the nominal model per robot and thread, reset before each episode. A deep copy
# of iCub's model takes 22 ms (its collision meshes), as long as 0.5 s of a falling walk; resetting the arrays
# the errors write takes microseconds.
_PLANT_FIELDS = ("body_mass", "body_inertia", "body_ipos", "geom_friction", "dof_frictionloss", "dof_damping",
                 "actuator_gainprm", "actuator_biasprm")


class _PlantCache(threading.local):
    def __init__(self) -> None:
        self.copies: dict[int, tuple[mujoco.MjModel, mujoco.MjModel]] = {}  # id(nominal) -> (nominal, plant)


_PLANTS = _PlantCache()
_MASS_FIELDS = ("body_mass", "body_inertia", "body_ipos")  # what mj_setConst's derived constants follow


def _reset_plant(nominal: mujoco.MjModel) -> mujoco.MjModel:
    """This thread's plant copy of ``nominal`` with every perturbed parameter back to nominal. It stays valid
    until the next call for the same model in the same thread (an episode runs on one thread, start to end)."""
    entry = _PLANTS.copies.get(id(nominal))
    if entry is None or entry[0] is not nominal:
        plant = copy.deepcopy(nominal)
        _PLANTS.copies[id(nominal)] = (nominal, plant)
        return plant
    plant = entry[1]
    masses_changed = any(not np.array_equal(getattr(plant, name), getattr(nominal, name)) for name in _MASS_FIELDS)
    for name in _PLANT_FIELDS:
        getattr(plant, name)[:] = getattr(nominal, name)
    plant.opt.gravity[:] = nominal.opt.gravity
    if masses_changed:  # the last episode's mass or CoM errors left their derived constants: recompute them
        mujoco.mj_setConst(plant, mujoco.MjData(plant))
    return plant


_BLENDED = ("com_m", "com_velocity_mps", "angular_momentum", "zmp_m", "foot_forces_n", "torso_height_m")
_ROTATIONS = ("torso_rotation", "pelvis_rotation")
_DELAYED = _BLENDED + _ROTATIONS


@dataclass
class Perturbation:
    """One realisation of a ``PerturbationSpec``; pass it to ``simulate(..., perturbation=...)``.

    Build it with ``Perturbation.draw``. The drawn values are plain fields (picklable, printable);
    the sensing stream (delay buffer, noise generator) is reset by ``apply_model`` at the start of
    every episode, so the same object gives the same episode every time.
    """

    spec: PerturbationSpec
    seed: int
    mass_scale: np.ndarray | None = None  # (nbody,) factor per body, world first (1)
    friction_scale: float = 1.0
    latency_s: float = 0.0
    noise_std: float = 0.0
    noise_seed: int = 0
    push_force_n: np.ndarray | None = None  # (3,) world, horizontal
    push_start_s: float = 0.0
    push_duration_s: float = PUSH_DURATION_S
    push_body: str = ""
    control_period_s: float = CONTROL_PERIOD_S
    # the real robot's error model (see ``walktune.simulation.error_model`` for each size's source)
    encoder_std_rad: float = 0.0
    ft_std_n: float = 0.0
    imu_std_rad: float = 0.0
    imu_bias_rad: np.ndarray | None = None  # (3,) constant orientation error of the IMU, per trial
    actuation_delay_s: float = 0.0
    com_offset_m: np.ndarray | None = None  # (nbody, 3) shift of each body's CoM, body frame
    joint_friction_nm: np.ndarray | None = None  # (n_joints,) Coulomb friction (frictionloss)
    joint_damping_nms: np.ndarray | None = None  # (n_joints,) viscous damping
    stiffness_scale: np.ndarray | None = None  # (n_joints,) factor on each servo's kp
    tilt_rad: np.ndarray | None = None  # (2,) floor slope about world x and y
    noise_seed_sensing: int = 0
    _history: deque = field(default_factory=deque, init=False, repr=False, compare=False)
    _commands: deque = field(default_factory=deque, init=False, repr=False, compare=False)
    _sense_data: Any = field(default=None, init=False, repr=False, compare=False)
    _sense_rng: np.random.Generator | None = field(default=None, init=False, repr=False, compare=False)
    _joint_qpos: np.ndarray | None = field(default=None, init=False, repr=False, compare=False)
    _joint_dofs: np.ndarray | None = field(default=None, init=False, repr=False, compare=False)
    _ft_indices: np.ndarray | None = field(default=None, init=False, repr=False, compare=False)
    _rng: np.random.Generator | None = field(default=None, init=False, repr=False, compare=False)
    _push_body_id: int = field(default=-1, init=False, repr=False, compare=False)
    _pushing: bool = field(default=False, init=False, repr=False, compare=False)
    _weight_n: float = field(default=0.0, init=False, repr=False, compare=False)

    # --- drawing ---------------------------------------------------------------------------
    @classmethod
    def draw(cls, spec: PerturbationSpec | str, robot: Robot, trajectory: Any, duration_s: float | None = None,
             seed: int = 0, push_duration_s: float = PUSH_DURATION_S) -> Perturbation:
        """Draw every kind of ``spec`` from its own stream of ``seed`` (see the module docstring).

        ``trajectory`` is a ``TrajectorySpec`` (or name); it and ``duration_s`` set the push window.
        ``push_duration_s`` (whole control ticks, at most 1 s) is how long the push lasts: the spec and
        ``validate`` keep 0.1 s; a shorter, harder push of the same impulse is a different test
        (150 N for 0.05 s, Romualdi et al. 2019).
        """
        from walktune.planning.trajectory import TrajectorySpec, load_trajectory

        spec = PerturbationSpec.parse(spec)
        traj = trajectory if isinstance(trajectory, TrajectorySpec) else load_trajectory(trajectory)
        duration = traj.duration_s if duration_s is None else float(duration_s)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ConfigurationError(f"perturbation seed must be an integer >= 0, got {seed!r}")
        push_duration_s = _push_duration(push_duration_s)
        streams = {k: np.random.default_rng(np.random.SeedSequence([int(seed), i])) for i, k in enumerate(KINDS)}
        # Every stream is consumed identically whatever the sizes, so a kind's draw never depends
        # on which other kinds are on.
        u_mass = streams["mass"].uniform(-1.0, 1.0, robot.model.nbody)
        u_friction = streams["friction"].uniform(-1.0, 1.0)
        u_latency = streams["latency"].uniform(0.0, 1.0)
        noise_seed = int(streams["noise"].integers(0, 2**31 - 1))
        push_angle = streams["push"].uniform(0.0, 2 * math.pi)
        u_push_time = streams["push"].uniform(0.0, 1.0)
        n_joints = robot.n_joints
        sense_seed = int(streams["encoder"].integers(0, 2**31 - 1))  # encoder and FT noise share one generator
        u_imu_bias = streams["imu"].uniform(-1.0, 1.0, 3)
        u_actuation = streams["actuation"].uniform(0.0, 1.0)
        u_com = streams["com_offset"].uniform(-1.0, 1.0, (robot.model.nbody, 3))
        u_friction_joint = streams["joint_friction"].uniform(0.5, 1.5, n_joints)
        u_damping = streams["joint_damping"].uniform(0.5, 1.5, n_joints)
        u_stiffness = streams["stiffness"].uniform(-1.0, 1.0, n_joints)
        tilt_angle = streams["tilt"].uniform(0.0, 2 * math.pi)
        u_tilt = streams["tilt"].uniform(0.0, 1.0)

        mass_scale = None
        if spec.mass > 0:
            mass_scale = 1.0 + spec.mass * u_mass
            mass_scale[0] = 1.0
        push_force = None
        push_start = 0.0
        if spec.push > 0:
            push_force = spec.push * np.array([math.cos(push_angle), math.sin(push_angle), 0.0])
            first, last = traj.initial_double_support_s, min(traj.walking_end_s, duration) - push_duration_s
            if traj.steps == 0 or last <= first:
                first, last = min(0.5, duration / 4), max(duration - 0.5 - push_duration_s, min(0.5, duration / 4))
            push_start = round((first + u_push_time * (last - first)) / CONTROL_PERIOD_S) * CONTROL_PERIOD_S
        return cls(
            spec=spec,
            seed=int(seed),
            mass_scale=mass_scale,
            friction_scale=1.0 + spec.friction * u_friction if spec.friction > 0 else 1.0,
            latency_s=spec.latency * u_latency if spec.latency > 0 else 0.0,
            noise_std=spec.noise,
            noise_seed=noise_seed,
            push_force_n=push_force,
            push_start_s=round(push_start, 9),
            push_duration_s=push_duration_s,
            push_body=robot.profile.torso_frame,
            encoder_std_rad=spec.encoder,
            ft_std_n=spec.ft,
            imu_std_rad=spec.imu,
            imu_bias_rad=spec.imu * u_imu_bias if spec.imu > 0 else None,
            noise_seed_sensing=sense_seed,
            actuation_delay_s=spec.actuation * u_actuation if spec.actuation > 0 else 0.0,
            com_offset_m=_world_fixed(spec.com_offset * u_com) if spec.com_offset > 0 else None,
            joint_friction_nm=spec.joint_friction * u_friction_joint if spec.joint_friction > 0 else None,
            joint_damping_nms=spec.joint_damping * u_damping if spec.joint_damping > 0 else None,
            stiffness_scale=1.0 + spec.stiffness * u_stiffness if spec.stiffness > 0 else None,
            tilt_rad=(spec.tilt * u_tilt * np.array([math.cos(tilt_angle), math.sin(tilt_angle)])
                      if spec.tilt > 0 else None),
        )

    def describe(self) -> dict[str, Any]:
        """The drawn values, JSON-ready."""
        out: dict[str, Any] = {"seed": self.seed, "spec": str(self.spec)}
        if self.mass_scale is not None:
            out["mass_scale_min"] = float(self.mass_scale[1:].min())
            out["mass_scale_max"] = float(self.mass_scale[1:].max())
        if self.friction_scale != 1.0:
            out["friction_scale"] = self.friction_scale
        if self.spec.latency > 0:
            out["latency_s"] = self.latency_s
        if self.noise_std > 0:
            out["noise_std_m"] = self.noise_std
        if self.push_force_n is not None:
            out["push_force_n"] = [float(v) for v in self.push_force_n]
            out["push_start_s"] = self.push_start_s
            out["push_duration_s"] = self.push_duration_s
            out["push_body"] = self.push_body
        for name, value in (("encoder_std_rad", self.encoder_std_rad), ("ft_std_n", self.ft_std_n),
                            ("imu_std_rad", self.imu_std_rad), ("actuation_delay_s", self.actuation_delay_s)):
            if value > 0:
                out[name] = value
        if self.imu_bias_rad is not None:
            out["imu_bias_rad"] = [float(v) for v in self.imu_bias_rad]
        if self.com_offset_m is not None:
            out["com_offset_max_m"] = float(np.abs(self.com_offset_m).max())
        for name, array in (("joint_friction_nm", self.joint_friction_nm), ("joint_damping_nms", self.joint_damping_nms),
                            ("stiffness_scale", self.stiffness_scale)):
            if array is not None:
                out[name + "_range"] = [float(array.min()), float(array.max())]
        if self.tilt_rad is not None:
            out["tilt_rad"] = [float(v) for v in self.tilt_rad]
        return out

    # --- simulate() hooks ------------------------------------------------------------------
    def apply_model(self, robot: Robot) -> mujoco.MjModel:
        """The plant: a perturbed copy of ``robot.model`` (or the nominal model itself when no
        model error is drawn). Also resets the sensing stream for a new episode."""
        self._history = deque(maxlen=int(math.ceil(self.latency_s / self.control_period_s)) + 2)
        self._rng = np.random.default_rng(self.noise_seed)
        self._pushing = False
        self._weight_n = robot.mass_kg * GRAVITY_MPS2
        self._push_body_id = -1
        if self.push_force_n is not None:
            self._push_body_id = mujoco.mj_name2id(robot.model, mujoco.mjtObj.mjOBJ_BODY, self.push_body)
            if self._push_body_id < 0:
                raise ConfigurationError(f"robot has no body {self.push_body!r} to push")
        self._commands = deque(maxlen=int(math.ceil(self.actuation_delay_s / self.control_period_s)) + 2)
        self._joint_qpos = np.asarray(robot.qpos_indices)
        self._joint_dofs = np.asarray(robot.dof_indices)
        self._ft_indices = np.asarray(robot.ft_sensor_indices).reshape(-1)
        self._sense_rng = np.random.default_rng(self.noise_seed_sensing)
        if not self.changes_model:
            model = robot.model
        else:
            model = _reset_plant(robot.model)
            self._apply_model_errors(robot, model)
        self._sense_data = mujoco.MjData(model) if self.encoder_std_rad > 0 or self.ft_std_n > 0 else None
        return model

    @property
    def changes_model(self) -> bool:
        return (self.mass_scale is not None or self.friction_scale != 1.0 or self.com_offset_m is not None
                or self.joint_friction_nm is not None or self.joint_damping_nms is not None
                or self.stiffness_scale is not None or self.tilt_rad is not None)

    def _apply_model_errors(self, robot: Robot, model: mujoco.MjModel) -> None:
        """The plant's errors on ``model`` (a copy): what the URDF and the controller's model leave out. Every
        array written here is in ``_PLANT_FIELDS`` (reset from the nominal model before each episode)."""
        for name in ("mass_scale", "com_offset_m"):
            value = getattr(self, name)
            if value is not None and value.shape[0] != model.nbody:
                raise ConfigurationError(f"{name.split('_')[0]} perturbation was drawn for another robot")
        if self.mass_scale is not None:
            model.body_mass[:] = model.body_mass * self.mass_scale
            model.body_inertia[:] = model.body_inertia * self.mass_scale[:, None]
        if self.com_offset_m is not None:
            model.body_ipos[:] = model.body_ipos + self.com_offset_m
        if self.mass_scale is not None or self.com_offset_m is not None:
            mujoco.mj_setConst(model, mujoco.MjData(model))
        if self.friction_scale != 1.0:
            model.geom_friction[:] = model.geom_friction * self.friction_scale
        dofs = np.asarray(robot.dof_indices)
        for name, array in (("joint_friction_nm", self.joint_friction_nm), ("joint_damping_nms", self.joint_damping_nms),
                            ("stiffness_scale", self.stiffness_scale)):
            if array is not None and array.shape != (len(dofs),):
                raise ConfigurationError(f"{name} perturbation was drawn for another robot")
        if self.joint_friction_nm is not None:
            model.dof_frictionloss[dofs] = model.dof_frictionloss[dofs] + self.joint_friction_nm
        if self.joint_damping_nms is not None:
            model.dof_damping[dofs] = model.dof_damping[dofs] + self.joint_damping_nms
        if self.stiffness_scale is not None:
            # position servos: force = kp (ctrl - q) - kv qdot, i.e. gainprm[0] = kp, biasprm[1] = -kp
            actuators = np.asarray(robot.actuator_indices)
            model.actuator_gainprm[actuators, 0] *= self.stiffness_scale
            model.actuator_biasprm[actuators, 1] *= self.stiffness_scale
        if self.tilt_rad is not None:
            # A floor tilted by (rx, ry) is, for the robot, gravity tilted the other way; the IMU is aligned to
            # the floor it stands on, so the controller does not see the slope.
            g = float(np.linalg.norm(model.opt.gravity))
            rotation = _rotation_from_vector(np.array([-self.tilt_rad[0], -self.tilt_rad[1], 0.0]))
            model.opt.gravity[:] = rotation @ np.array([0.0, 0.0, -g])

    def _delayed(self, measurement: Measurement) -> Measurement:
        self._history.append(measurement)
        a, b, f = _delayed_pair(self._history, self.latency_s / self.control_period_s)
        if f == 0.0:
            return measurement.replaced(**{name: getattr(a, name) for name in _DELAYED})
        fields_a, fields_b = a.__dict__, b.__dict__
        values = {name: _blend(fields_a[name], fields_b[name], f) for name in _BLENDED}
        for name in _ROTATIONS:
            values[name] = _blend(fields_a[name], fields_b[name], f, rotation=True)
        return measurement.replaced(**values)

    def _noisy(self, m: Measurement) -> Measurement:
        rng, s = self._rng, self.noise_std
        assert rng is not None, "apply_model starts the episode"
        com = m.com_m + rng.normal(0.0, s, 3)
        height = max(float(m.com_m[2]), 0.1)
        values: dict[str, Any] = {
            "com_m": com,
            "com_velocity_mps": m.com_velocity_mps + rng.normal(0.0, s / NOISE_TIME_S, 3),
            "angular_momentum": m.angular_momentum
            + rng.normal(0.0, s / NOISE_TIME_S * self._weight_n / GRAVITY_MPS2 * height, 3),
            "foot_forces_n": m.foot_forces_n + rng.normal(0.0, s * self._weight_n / NOISE_FORCE_LENGTH_M, (2, 3)),
        }
        zmp_noise = rng.normal(0.0, s, 2)
        values["zmp_m"] = None if m.zmp_m is None else m.zmp_m + zmp_noise
        for name in _ROTATIONS:
            w = rng.normal(0.0, s * NOISE_RAD_PER_M, 3)
            rotation = getattr(m, name)
            values[name] = None if rotation is None else rotation @ _rotation_from_vector(w)
        height_noise = rng.normal(0.0, s)
        values["torso_height_m"] = None if m.torso_height_m is None else m.torso_height_m + height_noise
        return m.replaced(**values)

    def corrupt(self, measurement: Measurement, t: float) -> Measurement:
        """What the controller reads at tick time ``t``: delayed, then noisy."""
        del t
        if self.latency_s > 0:
            measurement = self._delayed(measurement)
        if self.noise_std > 0:
            measurement = self._noisy(measurement)
        if self.imu_std_rad > 0:
            measurement = self._imu(measurement)
        return measurement

    def sensing_data(self, model: mujoco.MjModel, data: mujoco.MjData) -> mujoco.MjData | None:
        """What the sensors read: a copy of ``data`` whose joint encoders and foot FT sensors are noisy (None
        without encoder or FT noise: the sensors read ``data`` itself).

        Encoder noise goes through the robot's kinematics (the CoM and feet the leg odometry computes move as a
        real robot's would), FT noise through the ZMP computed from the noisy wrenches."""
        sense = self._sense_data
        if sense is None:
            return None
        rng = self._sense_rng
        assert rng is not None, "apply_model starts the episode"
        sense.time = data.time
        sense.qpos[:] = data.qpos
        sense.qvel[:] = data.qvel
        if self.encoder_std_rad > 0:
            sense.qpos[self._joint_qpos] += rng.normal(0.0, self.encoder_std_rad, len(self._joint_qpos))
            sense.qvel[self._joint_dofs] += rng.normal(0.0, self.encoder_std_rad / ENCODER_VELOCITY_TIME_S,
                                                       len(self._joint_dofs))
        mujoco.mj_kinematics(model, sense)
        mujoco.mj_comPos(model, sense)
        mujoco.mj_comVel(model, sense)
        sense.sensordata[:] = data.sensordata
        if self.ft_std_n > 0:
            n = len(self._ft_indices)
            noise = rng.normal(0.0, self.ft_std_n, n).reshape(-1, 6) if n % 6 == 0 else rng.normal(0.0, self.ft_std_n, n)
            if noise.ndim == 2:
                noise[:, 3:] *= FT_TORQUE_ARM_M  # the torque channels: the force noise times a small lever
            sense.sensordata[self._ft_indices] += noise.reshape(-1)
        return sense

    def _imu(self, m: Measurement) -> Measurement:
        """The IMU's orientation error: a constant bias of the trial plus white noise, on torso and pelvis (the
        base estimate rotates with the IMU)."""
        rng = self._sense_rng
        assert rng is not None and self.imu_bias_rad is not None
        error = _rotation_from_vector(self.imu_bias_rad + rng.normal(0.0, self.imu_std_rad, 3))
        values = {name: None if getattr(m, name) is None else error @ getattr(m, name) for name in _ROTATIONS}
        if m.feet_yaw_rad is not None:  # the soles' headings come through the same base estimate
            values["feet_yaw_rad"] = m.feet_yaw_rad + math.atan2(error[1, 0], error[0, 0])
        return m.replaced(**values)

    def command(self, joints: np.ndarray, t: float) -> np.ndarray:
        """The joint references the servos receive at ``t``: delayed by the actuation delay (interpolated
        between the two neighbouring past commands, the oldest held at the start)."""
        del t
        if self.actuation_delay_s <= 0:
            return joints
        self._commands.append(np.array(joints, dtype=float))
        a, b, f = _delayed_pair(self._commands, self.actuation_delay_s / self.control_period_s)
        return a if f == 0.0 else (1.0 - f) * a + f * b

    def push_active(self, t: float) -> bool:
        return (self.push_force_n is not None
                and self.push_start_s - 1e-9 <= t < self.push_start_s + self.push_duration_s - 1e-9)

    def before_step(self, data: mujoco.MjData, t: float) -> None:
        """Apply (or clear) the push for the physics steps of the tick starting at ``t``."""
        if self.push_force_n is None:
            return
        active = self.push_active(t)
        if active:
            data.xfrc_applied[self._push_body_id, :3] = self.push_force_n
            data.xfrc_applied[self._push_body_id, 3:] = 0.0
        elif self._pushing:
            data.xfrc_applied[self._push_body_id] = 0.0
        self._pushing = active


# --------------------------------------------------------------------------------------------
# Trial seeds and the robust objective
# --------------------------------------------------------------------------------------------
VALIDATION_STREAM, ROBUST_STREAM = 0, 1


def trial_seed(seed: int, trial: int, stream: int = VALIDATION_STREAM) -> int:
    """The seed of trial ``trial`` of a campaign seeded ``seed`` (independent streams).

    ``stream`` separates uses: ``validate`` draws from ``VALIDATION_STREAM``, ``robust_episode``
    from ``ROBUST_STREAM``, so tuning robustly with seed S never meets the perturbations that
    ``validate --seed S`` then tests (the validation stays held out)."""
    entropy = [int(seed), int(trial)] + ([int(stream)] if stream else [])
    return int(np.random.SeedSequence(entropy).generate_state(1)[0])


def perturbed_episode(robot: Robot, gains: Any, trajectory: Any, duration_s: float | None,
                      perturbation: Perturbation | None, *, log_signals: bool = False,
                      settings: Any = None, criteria: Any = None) -> EpisodeResult:
    from walktune.simulation.episode import simulate

    return simulate(robot, gains, trajectory, duration_s, log_signals=log_signals, settings=settings,
                    criteria=criteria, perturbation=perturbation)


def robust_episode(robot: Robot, gains: Any, trajectory: Any = "forward", duration_s: float | None = None,
                   spec: PerturbationSpec | str = "real", trials: int = 4, seed: int = 0, *,
                   settings: Any = None, criteria: Any = None) -> EpisodeResult:
    """The robust objective's episode: K = ``trials`` episodes under perturbations drawn from ``spec``
    (default: ``real``, the real robot's error model, as every other default of the trials' perturbation).

    Trial j uses ``Perturbation.draw(spec, robot, trajectory, duration_s, trial_seed(seed, j,
    ROBUST_STREAM))``, so the result is deterministic given ``seed``, every gain set scored with the
    same seed meets the same K perturbations (common random numbers: keep the seed fixed within a
    study), and none of them is one that ``validate`` draws (a different stream).

    Returns one ``EpisodeResult`` whose ``walked_time_s``, ``mean_torque_norm_nm`` and
    ``distance_m`` are the means over the K episodes, ``wall_time_s`` and ``timings_s`` their sums;
    ``success`` is True only when all K complete (then G1/G2 of the mean are those of a complete
    walk); ``failure`` is the most frequent failure among those that fell, ``failure_detail`` says
    how many fell. ``g1``/``g2`` apply to it unchanged.
    """
    from walktune.planning.trajectory import TrajectorySpec, load_trajectory

    if isinstance(trials, bool) or not isinstance(trials, (int, np.integer)) or trials < 1:
        raise ConfigurationError(f"trials (K) must be an integer >= 1, got {trials!r}")
    spec = PerturbationSpec.parse(spec)
    traj = trajectory if isinstance(trajectory, TrajectorySpec) else load_trajectory(trajectory)
    results = []
    for j in range(int(trials)):
        perturbation = Perturbation.draw(spec, robot, traj, duration_s, trial_seed(seed, j, ROBUST_STREAM))
        results.append(perturbed_episode(robot, gains, traj, duration_s, perturbation, settings=settings,
                                         criteria=criteria))
    return combine_results(results)


__all__ = [
    "DEFAULT_SPEC_TEXT", "KINDS", "ROBUST_STREAM", "VALIDATION_STREAM", "Perturbation", "PerturbationSpec",
    "perturbed_episode", "robust_episode", "trial_seed",
]
