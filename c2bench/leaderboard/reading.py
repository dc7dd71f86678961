"""Reading the run directories under a report root, and checking them.

A run directory is any folder under the root that holds a run's files (found through
:class:`~c2bench.rundir.RunDirectory`, which alone knows the format); its group is the
experiment group whose folder it sits in (``runs/GROUP/...``), else ``""``. Nothing is
trusted: every problem below is returned as a :class:`Problem`, listed by the report under
"Problems" and on stderr (``c2 bench report --strict`` makes them errors), and never pooled
or dropped without a word.

==============  ==============================================================================
kind            what, and what the report does with the run
==============  ==============================================================================
bad-experiment  the sweep's ``experiment.json`` does not load: the runs are read without it
bad-config      ``config.json`` missing, not a JSON object, or without a valid env_id, method,
                seed and schedule (:data:`_SCHEDULE_KEYS`): the run is left out of the tables
outside         the run folder is a symbolic link, or a file or folder in it leads outside it
                (:meth:`~c2bench.rundir.RunDirectory.check_contained`): left out, never read
malformed       a line of ``designs.jsonl`` / a row of ``episodes.csv`` / ``summary.json``
                that does not parse or lacks a key (named by file and line): left out
non-finite      a NaN or infinite return or env-step count (named by file and line): left out
duplicate       two run directories with the same group, task (env and env arguments), method
                and seed: the one at the sweep's own path is kept where there is one, the
                others are left out
mixed-budget    runs of one group and task with different profiles or budgets
                (:data:`BUDGET_KEYS`): each budget gets its own table, never one pooled table
==============  ==============================================================================

A run whose files all read is then cross-checked: its place against ``config.json``, the
files against each other and against the experiment
(:mod:`~c2bench.leaderboard.consistency`, whose table lists those kinds); each disagreement is
a problem of its own kind, and the run is left out of every table.
"""

from __future__ import annotations

import json
import os
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from c2algos.codesign.config import saved_values
from c2algos.codesign.records import DesignRecord, EpisodeRecord, SummaryRecord
from c2bench.leaderboard.consistency import KINDS, Finding, check_run
from c2bench.leaderboard.experiment import EXPERIMENT_JSON, Experiment, run_dir_for
from c2bench.rundir import RunDataError, RunDirectory, finite

PROBLEM_KINDS = (
    "bad-experiment",
    "bad-config",
    "outside",
    "malformed",
    "non-finite",
    "duplicate",
    "mixed-budget",
    *KINDS,
)

BUDGET_KEYS = (
    "profile",
    "episode_length",
    "design_iterations",
    "n_initial_designs",
    "initial_episodes",
    "episodes_per_design",
    "ind_updates_per_episode",
    "pop_updates_per_episode",
    "eval_episodes",
    "env_kwargs",
    "initial_designs",
    "design_sequence",
)
"""Config keys that runs pooled into one table must share: what and how much each run did."""


@dataclass(frozen=True)
class Problem:
    """Something wrong with a run directory (``kind`` is one of :data:`PROBLEM_KINDS`)."""

    kind: str
    path: Path
    message: str

    def text(self, root: Path | None = None) -> str:
        where = self.path
        if root is not None and self.path.is_relative_to(root):
            where = self.path.relative_to(root)
        return f"[{self.kind}] {where.as_posix()}: {self.message}"


