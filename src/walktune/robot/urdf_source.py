"""Locate and pre-process a robot's URDF so MuJoCo's importer can read it offline."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from walktune.errors import RobotModelError
from walktune.files import read_bytes, regular_file
from walktune.robot.profile import RobotProfile

# Frames that must survive even though they carry no mass.
_KEEP_FRAMES_EXTRA = ("root_link",)
MAX_URDF_BYTES = 16 << 20  # ergoCub's is 0.15 MB
MAX_MESH_BYTES = 256 << 20  # one mesh file; ergoCub's largest is 0.65 MB


def resolve_urdf_path(profile: RobotProfile, model_path: str | Path | None) -> tuple[Path, dict[str, Path]]:
    """Return the URDF file and the package:// roots its meshes resolve against."""
    kind = profile.source.get("kind")
    if model_path is None and kind == "icub-models":
        try:
            import icub_models
        except ImportError:  # pragma: no cover - a declared dependency
            raise RobotModelError("the default robot needs the PyPI package 'icub-models'") from None
        variant = profile.source.get("variant", "iCubGazeboV2_7")
        if variant not in icub_models.get_robot_names():
            raise RobotModelError(f"icub-models has no variant {variant!r}")
        urdf = Path(icub_models.get_model_file(variant))
        return urdf, {"iCub": Path(icub_models.get_models_path()).parent}
    if model_path is None:
        env = profile.source.get("env_var")
        value = os.environ.get(env) if env else None
        if not value:
            hint = f" or set {env}" if env else ""
            raise RobotModelError(
                f"robot {profile.name!r} is not shipped with walktune: give its model with --robot-model PATH{hint}"
            )
        model_path = value
    if not str(model_path).strip():
        raise RobotModelError(f"robot {profile.name!r}: the model path is empty")
    path = Path(model_path).expanduser()
    if path.is_dir():
        path = _urdf_in_folder(profile, path)
    if not path.exists():
        raise RobotModelError(f"robot model path {str(path)!r} does not exist")
    regular_file(path, "robot model", RobotModelError, MAX_URDF_BYTES)
    if path.suffix.lower() != ".urdf":
        hint = " (MJCF models are not supported: give the robot's URDF)" if path.suffix.lower() == ".xml" else ""
        raise RobotModelError(f"robot model {str(path)!r} is not a .urdf file{hint}")
    package = profile.source.get("package", "")
    roots: dict[str, Path] = {}
    if package:
        roots[package] = _package_root(package, path)
    return path, roots


def _urdf_in_folder(profile: RobotProfile, folder: Path) -> Path:
    """The URDF in one of the documented layouts, looked up by name, never by a recursive scan (a
    folder such as ``/`` would take minutes and yield any ``model.urdf``): ``folder/<urdf_name>``
    (the robot's folder), ``folder/robots/*/<urdf_name>`` (the ``ergoCub`` folder) or
    ``folder/<package>/robots/*/<urdf_name>`` (the folder that holds ``ergoCub/``); among several
    robots, the one ``urdf_glob`` names, else the first by name."""
    urdf_name = profile.source.get("urdf_name", "model.urdf")
    package = profile.source.get("package", "")
    layouts = [folder, *_robot_folders(folder / "robots")]
    if package:
        layouts += _robot_folders(folder / package / "robots")
    candidates = [d / urdf_name for d in layouts if (d / urdf_name).is_file()]
    wanted = profile.source.get("urdf_glob")
    if wanted:
        candidates = [c for c in candidates if c.match(wanted)] or candidates
    if not candidates:
        holder = f", {package}/robots/NAME/{urdf_name}" if package else ""
        raise RobotModelError(f"no {urdf_name} found under {str(folder)!r} (looked for {urdf_name}, robots/NAME/{urdf_name}"
                              f"{holder}); give the URDF file of robot {profile.name!r}")
    return candidates[0]


def _robot_folders(robots: Path) -> list[Path]:
    try:
        return sorted(p for p in robots.iterdir() if p.is_dir())[:1000] if robots.is_dir() else []
    except OSError:
        return []


def _package_root(package: str, urdf: Path) -> Path:
    """Where ``package://<package>/`` points for this URDF.

    <root>/<package>/robots/<variant>/model.urdf: the nearest folder above the URDF named <package>;
    else a folder <entry>/<package> for an entry of RRU_ADDITIONAL_PATHS (as resolve-robotics-uri
    reads it); else three levels above the URDF.
    """
    for parent in urdf.resolve().parents:
        if parent.name == package:
            return parent
    for entry in os.environ.get("RRU_ADDITIONAL_PATHS", "").split(os.pathsep):
        if entry and (Path(entry).expanduser() / package).is_dir():
            return Path(entry).expanduser() / package
    return urdf.parent.parent.parent


