"""docs/results/campaigns.md: the optimisers compared, from the campaign folders under docs/results/
(their study files, read by the same code as `walktune report`)."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _page import DOCS, ROOT, main  # noqa: E402

sys.path.insert(0, str(ROOT / "src"))
from walktune.reports.data import load_campaign  # noqa: E402
from walktune.reports.tables import (  # noqa: E402
    best_objective_markdown,
    best_objective_table,
    first_walk_markdown,
    first_walk_table,
)
from walktune.storage.manifest import read_manifest  # noqa: E402

RESULTS = DOCS / "results"
# folder -> what the campaign asks (the prose a table cannot give)
CAMPAIGNS = {
    "laptop": "The paper's experiment at a laptop's budget, on the paper's slow walk: G1 and G2.",
    "fast": "The `fast` task: `walk-0.4` (0.39 m/s), which the default gains do not walk.",
    "fast-robust": "The `fast-robust` task: `walk-0.3` under 1 cm of CoM noise, K = 10 trials, multi-fidelity.",
    "robust": "The `robust` task: the paper's walk under model errors and a 100 N push, K = 10 trials.",
}


def _command(folder: str, settings: dict) -> str:
    task = settings.get("task") or {}
    parts = ["walktune campaign"]
    if task.get("name") and task["name"] != "paper":
        parts.append(f"--task {task['name']}")
    if settings.get("fidelity"):
        parts.append("--fidelity asha")
    parts += [f"--algos {','.join(settings['algorithms'])}", f"--objectives {','.join(settings['objectives'])}",
              f"--runs {settings['runs']}", f"--budget {settings['budget']}", f"--popsize {settings['popsize']}",
              f"--out-dir docs/results/{folder}"]
    return " ".join(parts)


def _section(folder: str, intro: str) -> list[str]:
    directory = RESULTS / folder
    settings = read_manifest(directory)["settings"]
    data = load_campaign(directory)
    best = best_objective_table(data)
    lines = [f"## `{folder}`", "", intro, "", "```bash", _command(folder, settings),
             f"walktune report docs/results/{folder}", "```", ""]
    for objective in data.objectives:
        lines += [f"Best {objective} per run:", "", best_objective_markdown(best, objective), ""]
        figure = directory / "report" / f"fig4_{objective}.png"
        if figure.is_file():
            lines += [f"![Best {objective} so far, per algorithm]({folder}/report/fig4_{objective}.png)", ""]
    lines += ["Evaluations to the first complete walk:", "", first_walk_markdown(first_walk_table(data)), "",
              f"The full report (success-rate curves, effort, the tuned-gain spread): `docs/results/{folder}/report/report.md`.",
              ""]
    return lines


def build() -> str:
    lines = [
        "# Comparing the optimisers",
        "",
        "Each campaign runs every algorithm × objective × run as a study over one executor; its folder",
        "holds `campaign.json`, the study files and `report/` (`walktune report`). The tables below are",
        "computed from those study files: the mean and spread of each run's best score, the Mann–Whitney U",
        "test against random search, and how many evaluations each run needed to find a complete walk.",
        "",
    ]
    for folder, intro in CAMPAIGNS.items():
        if (RESULTS / folder / "campaign.json").is_file():
            lines += _section(folder, intro)
    lines += ["```bash", "python scripts/pages/campaigns.py      # this page, from the campaign folders", "```"]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main("campaigns.py", RESULTS / "campaigns.md", build))