@dataclass
class RunRecord:
    """One checked run directory: its config, design records, episode rows and summary."""

    run_dir: Path
    group: str
    config: dict[str, Any]
    designs: list[DesignRecord]
    episodes: list[EpisodeRecord]
    summary: SummaryRecord | None

    @property
    def env_id(self) -> str:
        return self.config["env_id"]

    @property
    def method(self) -> str:
        return self.config["method"]

    @property
    def seed(self) -> int:
        return self.config["seed"]

    @property
    def profile(self) -> str:
        return str(self.config.get("profile", "?"))

    @property
    def complete(self) -> bool:
        return self.summary is not None and self.summary.complete

    @property
    def label(self) -> str:
        return "/".join([*filter(None, [self.group]), self.env_id, self.method, f"seed{self.seed}"])

    @property
    def returns(self) -> np.ndarray:
        """``eval_return`` per design iteration, in order."""
        return np.array([float(d.eval_return) for d in self.designs])

    def task_key(self) -> str:
        """The env arguments of the run's task (its ground, mass model, ...), as one comparable
        string (JSON, sorted keys): runs of one env with other arguments are other tasks."""
        return json.dumps(self.config.get("env_kwargs") or {}, sort_keys=True)

    def budget_key(self) -> str:
        """The run's :data:`BUDGET_KEYS` values, as one comparable string."""
        return json.dumps({k: self.config.get(k) for k in BUDGET_KEYS}, sort_keys=True)


def find_run_dirs(root: Path) -> list[Path]:
    """Every folder under ``root``, at any depth, holding a run's config, identity, design
    table, summary or checkpoint: a run folder inside another one's (made before ``c2 run``
    refused it) is read too, never hidden by the outer one, and a folder without a
    ``config.json`` is then a ``bad-config`` problem, not silently skipped."""
    found = []
    for folder, subfolders, _ in os.walk(root):
        directory = RunDirectory(folder)
        subfolders.sort()
        marks = (
            directory.config,
            directory.identity_file,
            directory.designs,
            directory.summary,
            directory.checkpoint,
        )
        if any(p.exists() for p in marks):
            found.append(Path(folder))
        chunks = RunDirectory(Path(folder).parent).chunks  # where folder is a run's checkpoints
        if Path(folder) == chunks.parent and chunks.name in subfolders:
            subfolders.remove(chunks.name)  # a run's episode chunks: thousands of files, no run
        # os.walk lists a link to a folder but never enters it: a run behind one is
        # listed here, and load_run reports it instead of reading it.
        found += [
            Path(folder, s)
            for s in subfolders
            if os.path.islink(os.path.join(folder, s)) and RunDirectory(Path(folder, s)).exists()
        ]
    return sorted(found)


def group_of(root: Path, run_dir: Path, experiment: Experiment | None) -> str:
    """The experiment group whose folder ``runs/GROUP`` holds ``run_dir``, else ``""``."""
    if experiment is None or not experiment.grouped:
        return ""
    try:
        first = run_dir.relative_to(Path(root) / "runs").parts[0]
    except (ValueError, IndexError):
        return ""
    return first if first in {g.name for g in experiment.groups} else ""


def load_run(
    run_dir: Path, group: str = "", root: Path | None = None, experiment: Experiment | None = None
) -> tuple[RunRecord | None, list[Problem]]:
    """Read and check one run directory: the record, or ``None`` and why it is left out.

    Args:
        run_dir: the run directory.
        group: the experiment group it belongs to (:func:`group_of`).
        root: the report root (default: the run directory's parent).
        experiment: the sweep's experiment, against which the run's place and settings are
            checked (:mod:`~c2bench.leaderboard.consistency`).
    """
    directory = RunDirectory(run_dir)
    try:
        directory.check_contained(within=Path(run_dir).parent if root is None else root)
    except RunDataError as err:
        return None, [Problem("outside", directory.root, f"{err}; left out")]
    try:
        config = directory.read_config()
    except RunDataError as err:
        return None, [
            Problem("bad-config", directory.config, f"{_reason(err, directory.config)}; left out")
        ]
    bad = _identity_problem(config)
    if bad:
        return None, [Problem("bad-config", directory.config, f"{bad}; left out")]
    # As on resume, a RunConfig key added after the run was saved counts as what that run did
    # (its legacy value, else its default), so neither the budget check nor the settings line
    # mistakes a run's age for a difference.
    recorded = saved_values(config, defaults=False)  # what the run's files say it did
    config = saved_values(config)
    bad = _schedule_problem(config)
    if bad:
        return None, [Problem("bad-config", directory.config, f"{bad}; left out")]
    problems = []
    try:
        designs = directory.read_designs()
    except RunDataError as err:
        designs = []
        problems.append(
            Problem("malformed", directory.designs, f"{_reason(err, directory.designs)}; left out")
        )
    try:
        episodes = directory.read_episodes()
    except RunDataError as err:
        episodes = []
        problems.append(
            Problem(
                "malformed", directory.episodes, f"{_reason(err, directory.episodes)}; left out"
            )
        )
    try:
        summary = directory.read_summary()
    except RunDataError as err:
        summary = None
        problems.append(
            Problem("malformed", directory.summary, f"{_reason(err, directory.summary)}; left out")
        )
    problems += _value_problems(directory, designs, episodes)
    if not problems:  # cross-checks read values that the checks above vouch for
        root = Path(run_dir).parent if root is None else Path(root)
        found = check_run(
            directory, config, designs, episodes, summary,
            root=root, group=group, experiment=experiment, recorded=recorded,
        )  # fmt: skip
        problems = _capped(found)
    if problems:
        return None, problems
    return RunRecord(Path(run_dir), group, config, designs, episodes, summary), []


