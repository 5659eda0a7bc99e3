"""Fuzz: hundreds of generated bad inputs over every command and every file type, in-process.

Each case is a command line that must be refused: exit code 2, exactly one line on stderr
("walktune: error: ..."), no traceback, within a few seconds (no hang), and no file written
(the cases' output folder is unchanged). Files are generated from valid ones by mutation (every
field of a gains file, a trajectory or a robot profile given the wrong type or an impossible
value; non-UTF-8, truncated, empty, nested, oversized files; study files truncated, overwritten
or emptied; campaign manifests broken), options by giving each a value it must refuse.
Round two adds hostile files: FIFOs in place of every input file, YAML alias bombs ("billion
laughs"), YAML 1.1 forms (base 60, hex, octal, yes/no, duplicate keys), SQL planted in a study's
schema, oversized stored texts and studies beyond the report's row limit, control characters, and
links planted in received folders (their target outside must stay unchanged). No case may print a
control character either.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
import traceback
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from walktune.cli.main import app
from walktune.gains import DEFAULT_GAINS, GAIN_NAMES

CASE_TIMEOUT_S = 10.0
NOT_UTF8 = [b"k_zmp: 0.9 # caf\xe9\n", b"\xff\xfe\x00g\x00a\x00", b"\x80" * 64]
WRONG_VALUES = [True, "0.9", None, [], {}, float("nan"), float("inf"), -1e9, 1e9, 10**400]
NUMBER_WORDS = ["", "abc", "nan", "inf", "-inf", "1e999", "0x10"]
UNWRITABLE = "/proc/walktune-nope/out"  # a folder that cannot be made, even by root
# Breakages in what a report does not read (the resume settings, the asks): reports of them are fine.
NOT_READ_BY_REPORT = ("settings-types", "settings-algo", "no-asks-table", "unit-text", "trajectory-fifo",
                      "trajectory-bomb")


FIFO = b"<a FIFO: opening it for reading blocks until a writer comes>"
CONTROL = re.compile(r"[\x00-\x09\x0b-\x1f\x7f-\x9f]")  # what may never reach a terminal from a file


def bomb_layers() -> str:
    """A 9^9 "billion laughs": 700 bytes that yaml.safe_load parses at once (the lists are shared)."""
    lines = ['l0: &l0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9)}]" for i in range(1, 9)]
    return "\n".join(lines) + "\n"


def yaml_1_1_forms(text: str, key: str) -> Iterator[tuple[str, bytes]]:
    """``text`` (YAML with a line ``key: value``) with that value in forms YAML 1.1 converts behind the
    user's back, and with the key given twice."""
    pattern = re.compile(rf"^({re.escape(key)}): .*$", re.M)
    assert pattern.search(text), key
    for index, form in enumerate(["1:40", "0:50", "0x1", "0o1", "0b1", "1_0", "yes", "on", "2001-12-14"]):
        yield f"yaml11-{key}-{index}.yaml", pattern.sub(rf"\1: {form}", text, count=1).encode()
    line = pattern.search(text).group(0)
    yield f"duplicate-{key}.yaml", text.replace(line, f"{line}\n{line}", 1).encode()


def hostile_yaml(base: dict, field: str, escaped: str | None = None) -> Iterator[tuple[str, bytes]]:
    """A FIFO, an alias bomb in ``field``, and a terminal control sequence in a key (or in the value
    of ``escaped``)."""
    yield "fifo.yaml", FIFO
    rest = yaml.safe_dump({k: v for k, v in base.items() if k != field}, sort_keys=False)
    yield f"bomb-{field}.yaml", (bomb_layers() + rest + f"{field}: *l8\n").encode()
    if escaped is None:
        yield "escape-key.yaml", dump(base | {"\x1b]0;pwned\x07\x1b[2J": 1}, ".yaml")
    else:
        yield f"escape-{escaped}.yaml", dump(base | {escaped: "x\x1b]0;pwned\x07\x1b[2J"}, ".yaml")


class CaseTimeout(BaseException):
    """Raised by the alarm: a case ran past CASE_TIMEOUT_S (a hang, or work that started)."""


@dataclass
class Outcome:
    code: object
    stdout: str
    stderr: str


def run_cli(argv: list[str]) -> Outcome:
    out, err = io.StringIO(), io.StringIO()

    def alarm(signum: int, frame: object) -> None:
        raise CaseTimeout

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, CASE_TIMEOUT_S)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code: object = app(argv, prog_name="walktune", standalone_mode=False)
    except CaseTimeout:
        code = "timeout"
    except BaseException as exc:  # noqa: BLE001 - a case that escapes the CLI is a failure
        code = f"raised {type(exc).__name__}"
        err.write(traceback.format_exc())
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    return Outcome(code, out.getvalue(), err.getvalue())


# --- files -------------------------------------------------------------------------------------
def dump(value: object, suffix: str) -> bytes:
    if suffix == ".json":
        return json.dumps(value).encode()
    return yaml.safe_dump(value, sort_keys=False).encode()


def broken_texts() -> list[bytes]:
    """Contents that are no valid file of any kind."""
    return [b"", b"   \n", b"[]", b"- 1\n- 2\n", b"42", b"just text", b": : :\n", b"{unclosed: [1, 2",
            b"[" * 3000, b"a: &a [*a]\n", b"!!python/object/apply:os.system ['touch /tmp/walktune-pwned']\n",
            b"x" * (1 << 21), *NOT_UTF8]


