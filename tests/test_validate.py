"""Validation: every trajectory walks, the trial campaign's bookkeeping, the Fig.-5 data, the CLI."""

import json
import subprocess
import sys

import numpy as np
import pytest

from walktune import Gains, simulate
from walktune.planning import LEFT, RIGHT, WalkingPlan, builtin_trajectory_names, load_trajectory
from walktune.reports.tracking import SERIES, compute_tracking, plot_tracking
from walktune.validation import validate


def test_the_four_trajectories_are_built_in():
    assert {"forward", "curved", "in_place", "standing"} <= set(builtin_trajectory_names())


@pytest.mark.parametrize("name", builtin_trajectory_names())
def test_every_trajectory_is_feasible_and_the_controller_walks_it(icub, name):
    spec = load_trajectory(name)
    data = icub.new_data()
    feet = data.site_xpos[icub.foot_site_ids][:, :2].copy()
    plan = WalkingPlan(spec, feet, float(data.subtree_com[0][2]), 9.81)  # the planner accepts it
    assert len(plan.footsteps) == spec.steps and spec.walking_end_s <= spec.duration_s
    for t in np.arange(0.0, spec.duration_s, 0.1):  # the ZMP plan stays over the feet in contact
        contacts = [plan.foot(f, t).position_m[:2] for f in (LEFT, RIGHT) if plan.in_contact(f, t)]
        lo, hi = np.min(contacts, axis=0) - 0.03, np.max(contacts, axis=0) + 0.03
        assert np.all(plan.zmp(t) >= lo) and np.all(plan.zmp(t) <= hi)
    # 4 s: the first double support, the first swing, the second double support, the second swing.
    # walk-0.4 is the `fast` task's rung, which the default gains do not walk (they fall at 3.5 s).
    gains = Gains.named("icub-walk-0.3") if name == "walk-0.4" else Gains.default()
    result = simulate(icub, gains, spec, duration_s=4.0, log_signals=True)
    assert result.success, result.failure_detail
    signals = result.signals
    if spec.steps:
        assert signals["left_foot_m"][:, 2].max() > 0.02  # a foot really lifted
    if name == "curved":  # the held-out walk: a bending path with swinging arms
        final_y = np.mean([s.target_xy_m[1] for s in plan.footsteps[-2:]])
        assert abs(final_y - feet[:, 1].mean()) > 0.04
        shoulder = icub.qpos_indices[icub.joint_names.index("l_shoulder_pitch")]
        assert np.ptp(signals["qpos"][:, shoulder]) > 0.05
    if name == "standing":
        assert result.distance_m < 0.005


def test_validate_runs_each_kind_and_the_combination(icub):
    seen = []
    report = validate("icub", Gains.default(), "standing", 1.5, "mass=0.1,push=40", trials=2, seed=1,
                      progress=lambda trial, done, total: seen.append((trial.group, done, total)))
    assert report.group_names == ["nominal", "mass", "push", "combined"]
    assert [len(report.group(g)) for g in report.group_names] == [1, 2, 2, 2]
    assert seen[-1][1:] == (7, 7)
    summary = report.to_dict()
    assert summary["groups"]["combined"]["trials"] == 2 and summary["overall"]["trials"] == 6
    assert 0.0 <= summary["success_rate"] <= 1.0
    # Trial j of every group shares its random numbers with the combined trial j.
    mass, combined = report.group("mass")[1].perturbation, report.group("combined")[1].perturbation
    np.testing.assert_array_equal(mass.mass_scale, combined.mass_scale)
    json.dumps(summary)  # JSON-ready


def _run(signal_len, offset):
    t = np.arange(signal_len) * 0.01
    ones = np.ones_like(t)
    return {
        "time_s": t,
        "com_m": np.stack([t + offset, 0 * t, 0.5 * ones], 1), "com_ref_m": np.stack([t, 0 * t, 0.5 * ones], 1),
        "zmp_m": np.stack([t, 0 * t], 1), "zmp_ref_m": np.stack([t, 0 * t], 1),
        "angular_momentum": np.zeros((signal_len, 3)), "angular_momentum_ref": np.zeros((signal_len, 3)),
        "foot_forces_n": np.tile([0, 0, 160.0, 0, 0, 160.0], (signal_len, 1)),
    }


