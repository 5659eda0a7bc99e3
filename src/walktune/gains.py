"""The 14 tunable gains of the walking controller, in the paper's order, with Table I bounds.

xi = [7 centroidal-MPC weights, 2 ZMP-CoM gains, 5 whole-body-QP gains]. The MPC weights are
dimensionless: each MPC cost term is normalised by a nominal force, momentum or distance (see
``walktune.control.centroidal_mpc``), so that the Table I ranges mean the same thing on any robot.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from walktune.errors import InvalidGainsError
from walktune.files import parse_json, parse_yaml, preview, read_text_file, write_file


@dataclass(frozen=True)
class GainSpec:
    """Name, group, bounds and meaning of one gain."""

    name: str
    group: str
    lower: float
    upper: float
    unit: str
    meaning: str


GAIN_SPECS: tuple[GainSpec, ...] = (
    GainSpec("w_force", "mpc", 10.0, 150.0, "-", "contact-force regularisation (symmetry) weight W_f"),
    GainSpec("w_force_rate_xy", "mpc", 10.0, 150.0, "-", "tangential force-rate weight W_fdot,xy"),
    GainSpec("w_force_rate_z", "mpc", 10.0, 150.0, "-", "normal force-rate weight W_fdot,z"),
    GainSpec("w_linear_momentum_xy", "mpc", 2.0, 50.0, "-", "horizontal CoM/linear-momentum tracking weight W_hp,xy"),
    GainSpec("w_linear_momentum_z", "mpc", 80.0, 140.0, "-", "vertical CoM/linear-momentum tracking weight W_hp,z"),
    GainSpec("w_angular_momentum", "mpc", 10.0, 150.0, "-", "angular-momentum tracking weight W_homega"),
    GainSpec("w_contact_position", "mpc", 10.0, 150.0, "-", "foothold regularisation weight W_p"),
    GainSpec("k_zmp", "zmp_com", 0.5, 1.0, "1/s", "ZMP feedback gain K_zmp (x = y)"),
    GainSpec("k_com", "zmp_com", 3.5, 5.0, "1/s", "CoM feedback gain K_com (x = y)"),
    GainSpec("k_foot_linear", "qp", 2.5, 5.0, "1/s", "feet position gain k_F"),
    GainSpec("k_foot_angular", "qp", 1.0, 10.0, "1/s", "feet orientation gain k_omegaF"),
    GainSpec("k_com_qp", "qp", 1.0, 5.0, "1/s", "CoM integral-tracking gain K^p_CoM"),
    GainSpec("k_torso_height", "qp", 1.0, 5.0, "1/s", "torso height gain k_zT"),
    GainSpec("k_torso_angular", "qp", 1.0, 10.0, "1/s", "torso orientation gain k_omegaT"),
)

# The wide box (``box="wide"``): Table I widened to hold every value a real robot runs (``walktune.deploy``'s
# deployed.yaml: ergoCubSN001, iCubGenova09), so that the gains a robot runs today can be simulated, evaluated and
# validated. One rule for every gain: from min(Table I low, smallest deployed / 10) to max(Table I high, 10 x the
# largest deployed), a decade beyond anything run on hardware on each side (an MPC weight only counts relative to
# the others, so a decade is its natural unit); the 1/s gains stop at 50 1/s, a 20 ms time constant, two ticks of
# the 100 Hz loop (k dt = 0.5: beyond k dt = 1 the discrete loop overshoots at every tick).
# tests/test_deploy.py checks these numbers against the rule and the deployed data. The paper's box stays the
# default of every command, search and stored study.
WIDE_BOUNDS: dict[str, tuple[float, float]] = {
    "w_force": (1.0, 150.0),  # dnn-mpc contact_force_symmetry_weight 10
    "w_force_rate_xy": (0.01, 150.0),  # force_rate_of_change_weight x, y: ergoCubSN001 0.1, iCubGenova09 10
    "w_force_rate_z": (1.0, 150.0),  # z: 10 on both
    "w_linear_momentum_xy": (0.1, 100.0),  # com_weight x, y: 10, 1
    "w_linear_momentum_z": (10.0, 2000.0),  # com_weight z: 100, 200
    "w_angular_momentum": (10.0, 5000.0),  # angular_momentum_weight: 500, 100
    "w_contact_position": (6.0, 2000.0),  # contact_position_weight: 60, 200
    "k_zmp": (0.08, 18.0),  # zmp_gain 0.8, 1.0; kZMP_walking 1.3, 1.8
    "k_com": (0.4, 50.0),  # com_gain 4, 5; kCoM_walking 5
    "k_foot_linear": (0.5, 50.0),  # feet kp_linear 10, 5, 7
    "k_foot_angular": (0.4, 50.0),  # feet kp_angular 4, 4, 5
    "k_com_qp": (0.2, 50.0),  # CoM kp_linear 10, 10, 2
    "k_torso_height": (0.05, 50.0),  # root kp_linear 5 (dnn-mpc), 1 and 0.5 (walking-controllers)
    "k_torso_angular": (0.5, 50.0),  # chest kp_angular 5 everywhere
}
BOXES = ("paper", "wide")
_BOX_SPECS: dict[str, tuple[GainSpec, ...]] = {
    "paper": GAIN_SPECS,
    "wide": tuple(replace(s, lower=WIDE_BOUNDS[s.name][0], upper=WIDE_BOUNDS[s.name][1]) for s in GAIN_SPECS),
}


def box_specs(box: str) -> tuple[GainSpec, ...]:
    """The gains' specs with the bounds of ``box`` (``paper``: Table I; ``wide``: ``WIDE_BOUNDS``)."""
    if box not in _BOX_SPECS:
        raise InvalidGainsError(f"unknown gain box {box!r}; choose one of {', '.join(BOXES)}")
    return _BOX_SPECS[box]