def gains_files() -> Iterator[tuple[str, bytes]]:
    for suffix in (".yaml", ".json"):
        for index, content in enumerate(broken_texts()):
            yield f"broken{index}{suffix}", content
        for name in GAIN_NAMES:
            for index, value in enumerate(WRONG_VALUES):
                if suffix == ".json" and isinstance(value, float) and value != value:
                    continue
                yield f"{name}-{index}{suffix}", dump({"gains": DEFAULT_GAINS | {name: value}}, ".yaml" if index == 9 else suffix)
        yield f"missing{suffix}", dump({k: v for k, v in DEFAULT_GAINS.items() if k != "k_zmp"}, suffix)
        yield f"fifo{suffix}", FIFO
        yield f"escape-key{suffix}", dump({"gains": DEFAULT_GAINS | {"\x1b]0;pwned\x07": 0.9}}, suffix)
        yield f"unknown{suffix}", dump(DEFAULT_GAINS | {"k_zmpp": 0.9}, suffix)
        yield f"nested{suffix}", dump({"gains": list(DEFAULT_GAINS.values())}, suffix)
    yield "duplicate.json", b'{"gains": ' + json.dumps(DEFAULT_GAINS).encode()[:-1] + b', "k_zmp": 0.9}}'
    text = yaml.safe_dump({"gains": DEFAULT_GAINS}, sort_keys=False)
    yield "bomb.yaml", (bomb_layers() + re.sub(r"^  k_zmp: .*$", "  k_zmp: *l8", text, flags=re.M)).encode()
    yield from yaml_1_1_forms(text, "  k_zmp")


def trajectory_files() -> Iterator[tuple[str, bytes]]:
    from importlib import resources

    base = yaml.safe_load((resources.files("walktune.planning") / "trajectories" / "forward.yaml").read_text())
    for index, content in enumerate(broken_texts()):
        yield f"broken{index}.yaml", content
    for field in base:
        for index, value in enumerate([True, "1.0", None, [], {}, -1, float("nan"), 10**9]):
            if field in ("name", "description") and index in (1, 5, 6, 7):
                continue  # names are free text
            yield f"{field}-{index}.yaml", dump(base | {field: value}, ".yaml")
    yield "unknown.yaml", dump(base | {"speed": 1.0}, ".yaml")
    yield "path-kind.yaml", dump(base | {"path": {"kind": "zigzag"}}, ".yaml")
    yield "path-lateral.yaml", dump(base | {"path": {"kind": "parabola", "lateral_m": "far"}}, ".yaml")
    yield "path-extra.yaml", dump(base | {"path": {"kind": "straight", "radius": 2}}, ".yaml")
    yield from hostile_yaml(base, "steps")
    yield from yaml_1_1_forms(yaml.safe_dump(base, sort_keys=False), "steps")


def task_files() -> Iterator[tuple[str, bytes]]:
    """Task files from the built-in ``robust`` one: broken, each key of a wrong type or value."""
    from importlib import resources

    base = yaml.safe_load((resources.files("walktune.tasks") / "builtin" / "robust.yaml").read_text())
    for index, content in enumerate(broken_texts()):
        yield f"broken{index}.yaml", content
    for key in base:
        for index, value in enumerate([True, None, [], {}, -1, float("nan"), 10**9, "x"]):
            if (key in ("description", "name") and index == 7) or (key == "seed" and index == 6):
                continue  # free text; a valid seed
            yield f"{key}-{index}.yaml", dump(base | {key: value}, ".yaml")
    yield "unknown-key.yaml", dump(base | {"speed": 1.0}, ".yaml")
    yield "no-name.yaml", dump({k: v for k, v in base.items() if k != "name"}, ".yaml")
    yield "trajectory-unknown.yaml", dump(base | {"trajectories": ["moonwalk"]}, ".yaml")
    yield "trajectory-file-missing.yaml", dump(base | {"trajectories": ["/nonexistent/walk.yaml"]}, ".yaml")
    yield "trajectories-empty.yaml", dump(base | {"trajectories": []}, ".yaml")
    yield "trajectories-number.yaml", dump(base | {"trajectories": [3]}, ".yaml")
    for index, perturb in enumerate(["mass=abc", "bogus=1", "push=1e999", "mass=-1", "mass", "push=10,push=20"]):
        yield f"perturb-{index}.yaml", dump(base | {"perturb": perturb}, ".yaml")
    for index, trials in enumerate([0, -1, 101, 1.5, "8"]):
        yield f"trials-{index}.yaml", dump(base | {"trials": trials}, ".yaml")
    yield "trials-nominal.yaml", dump(base | {"perturb": "none", "trials": 4}, ".yaml")
    yield "seed-big.yaml", dump(base | {"seed": 2**32}, ".yaml")
    yield "objective-unknown.yaml", dump(base | {"objective": "g3"}, ".yaml")
    yield "duration-short.yaml", dump(base | {"duration_s": 0.5}, ".yaml")
    yield "duration-long.yaml", dump(base | {"duration_s": 601}, ".yaml")
    yield "a-list.yaml", dump([base], ".yaml")
    yield "name-escape.yaml", dump(base | {"name": "robust\x1b]0;pwned\x07"}, ".yaml")
    yield from hostile_yaml(base, "trials")
    yield from yaml_1_1_forms(yaml.safe_dump(base, sort_keys=False), "trials")


