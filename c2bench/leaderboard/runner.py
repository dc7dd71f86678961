"""Run an experiment's sweep: one ``c2 run`` subprocess per planned run.

The layout under ``OUT`` is :mod:`c2bench.leaderboard.experiment`'s; each run directory also
gets ``bench.log``, that run's stdout and stderr appended per attempt. The sweep holds
``OUT``'s lock (:meth:`c2bench.rundir.RunDirectory.lock`) for its life, so a second
``c2 bench run`` on the same ``OUT`` stops at once, naming the holder's PID.

A complete run (``summary.json`` says so) is skipped; a run whose directory holds a
``config.json`` is continued with ``--resume`` (from its checkpoint), any other is started.
Rerunning the same command therefore completes a sweep. Each subprocess gets
``OMP_NUM_THREADS=1`` and ``MKL_NUM_THREADS=1``: parallel runs that each spawn a thread per
core oversubscribe the CPUs (and can hang). The plug-in modules of the sweep's own command
(``c2 --import MODULE bench run ...``: ``imports``) reach every child as ``--import=MODULE``, so
a method or env they register is known to the runs as it was to the sweep's checks; the
children run in the sweep's working folder, where ``--import`` finds a module of that folder.

Progress: a line when a run starts, one per finished design iteration (read from the run's
``designs.jsonl`` through :class:`~c2bench.rundir.RunDirectory`) and one when a run ends.

Interruption: the first SIGINT or SIGTERM stops launching queued runs and sends SIGINT to the
running ones, which stop at their next checkpoint (exit 130); the sweep waits for them and
raises :class:`SweepInterrupted`. A second signal kills them (SIGKILL), which loses at most
the episode in progress. The children run in their own sessions, so a Ctrl-C in the terminal
reaches them only through the sweep, once.

Shared prefixes (``share_prefixes``, ``c2 bench run --share-prefixes``; off by default): the
runs that share their initial-design phase train it once and branch from its checkpoint
(:mod:`c2bench.leaderboard.prefixes`); the phases run first, through the same launcher, then
every run as without the option.

Launchers: ``local`` runs up to ``workers`` subprocesses at a time; ``ray`` submits each run
as a ``ray.remote(num_cpus=1)`` task that executes the same command on a Ray cluster
(``ray.init(address="auto")`` when ``RAY_ADDRESS`` is set, else a local Ray instance); on a
cluster ``OUT`` must be on a file system that every node shares.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import IO, Any, Literal

from c2bench.exit_codes import EXIT_INTERRUPTED, EXIT_LOCKED
from c2bench.leaderboard.experiment import EXPERIMENT_JSON, Experiment, RunSpec, plan_runs
from c2bench.rundir import (
    BENCH_LOG,
    RunDataError,
    RunDirectory,
    RunLockedError,
    atomic_write_text,
)

RunStatus = Literal["complete", "partial", "missing"]
LAUNCHERS = ("local", "ray")
ORDERS = ("plan", "seed")  # the order runs start in (see run_experiment)
LOG_NAME = BENCH_LOG  # each run's log (the run directory's name for it)
THREAD_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
POLL_S = 0.5


def default_base_command() -> list[str]:
    """The ``c2`` program of the interpreter running this code (evaluated on the worker)."""
    return [sys.executable, "-m", "c2bench.cli"]


def run_status(run_dir: Path) -> RunStatus:
    """``complete`` (its summary says so), ``partial`` (it holds a config.json) or ``missing``."""
    directory = RunDirectory(run_dir)
    if directory.is_complete():
        return "complete"
    return "partial" if directory.exists() else "missing"


class SweepInterrupted(Exception):
    """The sweep stopped on a signal; ``results`` holds the runs that ended (130: stopped)."""

    def __init__(self, signal_name: str, results: list[RunResult], not_started: int) -> None:
        super().__init__(signal_name)
        self.results = results
        self.not_started = not_started


@dataclass(frozen=True)
class RunResult:
    """How one executed run ended."""

    spec: RunSpec
    returncode: int
    seconds: float

    @property
    def ok(self) -> bool:
        return self.returncode == 0

    @property
    def log_path(self) -> Path:
        return RunDirectory(self.spec.run_dir).bench_log

    def verdict(self) -> str:
        if self.ok:
            return "ok"
        if self.returncode == EXIT_INTERRUPTED:
            return "stopped at its last checkpoint (exit 130)"
        why = ": locked by another process" if self.returncode == EXIT_LOCKED else ""
        return f"FAILED (exit {self.returncode}{why}, see {self.log_path})"


# ----------------------------------------------------------------------------- one run
@dataclass
class _Process:
    """A launched ``c2 run`` and its log."""

    spec: RunSpec
    popen: subprocess.Popen
    log: IO[str]
    start: float = field(default_factory=time.monotonic)

    def finish(self) -> RunResult:
        returncode = self.popen.wait()
        self.log.write(f"=== exit status {returncode}\n")
        self.log.close()
        return RunResult(self.spec, returncode, time.monotonic() - self.start)


def child_base_command(
    base_command: Sequence[str] | None, imports: Sequence[str] = ()
) -> list[str]:
    """The ``c2`` program of a child run: ``base_command`` (default
    :func:`default_base_command`) and an ``--import=MODULE`` per plug-in module."""
    return [*(base_command or default_base_command()), *(f"--import={m}" for m in imports)]


def _launch(spec: RunSpec, base_command: Sequence[str] | None, imports: Sequence[str]) -> _Process:
    spec.run_dir.mkdir(parents=True, exist_ok=True)
    # --resume only continues a run that exists: c2 run refuses it on an empty directory.
    cmd = spec.command(
        child_base_command(base_command, imports), RunDirectory(spec.run_dir).exists()
    )
    log = open(RunDirectory(spec.run_dir).bench_log, "a")  # noqa: SIM115 - closed by finish()
    stamp = datetime.now(timezone.utc).isoformat(timespec="seconds")
    log.write(f"\n=== {stamp} {subprocess.list2cmdline(cmd)}\n")
    log.flush()
    popen = subprocess.Popen(
        cmd,
        stdout=log,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        env={**os.environ, **THREAD_ENV},
        start_new_session=True,  # signals reach it from the sweep only, exactly once
    )
    return _Process(spec, popen, log)


def execute_run(
    spec: RunSpec, base_command: Sequence[str] | None = None, imports: Sequence[str] = ()
) -> RunResult:
    """Run one ``c2 run`` to its end (a Ray task's body). A ``KeyboardInterrupt`` (Ray's
    cancellation) is passed on to the run as SIGINT, and the run's checkpointed exit awaited."""
    process = _launch(spec, base_command, imports)
    try:
        process.popen.wait()
    except KeyboardInterrupt:
        process.popen.send_signal(signal.SIGINT)
    return process.finish()