GAIN_NAMES: tuple[str, ...] = tuple(s.name for s in GAIN_SPECS)
N_GAINS = len(GAIN_SPECS)
LOWER_BOUNDS = np.array([s.lower for s in GAIN_SPECS])
UPPER_BOUNDS = np.array([s.upper for s in GAIN_SPECS])


def _check_value(spec: GainSpec, value: float) -> float:
    # A bool or a quoted number is a mistake in the file, not a gain: float() would accept both.
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidGainsError(f"gain {spec.name!r} must be a number, got {preview(value)}")
    try:
        value = float(value)
    except OverflowError:  # an integer beyond any float
        value = math.inf if value > 0 else -math.inf
    if not math.isfinite(value):
        raise InvalidGainsError(f"gain {spec.name!r} is {value}; it must be finite, in [{spec.lower}, {spec.upper}]")
    if not spec.lower <= value <= spec.upper:
        raise InvalidGainsError(
            f"gain {spec.name!r} = {value:g} is out of its bounds [{spec.lower:g}, {spec.upper:g}]"
        )
    return value


@dataclass(frozen=True)
class Gains:
    """One point xi of the search space. Construction validates every gain against Table I, or against the
    wide box with ``box="wide"`` (gains a robot runs, imported by ``walktune import``; see ``WIDE_BOUNDS``).
    ``box`` says which check was made; it is not a gain (equal values are equal gains)."""

    w_force: float
    w_force_rate_xy: float
    w_force_rate_z: float
    w_linear_momentum_xy: float
    w_linear_momentum_z: float
    w_angular_momentum: float
    w_contact_position: float
    k_zmp: float
    k_com: float
    k_foot_linear: float
    k_foot_angular: float
    k_com_qp: float
    k_torso_height: float
    k_torso_angular: float
    box: str = field(default="paper", compare=False, repr=False)

    def __post_init__(self) -> None:
        for spec in box_specs(self.box):
            object.__setattr__(self, spec.name, _check_value(spec, getattr(self, spec.name)))

    def outside_table_i(self) -> list[str]:
        """The names of the gains outside the paper's Table I box (only a wide-box Gains has any)."""
        return [s.name for s in GAIN_SPECS if not s.lower <= getattr(self, s.name) <= s.upper]

    # --- conversions -------------------------------------------------------------------------
    @classmethod
    def from_vector(cls, vector: Any, box: str = "paper") -> Gains:
        """Build from a length-14 sequence in the paper's order."""
        try:
            values = [float(v) for v in np.asarray(vector, dtype=float).ravel()]
        except (TypeError, ValueError):
            raise InvalidGainsError(f"a gain vector must be {N_GAINS} numbers, got {preview(vector)}") from None
        if len(values) != N_GAINS:
            raise InvalidGainsError(
                f"a gain vector must have {N_GAINS} entries ({', '.join(GAIN_NAMES)}), got {len(values)}"
            )
        return cls(*values, box=box)

    def to_vector(self) -> np.ndarray:
        return np.array([getattr(self, n) for n in GAIN_NAMES])

    def to_dict(self) -> dict[str, float]:
        return {name: getattr(self, name) for name in GAIN_NAMES}

    @classmethod
    def from_dict(cls, data: dict[str, Any], box: str = "paper") -> Gains:
        if not isinstance(data, dict):
            raise InvalidGainsError(f"gains must be a mapping of the {N_GAINS} gain names to numbers")
        data = data.get("gains", data) if isinstance(data.get("gains"), dict) else data
        unknown = sorted(set(map(str, data)) - set(GAIN_NAMES))
        missing = [n for n in GAIN_NAMES if n not in data]
        if unknown:
            raise InvalidGainsError(f"unknown gain name(s) {preview(unknown)}; valid names: {', '.join(GAIN_NAMES)}")
        if missing:
            raise InvalidGainsError(f"missing gain(s) {missing}")
        return cls(**{n: data[n] for n in GAIN_NAMES}, box=box)

    @classmethod
    def from_normalised(cls, unit_vector: Any) -> Gains:
        """Map a point of [0, 1]^14 onto the bounds (optimisers search the unit cube)."""
        u = np.asarray(unit_vector, dtype=float).ravel()
        if u.shape != (N_GAINS,):
            raise InvalidGainsError(f"a normalised gain vector must have {N_GAINS} entries, got {u.size}")
        return cls.from_vector(LOWER_BOUNDS + u * (UPPER_BOUNDS - LOWER_BOUNDS))

    def to_normalised(self) -> np.ndarray:
        return (self.to_vector() - LOWER_BOUNDS) / (UPPER_BOUNDS - LOWER_BOUNDS)

    # --- files -------------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write a YAML (``.yaml``/``.yml``) or JSON file, chosen by the suffix (atomically, through no link)."""
        path = Path(path)
        if path.suffix.lower() in (".yaml", ".yml"):
            import yaml

            text = yaml.safe_dump({"gains": self.to_dict()}, sort_keys=False)
        else:
            text = json.dumps({"gains": self.to_dict()}, indent=2) + "\n"
        return write_file(path, text, InvalidGainsError)  # atomic, through no link

    @classmethod
    def load(cls, path: str | Path, box: str = "paper") -> Gains:
        """Read a YAML (``.yaml``/``.yml``) or JSON gains file: ``{gains: {name: value}}`` or the
        mapping alone; every gain must be a number (not a quoted one) within the bounds of ``box``."""
        path = Path(path)
        text = read_text_file(path, "gains file", InvalidGainsError)
        origin = f"gains file {str(path)!r}"
        if path.suffix.lower() in (".yaml", ".yml"):
            data = parse_yaml(text, origin, InvalidGainsError)
        else:
            data = parse_json(text, origin, InvalidGainsError)
        return cls.from_dict(data, box)

    @classmethod
    def named(cls, name: str) -> Gains:
        """A tuned set shipped with walktune (``walktune/tuned/<name>.yaml``, see ``tuned_gains_names``)."""
        names = tuned_gains_names()
        if name not in names:
            raise InvalidGainsError(f"no shipped gains {name!r}; shipped: {', '.join(names)}")
        from importlib import resources

        text = (resources.files("walktune") / "tuned" / f"{name}.yaml").read_text(encoding="utf-8")
        return cls.from_dict(parse_yaml(text, f"shipped gains {name!r}", InvalidGainsError))

    # --- factories ---------------------------------------------------------------------------
    @classmethod
    def default(cls) -> Gains:
        """A hand-picked set that walks the default trajectory on the default robot, chosen with a
        margin: moving any one gain by a quarter of its range still walks the 20 s forward and
        curved walks (K_zmp, K_com, K^p_CoM and k_omegaT are the sensitive ones)."""
        return cls(**DEFAULT_GAINS)

    @classmethod
    def random(cls, seed: int) -> Gains:
        """Uniform in the Table I box."""
        rng = np.random.default_rng(seed)
        return cls.from_normalised(rng.uniform(0.0, 1.0, N_GAINS))

    @classmethod
    def centre(cls) -> Gains:
        return cls.from_vector(0.5 * (LOWER_BOUNDS + UPPER_BOUNDS))