def profile_files() -> Iterator[tuple[str, bytes]]:
    from importlib import resources

    base = yaml.safe_load((resources.files("walktune.robot") / "profiles" / "icub.yaml").read_text())
    for index, content in enumerate(broken_texts()):
        if index in (0, 2, 3, 4, 5, 9, 14, 15):
            yield f"broken{index}.yaml", content
    yield "unbuildable.yaml", dump(base | {"base_link": "no_such_link"}, ".yaml")
    group = base["actuator_groups"][0]
    for index, value in enumerate([True, "3000", None, 0, -1, float("nan")]):
        yield f"kp-{index}.yaml", dump(base | {"actuator_groups": [group | {"kp": value}, *base["actuator_groups"][1:]]},
                                       ".yaml")
        yield f"height-{index}.yaml", dump(base | {"stance": base["stance"] | {"base_height_m": value}}, ".yaml")
        yield f"timestep-{index}.yaml", dump(base | {"simulation": base.get("simulation", {}) | {"timestep_s": value}},
                                             ".yaml")
    left = base["feet"]["left"]
    for index, value in enumerate([[0.1, 0.05], "0.1,0.05,0.01", [0.1, "0.05", 0.01], [0.1, 0.05, -0.01]]):
        yield f"box-{index}.yaml", dump(base | {"feet": base["feet"] | {"left": left | {"box_size_m": value}}}, ".yaml")
    yield from hostile_yaml(base, "stance", escaped="name")
    yield "push-stepping-yes.yaml", yaml.safe_dump(base | {"controller": {"push_stepping": True}}, sort_keys=False).replace(
        "push_stepping: true", "push_stepping: yes").encode()
    for field in ("feet", "stance", "actuator_groups", "controlled_joints", "source", "base_link", "name"):
        yield f"no-{field}.yaml", dump({k: v for k, v in base.items() if k != field}, ".yaml")
        for index, value in enumerate([5, None, [], "x"]):
            if field in ("name", "base_link") and value == "x":
                continue  # a name; base_link 'x' is caught by the builder (slow)
            yield f"{field}-{index}.yaml", dump(base | {field: value}, ".yaml")


def write_all(folder: Path, files: Iterator[tuple[str, bytes]]) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, content in files:
        path = folder / name
        if content is FIFO:
            os.mkfifo(path)
        else:
            path.write_bytes(content)
        paths.append(path)
    return paths


def make_study(path: Path, *extra: str) -> None:
    outcome = run_cli(["tune", "--problem", "synthetic", "--algo", "random", "--budget", "4", "--popsize", "2",
                       "--executor", "serial", "--study", str(path), "--out", str(path) + ".best.yaml", *extra])
    assert outcome.code == 0, outcome.stderr


def broken_fidelity_studies(folder: Path) -> list[Path]:
    """A multi-fidelity study whose stored episodes (``trials``) are broken one way each (read on resume;
    ``report`` reads them too, to score each vector on all K trials)."""
    valid = folder / "valid-fidelity.sqlite"
    make_study(valid, "--trials", "4", "--fidelity", "asha:eta=2")
    edits = {
        "trials-beyond-k": "UPDATE trials SET trial = 7 WHERE trial = 3",
        "trials-first-rung-missing": "DELETE FROM trials WHERE trial = 0 AND eval_id = 0",
        "trials-walked-text": "UPDATE trials SET walked_time_s = 'long'",
        "trials-walked-negative": "UPDATE trials SET walked_time_s = -1",
        "trials-failure": "UPDATE trials SET failure = 'exploded'",
        "trials-fidelity-setting": "UPDATE studies SET settings = json_set(settings, '$.fidelity', 'asha:eta=1')",
    }
    return edited_copies(folder, valid, edits)


def edited_copies(folder: Path, valid: Path, edits: dict[str, str]) -> list[Path]:
    """A copy of the valid study per edit, each changed by its SQL."""
    paths = []
    for name, sql in edits.items():
        path = folder / f"{name}.sqlite"
        shutil.copyfile(valid, path)
        db = sqlite3.connect(path)
        db.executescript(sql)
        db.commit()
        db.close()
        paths.append(path)
    return paths


