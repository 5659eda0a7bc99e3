"""Convex centroidal MPC: layer 1 of the walking controller (paper Sec. II-C-1).

Model (real mass m, N knots of dt seconds, flat ground z = 0). State x_k = (c_k, cdot_k, L_k): CoM [m], CoM
velocity [m/s], centroidal angular momentum about the CoM [kg m^2/s]. Input: 4 corner forces per foot, world
frame [N], foot 0 = left, 1 = right, held constant over each interval (zero-order hold). Discretisation:

* translation is integrated *exactly* for a constant force over the interval, so the prediction matches a
  fine-step simulation of the same forces:  cdot+ = cdot + dt (g + F/m),  c+ = c + dt cdot + dt^2/2 (g + F/m);
* angular momentum uses forward Euler with the lever arm at the start of the interval (as BLF does):
  L+ = L + dt sum_i (p_i - c_k) x f_i.

The lever arm (p_i - c_k) x f_i is bilinear in (c, p, f). It is replaced by its first-order Taylor expansion about
the previous solution shifted one knot (one real-time SQP step), so the problem is a convex QP:
(p_bar - c_bar) x f + (delta - delta_bar) x f_bar - (c - c_bar) x f_bar. On the first call (or after ``reset``) the
point is the CoM reference with the weight split evenly over the corners in contact. ``centroidal_mpc_nlp`` keeps the
bilinear term exact and is the reference this QP is checked against.

Footholds: the *next* landing of each foot inside the horizon (``ContactSchedule.adjustable``) gets a 2D offset delta
inside a box; feet in stance are fixed. The paper's MPC outputs contact-point velocities; here the swing planner is
expected to retarget the landing by ``MpcSolution.foothold_offset_m`` instead, which is the same information.

Normalisation (why: the Table I ranges of the 7 weights then mean the same on any robot). Decision variables are
the scaled deviations the cost is written in, so the QP is also well conditioned for first-order solvers:

* force:     u = f / f_nom,   f_nom = m g / 8 (one corner's share standing on both feet);
* CoM:       (c - c_ref) / d_nom,            d_nom = ``nominal_distance_m`` (default 0.01 m);
* velocity:  (cdot - cdot_ref) / v_nom,      v_nom = ``nominal_velocity_mps`` (default 0.1 m/s);
* momentum:  (L - L_ref) / L_nom,            L_nom = m g d_nom dt, the momentum the weight acting at a lever of
  d_nom adds in one knot (0.32 kg m^2/s for iCub's 33 kg);
* foothold:  delta / d_foot,                 d_foot = ``nominal_foothold_m`` (default 0.01 m).

Cost (each term weighted by one gain, summed over the knots):

* W_f:      sum ||u_i - mean_foot(u)||^2 + rho ||u_i - u_bar_i||^2: corner symmetry within each foot, plus a gentle
  pull (rho = ``even_split_ratio``) towards the linearisation forces u_bar, which are the even split over the corners
  in contact on a first call and the previous plan afterwards. Pulling to the previous plan rather than always to
  the even split keeps the lever-rule split between the feet unbiased and acts as the SQP step's trust region;
* W_fdot:   sum_k ||u_k - u_{k-1}||^2 per axis group (xy, z), k = 0 links to the previously applied force;
* W_hp:     sum_{k=1..N} (xy, z) ||(c - c_ref)/d_nom||^2 + rho_v ||(cdot - cdot_ref)/v_nom||^2, the terminal knot
  times ``terminal_weight_factor``;
* W_homega: sum_{k=1..N} ||(L - L_ref)/L_nom||^2;
* W_p:      sum_feet ||delta / d_foot||^2.

Hot path: compiled kernels (``centroidal_mpc_kernels``) write the values; the sparse matrices keep one sparsity pattern
for the life of the object, only values change.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from walktune.control.centroidal_mpc_kernels import (
    QpScales,
    linearisation_forces,
    nominal_corners,
    qp_values,
    shifted_corners,
    unpacked,
)
from walktune.control.mpc_qp_backends import BACKENDS, QpData, make_backend
from walktune.errors import ConfigurationError, WalktuneError
from walktune.gains import Gains
from walktune.robot.builder import GRAVITY_MPS2

N_FEET = 2
N_CORNERS = 4
FORCES_PER_KNOT = N_FEET * N_CORNERS * 3  # 24
STATES_PER_KNOT = 9
SOLVERS = tuple(BACKENDS)

# iCub sole rectangle used by the paper's code: (+-0.1, +-0.05) m in the sole frame.
DEFAULT_CORNER_OFFSETS_M = np.array([[0.1, 0.05], [0.1, -0.05], [-0.1, -0.05], [-0.1, 0.05]])


class MpcFailure(WalktuneError, RuntimeError):
    """The MPC produced no usable forces (invalid input, infeasible or unsolved QP); ``status`` says which."""

    def __init__(self, message: str, status: str = "unknown") -> None:
        super().__init__(f"{message} (status: {status})")
        self.status = status


@dataclass(frozen=True)
class MpcSettings:
    """Problem and solver settings that are not tuned (the tuned ones are ``MpcWeights``)."""

    sampling_time_s: float = 0.1
    horizon_knots: int = 12
    friction_coefficient: float = 0.5
    max_normal_force_n: float | None = None  # per corner; None: m g / 2
    foothold_box_m: tuple[float, float] = (0.04, 0.02)  # |dx|, |dy| of the next landing, sole frame axes of world
    solver: str = "osqp"
    nominal_distance_m: float = 0.01
    nominal_velocity_mps: float = 0.1
    nominal_foothold_m: float = 0.01
    even_split_ratio: float = 0.02
    velocity_tracking_ratio: float = 1.0
    terminal_weight_factor: float = 5.0
    eps_abs: float = 1e-3  # OSQP; eps_rel is always 0 (cost-floors.md section 3); see the benchmark for 1e-4
    # OSQP recomputes its Ruiz equilibration at every matrix update; 2 passes (default 10) suffice for these
    # already normalised variables and save about a tenth of each solve (benchmarks/bench_mpc_osqp.py). 1 pass is
    # 6 % cheaper on a walk's QPs but leaves a cold solve's dynamics rows 0.2 mm off (test_centroidal_mpc)
    osqp_scaling_iterations: int = 2
    max_iterations: int = 4000
    accept_inaccurate: bool = True  # OSQP "solved inaccurate" / PIQP "max iter" with a finite answer is kept

    def __post_init__(self) -> None:
        positive = ("sampling_time_s", "friction_coefficient", "nominal_distance_m", "nominal_velocity_mps",
                    "nominal_foothold_m", "eps_abs")
        for name in positive:
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ConfigurationError(f"MpcSettings.{name} must be finite and > 0, got {value!r}")
        if int(self.horizon_knots) != self.horizon_knots or self.horizon_knots < 2:
            raise ConfigurationError(f"MpcSettings.horizon_knots must be an integer >= 2, got {self.horizon_knots!r}")
        if self.max_normal_force_n is not None and not self.max_normal_force_n > 0:
            raise ConfigurationError(f"MpcSettings.max_normal_force_n must be > 0, got {self.max_normal_force_n!r}")
        if len(self.foothold_box_m) != 2 or min(self.foothold_box_m) < 0:
            raise ConfigurationError(f"MpcSettings.foothold_box_m must be two values >= 0, got {self.foothold_box_m!r}")
        if self.solver not in SOLVERS:
            raise ConfigurationError(f"MpcSettings.solver must be one of {SOLVERS}, got {self.solver!r}")
        for name in ("even_split_ratio", "velocity_tracking_ratio"):
            if not getattr(self, name) >= 0:
                raise ConfigurationError(f"MpcSettings.{name} must be >= 0, got {getattr(self, name)!r}")
        if not self.terminal_weight_factor >= 1:
            raise ConfigurationError(
                f"MpcSettings.terminal_weight_factor must be >= 1, got {self.terminal_weight_factor!r}")
        if int(self.osqp_scaling_iterations) != self.osqp_scaling_iterations or self.osqp_scaling_iterations < 0:
            raise ConfigurationError(
                f"MpcSettings.osqp_scaling_iterations must be an integer >= 0, got {self.osqp_scaling_iterations!r}")
        if self.max_iterations < 1:
            raise ConfigurationError(f"MpcSettings.max_iterations must be >= 1, got {self.max_iterations!r}")


@dataclass(frozen=True)
class MpcWeights:
    """The 7 dimensionless MPC weights of Table I (see the module docstring for what each multiplies)."""

    w_force: float = 40.0
    w_force_rate_xy: float = 40.0
    w_force_rate_z: float = 40.0
    w_linear_momentum_xy: float = 30.0
    w_linear_momentum_z: float = 100.0
    w_angular_momentum: float = 50.0
    w_contact_position: float = 100.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ConfigurationError(f"MpcWeights.{name} must be finite and > 0, got {value!r}")

    @classmethod
    def from_gains(cls, gains: Gains) -> MpcWeights:
        return cls(**{name: getattr(gains, name) for name in cls.__dataclass_fields__})

    def at_sampling_time(self, sampling_time_s: float, reference_s: float = 0.1) -> MpcWeights:
        """The weights that give the same cost, as a time integral, on knots of ``sampling_time_s`` as these give
        on knots of ``reference_s`` (Table I's, the paper's 10 Hz): with r = dt / dt_ref there are 1/r times as many
        knots, so each per-knot term is scaled by r; a force rate of change per second moves u by r times as much
        per knot (W_fdot: 1 / r); the momentum scale L_nom = m g d_nom dt shrinks with dt (W_homega: r^3); W_p is
        one term per landing (unchanged). r = 1 returns these weights unchanged."""
        r = sampling_time_s / reference_s
        if r == 1.0:
            return self
        return MpcWeights(self.w_force * r, self.w_force_rate_xy / r, self.w_force_rate_z / r,
                          self.w_linear_momentum_xy * r, self.w_linear_momentum_z * r,
                          self.w_angular_momentum * r ** 3, self.w_contact_position)


@dataclass(frozen=True)
class CentroidalState:
    """CoM [m], CoM velocity [m/s] and angular momentum about the CoM [kg m^2/s], world frame."""

    com_m: np.ndarray
    com_velocity_mps: np.ndarray
    angular_momentum: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        for name in ("com_m", "com_velocity_mps", "angular_momentum"):
            value = np.array(getattr(self, name), dtype=float).reshape(-1)
            if value.shape != (3,):
                raise MpcFailure(f"CentroidalState.{name} must have 3 entries, got {value.size}", "invalid input")
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    def as_vector(self) -> np.ndarray:
        return np.concatenate([self.com_m, self.com_velocity_mps, self.angular_momentum])


@dataclass(frozen=True)
class ContactSchedule:
    """Which foot touches where at each knot k = 0..N-1 (foot 0 = left, 1 = right).

    ``position_m`` is the nominal sole centre (z = 0), ``yaw_rad`` the sole yaw. ``adjustable`` marks the knots of a
    foot's *next* landing: one contiguous run of active knots that gets the foothold offset. A foot in stance at
    knot 0 keeps its position until it lifts off.
    """

    active: np.ndarray  # (N, 2) bool
    position_m: np.ndarray  # (N, 2, 3)
    yaw_rad: np.ndarray  # (N, 2)
    adjustable: np.ndarray  # (N, 2) bool

    def __post_init__(self) -> None:
        active = np.array(self.active, dtype=bool)
        n = active.shape[0] if active.ndim == 2 else -1
        position = np.array(self.position_m, dtype=float)
        yaw = np.array(self.yaw_rad, dtype=float)
        adjustable = np.array(self.adjustable, dtype=bool)
        if active.shape != (n, 2) or position.shape != (n, 2, 3) or yaw.shape != (n, 2) or adjustable.shape != (n, 2):
            raise MpcFailure(
                "ContactSchedule needs active (N,2), position_m (N,2,3), yaw_rad (N,2), adjustable (N,2); got "
                f"{active.shape}, {position.shape}, {yaw.shape}, {adjustable.shape}", "invalid input")
        if not (np.all(np.isfinite(position)) and np.all(np.isfinite(yaw))):
            raise MpcFailure("ContactSchedule positions and yaws must be finite", "invalid input")
        if np.any(adjustable & ~active):
            raise MpcFailure("ContactSchedule.adjustable marks a knot where the foot is not in contact",
                             "invalid input")
        for foot in range(2):
            knots = np.flatnonzero(adjustable[:, foot])
            if knots.size and (knots[-1] - knots[0] + 1 != knots.size or knots[0] == 0 and active[0, foot]):
                raise MpcFailure(
                    f"ContactSchedule.adjustable for foot {foot} must be one contiguous landing that starts after "
                    "knot 0", "invalid input")
        self._freeze(active, position, yaw, adjustable)

    def _freeze(self, active: np.ndarray, position_m: np.ndarray, yaw_rad: np.ndarray, adjustable: np.ndarray) -> None:
        for name, value in (("active", active), ("position_m", position_m), ("yaw_rad", yaw_rad),
                            ("adjustable", adjustable)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @classmethod
    def trusted(cls, active: np.ndarray, position_m: np.ndarray, yaw_rad: np.ndarray,
                adjustable: np.ndarray) -> ContactSchedule:
        """A schedule from arrays the caller built consistent (the MPC adapter, each solve): the checks
        cost more than the rest of the schedule's assembly, so they are skipped."""
        schedule = object.__new__(cls)
        schedule._freeze(active, position_m, yaw_rad, adjustable)
        return schedule

    @property
    def horizon_knots(self) -> int:
        return self.active.shape[0]

    @classmethod
    def fixed(cls, horizon_knots: int, left_m: np.ndarray, right_m: np.ndarray, left_yaw_rad: float = 0.0,
              right_yaw_rad: float = 0.0, active: tuple[bool, bool] = (True, True)) -> ContactSchedule:
        """Both feet where they are for the whole horizon (standing, or one foot held up)."""
        position = np.broadcast_to(np.stack([np.asarray(left_m, float), np.asarray(right_m, float)]),
                                   (horizon_knots, 2, 3))
        return cls(np.tile(np.asarray(active, bool), (horizon_knots, 1)), position.copy(),
                   np.tile([left_yaw_rad, right_yaw_rad], (horizon_knots, 1)), np.zeros((horizon_knots, 2), bool))


