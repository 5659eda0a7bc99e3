import json
import subprocess
import sys

import pytest


def _run(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "walktune", *args], capture_output=True, text=True,
                          timeout=timeout)


def test_evaluate_json():
    proc = _run("evaluate", "--default", "--duration", "2", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    for key in ("success", "walked_time_s", "distance_m", "mean_torque_norm_Nm", "g1", "g2", "failure", "wall_time_s"):
        assert key in out
    assert out["success"] is True and out["walked_time_s"] == 2.0 and out["failure"] == "none"


@pytest.mark.parametrize(
    "args, message",
    [
        (["evaluate", "--gains", "/no/such/file.yaml"], "cannot read gains file"),
        (["evaluate", "--duration", "0"], "--duration"),
        (["evaluate", "--robot", "asimo"], "unknown robot 'asimo'"),
        (["evaluate", "--trajectory", "moonwalk"], "unknown trajectory 'moonwalk'"),
        (["evaluate", "--default", "--random", "3"], "choose one of"),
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
    proc = _run("evaluate", "--gains", str(path))
    assert proc.returncode == 2 and "'k_zmp' = 2 is out of its bounds [0.5, 1]" in proc.stderr


def test_version_and_bare_command():
    from walktune import __version__

    proc = _run("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == __version__
    bare = _run()
    assert bare.returncode == 2 and "evaluate" in bare.stdout
