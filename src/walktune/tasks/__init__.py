"""Tasks: what a gain vector is scored on (trajectories, perturbation trials, duration, objective), as data.

``load_task`` reads a built-in task (``paper``, ``fast``, ``robust``, ``fast-robust``, in
``tasks/builtin/``) or a YAML file; ``plan_trials`` lists a task's walks in a fixed order and
``walk_trials`` walks a range of them (common random numbers: every gain vector meets the same draws).
"""

from walktune.tasks.task import MAX_TRIALS, Task, TaskError, builtin_task_names, load_task
from walktune.tasks.trials import Trial, draw_perturbation, plan_trials, walk_trials

__all__ = ["MAX_TRIALS", "Task", "TaskError", "Trial", "builtin_task_names", "draw_perturbation", "load_task",
           "plan_trials", "walk_trials"]