def broken_studies(folder: Path, valid: Path) -> list[Path]:
    """Copies of a valid study, each broken in one way."""
    data = valid.read_bytes()
    size = len(data)
    contents = {
        "empty": b"", "text": b"this is not a study " * 100, "header-only": data[:100],
        **{f"truncated-{n}": data[: size * n // 8] for n in (1, 3, 5, 7)},
        "header-flipped": bytes(b ^ 0xFF for b in data[:100]) + data[100:],
    }
    paths = write_all(folder, ((f"{name}.sqlite", content) for name, content in contents.items()))
    edits = {
        "no-evaluations": "DELETE FROM evaluations; DELETE FROM asks",
        "settings-garbage": "UPDATE studies SET settings = 'not json'",
        "settings-list": "UPDATE studies SET settings = '[1, 2]'",
        "settings-types": "UPDATE studies SET settings = json_set(settings, '$.budget', 'many')",
        "settings-algo": "UPDATE studies SET settings = json_set(settings, '$.algorithm', 'nope')",
        "no-studies-row": "DELETE FROM studies",
        "no-asks-table": "DROP TABLE asks",
        "no-meta": "DROP TABLE meta",
        "schema-99": "UPDATE meta SET value = '99' WHERE key = 'schema_version'",
        "score-text": "UPDATE evaluations SET score = 'high'",
        "score-inf": "UPDATE evaluations SET score = 1e999",
        "gain-out-of-box": "UPDATE evaluations SET k_zmp = 1e300",
        "unit-text": "UPDATE asks SET u_00 = 'x'",
        "settings-task": "UPDATE studies SET settings = json_set(settings, '$.task', json('{\"name\": \"x\", \"trials\": -1}'))",
        "settings-task-type": "UPDATE studies SET settings = json_set(settings, '$.task', 'paper')",
        "trial-text": "UPDATE trials SET walked_time_s = 'long'",
        "trial-failure": "UPDATE trials SET failure = 'exploded'",
        "trial-tracking-nan": "UPDATE trials SET com_tracking_rms_m = -1",
        # SQL planted in the schema: each compared with what walktune creates, not only by name
        "index-printf": "DROP INDEX evaluations_score; CREATE INDEX evaluations_score ON "
                        "evaluations(printf('%.*c', 900000000, 'x')) WHERE eval_id >= 1000",
        "index-same-name": "DROP INDEX evaluations_score; CREATE INDEX evaluations_score ON evaluations(score)",
        "index-partial-unique": "CREATE UNIQUE INDEX evaluations_unique ON evaluations(score) WHERE eval_id > 100",
        "check-constraint": "ALTER TABLE meta RENAME TO meta_old; CREATE TABLE meta (key TEXT PRIMARY KEY, "
                            "value TEXT NOT NULL CHECK (length(value) < 99)); INSERT INTO meta SELECT * FROM meta_old; "
                            "DROP TABLE meta_old",
        "analyze": "ANALYZE",
        "view": "CREATE VIEW v AS SELECT 1",
        # legal SQL, oversized texts (checked before any work)
        "settings-2mb": "UPDATE studies SET settings = json_set(settings, '$.pad', printf('%.*c', 2000000, 'x'))",
        "meta-2mb": "INSERT INTO meta VALUES ('pad', printf('%.*c', 2000000, 'x'))",
        "detail-2mb": "UPDATE evaluations SET failure_detail = printf('%.*c', 2000000, 'x') WHERE eval_id = 0",
        # stored text with terminal control sequences; a trajectory that is a FIFO or a YAML bomb
        "task-name-escape": "UPDATE studies SET settings = json_set(settings, '$.task', json_object('name', "
                            "'x' || char(27) || ']0;pwned' || char(7), 'trials', 0))",
        "trajectory-fifo": f"UPDATE studies SET settings = json_set(settings, '$.trajectory', "
                           f"'{folder.parent / 'trajectories' / 'fifo.yaml'}', '$.problem', 'walk')",
        "trajectory-bomb": f"UPDATE studies SET settings = json_set(settings, '$.trajectory', "
                           f"'{folder.parent / 'trajectories' / 'bomb-steps.yaml'}', '$.problem', 'walk')",
    }
    return paths + edited_copies(folder, valid, edits)


def huge_study(folder: Path, valid: Path, rows: int) -> Path:
    """A legal study with ``rows`` evaluations (every one a copy of evaluation 0, under its own id)."""
    path = folder / f"huge-{rows}.sqlite"
    shutil.copyfile(valid, path)
    db = sqlite3.connect(path)
    for table, order in (("asks", "eval_id"), ("evaluations", "tell_index")):
        columns = [row[1] for row in db.execute(f"PRAGMA table_info({table})")]
        picked = ", ".join("n.i" if c in ("eval_id", order) else c for c in columns)
        db.execute(f"DELETE FROM {table} WHERE eval_id > 0")
        db.execute(f"WITH RECURSIVE n(i) AS (SELECT 1 UNION ALL SELECT i + 1 FROM n WHERE i < {rows - 1}) "
                   f"INSERT INTO {table} SELECT {picked} FROM n, {table} WHERE {table}.eval_id = 0")
    db.execute("DELETE FROM trials")
    db.commit()
    db.close()
    return path


def broken_campaigns(folder: Path, valid: Path) -> list[Path]:
    manifest = json.loads((valid / "campaign.json").read_text())
    variants: dict[str, bytes] = {f"broken{i}": c for i, c in enumerate(broken_texts()) if i not in (12,)}
    for key in ("settings", "studies"):  # the rest (version, dates, status, sessions) is informative
        for index, value in enumerate([None, "x", [], 10**9]):
            variants[f"{key}-{index}"] = json.dumps(manifest | {key: value}).encode()
        variants[f"no-{key}"] = json.dumps({k: v for k, v in manifest.items() if k != key}).encode()
    variants["fifo"] = FIFO
    paths = []
    for name, content in variants.items():
        copy = folder / name
        shutil.copytree(valid, copy)
        if content is FIFO:
            (copy / "campaign.json").unlink()
            os.mkfifo(copy / "campaign.json")
        else:
            (copy / "campaign.json").write_bytes(content)
        paths.append(copy)
    return paths


def planted_links(root: Path, valid_study: Path, valid_campaign: Path) -> list[list[str]]:
    """Received folders with a link planted where walktune writes (or reads) by a fixed name, each
    pointing outside; the commands that must refuse them. ``outside/`` must stay unchanged."""
    outside = root / "outside"
    outside.mkdir()
    victim = outside / "victim.txt"
    victim.write_text("a file outside the received folder\n")
    (outside / "folder").mkdir()
    cases = []
    for name, planted, link in [("lock", ".lock", "symlink"), ("lock-hard", ".lock", "hardlink"),
                                ("best", ".best.yaml", "symlink"), ("wal", "-wal", "symlink"), ("shm", "-shm", "symlink"),
                                ("csv", ".csv", "symlink"), ("lock-fifo", ".lock", "fifo")]:
        folder = root / "received" / name
        folder.mkdir(parents=True)
        study = folder / "s.sqlite"
        shutil.copyfile(valid_study, study)
        target = study.with_suffix(".csv") if planted == ".csv" else study.with_name(study.name + planted)
        {"symlink": lambda: target.symlink_to(victim), "hardlink": lambda: os.link(victim, target),
         "fifo": lambda: os.mkfifo(target)}[link]()
        cases.append(["tune", "--resume", str(study), "--executor", "serial", *(["--export"] if name == "csv" else [])])
        if name in ("wal", "shm"):
            cases.append(["report", str(folder)])
    for name in ("lock", "manifest", "report", "report-md", "study-lock"):
        copy = root / "received" / f"campaign-{name}"
        shutil.copytree(valid_campaign, copy)
        first = sorted((copy / "studies").glob("*.sqlite"))[0]
        if name == "lock":
            (copy / "campaign.json.lock").symlink_to(victim)
        elif name == "manifest":
            shutil.move(copy / "campaign.json", outside / "campaign.json")
            (copy / "campaign.json").symlink_to(outside / "campaign.json")
        elif name == "report":
            shutil.rmtree(copy / "report", ignore_errors=True)
            (copy / "report").symlink_to(outside / "folder")
        elif name == "report-md":
            (copy / "report").mkdir(exist_ok=True)
            (copy / "report" / "report.md").unlink(missing_ok=True)
            (copy / "report" / "report.md").symlink_to(victim)
        else:
            first.with_name(first.name + ".lock").symlink_to(victim)
        if name != "report" and name != "report-md":
            cases.append(["campaign", "--resume", "--executor", "serial", "--out-dir", str(copy)])
        if name != "lock" and name != "study-lock":
            cases.append(["report", str(copy)])
    linked = root / "received" / "linked-studies"  # a folder whose only study links to one outside
    linked.mkdir()
    shutil.copyfile(valid_study, outside / "study.sqlite")
    (linked / "s.sqlite").symlink_to(outside / "study.sqlite")
    cases.append(["report", str(linked)])
    fifo = root / "received" / "fifo-study"
    fifo.mkdir()
    os.mkfifo(fifo / "s.sqlite")
    cases += [["tune", "--resume", str(fifo / "s.sqlite"), "--executor", "serial"], ["report", str(fifo)]]
    return cases


# --- cases -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Fixtures:
    root: Path
    outputs: Path
    gains: list[Path]
    trajectories: list[Path]
    profiles: list[Path]
    tasks: list[Path]
    models: list[Path]
    studies: list[Path]
    campaigns: list[Path]
    valid_study: Path
    valid_campaign: Path
    links: list[list[str]]
    huge: Path


def option_cases(f: Fixtures) -> Iterator[list[str]]:
    out = f.outputs
    durations = [*NUMBER_WORDS, "0", "-1", "601", "0.001", "1.9"]
    walk = ["--robot", "asimo"], ["--robot", ""], ["--robot", str(f.root / "nope.yaml")], \
        ["--robot-model", "/nonexistent"], ["--robot-model", ""], \
        ["--robot", "ergocub", "--robot-model", "/nonexistent"], \
        ["--robot", "ergocub", "--robot-model", str(f.root)], \
        ["--robot", "ergocub", "--robot-model", str(f.gains[0])], \
        ["--trajectory", "moonwalk"], ["--trajectory", ""], ["--trajectory", str(f.root / "nope.yaml")], \
        ["--nonsense"], ["extra", "args", "here"]
    # evaluate
    for duration in durations:
        yield ["evaluate", "--duration", duration]
    for args in walk:
        yield ["evaluate", *args]
    for word in ["", " ", "random", "random:", "random:-1", "random:abc", "random:1e3", "random:99999999999", "random:\u00b2",
                 "defaults", str(f.root / "nope.yaml"), str(f.root)]:
        yield ["evaluate", word]
    # arguments that are not UTF-8 (Python keeps the bytes as surrogates)
    for args in (["evaluate", "\udcff.yaml"], ["evaluate", "--\udcff"], ["evaluate", "--trajectory", "\udcfe\udcff"],
                 ["evaluate", "--robot", "\udcff"], ["validate", "\udcff"], ["report", "\udcff"]):
        yield args
    # tune
    study = ["--study", str(out / "s.sqlite")]
    tune_bad = [
        ["--algo", ""], ["--algo", "nope"], ["--objective", "g3"], ["--objective", ""],
        *[["--budget", v] for v in ["0", "-1", "abc", "1e3", "1000000000000"]],
        *[["--popsize", v] for v in ["0", "1", "-5", "100000000", "abc"]],
        ["--algo", "cma-ipop", "--popsize", "100000000"], ["--algo", "ga", "--popsize", "100000000"],
        *[["--workers", v] for v in ["0", "-1", "100000", "abc"]],
        ["--executor", "dask"], ["--executor", ""], ["--address", "auto"], ["--executor", "ray", "--address", "nonsense"],
        ["--executor", "ray", "--address", "127.0.0.1:1"],
        *[["--seed", v] for v in ["-1", "18446744073709551616", "abc"]],
        *[["--duration", v] for v in durations],
        *walk[:-2],
        *[["--bound", v] for v in ["k_zmp", "k_zmp=", "k_zmp=0.6", "k_zmp=a:b", "k_zmp=0.9:0.6", "nope=0.6:0.9",
                                   "k_zmp=nan:0.9", "k_zmp=0.6:inf", "=0.6:0.9"]],
        *[["--algo", "cma-ipop", "--option", v] for v in ["sigma0", "=1", "sigma0=abc", "sigma0=true", "sigma0=[1, 2]",
                                                          "sigma0=-1", "sigma0=nan", "sigma0=", "nosuch=1"]],
        *[["--algo", "ga", "--option", v] for v in ["mutation_percent=abc", "elitism=-3", "elitism=1.5"]],
        ["--preset", "fast"], ["--preset", ""],
        ["--out", str(out)], ["--out", UNWRITABLE + ".yaml"],
        ["--trials", "-1"], ["--trials", "abc"], ["--trials", "2", "--trials-perturb", ""],
        ["--trials", "2", "--trials-perturb", "mass=abc"], ["--trials", "2", "--trials-perturb", "bogus=1"],
        ["--problem", "nope"], ["--problem", "synthetic", "--synthetic-cost", "-1"],
        ["--task", "nope"], ["--task", ""], ["--task", str(f.root / "nope.yaml")], ["--task", str(f.root)],
        ["--task", "paper", "--trajectory", "curved"], ["--task", "fast", "--duration", "4"],
        ["--task", "robust", "--trials", "3"], ["--task", "robust", "--trials-perturb", "push=10"],
        ["--task", "paper", "--trials", "2"], ["--task", "robust", "--objective", "g3"],
        *[["--trials", "8", "--fidelity", v] for v in ["", "nope", "asha:", "asha:eta", "asha:eta=1", "asha:eta=abc",
                                                       "asha:eta=1e3", "asha:min=0", "asha:min=8", "asha:k=2",
                                                       "asha:eta=2,eta=3", "full:eta=2", "asha:eta=101"]],
        ["--nominal", "--fidelity", "asha"], ["--trials", "1", "--fidelity", "asha"], ["--nominal", "--trials", "2"],
        ["--start", "nosuch"], ["--algo", "ga", "--start", "default"], ["--verdict-trials", "-1"],
        ["--robust", "2"], ["--trials", "2", "--robust-perturb", "push=10"],  # renamed: say the new name
    ]
    for args in tune_bad:
        yield ["tune", "--executor", "serial", *study, *args] if "--executor" not in args else ["tune", *study, *args]
    for target in [str(out), UNWRITABLE + ".sqlite", str(f.gains[0])]:
        yield ["tune", "--executor", "serial", "--study", target]
    yield ["tune", "--executor", "serial", str(out / "a.sqlite"), "--study", str(out / "b.sqlite")]
    yield ["tune", "--resume"]
    yield ["tune", "--resume", str(out / "missing.sqlite")]
    yield ["tune", "--resume", str(f.valid_study), "--budget", "99"]
    yield ["tune", "--resume", str(f.valid_study), "--out", UNWRITABLE + ".yaml"]
    yield ["tune", "--executor", "serial", "--study", str(f.valid_study)]
    # campaign
    campaign_out = ["--out-dir", str(out / "c")]
    campaign_bad = [
        ["--algos", ""], ["--algos", "ga,,de"], ["--algos", "nope"], ["--objectives", "g3"], ["--objectives", ""],
        *[["--runs", v] for v in ["0", "-1", "abc"]], *[["--budget", v] for v in ["0", "-1", "1000000000000"]],
        *[["--popsize", v] for v in ["0", "100000000"]], ["--seed", "-1"], ["--workers", "0"], ["--executor", "dask"],
        *[["--duration", v] for v in ["0", "601", "nan", "0.001"]], ["--robot", "asimo"], ["--trajectory", "moonwalk"],
        ["--preset", "fast"], ["--task", "nope"], ["--task", "paper", "--trajectory", "curved"],
        ["--task", "robust", "--trials", "2"], ["--task", "fast", "--objectives", "g1,g3"],
        ["--preset", "fast"], ["--fidelity", "asha"], ["--trials", "4", "--fidelity", "asha:eta=0"], ["--robust", "2"],
    ]
    for args in campaign_bad:
        yield ["campaign", "--executor", "serial", *campaign_out, *args]
    for target in [str(f.gains[0]), UNWRITABLE]:
        yield ["campaign", "--executor", "serial", "--out-dir", target]
    yield ["campaign", "--resume", "--out-dir", str(out / "missing")]
    yield ["campaign", "--resume", "--out-dir", str(f.root)]
    # report
    yield ["report", str(out / "missing")]
    yield ["report", str(f.gains[0])]
    yield ["report", str(f.valid_campaign), "--out-dir", str(f.gains[0])]
    yield ["report", str(f.valid_campaign), "--out-dir", UNWRITABLE]
    yield ["report", str(f.valid_campaign), "--out", str(f.outputs / "r")]  # renamed: --out-dir
    yield ["report", str(f.valid_campaign), "--task", "nope"]
    yield ["report", str(f.valid_campaign), "--task", "robust"]  # no study of that task
    yield ["tune", "--resume", str(f.valid_study), "--task", "paper"]  # made without a task
    # validate / plot-tracking / render
    for args in [*[["--trials", v] for v in ["0", "-1", "abc", "1000000000"]], ["--seed", "-1"], ["--workers", "0"],
                 *[["--perturb", v] for v in ["", " ", "mass=abc", "bogus=1", "mass", "mass=0.1,mass=0.2", "mass=-1",
                                              "mass=nan", "push=1e999"]],
                 *[["--zoom", v] for v in ["", "6", "11,6", "a,b", "-1,2", "nan,1", "1,inf"]],
                 *[["--duration", v] for v in durations], *walk,
                 ["--plot", str(out)], ["--plot", UNWRITABLE + ".png"],
                 ["--task", "nope"], ["--task", "robust", "--trials", "3"], ["--task", "fast", "--trajectory", "curved"],
                 ["--task", "robust", "--perturb", "push=10"], ["--task", "paper", "--duration", "4"]]:
        yield ["validate", "default", *args]
    for args in [["--trials", "-1"], ["--trials", "2"], ["--perturb", ""], ["--zoom", "b"], ["--out", str(out)],
                 ["--out", UNWRITABLE + ".png"], ["--duration", "0"], ["--duration", "601"]]:
        yield ["plot-tracking", "default", *args]
    frame = ["--out", str(out / "f.png")]
    for args in [["--out", str(out / "walk.avi")], ["--out", str(out)], ["--out", UNWRITABLE + ".png"],
                 *[["--fps", v] for v in ["0", "-1", "abc"]], *[["--width", v] for v in ["0", "100000"]],
                 *[["--height", v] for v in ["0", "-5"]], *[["--speed", v] for v in ["0", "-1", "nan"]],
                 *[[*frame, "--time", v] for v in ["-1", "1e9", "nan"]], ["--out", str(out / "w.mp4"), "--time", "1"],
                 [*frame, "--seed", "-1"], [*frame, "--trial", "-1"], [*frame, "--perturb", ""],
                 [*frame, "--duration", "0"], [*frame, "--duration", "601"], *[[*frame, *a] for a in walk]]:
        yield ["render", "default", *args]


def stored_file_cases(f: Fixtures) -> Iterator[list[str]]:
    """Broken study files (tune --resume, report) and campaign manifests (campaign --resume)."""
    for path in f.studies:
        if path.stem != "no-evaluations":  # a study with nothing done yet resumes from its start
            yield ["tune", "--resume", str(path), "--executor", "serial"]
        if path.stem not in NOT_READ_BY_REPORT and not path.stem.startswith("trials-"):
            yield ["report", str(path.with_suffix(""))]
    for path in f.campaigns:
        yield ["campaign", "--resume", "--executor", "serial", "--out-dir", str(path)]
    yield from f.links


def model_files() -> Iterator[tuple[str, bytes]]:
    """URDF files of a robot walktune does not ship (ergoCub) that cannot be one."""
    yield "garbage.urdf", b"not xml at all <<"
    yield "not-utf8.urdf", b"\xff\xfe<robot>"
    yield "tiny.urdf", b'<robot name="x"><link name="a"/></robot>'
    yield "empty.urdf", b""
    yield "model.xml", b"<mujoco/>"
    yield "fifo.urdf", FIFO


def file_cases(f: Fixtures) -> Iterator[list[str]]:
    for path in f.models:
        yield ["evaluate", "--robot", "ergocub", "--robot-model", str(path)]
        yield ["tune", "--executor", "serial", "--robot", "ergocub", "--robot-model", str(path),
               "--study", str(f.outputs / "m.sqlite")]
    unbuildable = f.root / "profiles" / "unbuildable.yaml"  # passes the profile checks, fails in the builder
    yield ["tune", "--robot", str(unbuildable), "--workers", "1", "--study", str(f.outputs / "u.sqlite")]
    for path in f.gains:
        yield ["evaluate", str(path)]
    for path in f.gains[::7]:
        yield ["validate", str(path)]
        yield ["render", str(path), "--out", str(f.outputs / "f.png")]
        yield ["plot-tracking", "default", str(path), "--out", str(f.outputs / "t.png")]
    for path in f.trajectories:
        yield ["evaluate", "--trajectory", str(path)]
    for path in f.trajectories[::5]:
        yield ["tune", "--executor", "serial", "--trajectory", str(path), "--study", str(f.outputs / "t.sqlite")]
        yield ["validate", "default", "--trajectory", str(path)]
    for path in f.tasks:
        yield ["tune", "--executor", "serial", "--task", str(path), "--study", str(f.outputs / "k.sqlite")]
    for path in f.tasks[::3]:
        yield ["campaign", "--executor", "serial", "--task", str(path), "--out-dir", str(f.outputs / "kc")]
        yield ["validate", "default", "--task", str(path)]
        yield ["report", str(f.valid_campaign), "--task", str(path)]
    for path in f.profiles:
        yield ["evaluate", "--robot", str(path)]
    for path in f.profiles[::4]:
        yield ["tune", "--executor", "serial", "--robot", str(path), "--study", str(f.outputs / "r.sqlite")]


@pytest.fixture(scope="module")
def fixtures(tmp_path_factory: pytest.TempPathFactory) -> Fixtures:
    root = tmp_path_factory.mktemp("fuzz")
    valid_study = root / "valid" / "study.sqlite"
    valid_study.parent.mkdir()
    make_study(valid_study)
    valid_campaign = root / "campaign"
    outcome = run_cli(["campaign", "--problem", "synthetic", "--algos", "random", "--objectives", "g1", "--runs", "1",
                       "--budget", "2", "--popsize", "2", "--executor", "serial", "--out-dir", str(valid_campaign)])
    assert outcome.code == 0, outcome.stderr
    studies = broken_studies(root / "studies", valid_study) + broken_fidelity_studies(root / "studies")
    for path in studies:  # report reads folders: one broken study in each
        folder = path.with_suffix("")
        folder.mkdir()
        shutil.copyfile(path, folder / "study.sqlite")
    outputs = root / "outputs"
    outputs.mkdir()
    huge = root / "huge"  # a legal study past the old per-study limit: reported (streamed) in test_hostile_files
    huge.mkdir()
    return Fixtures(
        root=root, outputs=outputs,
        gains=write_all(root / "gains", gains_files()),
        trajectories=write_all(root / "trajectories", trajectory_files()),
        profiles=write_all(root / "profiles", profile_files()),
        tasks=write_all(root / "tasks", task_files()),
        models=write_all(root / "models", model_files()),
        studies=studies,
        campaigns=broken_campaigns(root / "campaigns", valid_campaign),
        valid_study=valid_study, valid_campaign=valid_campaign,
        links=planted_links(root, valid_study, valid_campaign),
        huge=huge,
    )


def _tree(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def _stat(folder: Path) -> list[tuple[str, int, float]]:
    return sorted((str(p.relative_to(folder)), p.stat().st_size, p.stat().st_mtime) for p in folder.rglob("*")
                  if p.is_file())


MAX_CASE_S = 10.0
MAX_PEAK_MB = 500.0  # the test process's own peak over the cases bounds every in-process case's
# What the cases may add to the process they run in: a pytest worker that ran other tests first starts the cases
# hundreds of MB up (memory Python keeps), which no case caused; alone, the cases start at about 170 MB (peak 303 MB).
MAX_GROWTH_MB = MAX_PEAK_MB - 170.0


def warm_kernel_cache() -> None:
    """Walk once in a child process so that every compiled kernel is in numba's on-disk cache. A fresh checkout's
    first walk compiles them (LLVM: a few hundred MB, once per install); the memory bounds here are those of an
    installed walktune, which loads its kernels from that cache."""
    src = str(Path(__file__).resolve().parents[1] / "src")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (src, os.environ.get("PYTHONPATH")) if p)}
    subprocess.run([sys.executable, "-m", "walktune", "evaluate", "default", "--duration", "2"], env=env, check=True,
                   capture_output=True, timeout=600)


def _reset_peak_rss() -> None:
    """Restart the process's high-water mark of resident memory (Linux: ``clear_refs`` 5) at its current size: a
    pytest worker that ran other tests first keeps their peak in ``ru_maxrss``, which no case here caused."""
    Path("/proc/self/clear_refs").write_text("5")


def _peak_rss_mb() -> float:
    """The resident-memory high-water mark since ``_reset_peak_rss`` (``VmHWM``)."""
    return _status_mb("VmHWM")


def _status_mb(field: str) -> float:
    status = Path("/proc/self/status").read_text()
    return int(re.search(rf"{field}:\s+(\d+) kB", status).group(1)) / 1024


def run_cases(fixtures: Fixtures, cases: list[list[str]]) -> list[str]:
    """The failures among ``cases``: anything but exit 2 with one line within 10 s, or a file
    written; and the process past 500 MB at any time (its peak bounds each case's)."""
    before = _stat(fixtures.root)
    failures = []
    warm_kernel_cache()
    _reset_peak_rss()
    start_mb = _status_mb("VmRSS")
    for argv in cases:
        started = time.monotonic()
        outcome = run_cli(argv)
        elapsed = time.monotonic() - started
        lines = outcome.stderr.strip().splitlines()
        ok = (outcome.code == 2 and len(lines) == 1 and lines[0].startswith("walktune: error: ")
              and "Traceback" not in outcome.stderr and not CONTROL.search(outcome.stderr + outcome.stdout)
              and elapsed < MAX_CASE_S)
        written = _tree(fixtures.outputs)
        for name in written:
            target = fixtures.outputs / name
            shutil.rmtree(target) if target.is_dir() else target.unlink(missing_ok=True)
        if not ok or written:
            failures.append(f"{argv}: code {outcome.code} after {elapsed:.1f} s, wrote {written}, "
                            f"stderr {outcome.stderr.strip()[-600:]!r}")
    assert not Path("/tmp/walktune-pwned").exists(), "a YAML tag ran a command"
    peak_mb = _peak_rss_mb()
    print(f"test process: {start_mb:.0f} MB before the cases, peak over them {peak_mb:.0f} MB")
    if peak_mb >= max(MAX_PEAK_MB, start_mb + MAX_GROWTH_MB):
        failures.append(f"the test process peaked at {peak_mb:.0f} MB over the cases, from {start_mb:.0f} MB "
                        f"(at most {MAX_PEAK_MB:.0f} MB, or {MAX_GROWTH_MB:.0f} MB more than before them)")
    changed = sorted(set(_stat(fixtures.root)) ^ set(before))
    failures += [f"changed or created {name}" for name, *_ in changed if not name.endswith(("-wal", "-shm"))]
    return failures


def test_every_bad_option_and_input_file_is_one_line_and_exit_2(fixtures: Fixtures) -> None:
    cases = [*option_cases(fixtures), *file_cases(fixtures)]
    failures = run_cases(fixtures, cases)
    print(f"{len(cases)} bad inputs, {len(failures)} failures")
    assert len(cases) >= 300
    assert not failures, f"{len(failures)} of {len(cases)} bad inputs were not refused cleanly:\n" + "\n".join(failures)


def test_every_broken_study_file_and_campaign_manifest_is_one_line_and_exit_2(fixtures: Fixtures) -> None:
    cases = list(stored_file_cases(fixtures))
    failures = run_cases(fixtures, cases)
    print(f"{len(cases)} broken stored files, {len(failures)} failures")
    assert not failures, f"{len(failures)} of {len(cases)} broken files were not refused cleanly:\n" + "\n".join(failures)