# ----------------------------------------------------------------------------- progress
def _number(value: object) -> str:
    """A return for a progress line (whatever a damaged record holds, it prints)."""
    return f"{value:.1f}" if isinstance(value, int | float) else repr(value)


class ProgressMonitor:
    """Echoes each design iteration that a running run finishes, read from its run directory."""

    def __init__(self, echo: Callable[[str], None]) -> None:
        self.echo = echo
        self._seen: dict[Path, int] = {}
        self._stamp: dict[Path, tuple[int, int]] = {}
        self._totals: dict[Path, int | None] = {}

    def start(self, spec: RunSpec) -> None:
        """Remember what the run already has (a resumed run's old iterations are not news)."""
        self._seen[spec.run_dir] = len(self._records(spec.run_dir) or [])

    def poll(self, specs: Sequence[RunSpec]) -> None:
        for spec in specs:
            records = self._records(spec.run_dir, only_if_changed=True)
            if records is None:
                continue
            seen = min(self._seen.get(spec.run_dir, 0), len(records))  # resume truncates
            total = self._total(spec.run_dir)
            for record in records[seen:]:
                i = record["iteration"]
                pop = record.get("eval_return_population")
                self.echo(
                    f"  {spec.label}: iteration {i} done ({record['source']}), eval return "
                    f"{_number(record['eval_return'])}"
                    + ("" if pop is None else f", population {_number(pop)}")
                    + (f"; {i + 1} of {total} iterations" if total else "")
                )
            self._seen[spec.run_dir] = len(records)

    def _records(self, run_dir: Path, only_if_changed: bool = False) -> list[dict] | None:
        directory = RunDirectory(run_dir)
        try:
            st = directory.designs.stat()
        except FileNotFoundError:
            return []
        stamp = (st.st_mtime_ns, st.st_size)
        if only_if_changed and self._stamp.get(run_dir) == stamp:
            return None
        try:
            records = directory.read_designs()
        except RunDataError:
            return None  # a line being written: read it at the next poll
        self._stamp[run_dir] = stamp
        return records

    def _total(self, run_dir: Path) -> int | None:
        if self._totals.get(run_dir) is None:
            try:
                self._totals[run_dir] = int(
                    RunDirectory(run_dir).read_config()["design_iterations"]
                )
            except (RunDataError, KeyError, TypeError, ValueError):
                self._totals[run_dir] = None
        return self._totals[run_dir]


