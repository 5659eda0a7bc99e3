"""A humanoid described as data: which model to build, which joints to control, feet, gains, stance.

Another humanoid is a new YAML profile, not new code (see ``profiles/icub.yaml``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any


from walktune.errors import RobotModelError
from walktune.files import parse_yaml, preview, read_text_file


@dataclass(frozen=True)
class FootSpec:
    sole_frame: str
    ft_frame: str
    box_center_m: tuple[float, float, float]
    box_size_m: tuple[float, float, float]

    @property
    def contact_center_m(self) -> tuple[float, float, float]:
        """Bottom centre of the contact box in the sole frame: the foot point the planner places."""
        cx, cy, cz = self.box_center_m
        return (cx, cy, cz - 0.5 * self.box_size_m[2])


@dataclass(frozen=True)
class ActuatorGroup:
    joints: tuple[str, ...]
    kp: float
    kv: float
    effort_limit_nm: float | None  # None: take the URDF's effort limit
    # Reflected rotor inertia of the joint's motor and gearbox (kg m^2): a motor behind a 100:1 harmonic
    # drive adds (rotor inertia) x 100^2 to the joint, a real inertia that URDFs leave out.
    armature_kg_m2: float = 0.0


@dataclass(frozen=True)
class RobotProfile:
    name: str
    description: str
    source: dict[str, Any]
    base_link: str
    base_yaw_rad: float
    controlled_joints: tuple[str, ...]
    left_foot: FootSpec
    right_foot: FootSpec
    torso_frame: str
    pelvis_frame: str
    actuator_groups: tuple[ActuatorGroup, ...]
    default_velocity_limit_radps: float
    nominal_posture_rad: dict[str, float]
    stance_base_height_m: float
    stance_feet_lateral_distance_m: float
    leg_seed_rad: dict[str, float]
    timestep_s: float = 0.002
    floor_friction: float = 1.0
    # Contact stiffness of the foot boxes and floor: MuJoCo's solref time constant (its default 0.02 s
    # lets a 33 kg robot rock on its soles as on a mattress; see the builder).
    contact_time_constant_s: float = 0.007
    friction_cone: str = "elliptic"
    # Whether the walking controller's default settings step to recover from pushes (``controller.push_stepping``;
    # explicit ``ControllerSettings`` always win): off where it was measured to arm on undisturbed gaits.
    push_stepping: bool = True
    # The trailing foot's heel-up pitch before its swing (``controller.toe_off_rad``, ``ControllerSettings.toe_off_rad``;
    # 0: flat feet): behind a long stride the ankle otherwise bends past its joint limit.
    toe_off_rad: float = 0.0
    # The heading loop (``controller.heading_loop``, ``ControllerSettings.heading_loop``, ``control.heading_loop``):
    # each swing takes back half of the walk's heading error (the feet's turns on the floor). Off unless the profile switches it
    # on: iCub's does; ergoCub's walks have not been measured with it.
    heading_loop: bool = False
    # The real robot's control rates, from its stack's config files (``controller.robot_rates``): the whole-body
    # loop's period and the MPC's, in s. ``ControllerSettings.for_robot(robot, rates="robot")`` walks at them;
    # the default walks keep walktune's 10 ms / 100 ms (the paper's).
    robot_control_period_s: float = 0.01
    robot_mpc_period_s: float = 0.1
    robot_rates_source: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def feet(self) -> tuple[FootSpec, FootSpec]:
        return (self.left_foot, self.right_foot)

    @classmethod
    def from_dict(cls, data: dict[str, Any], origin: str = "<dict>") -> RobotProfile:
        _check_shape(data, origin)
        try:
            feet = data["feet"]
            stance = data["stance"]
            sim = data.get("simulation", {})
            controller = data.get("controller", {})
            push_stepping = controller.get("push_stepping", True)
            if not isinstance(push_stepping, bool):
                raise ValueError(f"controller.push_stepping must be true or false, got {preview(push_stepping)}")
            heading_loop = controller.get("heading_loop", False)
            if not isinstance(heading_loop, bool):
                raise ValueError(f"controller.heading_loop must be true or false, got {preview(heading_loop)}")
            rates = controller.get("robot_rates", {})
            if not isinstance(rates, dict):
                raise ValueError(f"controller.robot_rates must be a mapping, got {preview(rates)}")
            groups = tuple(
                ActuatorGroup(
                    joints=tuple(g["joints"]),
                    kp=_number(g["kp"]),
                    kv=_number(g["kv"]),
                    effort_limit_nm=None if g["effort_limit_nm"] == "urdf" else _number(g["effort_limit_nm"]),
                    armature_kg_m2=_number(g.get("armature_kg_m2", 0.0)),
                )
                for g in data["actuator_groups"]
            )

            def foot(d: dict[str, Any]) -> FootSpec:
                return FootSpec(d["sole_frame"], d["ft_frame"], _vector3(d["box_center_m"]), _vector3(d["box_size_m"]))

            profile = cls(
                name=str(data["name"]),
                description=str(data.get("description", "")),
                source=dict(data["source"]),
                base_link=str(data["base_link"]),
                base_yaw_rad=_number(data.get("base_yaw_rad", 0.0)),
                controlled_joints=tuple(data["controlled_joints"]),
                left_foot=foot(feet["left"]),
                right_foot=foot(feet["right"]),
                torso_frame=str(data["torso_frame"]),
                pelvis_frame=str(data.get("pelvis_frame", data["base_link"])),
                actuator_groups=groups,
                default_velocity_limit_radps=_number(data.get("default_velocity_limit_radps", 3.0)),
                nominal_posture_rad={k: _number(v) for k, v in data.get("nominal_posture_rad", {}).items()},
                stance_base_height_m=_number(stance["base_height_m"]),
                stance_feet_lateral_distance_m=_number(stance["feet_lateral_distance_m"]),
                leg_seed_rad={k: _number(v) for k, v in stance.get("leg_seed_rad", {}).items()},
                timestep_s=_number(sim.get("timestep_s", 0.002)),
                floor_friction=_number(sim.get("floor_friction", 1.0)),
                contact_time_constant_s=_number(sim.get("contact_time_constant_s", 0.007)),
                friction_cone=str(sim.get("friction_cone", "elliptic")),
                push_stepping=push_stepping,
                toe_off_rad=_number(controller.get("toe_off_rad", 0.0)),
                heading_loop=heading_loop,
                robot_control_period_s=_number(rates.get("whole_body_period_s", 0.01)),
                robot_mpc_period_s=_number(rates.get("mpc_period_s", 0.1)),
                robot_rates_source=str(rates.get("source", "")),
                extra=dict(data.get("extra", {})),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise RobotModelError(f"robot profile {origin} is incomplete or malformed: {preview(exc)}") from None
        _check_ranges(profile, origin)
        grouped = [j for g in groups for j in g.joints]
        missing = sorted(set(profile.controlled_joints) - set(grouped))
        if missing:
            raise RobotModelError(f"robot profile {origin}: joints {missing} have no actuator group")
        return profile

    @classmethod
    def load(cls, path: str | Path) -> RobotProfile:
        path = Path(path)
        text = read_text_file(path, "robot profile", RobotModelError)
        return cls.from_dict(parse_yaml(text, f"robot profile {str(path)!r}", RobotModelError), origin=str(path))


def _number(value: Any) -> float:
    """A finite number from the YAML (a bool or a quoted number is a mistake, not a value)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"expected a finite number, got {preview(value)}")
    return float(value)