def _fix_inertia(inertia: ET.Element) -> None:
    """Clip non-positive eigenvalues (some published URDFs have singular link inertias)."""
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    try:
        ixx, ixy, ixz, iyy, iyz, izz = (float(inertia.get(k, 0.0)) for k in keys)
    except ValueError:
        return
    matrix = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    values, vectors = np.linalg.eigh(matrix)
    if values.min() > 1e-8:
        return
    fixed = vectors @ np.diag(np.maximum(values, 1e-5)) @ vectors.T
    for k, v in zip(keys, (fixed[0, 0], fixed[0, 1], fixed[0, 2], fixed[1, 1], fixed[1, 2], fixed[2, 2])):
        inertia.set(k, repr(float(v)))


def preprocess_urdf(profile: RobotProfile, urdf: Path, package_roots: dict[str, Path], visual: bool) -> str:
    """URDF text for MjSpec: absolute mesh paths, uncontrolled joints fixed, massless leaves dropped."""
    text = read_bytes(urdf, "URDF", RobotModelError, MAX_URDF_BYTES)
    try:
        root = ET.fromstring(text)
    except (ET.ParseError, OSError) as exc:
        raise RobotModelError(f"cannot parse URDF {str(urdf)!r}: {exc}") from None
    if root.tag != "robot":
        raise RobotModelError(f"{str(urdf)!r} is not a URDF (root element <{root.tag}>)")

    for tag in ("gazebo", "sensor", "transmission"):
        for element in root.findall(tag):
            root.remove(element)

    controlled = set(profile.controlled_joints)
    joints = {j.get("name"): j for j in root.findall("joint")}
    for name, joint in joints.items():
        ends = [joint.find(tag) for tag in ("parent", "child")]
        if any(end is None or not end.get("link") for end in ends):
            raise RobotModelError(f"URDF {str(urdf)!r}: joint {name!r} lacks a parent or child link")
    missing = sorted(controlled - set(joints))
    if missing:
        raise RobotModelError(f"URDF {str(urdf)!r} lacks controlled joints {missing}")
    for name, joint in joints.items():
        if joint.get("type") in ("revolute", "continuous", "prismatic") and name not in controlled:
            joint.set("type", "fixed")

    keep = {profile.base_link, profile.torso_frame, profile.pelvis_frame, *_KEEP_FRAMES_EXTRA}
    for foot in profile.feet:
        keep |= {foot.sole_frame, foot.ft_frame}
    # Drop massless leaf links (skin patches, gyros, DH frames) repeatedly: fewer bodies, faster steps.
    while True:
        children = {j.find("child").get("link") for j in root.findall("joint")}
        parents = {j.find("parent").get("link") for j in root.findall("joint")}
        removed = False
        for link in list(root.findall("link")):
            name = link.get("name")
            if name in keep or name in parents or name not in children:
                continue
            if link.find("inertial") is None:
                root.remove(link)
                for j in root.findall("joint"):
                    if j.find("child").get("link") == name:
                        root.remove(j)
                removed = True
        if not removed:
            break

    for inertia in root.iter("inertia"):
        _fix_inertia(inertia)
    for link in root.findall("link"):
        if not visual:
            for element in link.findall("visual"):
                link.remove(element)
    for mesh in root.iter("mesh"):
        filename = mesh.get("filename", "")
        if filename.startswith("package://"):
            package, _, rest = filename[len("package://") :].partition("/")
            base = package_roots.get(package)
            if base is None:
                raise RobotModelError(f"URDF mesh {filename!r}: unknown package {package!r}")
            filename = str(base / rest)
        elif filename.startswith("file://"):
            filename = filename[len("file://") :]
        elif not os.path.isabs(filename):
            filename = str(urdf.parent / filename)
        if not os.path.exists(filename):
            hint = ""
            if mesh.get("filename", "").startswith("package://"):
                hint = (f"; keep the URDF inside its package folder {package!r} or set RRU_ADDITIONAL_PATHS "
                        f"to the folder that holds {package + '/'!r}")
            raise RobotModelError(f"URDF mesh file {filename!r} not found{hint}")
        regular_file(filename, "URDF mesh file", RobotModelError, MAX_MESH_BYTES)  # a FIFO would block MuJoCo
        mesh.set("filename", filename)

    extension = ET.SubElement(root, "mujoco")
    ET.SubElement(
        extension,
        "compiler",
        strippath="false",
        fusestatic="false",
        discardvisual="false",
        balanceinertia="true",
        autolimits="true",
    )
    return ET.tostring(root, encoding="unicode")