# ----------------------------------------------------------------------------- signals
class _Stop:
    """Counts SIGINT/SIGTERM while installed (the first stops launching, the second kills)."""

    def __init__(self) -> None:
        self.count = 0
        self.name = ""

    def __call__(self, signum: int, frame: object) -> None:
        self.count += 1
        self.name = self.name or signal.Signals(signum).name


@contextmanager
def _stop_on_signals() -> Iterator[_Stop]:
    stop = _Stop()
    if os.name != "posix" or not _in_main_thread():
        yield stop  # signal handlers can only be set from the main thread
        return
    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _in_main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


# ----------------------------------------------------------------------------- launchers
def run_local(
    specs: Sequence[RunSpec],
    workers: int | None,
    base_command: Sequence[str] | None,
    monitor: ProgressMonitor,
    stop: _Stop,
    on_done: Callable[[RunResult], None],
    imports: Sequence[str] = (),
) -> tuple[list[RunResult], int]:
    """Execute ``specs``, at most ``workers`` (default: CPU count) at a time, until done or
    stopped; returns the results and how many queued runs were never started."""
    queue = deque(specs)
    running: list[_Process] = []
    results: list[RunResult] = []
    signalled = killed = False
    limit = workers or os.cpu_count() or 1
    try:
        while running or (queue and not stop.count):
            while queue and len(running) < limit and not stop.count:
                spec = queue.popleft()
                monitor.start(spec)
                running.append(_launch(spec, base_command, imports))
                monitor.echo(f"  {spec.label}: started")
            if stop.count and not signalled:
                signalled = True
                for process in running:
                    process.popen.send_signal(signal.SIGINT)
            if stop.count > 1 and not killed:
                killed = True
                for process in running:
                    process.popen.kill()
            time.sleep(POLL_S)
            monitor.poll([p.spec for p in running])
            for process in [p for p in running if p.popen.poll() is not None]:
                running.remove(process)
                result = process.finish()
                results.append(result)
                on_done(result)
    finally:
        for process in running:  # only on an unexpected error: leave no orphan behind
            process.popen.kill()
            process.finish()
    return results, len(queue)


def run_ray(
    specs: Sequence[RunSpec],
    base_command: Sequence[str] | None,
    monitor: ProgressMonitor,
    stop: _Stop,
    on_done: Callable[[RunResult], None],
    imports: Sequence[str] = (),
) -> tuple[list[RunResult], int]:
    """Execute ``specs`` as Ray tasks of one CPU each (Ray is an optional dependency)."""
    try:
        import ray
    except ImportError as err:
        raise RuntimeError("--launcher ray needs Ray: pip install 'c2-codesign[ray]'") from err
    if not ray.is_initialized():
        ray.init(address="auto" if os.environ.get("RAY_ADDRESS") else None)
    task = ray.remote(num_cpus=1)(execute_run)
    pending = {task.remote(spec, base_command, list(imports)): spec for spec in specs}
    for spec in specs:
        monitor.start(spec)
    results: list[RunResult] = []
    cancelled = False
    not_started = 0
    while pending:
        if stop.count and not cancelled:
            cancelled = True
            for ref in pending:  # queued tasks are dropped, running ones get KeyboardInterrupt
                ray.cancel(ref)
        done, _ = ray.wait(list(pending), num_returns=1, timeout=POLL_S)
        monitor.poll(list(pending.values()))
        for ref in done:
            pending.pop(ref)
            try:
                result = ray.get(ref)
            except ray.exceptions.TaskCancelledError:
                not_started += 1
                continue
            results.append(result)
            on_done(result)
    return results, not_started