MAX_SEED = 2**32 - 1  # numpy's legacy seeds (pygad, pycma) take 32 bits


def resolve_gains(text: str, box: str = "paper") -> tuple[str, Gains]:
    """(label, Gains) of the GAINS argument every command takes: ``default``, ``random:SEED``, the name of
    a shipped tuned set, or a YAML/JSON gains file (checked against ``box``: Table I, or the wide box)."""
    word = text.strip()
    if word.lower() == "default":
        return "default", Gains.default()
    if word.lower().startswith("random:"):
        seed_text = word.split(":", 1)[1].strip()
        if not (seed_text.isascii() and seed_text.isdigit()) or int(seed_text) > MAX_SEED:
            raise InvalidGainsError(f"GAINS random:SEED needs a seed in [0, {MAX_SEED}], got {text!r}")
        return f"random-{int(seed_text)}", Gains.random(int(seed_text))
    if not word:
        raise InvalidGainsError("GAINS is empty: give 'default', 'random:SEED', a shipped name or a gains file")
    if word in tuned_gains_names():
        return word, Gains.named(word)
    path = Path(text)
    return path.stem, Gains.load(path, box)


def tuned_gains_names() -> list[str]:
    """Names of the tuned gain sets shipped as package data: ``<robot>-<trajectory>``, each found by
    ``walktune tune`` (the command is in the file's header and in the README)."""
    from importlib import resources

    folder = resources.files("walktune") / "tuned"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml")) if folder.is_dir() else []


def gain_names() -> tuple[str, ...]:
    return GAIN_NAMES


DEFAULT_GAINS: dict[str, float] = {
    "w_force": 40.0,
    "w_force_rate_xy": 40.0,
    "w_force_rate_z": 40.0,
    "w_linear_momentum_xy": 30.0,
    "w_linear_momentum_z": 100.0,
    "w_angular_momentum": 50.0,
    "w_contact_position": 100.0,
    "k_zmp": 0.9,
    "k_com": 3.7,
    "k_foot_linear": 4.0,
    "k_foot_angular": 5.0,
    "k_com_qp": 2.0,
    "k_torso_height": 3.0,
    "k_torso_angular": 3.5,
}

