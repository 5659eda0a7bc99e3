"""Build a MuJoCo model of a humanoid from its profile: free base, floor, foot boxes, FT sensors,
position servos with torque limits. Nothing is downloaded and no converted model is written."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from walktune.errors import RobotModelError
from walktune.robot.model import Robot
from walktune.robot.profile import RobotProfile
from walktune.robot.stance import solve_stance
from walktune.robot.urdf_source import preprocess_urdf, resolve_urdf_path

GRAVITY_MPS2 = 9.81
# Collision classes: the floor collides with the feet (1) and with every other body (2);
# robot bodies never collide with each other (self-collision is not modelled).
_FEET_CLASS, _BODY_CLASS = 1, 2


def _movable_ancestor(spec_body: mujoco.MjsBody) -> mujoco.MjsBody:
    body = spec_body
    while body is not None and not body.joints:
        body = body.parent
    return body if body is not None else spec_body


CONTACT_DAMPING_RATIO = 1.5


def build_spec(profile: RobotProfile, model_path: str | Path | None = None, visual: bool = False) -> mujoco.MjSpec:
    urdf, roots = resolve_urdf_path(profile, model_path)
    text = preprocess_urdf(profile, urdf, roots, visual)
    try:
        spec = mujoco.MjSpec.from_string(text)
    except Exception as exc:  # noqa: BLE001 - MuJoCo raises plain ValueError with its message
        raise RobotModelError(f"MuJoCo cannot read {str(urdf)!r}: {exc}") from None

    spec.option.timestep = profile.timestep_s
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    # Elliptic friction cones: with MuJoCo's pyramidal cones each pyramid edge's regularisation grows
    # with 1 + mu^2, so a higher floor friction also *softens* the normal contact (at mu = 2 the soles
    # sank 3.4 mm instead of 0.5 mm and the robot rolled over a foot edge in its first weight shift).
    cones = {"elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC, "pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL}
    if profile.friction_cone not in cones:
        raise RobotModelError(f"simulation.friction_cone must be one of {sorted(cones)}, got {profile.friction_cone!r}")
    spec.option.cone = cones[profile.friction_cone]
    if not 2 * profile.timestep_s <= profile.contact_time_constant_s <= 0.1:
        raise RobotModelError("simulation.contact_time_constant_s must be in [2 x timestep, 0.1] s, got "
                              f"{profile.contact_time_constant_s}")
    spec.option.gravity = [0.0, 0.0, -GRAVITY_MPS2]
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 720

    base = spec.body(profile.base_link)
    if base is None:
        raise RobotModelError(f"model has no base link {profile.base_link!r}")
    base.add_freejoint(name="floating_base")

    # Contact stiffness (solref time constant, critically damped) of floor and soles: MuJoCo's default
    # 0.02 s makes the contact a soft spring under which the stiff-legged robot rocks on its soles (a
    # lateral mode that fell every gait faster than the paper's). 7 ms (3.5 physics steps), damping ratio
    # 1.5, is a hard floor under hard soles, 0.1 mm sinkage standing; 5 ms critically damped chattered under
    # the stiff leg servos (the standing foot force swung 120-440 N at 2 ms steps).
    # Feet: URDF foot collisions off, one box per sole.
    foot_bodies = []
    for foot in profile.feet:
        sole = spec.body(foot.sole_frame)
        if sole is None:
            raise RobotModelError(f"model has no sole frame {foot.sole_frame!r}")
        foot_bodies.append(sole)
    # The feet touch the floor only through their boxes: every body rigidly attached to a foot (the
    # sole's chain up to its last joint, and that body's whole subtree: ergoCub's front and rear plates)
    no_collide = set()
    for sole in foot_bodies:
        top = _movable_ancestor(sole)
        no_collide.add(top.name)
        no_collide.update(b.name for b in top.find_all(mujoco.mjtObj.mjOBJ_BODY))
    for geom in spec.geoms:
        is_collision = geom.contype != 0 or geom.conaffinity != 0
        if not is_collision or geom.parent.name in no_collide:
            geom.contype, geom.conaffinity = 0, 0
        else:
            geom.contype, geom.conaffinity = _BODY_CLASS, 0
        geom.group = 1 if is_collision else 2
    spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
        friction=[profile.floor_friction, 0.005, 1e-4], contype=_FEET_CLASS | _BODY_CLASS,
        conaffinity=_FEET_CLASS | _BODY_CLASS, condim=3, rgba=[0.75, 0.78, 0.8, 1],
        solref=[profile.contact_time_constant_s, CONTACT_DAMPING_RATIO],
    )
    spec.worldbody.add_light(pos=[0, 0, 3], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    for side, foot, sole in zip(("left", "right"), profile.feet, foot_bodies):
        half = [0.5 * s for s in foot.box_size_m]
        sole.add_geom(
            name=f"{side}_foot_box", type=mujoco.mjtGeom.mjGEOM_BOX, size=half, pos=list(foot.box_center_m),
            density=0.0, contype=_FEET_CLASS, conaffinity=_FEET_CLASS, condim=3,
            friction=[profile.floor_friction, 0.005, 1e-4], rgba=[0.2, 0.3, 0.8, 1], group=0,
            solref=[profile.contact_time_constant_s, CONTACT_DAMPING_RATIO],
        )
        sole.add_site(name=f"{side}_contact_center", pos=list(foot.contact_center_m), size=[0.005, 0.005, 0.005])
        ft_body = spec.body(foot.ft_frame)
        if ft_body is None:
            raise RobotModelError(f"model has no FT frame {foot.ft_frame!r}")
        ft_body.add_site(name=f"{side}_ft", size=[0.005, 0.005, 0.005])
        spec.add_sensor(name=f"{side}_ft_force", type=mujoco.mjtSensor.mjSENS_FORCE,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"{side}_ft")
        spec.add_sensor(name=f"{side}_ft_torque", type=mujoco.mjtSensor.mjSENS_TORQUE,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"{side}_ft")

    joint_specs = {j.name: j for j in spec.joints}
    for group in profile.actuator_groups:
        for name in group.joints:
            if name not in profile.controlled_joints:
                continue
            joint = joint_specs.get(name)
            if joint is None:
                raise RobotModelError(f"model has no joint {name!r}")
            effort = group.effort_limit_nm
            if effort is None:
                effort = float(joint.actfrcrange[1]) if joint.actfrclimited else 0.0
            if not effort or effort <= 0 or effort > 1e4:
                raise RobotModelError(f"joint {name!r} has no realistic effort limit; set one in the profile")
            joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
            if not 0.0 <= group.armature_kg_m2 <= 10.0:
                raise RobotModelError(f"joint {name!r}: armature_kg_m2 must be in [0, 10], got {group.armature_kg_m2}")
            joint.armature = group.armature_kg_m2
            actuator = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            actuator.set_to_position(kp=group.kp, kv=group.kv)
            actuator.ctrlrange = list(joint.range)
            actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            actuator.forcerange = [-effort, effort]
            actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    # Keep actuators in controlled-joint order.
    order = {n: i for i, n in enumerate(profile.controlled_joints)}
    actuators = sorted(spec.actuators, key=lambda a: order[a.name])
    if [a.name for a in actuators] != [a.name for a in spec.actuators]:
        raise RobotModelError("actuator groups must list joints in controlled_joints order")
    return spec


def _velocity_limits(spec_text_joint_limits: dict[str, float], profile: RobotProfile, names: tuple[str, ...]) -> np.ndarray:
    limits = []
    for name in names:
        value = spec_text_joint_limits.get(name, 0.0)
        limits.append(value if 0 < value < 100 else profile.default_velocity_limit_radps)
    return np.array(limits)


def _urdf_velocity_limits(profile: RobotProfile, model_path: str | Path | None) -> dict[str, float]:
    import xml.etree.ElementTree as ET

    urdf, _ = resolve_urdf_path(profile, model_path)
    out = {}
    for joint in ET.parse(urdf).getroot().findall("joint"):
        limit = joint.find("limit")
        if limit is not None and limit.get("velocity"):
            out[joint.get("name")] = float(limit.get("velocity"))
    return out


def build_robot(profile: RobotProfile, model_path: str | Path | None = None, visual: bool = False) -> Robot:
    """Compile the profile into a Robot with its stance solved (0.1-1 s)."""
    spec = build_spec(profile, model_path, visual)
    try:
        model = spec.compile()
    except Exception as exc:  # noqa: BLE001
        raise RobotModelError(f"MuJoCo could not compile robot {profile.name!r}: {exc}") from None

    def jid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)

    names = profile.controlled_joints
    joint_ids = np.array([jid(n) for n in names])
    qpos_idx = model.jnt_qposadr[joint_ids].copy()
    dof_idx = model.jnt_dofadr[joint_ids].copy()
    act_idx = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in names])
    lower = model.jnt_range[joint_ids, 0].copy()
    upper = model.jnt_range[joint_ids, 1].copy()
    effort = model.actuator_forcerange[act_idx, 1].copy()
    vel = _velocity_limits(_urdf_velocity_limits(profile, model_path), profile, names)

    def site(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)

    def body(name: str) -> int:
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        if i < 0:
            raise RobotModelError(f"model has no body {name!r}")
        return i

    def sensor_adr(name: str) -> int:
        return int(model.sensor_adr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)])

    sides = ("left", "right")
    lx, ly = profile.left_foot.box_size_m[0] / 2, profile.left_foot.box_size_m[1] / 2
    stance_qpos = solve_stance(model, profile, qpos_idx, dof_idx, [site(f"{s}_contact_center") for s in sides])
    for array in (qpos_idx, dof_idx, act_idx, lower, upper, effort, vel, stance_qpos):
        array.setflags(write=False)
    robot = Robot(
        profile=profile,
        model=model,
        joint_names=names,
        qpos_indices=qpos_idx,
        dof_indices=dof_idx,
        actuator_indices=act_idx,
        joint_lower_rad=lower,
        joint_upper_rad=upper,
        velocity_limit_radps=vel,
        effort_limit_nm=effort,
        foot_site_ids=np.array([site(f"{s}_contact_center") for s in sides]),
        foot_body_ids=np.array([body(f.sole_frame) for f in profile.feet]),
        foot_geom_ids=np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{s}_foot_box") for s in sides]),
        ft_force_adr=np.array([sensor_adr(f"{s}_ft_force") for s in sides]),
        ft_torque_adr=np.array([sensor_adr(f"{s}_ft_torque") for s in sides]),
        ft_site_ids=np.array([site(f"{s}_ft") for s in sides]),
        torso_body_id=body(profile.torso_frame),
        pelvis_body_id=body(profile.pelvis_frame),
        floor_geom_id=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor"),
        foot_half_extent_m=(lx, ly),
        stance_qpos=stance_qpos,
        mass_kg=float(model.body_subtreemass[0]),
    )
    return robot