@dataclass(frozen=True)
class MpcSolution:
    """Predicted forces and centroidal trajectory; only knot 0 is applied. ``foothold_offset_m[f]`` retargets the
    next landing of foot f (zero when that foot has no adjustable landing in the horizon)."""

    forces_n: np.ndarray  # (N, 2, 4, 3)
    com_m: np.ndarray  # (N+1, 3)
    com_velocity_mps: np.ndarray  # (N+1, 3)
    angular_momentum: np.ndarray  # (N+1, 3) kg m^2/s, from the linearised dynamics
    foothold_offset_m: np.ndarray  # (2, 2)
    corner_positions_m: np.ndarray  # (N, 2, 4, 3), offsets applied
    solve_time_s: float  # whole call: assembly + solver
    solver_time_s: float
    iterations: int
    status: str
    objective: float = float("nan")

    @property
    def foot_forces_n(self) -> np.ndarray:
        """(2, 3) net force of each foot at knot 0, what the lower layers apply."""
        return self.forces_n[0].sum(axis=1)


# ------------------------------------------------------------------------------------------------------------------
# Problem assembly
# ------------------------------------------------------------------------------------------------------------------


def _skew_table(pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which component of v, and with which sign, is entry (i, j) of skew(v), for each row of ``pairs`` (P, 2):
    entry p is sign[p] * v[source[p]] (``centroidal_mpc_kernels.qp_values`` fills A's skew entries so)."""
    source = np.array([[0, 2, 1], [2, 0, 0], [1, 0, 0]])[pairs[:, 0], pairs[:, 1]]
    sign = np.array([[0.0, -1.0, 1.0], [1.0, 0.0, -1.0], [-1.0, 1.0, 0.0]])[pairs[:, 0], pairs[:, 1]]
    return source, sign


class _Pattern:
    """Fixed COO entry list -> CSC with a stored permutation, so values can be refreshed without a new pattern."""

    def __init__(self, shape: tuple[int, int], rows: np.ndarray, cols: np.ndarray) -> None:
        coo = sp.coo_matrix((np.arange(1, rows.size + 1, dtype=float), (rows, cols)), shape=shape)
        csc = coo.tocsc()
        if csc.nnz != rows.size:
            raise AssertionError("duplicate entries in a QP sparsity pattern")
        csc.sort_indices()
        self.perm = csc.data.astype(np.int64) - 1
        self.matrix = csc

    def with_values(self, coo_values: np.ndarray) -> sp.csc_matrix:
        self.matrix.data = coo_values[self.perm]
        return self.matrix

    def copy(self) -> _Pattern:
        """The same pattern with a matrix of its own (``with_values`` writes into it)."""
        twin = object.__new__(_Pattern)
        twin.perm, twin.matrix = self.perm, self.matrix.copy()
        return twin


# The constraint pattern depends on the mass and the settings only, not on the gains: built once per process
# (13 ms) for every episode of a study. The ``CentroidalQp`` attributes it sets; the layouts, oldest first:
_LAYOUT_FIELDS = ("_off_skew", "_dl_skew", "_sl_lever", "_sl_com", "_sl_delta", "_sl_friction", "_A_pattern",
                  "_A_values")
_CONSTRAINT_LAYOUTS: dict[tuple[float, MpcSettings], dict[str, object]] = {}


class CentroidalQp:
    """Builds the MPC QP values for one (mass, corners, settings, weights); holds the fixed patterns.

    Variable layout: u_k (24 per knot, k = 0..N-1), s_k (9 per knot, k = 1..N: scaled CoM, velocity, momentum
    deviations), delta (2 per foot, scaled).
    """

    def __init__(self, mass_kg: float, corner_offsets_m: np.ndarray, settings: MpcSettings, weights: MpcWeights):
        if not (np.isfinite(mass_kg) and mass_kg > 0):
            raise ConfigurationError(f"mass_kg must be finite and > 0, got {mass_kg!r}")
        corners = np.array(corner_offsets_m, dtype=float)
        if corners.shape != (N_CORNERS, 2) or not np.all(np.isfinite(corners)):
            raise ConfigurationError(f"corner_offsets_m must be (4, 2) finite xy offsets, got shape {corners.shape}")
        self.mass_kg = float(mass_kg)
        self.corners = corners
        self.settings = settings
        self.weights = weights
        s = settings
        n = self.n = int(s.horizon_knots)
        self.dt = float(s.sampling_time_s)
        self.g = np.array([0.0, 0.0, -GRAVITY_MPS2])
        self.f_nom = self.mass_kg * GRAVITY_MPS2 / 8.0
        self.d_nom = s.nominal_distance_m
        self.v_nom = s.nominal_velocity_mps
        self.L_nom = self.mass_kg * GRAVITY_MPS2 * self.d_nom * self.dt
        self.d_foot = s.nominal_foothold_m
        self.fz_max_n = s.max_normal_force_n if s.max_normal_force_n is not None else self.mass_kg * GRAVITY_MPS2 / 2
        self.mu_inner = s.friction_coefficient / np.sqrt(2.0)
        self.sym_scale = 2.0  # symmetry deviations in units of 2 f_nom = m g / 4 (see module docstring)

        self.n_u = FORCES_PER_KNOT * n
        self.n_s = STATES_PER_KNOT * n
        self.n_vars = self.n_u + self.n_s + 2 * N_FEET
        self.n_eq = STATES_PER_KNOT * n
        self.n_friction = 4 * N_FEET * N_CORNERS * n
        # only fz gets a bound row: |fx|, |fy| <= mu fz_max already follow from the pyramid, and fz = 0 on a foot
        # in the air forces fx = fy = 0 through it; a smaller KKT system makes each OSQP iteration cheaper
        self.n_fz = N_FEET * N_CORNERS * n
        self.n_bounds = self.n_fz + 2 * N_FEET
        self.n_rows = self.n_eq + self.n_friction + self.n_bounds
        try:
            key = (self.mass_kg, settings)
            layout = _CONSTRAINT_LAYOUTS.get(key)
        except TypeError:  # settings holding a list: not cached
            key, layout = None, None
        if layout is None:
            self._build_constraint_pattern()
            layout = {name: getattr(self, name) for name in _LAYOUT_FIELDS}
            if key is not None:
                if len(_CONSTRAINT_LAYOUTS) >= 8:
                    _CONSTRAINT_LAYOUTS.pop(next(iter(_CONSTRAINT_LAYOUTS)))
                _CONSTRAINT_LAYOUTS[key] = layout
        for name, value in layout.items():
            setattr(self, name, value)
        self._A_pattern = self._A_pattern.copy()  # its matrix takes each solve's values
        self._build_cost()
        self._build_shifts()
        self._corners_of: tuple[ContactSchedule, np.ndarray] | None = None  # last schedule, its nominal corners
        # what the compiled assembly and unpacking read (``centroidal_mpc_kernels``)
        self.scales = QpScales(*map(float, (self.dt, self.f_nom, self.d_nom, self.v_nom, self.L_nom, self.d_foot,
                                            self.fz_max_n / self.f_nom,
                                            -2.0 * self.weights.w_force * self.settings.even_split_ratio / self.f_nom)))
        self._foothold_box = np.asarray(self.settings.foothold_box_m, dtype=float)
        self._friction_key: bytes | None = None  # the yaws of the cached friction rows

    # --- indices ---------------------------------------------------------------------------------------------------
    def u_index(self, k, foot, corner, axis):
        return k * FORCES_PER_KNOT + foot * 12 + corner * 3 + axis

    def s_index(self, k, j):
        """State j of knot k = 1..N."""
        return self.n_u + (k - 1) * STATES_PER_KNOT + j

    def delta_index(self, foot, axis):
        return self.n_u + self.n_s + foot * 2 + axis

    # --- A ---------------------------------------------------------------------------------------------------------
    def _build_constraint_pattern(self) -> None:
        n, dt, m = self.n, self.dt, self.mass_kg
        rows, cols, const_vals = [], [], []

        def add(r, c, v):
            c = np.atleast_1d(c)
            rows.append(np.broadcast_to(r, c.shape))
            cols.append(c)
            const_vals.append(np.broadcast_to(v, c.shape) * 1.0)

        a_c = dt * dt * self.f_nom / (2 * m * self.d_nom)
        a_v = dt * self.f_nom / (m * self.v_nom)
        corner_ids = [(f, c) for f in range(2) for c in range(4)]
        for k in range(n):
            for j in range(9):
                r = 9 * k + j
                add(r, self.s_index(k + 1, j), 1.0)
                if k >= 1:
                    add(r, self.s_index(k, j), -1.0)
                if j < 3 and k >= 1:
                    add(r, self.s_index(k, 3 + j), -dt * self.v_nom / self.d_nom)
                if j < 6:
                    coeff = -a_c if j < 3 else -a_v
                    add(r, [self.u_index(k, f, c, j % 3) for f, c in corner_ids], coeff)
        n_const = sum(len(r) for r in rows)
        # L rows x forces: off-diagonal skew entries, order (k, foot, corner, j, a) with a != j
        off = [(j, a) for j in range(3) for a in range(3) if a != j]
        self._off_skew = _skew_table(np.array(off))
        for k in range(n):
            for f, c in corner_ids:
                add([9 * k + 6 + j for j, _ in off], [self.u_index(k, f, c, a) for _, a in off], np.zeros(6))
        self._sl_lever = slice(n_const, n_const + n * 8 * 6)
        # L rows x CoM deviation at knot k >= 1
        start = self._sl_lever.stop
        for k in range(1, n):
            add([9 * k + 6 + j for j, _ in off], [self.s_index(k, a) for _, a in off], np.zeros(6))
        self._sl_com = slice(start, start + (n - 1) * 6)
        # L rows x foothold: skew(F)[:, :2] nonzeros (0,1), (1,0), (2,0), (2,1)
        dl_pairs = [(0, 1), (1, 0), (2, 0), (2, 1)]
        self._dl_skew = _skew_table(np.array(dl_pairs))
        start = self._sl_com.stop
        for k in range(n):
            for f in range(2):
                add([9 * k + 6 + j for j, _ in dl_pairs], [self.delta_index(f, a) for _, a in dl_pairs],
                    np.zeros(4))
        self._sl_delta = slice(start, start + n * 2 * 4)
        # friction: 4 faces per corner, on (fx, fy, fz)
        start = self._sl_delta.stop
        r0 = self.n_eq
        for k in range(n):
            for f, c in corner_ids:
                base = r0 + 4 * (k * 8 + f * 4 + c)
                for face in range(4):
                    add([base + face] * 3, [self.u_index(k, f, c, a) for a in range(3)], np.zeros(3))
        self._sl_friction = slice(start, start + n * 8 * 4 * 3)
        # variable bounds on forces and footholds
        start = self._sl_friction.stop
        r0 = self.n_eq + self.n_friction
        add(r0 + np.arange(self.n_fz), np.arange(2, self.n_u, 3), np.ones(self.n_fz))
        add(r0 + self.n_fz + np.arange(4), self.n_u + self.n_s + np.arange(4), np.ones(4))
        rows, cols, vals = np.concatenate(rows), np.concatenate(cols), np.concatenate(const_vals)
        self._A_pattern = _Pattern((self.n_rows, self.n_vars), rows, cols)
        vals.setflags(write=False)  # shared by the episodes of a process (``_CONSTRAINT_LAYOUTS``)
        self._A_values = vals

    def _build_shifts(self) -> None:
        """Index maps for the one-knot shift of the variables and the constraint rows (see ``QpData``)."""
        n = self.n

        def knot_blocks(start: int, per_knot: int) -> np.ndarray:
            source = np.minimum(np.arange(n) + 1, n - 1)  # knot k takes knot k + 1, the last keeps its own
            return start + (source[:, None] * per_knot + np.arange(per_knot)).reshape(-1)

        deltas = self.n_u + self.n_s + np.arange(2 * N_FEET)
        self.shift_x = np.concatenate([knot_blocks(0, FORCES_PER_KNOT), knot_blocks(self.n_u, STATES_PER_KNOT), deltas])
        b0 = self.n_eq + self.n_friction
        self.shift_y = np.concatenate([
            knot_blocks(0, STATES_PER_KNOT), knot_blocks(self.n_eq, 4 * N_FEET * N_CORNERS),
            knot_blocks(b0, N_FEET * N_CORNERS), b0 + self.n_fz + np.arange(2 * N_FEET)])

    # --- P, constant part of q ---------------------------------------------------------------------------------------
    def _build_cost(self) -> None:
        """P in the scaled variables, with and without the link of u_0 to the previous force. Built dense
        (0.4 ms instead of 12 ms for a sparse matrix filled entry by entry: every episode builds its own)."""
        n, w, s = self.n, self.weights, self.settings
        nv = self.n_vars
        H = np.zeros((nv, nv))
        rate = np.array([w.w_force_rate_xy, w.w_force_rate_xy, w.w_force_rate_z])
        sym = np.eye(4) - np.full((4, 4), 0.25)  # (I - 11'/4)'(I - 11'/4)
        # the forces of one (knot, foot, axis) over the four corners: u_index(k, f, c, a), shape (n, 2, 3, 4)
        u = (np.arange(n)[:, None, None, None] * FORCES_PER_KNOT + np.arange(2)[None, :, None, None] * 12
             + np.arange(3)[None, None, :, None] + np.arange(4)[None, None, None, :] * 3)
        # (u_k - u_{k-1}) for k >= 1 and (u_{k+1} - u_k) for k <= N-2; the k = 0 link is added below
        links = (np.arange(n) > 0).astype(int) + (np.arange(n) < n - 1)
        blocks = (w.w_force * (sym / self.sym_scale**2 + s.even_split_ratio * np.eye(4))
                  + np.eye(4) * (rate[None, :, None, None] * links[:, None, None, None]))  # (n, 3, 4, 4)
        H[u[..., :, None], u[..., None, :]] = blocks[:, None]
        minus_rate = np.broadcast_to(-rate[None, None, :, None], u[:-1].shape)
        H[u[:-1], u[1:]] = minus_rate
        H[u[1:], u[:-1]] = minus_rate
        pos = np.array([w.w_linear_momentum_xy, w.w_linear_momentum_xy, w.w_linear_momentum_z])
        factor = np.where(np.arange(1, n + 1) == n, s.terminal_weight_factor, 1.0)[:, None]  # (n, 1)
        state = self.n_u + np.arange(n)[:, None] * STATES_PER_KNOT + np.arange(3)  # s_index(k, j), k = 1..n
        H[state, state] = factor * pos
        H[state + 3, state + 3] = factor * s.velocity_tracking_ratio * pos
        H[state + 6, state + 6] = w.w_angular_momentum
        deltas = self.n_u + self.n_s + np.arange(2 * N_FEET)
        H[deltas, deltas] = w.w_contact_position
        P = sp.triu(sp.csc_matrix(2.0 * H), format="csc")
        P.sort_indices()
        self._P_no_link = P.data.copy()
        # link u_0 - u_prev: adds rate[a] on the diagonal of u_0
        u0 = np.arange(FORCES_PER_KNOT)
        H[u0, u0] += np.tile(rate, 8)
        P_link = sp.triu(sp.csc_matrix(2.0 * H), format="csc")
        P_link.sort_indices()
        if P_link.nnz != P.nnz or np.any(P_link.indices != P.indices):
            raise AssertionError("link term changed the P pattern")
        self._P_link = P_link.data.copy()
        self.P = P
        self._rate_u0 = np.tile(rate, 8)

    # --- per-solve values ------------------------------------------------------------------------------------------
    def _nominal_corners(self, schedule: ContactSchedule) -> np.ndarray:
        """(N, 2, 4, 3) world corner positions without foothold offsets (read-only), kept for the last
        schedule (a schedule is immutable; a solve asks twice)."""
        if self._corners_of is not None and self._corners_of[0] is schedule:
            return self._corners_of[1]
        # the sines and cosines by numpy's own (its SIMD loops may round otherwise than libm), the rest compiled
        nominal = nominal_corners(schedule.position_m, np.cos(schedule.yaw_rad), np.sin(schedule.yaw_rad),
                                  self.corners)
        nominal.setflags(write=False)
        self._corners_of = (schedule, nominal)
        return nominal

    def corner_positions(self, schedule: ContactSchedule, offsets_m: np.ndarray | None = None) -> np.ndarray:
        """(N, 2, 4, 3) world corner positions; ``offsets_m`` (2, 2) shifts the adjustable knots."""
        if offsets_m is None:
            return self._nominal_corners(schedule).copy()
        return shifted_corners(self._nominal_corners(schedule), schedule.adjustable,
                               np.asarray(offsets_m, dtype=float))

    def _friction_values(self, yaw_rad: np.ndarray) -> np.ndarray:
        """Pyramid rows (knot, foot, corner, face, axis) for the soles' yaws; cached, yaws change only at steps."""
        key = yaw_rad.tobytes()
        if key != self._friction_key:
            n, mu = self.n, self.mu_inner
            cy, sy = np.cos(yaw_rad), np.sin(yaw_rad)
            fr = np.empty((n, 2, 4, 4, 3))
            t1 = np.stack([cy, sy], -1)[:, :, None, :]  # (N,2,1,2)
            t2 = np.stack([-sy, cy], -1)[:, :, None, :]
            fr[:, :, :, 0, :2], fr[:, :, :, 1, :2] = t1, -t1
            fr[:, :, :, 2, :2], fr[:, :, :, 3, :2] = t2, -t2
            fr[..., 2] = -mu
            self._friction_key, self._friction = key, fr.reshape(-1)
        return self._friction

    def build(self, x0: np.ndarray, c_ref: np.ndarray, v_ref: np.ndarray, L_ref: np.ndarray,
              schedule: ContactSchedule, u_prev: np.ndarray | None, c_bar: np.ndarray, f_bar: np.ndarray,
              delta_bar: np.ndarray) -> QpData:
        """Values of the QP about the linearisation point (c_bar (N,3) with c_bar[0] = c_0, f_bar (N,2,4,3) [N],
        delta_bar (2,2) [m]). u_prev: (24,) previous knot-0 forces over f_nom, or None."""
        vals = self._A_values.copy()
        lo, hi, q = np.empty(self.n_rows), np.empty(self.n_rows), np.empty(self.n_vars)
        qp_values(self._nominal_corners(schedule), schedule.active, schedule.adjustable, c_bar, f_bar, delta_bar,
                  x0, c_ref, v_ref, L_ref, self.g, *self._off_skew, *self._dl_skew, self.scales,
                  self._sl_lever.start, self._sl_com.start, self._sl_delta.start, self._foothold_box, vals, lo, hi, q)
        vals[self._sl_friction] = self._friction_values(schedule.yaw_rad)
        A = self._A_pattern.with_values(vals)
        if u_prev is not None:
            q[:FORCES_PER_KNOT] += -2.0 * self._rate_u0 * u_prev
            self.P.data = self._P_link
        else:
            self.P.data = self._P_no_link
        return QpData(self.P, q, A, lo, hi, self.n_eq, self.n_friction, self.n_vars, self.shift_x, self.shift_y)

    def unpack(self, x: np.ndarray, x0: np.ndarray, c_ref, v_ref, L_ref, active: np.ndarray | None = None):
        """Solution vector -> forces [N] (N,2,4,3), states (N+1, 9) in SI, offsets [m] (2,2); with ``active``, a
        foot in the air has exactly zero force (the solver leaves ~eps_abs f_nom). Compiled
        (``centroidal_mpc_kernels.unpacked``)."""
        if active is None:
            active = np.ones((self.n, 2), dtype=bool)
        return unpacked(np.asarray(x, dtype=float), np.asarray(x0, dtype=float), c_ref, v_ref, L_ref, active,
                        self.scales)

    def pack_guess(self, forces, states, offsets, c_ref, v_ref, L_ref) -> np.ndarray:
        """Inverse of ``unpack`` (for warm starts)."""
        x = np.empty(self.n_vars)
        x[: self.n_u] = (forces / self.f_nom).reshape(-1)
        s = np.empty((self.n, 9))
        s[:, :3] = (states[1:, :3] - c_ref[1:]) / self.d_nom
        s[:, 3:6] = (states[1:, 3:6] - v_ref[1:]) / self.v_nom
        s[:, 6:] = (states[1:, 6:] - L_ref[1:]) / self.L_nom
        x[self.n_u: self.n_u + self.n_s] = s.reshape(-1)
        x[self.n_u + self.n_s:] = (offsets / self.d_foot).reshape(-1)
        return x


# ------------------------------------------------------------------------------------------------------------------
# The controller
# ------------------------------------------------------------------------------------------------------------------


def _check_array(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape:
        raise MpcFailure(f"{name} must have shape {shape}, got {arr.shape}", "invalid input")
    if not np.all(np.isfinite(arr)):
        raise MpcFailure(f"{name} contains NaN or inf", "invalid input")
    return arr


class CentroidalMPC:
    """Receding-horizon centroidal MPC. One object per episode: it keeps the solver, the warm start and the
    linearisation point between calls (``reset`` forgets them)."""

    def __init__(self, mass_kg: float, corner_offsets_m: np.ndarray, settings: MpcSettings | None = None,
                 weights: MpcWeights | None = None) -> None:
        self.settings = settings or MpcSettings()
        self.weights = weights or MpcWeights()
        self.qp = CentroidalQp(mass_kg, corner_offsets_m, self.settings, self.weights)
        self._backend = make_backend(self.settings)
        self._previous: MpcSolution | None = None
        self._previous_adjustable: np.ndarray | None = None

    @property
    def mass_kg(self) -> float:
        return self.qp.mass_kg

    def reset(self) -> None:
        self._previous = None
        self._previous_adjustable = None
        self._backend.reset()

    def linearisation_point(self, state: CentroidalState, com_reference_m: np.ndarray,
                            schedule: ContactSchedule) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(c_bar (N,3), f_bar (N,2,4,3) [N], delta_bar (2,2) [m]): previous solution shifted one knot, CoM moved
        so it starts at the measured CoM; knots without a usable previous force get the even split."""
        n = self.qp.n
        prev = self._previous
        c_bar = np.empty((n, 3))
        c_bar[0] = state.com_m
        f_bar = np.zeros((n, 2, 4, 3))
        delta_bar = np.zeros((2, 2))
        if prev is None:
            c_bar[1:] = com_reference_m[1:n]
        else:
            c_bar[1:] = prev.com_m[2: n + 1] + (state.com_m - prev.com_m[1])
            f_bar[: n - 1] = prev.forces_n[1:]
            f_bar[n - 1] = prev.forces_n[n - 1]
            keep = self._previous_adjustable.any(axis=0) & schedule.adjustable.any(axis=0)
            delta_bar[keep] = prev.foothold_offset_m[keep]
        weight = self.qp.mass_kg * GRAVITY_MPS2
        linearisation_forces(schedule.active, f_bar, 0.05 * weight, weight)
        return c_bar, f_bar, delta_bar

    def solve(self, state: CentroidalState, com_reference_m: np.ndarray, com_velocity_reference_mps: np.ndarray,
              schedule: ContactSchedule, previous_force_n: np.ndarray | None = None,
              angular_momentum_reference: np.ndarray | None = None) -> MpcSolution:
        """One MPC step. ``previous_force_n`` (2,4,3) is the force applied since the last call; when None, the
        previous solution's knot-0 forces stand in (none on the first call). Raises MpcFailure."""
        t_start = time.perf_counter()
        n = self.qp.n
        if schedule.horizon_knots != n:
            raise MpcFailure(f"schedule has {schedule.horizon_knots} knots, the MPC {n}", "invalid input")
        c_ref = _check_array("com_reference_m", com_reference_m, (n + 1, 3))
        v_ref = _check_array("com_velocity_reference_mps", com_velocity_reference_mps, (n + 1, 3))
        L_ref = (np.zeros((n + 1, 3)) if angular_momentum_reference is None
                 else _check_array("angular_momentum_reference", angular_momentum_reference, (n + 1, 3)))
        x0 = _check_array("state", state.as_vector(), (9,))
        if previous_force_n is not None:
            u_prev = _check_array("previous_force_n", previous_force_n, (2, 4, 3)).reshape(-1) / self.qp.f_nom
        elif self._previous is not None:
            u_prev = self._previous.forces_n[0].reshape(-1) / self.qp.f_nom
        else:
            u_prev = None
        c_bar, f_bar, delta_bar = self.linearisation_point(state, c_ref, schedule)
        data = self.qp.build(x0, c_ref, v_ref, L_ref, schedule, u_prev, c_bar, f_bar, delta_bar)
        result = self._backend.solve(data)
        if not result.ok:
            raise MpcFailure("centroidal MPC QP not solved", f"{self.settings.solver}: {result.status}")
        forces, states, offsets = self.qp.unpack(result.x, x0, c_ref, v_ref, L_ref, schedule.active)
        offsets = offsets * schedule.adjustable.any(axis=0)[:, None]
        solution = MpcSolution(
            forces_n=forces, com_m=states[:, :3], com_velocity_mps=states[:, 3:6], angular_momentum=states[:, 6:],
            foothold_offset_m=offsets, corner_positions_m=self.qp.corner_positions(schedule, offsets),
            solve_time_s=time.perf_counter() - t_start, solver_time_s=result.solve_time_s,
            iterations=result.iterations, status=result.status, objective=result.objective)
        self._previous = solution
        self._previous_adjustable = schedule.adjustable
        return solution
