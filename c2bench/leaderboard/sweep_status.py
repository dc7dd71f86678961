"""How far a sweep is, and how long the rest will take at the pace its complete runs measured.

``c2 bench run FILE --out DIR --dry-run`` prints :func:`describe_status`: one line per
selected run (complete, partial with its finished design iterations, or not started) and the
time left. It reads only (no lock, nothing written), so it can run beside the sweep itself.

The estimate uses the ``wall_time_s`` of each design iteration in ``designs.jsonl``: a run
left at iteration ``k`` needs the mean time, over the complete runs of the same group, env and
method, of iterations ``k`` to the end (initial designs train longer than later ones, so the
iterations are not interchangeable). Where that method has no complete run yet, the complete
runs of the other methods of its group and env stand in, then the same method's runs on the
same env in other groups, then any complete run on the env, then any complete run of the
same profile (another env: the same schedule, at that env's pace); where there is none, the
run's time is unknown and said so, and the total counts only the runs it could time ("at
least"), or is itself "unknown" when it could time none. The complete runs' times include whatever ran beside
them (the other workers of their sweep), so the estimate holds for a sweep run the same way.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from c2bench.leaderboard.experiment import Experiment, RunSpec
from c2bench.leaderboard.runner import RunStatus, run_status, select_runs
from c2bench.leaderboard.stats import count
from c2bench.rundir import RunDataError, RunDirectory


@dataclass(frozen=True)
class RunProgress:
    """One run of a sweep and how far it is."""

    spec: RunSpec
    status: RunStatus
    iteration_s: tuple[float, ...]  # wall time of each finished design iteration, in order
    readable: bool = True  # False: its designs.jsonl could not be read (being written, damaged)

    @property
    def done(self) -> int:
        return len(self.iteration_s)


def sweep_status(
    experiment: Experiment,
    out: Path | str,
    *,
    groups: Sequence[str] | None = None,
    seeds: Sequence[int] | None = None,
    methods: Sequence[str] | None = None,
    order: str = "plan",
) -> list[RunProgress]:
    """The progress of every run :func:`~c2bench.leaderboard.runner.select_runs` selects.

    Raises:
        ValueError: as :func:`~c2bench.leaderboard.runner.select_runs`.
    """
    specs = select_runs(
        experiment, Path(out), groups=groups, seeds=seeds, methods=methods, order=order
    )
    return [_progress(spec) for spec in specs]


def _progress(spec: RunSpec) -> RunProgress:
    status = run_status(spec.run_dir)
    if status == "missing":
        return RunProgress(spec, status, ())
    try:
        records = RunDirectory(spec.run_dir).read_designs()
    except RunDataError:
        return RunProgress(spec, status, (), readable=False)
    return RunProgress(spec, status, tuple(float(r.get("wall_time_s") or 0.0) for r in records))


def seconds_left(
    runs: Sequence[RunProgress], timed: Sequence[RunProgress] | None = None
) -> dict[str, float | None]:
    """Per run label, the estimated seconds it still needs (0 for a complete run, None where
    no complete run on its env measured the pace).

    Args:
        runs: the runs to time.
        timed: the runs whose complete ones set the pace (default: ``runs``), e.g. the whole
            sweep's where ``runs`` are the ones a selection left.
    """
    complete = [
        r
        for r in (runs if timed is None else timed)
        if r.status == "complete" and r.readable and r.done
    ]
    left: dict[str, float | None] = {}
    for run in runs:
        if run.status == "complete":
            left[run.spec.label] = 0.0
            continue
        pace = next((p for p in _pace_candidates(complete, run.spec) if p), [])
        start = run.done if run.readable else 0
        left[run.spec.label] = (
            float(np.mean([sum(c.iteration_s[start:]) for c in pace])) if pace else None
        )
    return left


def _pace_candidates(complete: list[RunProgress], spec: RunSpec) -> list[list[RunProgress]]:
    """The complete runs that can time ``spec``, the closest first: its group, env and method;
    its group and env; its env and method in any group; its env; its profile on any env."""
    env = [c for c in complete if c.spec.env_id == spec.env_id]
    group = [c for c in env if c.spec.group == spec.group]
    return [
        [c for c in group if c.spec.method == spec.method],
        group,
        [c for c in env if c.spec.method == spec.method],
        env,
        [c for c in complete if c.spec.profile == spec.profile],
    ]


def describe_status(
    runs: Sequence[RunProgress], timed: Sequence[RunProgress] | None = None, workers: int = 1
) -> list[str]:
    """Lines for the terminal: one per run, then the totals and the time left
    (:func:`seconds_left`; ``workers``: the parallel runs the wall-clock estimate assumes)."""
    left = seconds_left(runs, timed)
    lines = []
    for run in runs:
        label, eta = run.spec.label, left[run.spec.label]
        rest = "" if eta is None else f"; about {eta / 60:.0f} min left"
        if run.status == "complete":
            took = f"{run.done} iterations, {sum(run.iteration_s) / 60:.0f} min"
            lines.append(
                f"  {label}: complete ({took if run.readable else 'designs.jsonl unreadable'})"
            )
        elif run.status == "partial":
            done = (
                f"{count(run.done, 'iteration')} done"
                if run.readable
                else "designs.jsonl unreadable"
            )
            lines.append(f"  {label}: partial, {done}{rest or '; time left unknown'}")
        else:
            lines.append(f"  {label}: not started{rest or '; time unknown'}")
    counts = {s: sum(r.status == s for r in runs) for s in ("complete", "partial", "missing")}
    known = [s for s in left.values() if s is not None]
    unknown = [r.spec.label for r in runs if left[r.spec.label] is None]
    hours = sum(known) / 3600
    total = (
        f"{len(runs)} runs: {counts['complete']} complete, {counts['partial']} partial, "
        f"{counts['missing']} not started; left: "
    )
    timed_left = [r for r in runs if r.status != "complete" and left[r.spec.label] is not None]
    if unknown and not timed_left:
        # Nothing left could be timed: no number (a 0.0 would read as "done").
        return [
            *lines,
            total + f"unknown: no complete run of their env or profile times the {len(unknown)} "
            "runs left yet (the estimate follows the first complete run; --timed-by DIR times "
            "them by another sweep's, e.g. a committed one)",
        ]
    total += ("at least " if unknown else "") + f"about {hours:.1f} run-hours"
    if workers > 1:
        total += f" (about {hours / workers:.1f} h with {workers} workers)"
    if unknown:
        total += f", and {len(unknown)} runs not timed: no complete run of their env or profile"
    return [*lines, total]