def test_tracking_data_is_mean_and_std_across_runs(tmp_path):
    data = compute_tracking([_run(1000, 0.01), _run(1000, -0.01), _run(500, 0.0)], zoom_s=(2.0, 7.0))
    com = data.series["com_x"]
    np.testing.assert_allclose(com.measured.mean[:500], data.time_s[:500], atol=1e-12)
    np.testing.assert_allclose(com.measured.std[600:], 0.01)  # the short run no longer counts
    assert com.measured.count[0] == 3 and com.measured.count[-1] == 2
    assert data.zoom == slice(200, 701) and data.n_runs == 3
    assert com.tracking_error() == pytest.approx(0.0, abs=1e-12)
    assert set(data.series) == {s.name for s in SERIES}
    written = plot_tracking(data, tmp_path / "fig5.png", formats=("png",), dpi=40)
    assert [p.suffix for p in written] == [".png"] and written[0].stat().st_size > 5_000


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "walktune", *args], capture_output=True, text=True, timeout=120)


def test_validate_cli_json(tmp_path):
    plot = tmp_path / "fig.png"
    proc = _cli("validate", "default", "--trajectory", "standing", "--duration", "1.5", "--perturb", "push=40",
                "--trials", "2", "--seed", "3", "--plot", str(plot), "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["gains"] == "default" and out["trajectory"] == "standing" and out["perturbation"] == "push=40"
    assert set(out["groups"]) == {"nominal", "push"} and out["groups"]["push"]["trials"] == 2
    assert len(out["episodes"]) == 3 and out["episodes"][1]["perturbation"]["push_force_n"]
    assert plot.stat().st_size > 10_000 and plot.with_suffix(".svg").exists()


@pytest.mark.parametrize(
    "args, message",
    [
        (["validate", "default", "--perturb", "mass=-1"], "must be >= 0"),
        (["validate", "default", "--perturb", "wind=3"], "unknown perturbation 'wind'"),
        (["validate", "default", "--perturb", "garbage"], "KEY=VALUE"),
        (["validate", "default", "--trials", "0"], "--trials"),
        (["validate", "/no/such/gains.yaml"], "cannot read gains file"),
        (["validate", "default", "--trajectory", "moonwalk"], "unknown trajectory"),
        (["render", "default", "--out", "walk.avi"], "--out must end with"),
        (["render", "default", "--out", "x.png", "--perturb", "push=-3"], "must be >= 0"),
    ],
)
def test_bad_input_exits_2(args, message):
    from typer.testing import CliRunner

    from walktune.cli.main import app

    result = CliRunner().invoke(app, args)  # in-process: the same code path as the console script
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in result.stderr


def test_gains_file_argument(tmp_path, icub):
    path = Gains.default().save(tmp_path / "mine.yaml")
    from walktune.cli._options import resolve_gains

    label, gains = resolve_gains(str(path))
    assert label == "mine" and gains == Gains.default()
    assert resolve_gains("default")[0] == "default"


def test_validation_runs_on_the_executors_with_the_same_report():
    """validate is a fixed list of walks on the engine's scheduler: local processes give the serial report."""
    args = ("icub", Gains.default(), "standing", 1.0, "mass=0.1,push=40")
    serial = validate(*args, trials=1, seed=2, per_kind=False, executor="serial").to_dict()
    process = validate(*args, trials=1, seed=2, per_kind=False, executor="process", workers=2).to_dict()
    for report in (serial, process):
        for episode in report["episodes"]:
            episode["result"].pop("wall_time_s")
        for group in (*report["groups"].values(), report["overall"]):
            group.pop("wall_time_s", None)
    assert [e["group"] for e in serial["episodes"]] == ["nominal", "combined"]
    assert process == serial