def _reason(err: RunDataError, path: Path) -> str:
    """The error's text with ``path`` (which the problem names) cut off, line number kept."""
    text = str(err)
    if not text.startswith(str(path)):
        return text
    rest = text[len(str(path)) :].lstrip(":")
    line, _, tail = rest.partition(":")
    return f"line {line}:{tail}" if line.isdigit() else rest.strip()


def _identity_problem(config: dict[str, Any]) -> str | None:
    for key in ("env_id", "method"):
        if not isinstance(config.get(key), str) or not config[key]:
            return f"{key} = {config.get(key)!r} is not a non-empty string"
    seed = config.get("seed")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        return f"seed = {seed!r} is not an int >= 0"
    return None


# Config keys the cross-checks count with: ints, at least this.
_SCHEDULE_KEYS = {
    "design_iterations": 1,
    "n_initial_designs": 0,
    "initial_episodes": 0,
    "episodes_per_design": 0,
    "eval_episodes": 1,
}


def _schedule_problem(config: dict[str, Any]) -> str | None:
    for key, least in _SCHEDULE_KEYS.items():
        value = config.get(key)
        if not isinstance(value, int) or isinstance(value, bool) or value < least:
            return f"{key} = {value!r} is not an int >= {least}"
    return None


def _value_problems(
    directory: RunDirectory, designs: list[DesignRecord], episodes: list[EpisodeRecord]
) -> list[Problem]:
    """Non-finite numbers, and design records without a number the report needs."""
    found: list[Finding] = []
    for n, record in enumerate(designs, start=1):
        for key in ("eval_return", "env_steps"):
            if key not in record:
                found.append(("malformed", directory.designs, f"line {n}: no {key}"))
            elif not finite(record[key]):
                found.append(
                    ("non-finite", directory.designs, f"line {n}: {key} = {record[key]!r}")
                )
        values = [*(record.get("eval_returns") or []), record.get("eval_return_population", 0.0)]
        if not all(v is None or finite(v) for v in values):
            found.append(("non-finite", directory.designs, f"line {n}: a non-finite eval return"))
    for n, row in enumerate(episodes, start=2):  # line 1 is the header
        for key in ("return", "beta"):
            if row[key] is not None and not finite(row[key]):
                found.append(("non-finite", directory.episodes, f"line {n}: {key} = {row[key]!r}"))
    return _capped(found)


def _capped(found: list[Finding]) -> list[Problem]:
    """The first five findings as problems, and how many more there are."""
    problems = [Problem(kind, path, f"{message}; left out") for kind, path, message in found[:5]]
    if len(found) > 5:  # the first few say enough
        problems.append(Problem(found[5][0], found[5][1], f"and {len(found) - 5} more such"))
    return problems