def _check_in_sweep(what: str, chosen: Sequence[Any] | None, swept: set[Any]) -> None:
    """Refuse a selected seed or method that none of the selected groups runs."""
    missing = sorted(set(chosen or ()) - swept)
    if missing:
        raise ValueError(f"{what}(s) {missing} not in the sweep; its {what}s are {sorted(swept)}")


def select_runs(
    experiment: Experiment,
    out: Path,
    *,
    groups: Sequence[str] | None = None,
    seeds: Sequence[int] | None = None,
    methods: Sequence[str] | None = None,
    order: str = "plan",
) -> list[RunSpec]:
    """The runs of ``experiment`` under ``out`` that ``groups``, ``seeds`` and ``methods``
    select (all where None), in ``order`` (see :func:`run_experiment`).

    Raises:
        ValueError: an unknown order or group, or a seed or method none of the groups runs.
    """
    if order not in ORDERS:
        raise ValueError(f"order {order!r} must be one of {ORDERS}")
    names = [g.name for g in experiment.groups]
    unknown = sorted(set(groups or ()) - set(names))
    if unknown:
        raise ValueError(f"unknown group(s) {unknown}; the experiment has {names}")
    chosen = [g for g in experiment.groups if not groups or g.name in groups]
    _check_in_sweep("seed", seeds, {s for g in chosen for s in g.seeds})
    _check_in_sweep("method", methods, {m for g in chosen for m in g.methods})
    specs = [
        s
        for s in plan_runs(experiment, Path(out))
        if (not groups or s.group in groups)
        and (not seeds or s.seed in seeds)
        and (not methods or s.method in methods)
    ]
    if order == "seed":
        specs.sort(key=lambda spec: spec.seed)  # stable: plan order within a seed
    return specs


def run_experiment(
    experiment: Experiment,
    out: Path,
    *,
    workers: int | None = None,
    launcher: str = "local",
    base_command: Sequence[str] | None = None,
    groups: Sequence[str] | None = None,
    seeds: Sequence[int] | None = None,
    methods: Sequence[str] | None = None,
    order: str = "plan",
    imports: Sequence[str] = (),
    echo: Callable[[str], None] = print,
    share_prefixes: bool = False,
) -> list[RunResult]:
    """Run every run of ``experiment`` (of ``groups``, ``seeds`` and ``methods`` only, if
    given) that is not complete, in the order of :func:`plan_runs` (``order="plan"``) or seed by seed
    (``order="seed"``: every run's seed 0, then every seed 1, each in plan order).

    Writes ``out/experiment.json``, skips complete runs, resumes partial ones, and returns the
    results of the runs it executed (failures included: one failing run stops no other).
    ``imports``: plug-in modules every child run imports first (``c2 --import MODULE``), those
    that registered the experiment's methods or envs in this process. ``share_prefixes``:
    train each shared initial-design phase once and branch the runs not yet started from it
    (:mod:`c2bench.leaderboard.prefixes`).

    Raises:
        RunLockedError: another process runs a sweep in ``out``.
        SweepInterrupted: SIGINT or SIGTERM arrived; the running runs were stopped.
        ValueError: an unknown launcher, order or group, or a seed or method that none of the
            groups runs.
    """
    if launcher not in LAUNCHERS:
        raise ValueError(f"launcher {launcher!r} must be one of {LAUNCHERS}")
    out = Path(out)
    specs = select_runs(experiment, out, groups=groups, seeds=seeds, methods=methods, order=order)
    with RunDirectory(out).lock():
        atomic_write_text(out / EXPERIMENT_JSON, json.dumps(experiment.to_dict(), indent=2) + "\n")
        status = [run_status(spec.run_dir) for spec in specs]
        todo = [spec for spec, st in zip(specs, status, strict=True) if st != "complete"]
        counts = {s: status.count(s) for s in ("complete", "partial", "missing")}
        echo(
            f"{experiment.name}: {len(specs)} runs, {counts['complete']} complete (skipped), "
            f"{counts['partial']} to resume, {counts['missing']} to start ({launcher} launcher)"
        )
        done = 0

        def on_done(result: RunResult) -> None:
            nonlocal done
            done += 1
            minutes = result.seconds / 60
            echo(
                f"[{done}/{len(todo)}] {result.spec.label}: {result.verdict()} in {minutes:.1f} min"
            )

        monitor = ProgressMonitor(echo)
        with _stop_on_signals() as stop:
            if share_prefixes:
                launch = _launcher(launcher, workers, base_command, monitor, stop, imports)
                _share_prefixes(experiment, todo, launch, echo)
                if stop.count:
                    raise SweepInterrupted(stop.name, [], len(todo))
            if launcher == "ray":
                results, not_started = run_ray(todo, base_command, monitor, stop, on_done, imports)
            else:
                results, not_started = run_local(
                    todo, workers, base_command, monitor, stop, on_done, imports
                )
        if stop.count:
            raise SweepInterrupted(stop.name, results, not_started)
        return results


