"""The product's Python API: tune, campaign and validate reachable from ``import walktune``."""

from __future__ import annotations

from pathlib import Path

import pytest

import walktune
from walktune.errors import StudyError


def test_tune_then_resume_from_python(tmp_path: Path) -> None:
    study = tmp_path / "s.sqlite"
    result = walktune.tune(study, algorithm="random", budget=6, seed=2, problem="synthetic", executor="serial")
    assert (result.status, result.done, result.new_evaluations) == ("finished", 6, 0 + 6)
    assert result.best_gains == walktune.Gains.from_vector(result.best.gains)
    again = walktune.tune(study, resume=True, algorithm="random", executor="serial")
    assert (again.done, again.new_evaluations) == (6, 0)
    with pytest.raises(StudyError, match="with different settings: budget 7"):
        walktune.tune(study, resume=True, budget=7, executor="serial")


def test_campaign_from_python(tmp_path: Path) -> None:
    result = walktune.campaign(tmp_path / "c", algorithms=("random", "ga"), objectives=("g1",), runs=1, budget=4,
                               popsize=2, problem="synthetic", executor="serial")
    assert (result.status, result.done, result.total) == ("finished", 8, 8)
    assert [s.done for s in result.studies] == [4, 4]


def test_validate_from_python() -> None:
    report = walktune.validate("icub", walktune.Gains.default(), "standing", 0.5, "none", trials=1)
    assert report.group_names == ["nominal"] and report.success_rate == 1.0


def test_unknown_attribute() -> None:
    with pytest.raises(AttributeError, match="no attribute 'tunes'"):
        walktune.tunes  # noqa: B018