def read_experiment(root: Path) -> tuple[Experiment | None, list[Problem]]:
    """The sweep's ``experiment.json`` (``None`` without one), or the problem reading it."""
    path = Path(root) / EXPERIMENT_JSON
    if not path.is_file():
        return None, []
    try:
        return Experiment.from_dict(json.loads(path.read_text())), []
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, ValueError) as err:
        message = f"{err}; the runs are read without it (no groups, no planned runs)"
        return None, [Problem("bad-experiment", path, message)]


def read_runs(
    root: Path, experiment: Experiment | None = None
) -> tuple[list[RunRecord], list[Problem]]:
    """Every usable run under ``root`` (sorted by group, env, method, seed) and every problem."""
    root = Path(root)
    runs, problems = [], []
    for run_dir in find_run_dirs(root):
        record, found = load_run(run_dir, group_of(root, run_dir, experiment), root, experiment)
        problems += found
        if record is not None:
            runs.append(record)
    runs, duplicates = _drop_duplicates(root, runs, experiment)
    problems += duplicates + _budget_problems(runs)
    runs.sort(key=lambda r: (r.group, r.env_id, r.method, r.seed, str(r.run_dir)))
    return runs, problems


def _drop_duplicates(
    root: Path, runs: list[RunRecord], experiment: Experiment | None
) -> tuple[list[RunRecord], list[Problem]]:
    by_key: dict[tuple, list[RunRecord]] = defaultdict(list)
    for run in runs:
        by_key[(run.group, run.env_id, run.task_key(), run.method, run.seed)].append(run)
    kept, problems = [], []
    for (group, env_id, _task, method, seed), same in by_key.items():
        if len(same) == 1:
            kept += same
            continue
        own = run_dir_for(root, group, env_id, method, seed).resolve()
        keep = [r for r in same if experiment is not None and r.run_dir.resolve() == own]
        kept += keep
        dirs = ", ".join(f"`{_rel(root, r.run_dir)}`" for r in same)
        for run in same:
            if run not in keep:
                action = (
                    f"left out (the sweep's own is `{_rel(root, keep[0].run_dir)}`)"
                    if keep
                    else "left out, as is every copy: move the wrong ones away"
                )
                problems.append(
                    Problem(
                        "duplicate",
                        run.run_dir,
                        f"{len(same)} run directories for {run.label} ({dirs}); {action}",
                    )
                )
    return kept, problems


def differing_keys(budget_keys: list[str]) -> list[str]:
    """The :data:`BUDGET_KEYS` whose values differ between these :meth:`RunRecord.budget_key`."""
    configs = [json.loads(key) for key in budget_keys]
    return [k for k in BUDGET_KEYS if len({json.dumps(c[k]) for c in configs}) > 1]


def _budget_problems(runs: list[RunRecord]) -> list[Problem]:
    by_table: dict[tuple[str, str, str], dict[str, list[RunRecord]]] = defaultdict(
        lambda: defaultdict(list)
    )
    for run in runs:
        by_table[(run.group, run.env_id, run.task_key())][run.budget_key()].append(run)
    problems = []
    for (group, env_id, _task), budgets in by_table.items():
        if len(budgets) < 2:
            continue
        differ = sorted(differing_keys(list(budgets)))
        sizes = ", ".join(
            f"profile {group_runs[0].profile!r}: {len(group_runs)} run(s)"
            for group_runs in budgets.values()
        )
        where = "/".join(filter(None, [group, env_id]))
        problems.append(
            Problem(
                "mixed-budget",
                Path(os.path.commonpath([r.run_dir for rs in budgets.values() for r in rs])),
                f"the runs of {where} differ in {differ} ({sizes}); each budget gets its "
                "own table, none is pooled",
            )
        )
    return problems


def _rel(root: Path, path: Path) -> str:
    return (path.relative_to(root) if path.is_relative_to(root) else path).as_posix()