def _vector3(value: Any) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ValueError(f"expected 3 numbers [x, y, z], got {preview(value)}")
    x, y, z = (_number(v) for v in value)
    return (x, y, z)


def _check_ranges(profile: RobotProfile, origin: str) -> None:
    """Values a physical robot cannot have: the builder would accept them and simulate nonsense."""
    positive = {
        "stance.base_height_m": profile.stance_base_height_m,
        "simulation.floor_friction": profile.floor_friction,
        "simulation.contact_time_constant_s": profile.contact_time_constant_s,
        "default_velocity_limit_radps": profile.default_velocity_limit_radps,
        **{f"feet box_size_m[{i}]": v for i, v in enumerate(profile.left_foot.box_size_m + profile.right_foot.box_size_m)},
        **{f"actuator_groups kp/kv ({', '.join(g.joints[:2])}...)": min(g.kp, g.kv) for g in profile.actuator_groups},
    }
    for name, value in positive.items():
        if not value > 0:
            raise RobotModelError(f"robot profile {origin}: {name} must be > 0, got {value}")
    if not 0 <= profile.toe_off_rad <= 0.5:
        raise RobotModelError(f"robot profile {origin}: controller.toe_off_rad must be in [0, 0.5] rad, "
                              f"got {profile.toe_off_rad}")
    control, mpc = profile.robot_control_period_s, profile.robot_mpc_period_s
    ticks = mpc / control if control > 0 else 0.0
    if not (0 < control <= 0.1 and control <= mpc <= 1.0 and abs(ticks - round(ticks)) < 1e-9):
        raise RobotModelError(f"robot profile {origin}: controller.robot_rates needs 0 < whole_body_period_s <= 0.1 s "
                              f"and an mpc_period_s of a whole number of those up to 1 s, got {control} and {mpc}")
    if not 0 < profile.timestep_s <= 0.01:
        raise RobotModelError(f"robot profile {origin}: simulation.timestep_s must be in (0, 0.01] s, got {profile.timestep_s}")


