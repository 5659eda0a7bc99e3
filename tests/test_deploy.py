"""walktune export / import: gains to the real stacks' config files and back, the wide box, the robot's rates.

The exported files are read back by a YARP-ini reader written here, independent of walktune's own (groups,
includes, vectors in parentheses, # and // comments), and their keys and layouts are checked against fixture files
written from the real files' layout (tests/fixtures/stacks, the deployed values as facts)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from walktune.deploy import FORMATS, export_gains, import_gains
from walktune.deploy import yarp_ini
from walktune.deploy.deployed import deployed, deployed_range
from walktune.errors import ConfigurationError, InvalidGainsError
from walktune.gains import GAIN_NAMES, GAIN_SPECS, WIDE_BOUNDS, Gains

FIXTURES = Path(__file__).parent / "fixtures" / "stacks"
SOURCE = str(Path(__file__).resolve().parents[1] / "src")
FIXTURE_OF = {"blf-dnn-mpc": FIXTURES / "blf-dnn-mpc" / "ergoCubSN001",
              "blf-centroidal-mpc": FIXTURES / "blf-centroidal-mpc" / "iCubGenova09",
              "walking-controllers": FIXTURES / "walking-controllers" / "ergoCubSN001"}


# --- an independent YARP ini reader (the tests' own) ---------------------------------------------------------

def read_ini(path: Path, root: Path | None = None) -> dict:
    """{key: value, "[GROUP]": {...}}; values: floats, strings, lists; includes read as groups."""
    root = root or path.parent
    text = re.sub(r'("[^"]*")|#.*|//.*', lambda m: m.group(1) or "", path.read_text())
    tree: dict = {}
    node = tree
    lines = iter(text.splitlines())
    for line in lines:
        line = line.strip()
        if not line:
            continue
        include = re.fullmatch(r'\[include\s+(\w+)\s+"?([^"\]]+)"?\]', line)
        if include:
            tree[f"[{include.group(1)}]"] = read_ini((path.parent / include.group(2)).resolve(), root)
            node = tree
            continue
        group = re.fullmatch(r"\[(\w+)\]", line)
        if group:
            node = tree[f"[{group.group(1)}]"] = {}
            continue
        key, _, rest = line.partition(" ")
        while rest.count("(") > rest.count(")"):
            rest += " " + next(lines).strip()
        rest = rest.strip()
        if rest.startswith("("):
            node[key] = [_atom(t) for t in re.split(r"[,\s]+", rest[1:-1].strip()) if t]
        else:
            node[key] = _atom(rest)
    return tree


def _atom(token: str):
    try:
        return float(token)
    except ValueError:
        return token.strip('"')


def _lookup(tree: dict, group: str, key: str):
    node = tree[f"[{group}]"] if group else tree
    return node[key]


def _shipped() -> list[Gains]:
    return [Gains.named("icub-walk-0.3"), Gains.named("ergocub-walk-0.2"), Gains.default(), Gains.random(11)]


# --- round trip ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("fmt", sorted(FORMATS))
def test_export_then_import_gives_the_same_values_bit_for_bit(tmp_path, fmt):
    stack = FORMATS[fmt]
    imported = Gains.from_dict({n: v for n, v in zip(GAIN_NAMES, [5.0, 0.1, 10.0, 10.0, 100.0, 500.0, 60.0, 0.8, 4.0,
                                                                  10.0, 4.0, 10.0, 5.0, 5.0])}, box="wide")
    for version in (stack.default_version, stack.versions[-1]):
        for i, gains in enumerate(_shipped() + [imported]):
            out = tmp_path / f"{version}-{i}"
            export_gains(gains, fmt, out, version)
            back = import_gains([out], fmt, version, base=gains)
            assert back.gains.to_vector().tobytes() == gains.to_vector().tobytes()
            # the gains the stack has no key for come from the base, and the report says which
            exported = {n for k in stack.keys(version) for n in k.gains}
            assert set(back.from_base) == set(GAIN_NAMES) - exported
            # with another base those (and only those) change: the files really hold the others
            other = import_gains([out], fmt, version, base=Gains.centre())
            for name in GAIN_NAMES:
                expected = getattr(gains, name) if name in exported else getattr(Gains.centre(), name)
                assert getattr(other.gains, name) == expected
    if fmt == "walking-controllers":
        assert len({n for k in stack.keys(stack.default_version) for n in k.gains}) == 7


def test_cli_round_trip_and_what_it_says(tmp_path):
    env = {**os.environ, "PYTHONPATH": SOURCE}
    out = tmp_path / "wc"
    export = subprocess.run([sys.executable, "-m", "walktune", "export", "icub-walk-0.2", "--format",
                             "walking-controllers", "--out-dir", str(out)], capture_output=True, text=True, env=env)
    assert export.returncode == 0, export.stderr
    assert "not exported (walking-controllers has no key for them): w_force" in export.stderr
    back = subprocess.run([sys.executable, "-m", "walktune", "import", str(out), "--format", "walking-controllers",
                           "--base", "icub-walk-0.2", "--out", str(tmp_path / "back.yaml")],
                          capture_output=True, text=True, env=env)
    assert back.returncode == 0, back.stderr
    assert "w_contact_position from --base 'icub-walk-0.2'" in back.stderr
    assert Gains.load(tmp_path / "back.yaml", box="wide") == Gains.named("icub-walk-0.2")
    assert "from 'icub-walk-0.2', not from the stack" in (tmp_path / "back.yaml").read_text()


# --- the files, as the stacks read them ---------------------------------------------------------------------

@pytest.mark.parametrize("fmt", sorted(FORMATS))
def test_every_exported_key_reads_back_and_matches_the_real_layout(tmp_path, fmt):
    stack = FORMATS[fmt]
    gains = Gains.named("icub-walk-0.35")
    report = export_gains(gains, fmt, tmp_path, stack.default_version, label="icub-walk-0.35")
    assert sorted(p.relative_to(tmp_path).as_posix() for p in report.files) == sorted(stack.files(stack.default_version))
    for key in stack.keys(stack.default_version):
        written = _lookup(read_ini(tmp_path / key.file), key.group, key.key)
        expected = [getattr(gains, n) for n in key.gains]
        assert (written if isinstance(written, list) else [written]) == expected, key.where
        real = _lookup(read_ini(FIXTURE_OF[fmt] / key.file), key.group, key.key)  # the key exists where the stack reads it
        assert len(real if isinstance(real, list) else [real]) == len(key.gains), key.where
    header = (tmp_path / stack.files(stack.default_version)[0]).read_text().splitlines()[0]
    assert header.startswith("# walktune export of gains 'icub-walk-0.35': format " + fmt)


def test_the_fixtures_read_through_their_includes_with_both_readers():
    main = read_ini(FIXTURE_OF["blf-dnn-mpc"] / "dnn-mpc-walking.ini")
    assert main["[IK]"]["[LEFT_FOOT]"]["kp_linear"] == 10.0
    assert main["[TRAJECTORY_ADJUSTMENT]"]["[CENTROIDAL_MPC]"]["force_rate_of_change_weight"] == [0.1, 0.1, 10.0]
    tree = yarp_ini.read(FIXTURE_OF["blf-dnn-mpc"] / "dnn-mpc-walking.ini")
    entry = tree.group("TRAJECTORY_ADJUSTMENT", "CENTROIDAL_MPC").entries["force_rate_of_change_weight"]
    assert entry.value == (0.1, 0.1, 10.0)
    assert tree.group("IK", "JOINT_REGULARIZATION").entries["kp"].value == (5.0,) * 6  # two lines, a # comment
    assert tree.group("IK").entries["tasks"].value[0] == "LEFT_FOOT"
    assert tree.group("TRAJECTORY_ADJUSTMENT", "CENTROIDAL_MPC", "CONTACT_0").entries["corner_3"].value == (-0.08, 0.03, 0.0)
    # every key the tests' reader sees, walktune's reader sees with the same value
    ours = {(path, e.key): e.value for path, e in tree.walk()}
    for group in ("COM_ZMP_CONTROLLER", "WHOLE_BODY_RUNNER"):
        for key, value in main[f"[{group}]"].items():
            assert ours[((group,), key)] == (tuple(value) if isinstance(value, list) else value)


@pytest.mark.parametrize(("fmt", "robot"), [("blf-dnn-mpc", "ergoCubSN001"), ("blf-centroidal-mpc", "iCubGenova09"),
                                            ("walking-controllers", "ergoCubSN001"),
                                            ("walking-controllers", "iCubGenova09")])
def test_import_reads_the_gains_the_robots_run(fmt, robot):
    report = import_gains([FIXTURES / fmt / robot], fmt)
    facts = next(d for d in deployed() if d.robot == robot and d.stack == fmt)
    for name, value in facts.gains.items():
        assert getattr(report.gains, name) == value, name
    assert report.gains.box == "wide" and report.outside_table_i  # these robots run outside Table I
    if fmt == "walking-controllers":
        assert any("kZMP_stance" in note for note in report.notes)  # the stance value differs and is reported


def test_template_export_replaces_only_the_gain_values(tmp_path):
    fixture = FIXTURE_OF["blf-dnn-mpc"]
    gains = Gains.named("ergocub-walk-0.2")
    shutil.copytree(fixture, tmp_path, dirs_exist_ok=True)  # the robot's folder; the export rewrites three files
    export_gains(gains, "blf-dnn-mpc", tmp_path, template=fixture)
    for file in FORMATS["blf-dnn-mpc"].files("0.19.0"):
        before = (fixture / file).read_text().splitlines()
        lines = (tmp_path / file).read_text().splitlines()
        header, after = lines[:len(lines) - len(before)], lines[len(lines) - len(before):]
        assert header[0].startswith("# walktune export") and all(line.startswith("# ") for line in header)
        changed = [(a, b) for a, b in zip(before, after) if a != b]
        assert changed and all(a.split()[0] == b.split()[0] for a, b in changed)  # same keys, new values
    back = import_gains([tmp_path], "blf-dnn-mpc")
    assert back.gains == gains
    main = read_ini(tmp_path / "dnn-mpc-walking.ini", tmp_path)
    assert main["[WHOLE_BODY_RUNNER]"]["sampling_time"] == 0.002  # the rest of the file is the template's


# --- the wide box and the deployed data ---------------------------------------------------------------------

def test_the_wide_box_is_its_documented_rule_over_the_deployed_values():
    for spec in GAIN_SPECS:
        low, high, _ = deployed_range(spec.name)
        rule_low = min(spec.lower, low / 10)
        rule_high = max(spec.upper, 10 * high)
        if spec.unit == "1/s":
            rule_high = min(rule_high, 50.0)
        assert WIDE_BOUNDS[spec.name] == pytest.approx((rule_low, rule_high), rel=1e-12), spec.name


def test_wide_gains_are_refused_by_the_paper_box_and_kept_by_the_wide_one(tmp_path):
    report = import_gains([FIXTURE_OF["blf-dnn-mpc"]], "blf-dnn-mpc")
    path = tmp_path / "ergocub-deployed.yaml"
    path.write_text(json.dumps({"gains": report.gains.to_dict()}))
    with pytest.raises(InvalidGainsError, match="out of its bounds"):
        Gains.load(path)
    wide = Gains.load(path, box="wide")
    assert wide == report.gains and "box" not in wide.to_dict()
    assert set(wide.outside_table_i()) >= {"k_foot_linear", "k_com_qp", "w_force_rate_xy", "w_angular_momentum"}
    with pytest.raises(InvalidGainsError):
        Gains.from_vector(np.array([*wide.to_vector()[:-1], 51.0]), box="wide")  # beyond the wide box too
    with pytest.raises(InvalidGainsError, match="unknown gain box"):
        Gains.from_dict(Gains.default().to_dict(), box="huge")


def test_export_warns_for_values_no_robot_runs(tmp_path):
    report = export_gains(Gains.default(), "blf-dnn-mpc", tmp_path)
    assert any(w.startswith("w_angular_momentum = 50 is outside [100, 500]") for w in report.warnings)
    text = (tmp_path / "dnn-mpc" / "centroidal_mpc.ini").read_text()
    assert "# warning: w_angular_momentum = 50 is outside [100, 500]" in text
    facts = import_gains([FIXTURE_OF["blf-dnn-mpc"]], "blf-dnn-mpc").gains
    assert export_gains(facts, "blf-dnn-mpc", tmp_path / "facts").warnings == ()


# --- bad input: one line, exit 2 ----------------------------------------------------------------------------

def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "walktune", *args], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": SOURCE})


def _broken_copy(tmp_path: Path, edit) -> Path:  # noqa: ANN001
    folder = tmp_path / "cfg"
    for file in FORMATS["blf-dnn-mpc"].files("0.19.0"):
        (folder / file).parent.mkdir(parents=True, exist_ok=True)
        (folder / file).write_text((FIXTURE_OF["blf-dnn-mpc"] / file).read_text())
    edit(folder)
    return folder


def _sub(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))


@pytest.mark.parametrize(("edit", "message"), [
    (lambda d: _sub(d / "dnn-mpc/ik.ini", "kp_angular                      4.0\n", ""), "missing key 'kp_angular' in [LEFT_FOOT]"),
    (lambda d: _sub(d / "dnn-mpc/centroidal_mpc.ini", "(10.0, 10.0, 100.0)", "(10.0, 100.0)"), "com_weight must have 3 number(s), got 2"),
    (lambda d: _sub(d / "dnn-mpc/centroidal_mpc.ini", "(0.1, 0.1, 10.0)", "0.1"), "must be a vector of 3 numbers"),
    (lambda d: _sub(d / "dnn-mpc/ik.ini", "[CHEST]", "[TORSO]"), "no group [CHEST] for kp_angular (its groups: IK, LEFT_FOOT, RIGHT_FOOT, COM, TORSO"),
    (lambda d: (d / "dnn-mpc/ik.ini").write_text('{"LEFT_FOOT": {"kp_linear": 10}}\n'), "is not a key: not a YARP ini file"),
    (lambda d: (d / "dnn-mpc/ik.ini").write_bytes(b"\x89PNG\r\n\x1a\n\0\0"), "not a YARP ini file (binary data)"),
    (lambda d: _sub(d / "dnn-mpc-walking.ini", "zmp_gain                        (0.8, 0.8)", "zmp_gain (0.8, 0.9)"), "walktune has one gain for both"),
    (lambda d: _sub(d / "dnn-mpc/ik.ini", "kp_linear                       5.0", "kp_linear 5.0\nkp_linear 6.0"), "appears twice"),
    (lambda d: _sub(d / "dnn-mpc/ik.ini", "                                 5.0, 5.0, 5.0)", ""), "unclosed parenthesis"),
    (lambda d: (d / "dnn-mpc/centroidal_mpc.ini").unlink(), "has no dnn-mpc/centroidal_mpc.ini (the blf-dnn-mpc layout)"),
])
def test_bad_config_files_are_one_line_and_exit_2(tmp_path, edit, message):
    folder = _broken_copy(tmp_path, edit)
    result = _cli("import", str(folder), "--format", "blf-dnn-mpc", "--out", str(tmp_path / "g.yaml"))
    assert result.returncode == 2 and result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("walktune: error: ") and message in lines[0], result.stderr
    assert not (tmp_path / "g.yaml").exists()


@pytest.mark.parametrize("args", [
    ("export", "default", "--format", "blf-dnn-mpc", "--blf-version", "0.13", "--out-dir", "{tmp}/x"),
    ("export", "default", "--format", "blf-centroidal-mpc", "--blf-version", "banana", "--out-dir", "{tmp}/x"),
    ("export", "default", "--format", "ros2-control", "--out-dir", "{tmp}/x"),
    ("import", "{fixture}", "--format", "blf-centroidal-mpc", "--blf-version", "0.9.0", "--out", "{tmp}/g.yaml"),
    ("import", "{fixture}", "--format", "walking-controllers", "--out", "{tmp}/g.yaml"),
    ("export", "{tmp}/wide.yaml", "--format", "blf-dnn-mpc", "--out-dir", "{tmp}/x"),
    ("evaluate", "{tmp}/wide.yaml", "--duration", "2"),
    ("evaluate", "default", "--rates", "fast"),
])
def test_bad_options_are_one_line_and_exit_2(tmp_path, args):
    (tmp_path / "wide.yaml").write_text("box: wide\ngains:\n" + "".join(
        f"  {n}: {v}\n" for n, v in import_gains([FIXTURE_OF["blf-dnn-mpc"]], "blf-dnn-mpc").gains.to_dict().items()))
    result = _cli(*(a.format(tmp=tmp_path, fixture=FIXTURE_OF["blf-centroidal-mpc"]) for a in args))
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1 and lines[0].startswith("walktune: error: "), result.stderr
    assert not (tmp_path / "x").exists() and not (tmp_path / "g.yaml").exists()


def test_unknown_version_names_the_known_ones():
    with pytest.raises(ConfigurationError, match=r"known: 6cfe29f, 0\.14\.0"):
        FORMATS["blf-centroidal-mpc"].version("0.13.0")
    assert FORMATS["blf-dnn-mpc"].version("v0.19") == "0.19.0"


def test_writes_never_follow_symbolic_links(tmp_path):
    victim = tmp_path / "victim.ini"
    victim.write_text("precious\n")
    out = tmp_path / "out"
    (out / "dnn-mpc").mkdir(parents=True)
    (out / "dnn-mpc-walking.ini").symlink_to(victim)
    with pytest.raises(ConfigurationError, match="symbolic link"):
        export_gains(Gains.default(), "blf-dnn-mpc", out)
    assert victim.read_text() == "precious\n"
    (out / "dnn-mpc-walking.ini").unlink()
    (out / "dnn-mpc").rmdir()
    (out / "dnn-mpc").symlink_to(tmp_path)
    with pytest.raises(ConfigurationError, match="symbolic link"):
        export_gains(Gains.default(), "blf-dnn-mpc", out)
    assert not (tmp_path / "ik.ini").exists()
    result = _cli("import", str(FIXTURE_OF["blf-dnn-mpc"]), "--format", "blf-dnn-mpc", "--out", str(out / "dnn-mpc-walking.ini"))
    assert result.returncode == 0  # a plain file there now; and no temporary file is left behind
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []


def test_an_include_may_not_leave_its_folder(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "secret.ini").write_text("key 1\n")
    (tmp_path / "a" / "main.ini").write_text('[include X "../secret.ini"]\n')
    with pytest.raises(ConfigurationError, match="leaves the folder"):
        yarp_ini.read(tmp_path / "a" / "main.ini")


# --- rates --------------------------------------------------------------------------------------------------

def test_the_profiles_rates_are_the_stacks():
    from walktune.robot.profile import load_builtin_profile

    ergocub = load_builtin_profile("ergocub")
    main = read_ini(FIXTURE_OF["blf-dnn-mpc"] / "dnn-mpc-walking.ini")
    assert ergocub.robot_control_period_s == main["[WHOLE_BODY_RUNNER]"]["sampling_time"] == 0.002
    assert ergocub.robot_mpc_period_s == main["[CENTOIDAL_MPC_RUNNER]"]["sampling_time"] == 0.05
    icub = load_builtin_profile("icub")
    assert (icub.robot_control_period_s, icub.robot_mpc_period_s) == (0.002, 0.1)


def test_default_rates_are_the_old_settings_and_robot_rates_keep_the_costs_meaning():
    import walktune as wt
    from walktune.control.centroidal_mpc import MpcSettings, MpcWeights
    from walktune.control.mpc_adapter import mpc_settings_for_period
    from walktune.control.walking_controller import ControllerSettings

    robot = wt.load_robot("icub")
    default = ControllerSettings.for_robot(robot)
    assert default == ControllerSettings.for_robot(robot, "default")
    assert (default.control_period_s, default.mpc_period_s) == (0.01, 0.1)
    fast = ControllerSettings.for_robot(robot, "robot")
    assert (fast.control_period_s, fast.mpc_period_s) == (0.002, 0.1)
    assert mpc_settings_for_period(0.1) == MpcSettings()
    assert mpc_settings_for_period(0.05).horizon_knots == 24  # the same 1.2 s horizon
    weights = MpcWeights.from_gains(Gains.default())
    assert weights.at_sampling_time(0.1) is weights
    half = weights.at_sampling_time(0.05)
    assert half.w_force_rate_z == 2 * weights.w_force_rate_z and half.w_linear_momentum_z == weights.w_linear_momentum_z / 2
    with pytest.raises(ConfigurationError, match="unknown rates"):
        ControllerSettings.for_robot(robot, "fast")
    # a short walk at the robot's rates: 500 Hz control ticks, the robot stands and steps
    result = wt.simulate(robot, Gains.default(), "forward", duration_s=2.5, rates="robot")
    assert result.success and result.walked_time_s == 2.5


@pytest.mark.slow
@pytest.mark.parametrize(("robot_name", "fmt", "trajectory"), [
    ("icub", "blf-centroidal-mpc", "forward"), ("icub", "blf-centroidal-mpc", "walk-0.2"),
    ("ergocub", "blf-dnn-mpc", "forward"), ("ergocub", "blf-dnn-mpc", "walk-0.2")])
def test_the_robots_deployed_gains_walk_in_simulation(robot_name, fmt, trajectory):
    """ergoCubSN001's dnn-mpc gains on ergoCub and iCubGenova09's centroidal-mpc gains on iCub walk 20 s
    (measured: docs/deploy.md); ergoCub needs the model of tests/test_ergocub.py."""
    import walktune as wt

    model = None
    if robot_name == "ergocub":
        from test_ergocub import URDF

        if not URDF.is_file():
            pytest.skip(f"no ergoCub model at {URDF}")
        model = str(URDF)
    gains = import_gains([FIXTURE_OF[fmt]], fmt).gains
    result = wt.simulate(wt.load_robot(robot_name, model), gains, trajectory)
    assert result.success, result.failure_detail