# ----------------------------------------------------------------------------- shared prefixes
_Launch = Callable[[Sequence[RunSpec], Callable[[RunResult], None]], tuple[list[RunResult], int]]


def _launcher(
    launcher: str,
    workers: int | None,
    base_command: Sequence[str] | None,
    monitor: ProgressMonitor,
    stop: _Stop,
    imports: Sequence[str],
) -> _Launch:
    """The sweep's launcher as ``launch(specs, on_done)``."""
    if launcher == "ray":
        return lambda specs, done: run_ray(specs, base_command, monitor, stop, done, imports)
    return lambda specs, done: run_local(specs, workers, base_command, monitor, stop, done, imports)


def _share_prefixes(
    experiment: Experiment, todo: Sequence[RunSpec], launch: _Launch, echo: Callable[[str], None]
) -> None:
    """Run the donors' initial-design phases and branch the unstarted runs of each sharing
    set from them (:mod:`c2bench.leaderboard.prefixes`); a set that cannot share runs from
    scratch, as without the option."""
    from dataclasses import asdict

    from c2bench.leaderboard.prefixes import PhaseRunSpec, branch_run, phase_end, sharing_sets
    from c2bench.profiles import resolve_run

    settings = {}
    for spec in todo:
        group = experiment.group(spec.group)
        settings[spec.run_dir] = resolve_run(
            spec.env_id,
            spec.method,
            spec.profile,
            spec.seed,
            overrides=group.config_overrides(spec.method),
            env_kwargs=group.env_kwargs,
        )
    sets = sharing_sets([(s, settings[s.run_dir].config.to_dict()) for s in todo])
    plans = []  # (donor, branches, iterations)
    for donor, *others in sets:
        branches = [s for s in others if run_status(s.run_dir) == "missing"]
        if branches:
            plans.append((donor, branches, settings[donor.run_dir].config.n_initial_designs))
    phases = [
        PhaseRunSpec(**asdict(donor), iterations=n)
        for donor, _, n in plans
        if not phase_end(donor.run_dir, n) and not _past(donor.run_dir, n)
    ]
    if phases:
        echo(f"shared prefixes: {len(phases)} initial-design phase(s) to train first")

        def on_done(result: RunResult) -> None:
            echo(f"  {result.spec.label}: {result.verdict()} in {result.seconds / 60:.1f} min")

        launch(phases, on_done)
    for donor, branches, n in plans:
        if not phase_end(donor.run_dir, n):
            echo(f"  {donor.label}: its initial-design phase is not at hand: no branches")
            continue
        for spec in branches:
            try:
                branch_run(donor.run_dir, settings[spec.run_dir], spec.run_dir)
            except (ValueError, OSError, RunDataError, RunLockedError) as err:
                echo(f"  {spec.label}: not branched ({err}): it runs from scratch")
                continue
            echo(f"  {spec.label}: branched from {donor.label} after {n} initial designs")


def _past(run_dir: Path, iterations: int) -> bool:
    """Whether a run already recorded ``iterations`` design rows (or cannot be read): its
    phase's end is no longer its checkpoint, so no phase child is launched for it."""
    directory = RunDirectory(run_dir)
    if not directory.exists():
        return False
    try:
        return len(directory.read_designs()) >= iterations
    except RunDataError:
        return True