_TEXT_KEYS = ("name", "base_link", "torso_frame")
_MAPPING_KEYS = ("source", "feet", "stance", "simulation", "controller")


def _check_shape(data: Any, origin: str) -> None:
    """The keys whose wrong type would otherwise pass str()/tuple() and fail deep in the builder."""
    def bad(rule: str) -> RobotModelError:
        return RobotModelError(f"robot profile {origin}: {rule}")

    if not isinstance(data, dict):
        raise bad("expected a mapping of profile keys")
    for key in _TEXT_KEYS:
        if key in data and not (isinstance(data[key], str) and data[key].strip() and data[key].isprintable()):
            raise bad(f"{key} must be a non-empty printable name, got {preview(data[key])}")
    for key in _MAPPING_KEYS:
        if key in data and not isinstance(data[key], dict):
            raise bad(f"{key} must be a mapping, got {preview(data[key])}")
    joints = data.get("controlled_joints")
    if joints is not None and not (isinstance(joints, list) and joints and all(isinstance(j, str) for j in joints)):
        raise bad(f"controlled_joints must be a non-empty list of joint names, got {preview(joints)}")
    groups = data.get("actuator_groups")
    if groups is not None and not (isinstance(groups, list) and groups and all(
            isinstance(g, dict) and isinstance(g.get("joints"), list) and all(isinstance(j, str) for j in g["joints"])
            for g in groups)):
        raise bad("actuator_groups must be a non-empty list of {joints: [names], kp, kv, effort_limit_nm}")
    feet = data.get("feet")
    if isinstance(feet, dict) and not all(isinstance(feet.get(side), dict) for side in ("left", "right")):
        raise bad("feet must have a left and a right mapping")


def builtin_profile_names() -> list[str]:
    folder = resources.files("walktune.robot") / "profiles"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def load_builtin_profile(name: str) -> RobotProfile:
    names = builtin_profile_names()
    if name not in names:
        raise RobotModelError(f"unknown robot {name!r}; available: {', '.join(names)} (or a profile YAML path)")
    text = (resources.files("walktune.robot") / "profiles" / f"{name}.yaml").read_text()
    return RobotProfile.from_dict(parse_yaml(text, f"robot profile {name!r}", RobotModelError), origin=f"builtin:{name}")
