import json
import subprocess
import sys

import pytest


def _run(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "walktune", *args], capture_output=True, text=True,
                          timeout=timeout)


def test_evaluate_json():
    proc = _run("evaluate", "default", "--duration", "2", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    for key in ("success", "walked_time_s", "distance_m", "mean_torque_norm_Nm", "g1", "g2", "failure", "wall_time_s"):
        assert key in out
    assert out["success"] is True and out["walked_time_s"] == 2.0 and out["failure"] == "none"


@pytest.mark.parametrize(
    "args, message",
    [
        (["evaluate", "/no/such/file.yaml"], "cannot read gains file"),
        (["evaluate", "--duration", "0"], "duration must be a positive number of seconds, got 0.0"),
        (["evaluate", "--duration", "601"], "duration must be at most 600 s, got 601"),
        (["evaluate", "--duration", "0.001"], "duration 0.001 s ends before the first step of 'forward' (2 s)"),
        (["evaluate", "--robot", "asimo"], "unknown robot 'asimo'"),
        (["evaluate", "--robot-model", "/nonexistent"], "robot 'icub' is built from the PyPI package icub-models"),
        (["evaluate", "--trajectory", "moonwalk"], "unknown trajectory 'moonwalk'"),
        (["evaluate", "random:-3"], "GAINS random:SEED needs a seed in [0, 4294967295], got 'random:-3'"),
        (["evaluate", "--bogus"], "No such option: --bogus"),
        (["evaluate", "--duration", "abc"], "Invalid value for '--duration'"),
        # renamed options (one name per concept) name their new spelling
        (["tune", "--robust", "4"], "error: --robust is now --trials"),
        (["tune", "--trials", "4", "--robust-perturb", "push=3"], "error: --robust-perturb is now --trials-perturb"),
        (["campaign", "--robust=2", "--out-dir", "c"], "error: --robust is now --trials"),
        (["campaign", "--out", "c"], "error: --out is now --out-dir"),
        (["report", "c", "--out", "r"], "error: --out is now --out-dir"),
        (["export", "default", "--format", "blf-dnn-mpc", "--out", "x"], "error: --out is now --out-dir"),
        (["validate", "--robust", "2"], "No such option: --robust"),  # validate never had it
    ],
)
def test_bad_input_exits_2_with_one_line(args, message):
    proc = _run(*args)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0]
    assert "Traceback" not in proc.stderr


def test_out_of_bounds_gains_file(tmp_path):
    from walktune import Gains

    data = Gains.default().to_dict() | {"k_zmp": 2.0}
    path = tmp_path / "g.json"
    path.write_text(json.dumps(data))
    proc = _run("evaluate", str(path))
    assert proc.returncode == 2 and "'k_zmp' = 2 is out of its bounds [0.5, 1]" in proc.stderr


def test_version_and_bare_command():
    from walktune import __version__

    proc = _run("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == __version__
    bare = _run()
    assert bare.returncode == 2 and "evaluate" in bare.stdout


@pytest.mark.parametrize(("value", "shown"), [("true", "True"), ("'0.9'", "'0.9'")])
def test_a_bool_or_a_quoted_number_is_no_gain(tmp_path, value, shown):
    from walktune import Gains

    lines = [f"  {k}: {v}" for k, v in Gains.default().to_dict().items() if k != "k_zmp"]
    path = tmp_path / "g.yaml"
    path.write_text("gains:\n" + "\n".join(lines) + f"\n  k_zmp: {value}\n")
    proc = _run("evaluate", str(path))
    assert proc.returncode == 2 and proc.stderr.strip() == f"walktune: error: gain 'k_zmp' must be a number, got {shown}"


@pytest.mark.parametrize("kind", ["gains.yaml", "trajectory.yaml", "profile.yaml"])
def test_a_file_that_is_not_utf8_is_one_line(tmp_path, kind):
    path = tmp_path / kind
    path.write_bytes(b"name: caf\xe9\n")
    option = {"gains.yaml": [], "trajectory.yaml": ["--trajectory"], "profile.yaml": ["--robot"]}[kind]
    proc = _run("evaluate", *option, str(path))
    assert proc.returncode == 2 and "is not UTF-8 text (byte 9 is 0xe9)" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_debug_shows_the_traceback():
    quiet = _run("evaluate", "/no/such/file.yaml")
    loud = _run("evaluate", "/no/such/file.yaml", "--debug")
    assert "Traceback" not in quiet.stderr and quiet.returncode == 2
    assert "Traceback (most recent call last)" in loud.stderr and "InvalidGainsError" in loud.stderr


def test_the_same_gains_argument_on_every_command(tmp_path):
    """default, random:SEED and a file mean the same to evaluate, validate, render and plot-tracking."""
    from walktune.gains import resolve_gains
    from walktune.gains import Gains

    assert resolve_gains("random:7") == ("random-7", Gains.random(7))
    Gains.random(7).save(tmp_path / "g.yaml")
    assert resolve_gains(str(tmp_path / "g.yaml")) == ("g", Gains.random(7))
    for command in ("evaluate", "validate", "render", "plot-tracking"):
        proc = _run(command, "random:x", *(["--out", str(tmp_path / "f.png")] if command == "render" else []))
        assert proc.returncode == 2 and "GAINS random:SEED needs a seed" in proc.stderr, (command, proc.stderr)
