"""Robust by default: what ``walktune tune`` scores when the user does not ask for the nominal walk.

A nominal tune at the envelope's edge finds gains that walk the simulator's one deterministic walk and
fall under 5 % mass error or 10 ms of latency. So ``tune`` scores every gain vector on ``DEFAULT_TRIALS``
draws of the real robot's error model (``simulation.error_model``, common random numbers), with
multi-fidelity on (``DEFAULT_FIDELITY``: a vector walks 1 draw; after the last ask the best quarter walk 4 and the
best sixteenth all 8, ``FidelitySpec.end``; the draw order turns with the generation, ``FidelitySpec.rotate``), and
ranks by ``success`` (complete trials first).
``--nominal`` restores the one nominal walk.

Why these numbers (``docs/robust.md``, "Measured", budget 150 on long-stride gaits): eta = 4 found the same
held-out results as eta = 3 on two gaits with 20-37 % fewer walks (408 and 374 against 500 and 591), and ``end=1``
the same again with 297 each (2.4x and 3.5x a nominal tune's CPU-seconds). K = 16 with
rungs 1, 4, 16 gave a study estimate that matched the held-out one (9/16 against 11/20) where K = 8 can flatter
(5/8 in the study, 2/20 held out), at 1.6x the walks, so K = 8 stays the default and the held-out verdict corrects
the estimate. ``rotate`` because the optimiser is told first-rung scores only: without it every vector's first rung
is draw 0 and the search tunes for that draw.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from walktune.simulation.error_model import REAL_ROBOT
from walktune.simulation.perturbations import PerturbationSpec
from walktune.tasks.task import Task

DEFAULT_TRIALS = 8
DEFAULT_FIDELITY = "asha:eta=4,min=1,rotate=1,end=1"
DEFAULT_OBJECTIVE = "success"
ERROR_MODEL_NAME = "real"


def error_model_text() -> str:
    """The error model's sizes as stored in a study (expanded, so a later change of the named model does not
    change what a stored study means)."""
    return str(PerturbationSpec.parse(REAL_ROBOT))


# What the K trials draw from when the user names no perturbation (``tune``, ``campaign``, ``walktune.tune``,
# ``EvaluationSpec``): the real robot's error model, ``real``, expanded. Every study stores its own explicitly.
TRIALS_PERTURB_DEFAULT = error_model_text()


def robust_task(task: Task, trials: int = DEFAULT_TRIALS) -> Task:
    """A nominal ``task`` scored on ``trials`` draws of the error model (a task with its own draws is kept)."""
    if task.trials:
        return task
    return dataclasses.replace(task, name=f"{task.name}+{ERROR_MODEL_NAME}", perturb=error_model_text(),
                               trials=trials, objective=DEFAULT_OBJECTIVE,
                               description=(task.description + " " if task.description else "")
                               + f"under {trials} draws of the real robot's error model")


def robust_settings(explicit: dict[str, Any]) -> dict[str, Any]:
    """The settings of a tune without a task, robust unless they already say how to score (``trials``)."""
    out = dict(explicit)
    if "trials" in out:  # --trials K: the user chose; the error model is its default perturbation
        if out["trials"]:
            out.setdefault("trials_perturb", TRIALS_PERTURB_DEFAULT)
        return out
    out["trials"] = DEFAULT_TRIALS
    out.setdefault("trials_perturb", TRIALS_PERTURB_DEFAULT)
    out.setdefault("fidelity", DEFAULT_FIDELITY)
    out.setdefault("objective", DEFAULT_OBJECTIVE)
    return out


__all__ = ["DEFAULT_FIDELITY", "DEFAULT_OBJECTIVE", "DEFAULT_TRIALS", "ERROR_MODEL_NAME", "TRIALS_PERTURB_DEFAULT",
           "error_model_text", "robust_settings", "robust_task"]
