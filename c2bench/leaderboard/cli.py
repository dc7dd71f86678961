"""``c2 bench``: run an experiment's sweep and write its leaderboard.

::

    c2 bench run EXPERIMENT_FILE --out DIR [--workers N] [--launcher local|ray] [--group G]...
                 [--seed N]... [--method M]... [--order plan|seed] [--share-prefixes]
    c2 bench report DIR [--no-plots] [--strict] [--complete-only]
    c2 bench retrain DIR [--train-seed N]... [--random-designs K] [--override KEY=VALUE]...

``c2 bench run`` runs every planned run of the experiment file (schema and layout in
:mod:`c2bench.leaderboard.experiment`) as a ``c2 run`` subprocess under ``DIR/runs``, skipping
complete runs and resuming the others, and prints a line per finished design iteration;
``c2 --import MODULE bench run ...`` hands ``--import=MODULE`` on to every run it launches (a
plug-in's methods and envs).
Exit status: 0 all ran, 1 a run failed (after all the others ran), 2 bad input, 3 another
``c2 bench run`` holds ``DIR``, 130 interrupted (Ctrl-C or SIGTERM: queued runs are not
started, running ones stop at a checkpoint; the same command continues). ``c2 bench report``
aggregates whatever run directories exist under ``DIR`` (complete or partial) into
``DIR/LEADERBOARD.md``, ``results.json``, ``results.csv`` and ``plots/``, listing every
problem with the run directories (a file that does not read, a run whose place, files and
experiment disagree: :mod:`~c2bench.leaderboard.consistency`) under "Problems" and on stderr,
each such run left out; with ``--strict`` a problem is an error (exit 1, nothing written);
``--complete-only`` leaves out the runs still in progress; a folder with no run under it is an
error (exit 2, nothing written). ``c2 bench retrain`` trains each complete run's chosen design
from scratch (:mod:`~c2bench.leaderboard.retrain`). Without the ``c2`` script:
``python -m c2bench.leaderboard.cli bench run ...``.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

from c2bench.exit_codes import EXIT_FAILED, EXIT_INPUT, EXIT_INTERRUPTED, EXIT_LOCKED


def add_bench_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``bench run`` / ``bench report`` to ``subparsers``; each sets ``func(args) -> int``."""
    bench = subparsers.add_parser(
        "bench",
        help="benchmark sweeps and the leaderboard",
        description="Run an experiment's sweep of `c2 run` (bench run) and aggregate the run "
        "directories into LEADERBOARD.md, results.json, results.csv and plots (bench report).",
    )
    sub = bench.add_subparsers(dest="bench_command", required=True)
    run = sub.add_parser("run", help="run (or complete) an experiment's sweep")
    run.add_argument("experiment", type=Path, help="experiment file (.toml, .yaml)")
    run.add_argument("--out", type=Path, required=True, help="sweep directory")
    run.add_argument(
        "--workers",
        type=int,
        default=None,
        help="parallel runs of the local launcher (default: CPU count)",
    )
    run.add_argument("--launcher", choices=("local", "ray"), default="local")
    run.add_argument(
        "--group",
        dest="groups",
        action="append",
        default=None,
        metavar="NAME",
        help="run only this group of the experiment file; repeatable",
    )
    run.add_argument(
        "--seed",
        dest="seeds",
        action="append",
        type=int,
        default=None,
        metavar="N",
        help="run only this seed (e.g. seed 0 of every method first); repeatable",
    )
    run.add_argument(
        "--method",
        dest="methods",
        action="append",
        default=None,
        metavar="M",
        help="run only this method's runs (e.g. the arms a question needs first); repeatable",
    )
    run.add_argument(
        "--order",
        choices=("plan", "seed"),
        default="plan",
        help="plan: the file's order (group, env, method, seed); seed: every run's seed 0, "
        "then every seed 1, ... (a sweep stopped early has as many seeds of every method)",
    )
    run.add_argument(
        "--share-prefixes",
        action="store_true",
        help="train each initial-design phase that several methods share (c2 and random, "
        "coadapt_tb and coadapt_tp) once and branch the runs not yet started from its "
        "checkpoint (records as from scratch; c2bench.leaderboard.prefixes)",
    )
    run.add_argument(
        "--dry-run",
        action="store_true",
        help="run nothing: list the selected runs (complete, partial, not started) and the time "
        "left at the pace of the complete runs; reads only, so it can run beside the sweep",
    )
    run.add_argument(
        "--timed-by",
        dest="timed_by",
        action="append",
        type=Path,
        default=[],
        metavar="DIR",
        help="with --dry-run: time the runs also by the complete runs of another sweep "
        "directory of the same experiment (e.g. benchmarks/results/tenth, made on its CPU); "
        "repeatable",
    )
    run.set_defaults(func=_cmd_run)
    report = sub.add_parser("report", help="aggregate the runs under DIR into the leaderboard")
    report.add_argument("dir", type=Path, help="sweep directory (the --out of bench run)")
    report.add_argument("--no-plots", action="store_true", help="tables only")
    report.add_argument(
        "--strict",
        action="store_true",
        help="a problem with a run directory is an error (exit 1, nothing written)",
    )
    report.add_argument(
        "--complete-only",
        action="store_true",
        help="leave out runs still in progress (the report a clone of the complete runs gives)",
    )
    report.set_defaults(func=_cmd_report)
    from c2bench.leaderboard.retrain import add_retrain_parser

    add_retrain_parser(sub)  # bench retrain: c2bench.leaderboard.retrain
    return bench


def _imports(args: argparse.Namespace) -> list[str]:
    """The plug-in modules of ``c2 --import MODULE bench ...`` (none from this module's main)."""
    return list(getattr(args, "imports", None) or [])


def _resume_hint(args: argparse.Namespace) -> str:
    argv = ["c2", *(f"--import={m}" for m in _imports(args)), "bench", "run"]
    argv += [str(args.experiment), "--out", str(args.out)]
    if args.workers is not None:
        argv += ["--workers", str(args.workers)]
    if args.launcher != "local":
        argv += ["--launcher", args.launcher]
    for group in args.groups or ():
        argv += ["--group", group]
    for seed in args.seeds or ():
        argv += ["--seed", str(seed)]
    for method in args.methods or ():
        argv += ["--method", method]
    if args.order != "plan":
        argv += ["--order", args.order]
    if args.share_prefixes:
        argv += ["--share-prefixes"]
    return shlex.join(argv)


def _cmd_run(args: argparse.Namespace) -> int:
    from c2bench.leaderboard.experiment import load_experiment
    from c2bench.leaderboard.runner import SweepInterrupted, run_experiment
    from c2bench.rundir import RunLockedError

    if args.workers is not None and args.workers < 1:
        print("c2 bench run: error: --workers must be >= 1", file=sys.stderr)
        return EXIT_INPUT
    if args.dry_run:
        return _dry_run(args)
    try:
        experiment = load_experiment(args.experiment)
        results = run_experiment(
            experiment,
            args.out,
            workers=args.workers,
            launcher=args.launcher,
            imports=_imports(args),
            share_prefixes=args.share_prefixes,
            **_selection(args),
        )
    except RunLockedError as err:
        print(f"c2 bench run: error: {err}", file=sys.stderr)
        return EXIT_LOCKED
    except SweepInterrupted as err:
        stopped = sum(r.returncode == EXIT_INTERRUPTED for r in err.results)
        print(
            f"\nc2 bench run: interrupted ({err}): {stopped} running run(s) stopped at a "
            f"checkpoint, {err.not_started} not started; resume with: {_resume_hint(args)}",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    except (OSError, ValueError, RuntimeError) as err:  # RuntimeError: Ray missing
        print(f"c2 bench run: error: {err}", file=sys.stderr)
        return EXIT_INPUT
    failed = [r for r in results if not r.ok]
    for r in failed:
        print(f"FAILED {r.spec.label} (exit {r.returncode}): see {r.log_path}", file=sys.stderr)
    ok = len(results) - len(failed)
    print(f"{ok} of {len(results)} runs ok; report: c2 bench report {args.out}")
    return EXIT_FAILED if failed else 0


def _selection(args: argparse.Namespace) -> dict:
    """The part of the sweep ``--group``, ``--seed``, ``--method`` and ``--order`` select."""
    return {
        "groups": args.groups,
        "seeds": args.seeds,
        "methods": args.methods,
        "order": args.order,
    }


def _dry_run(args: argparse.Namespace) -> int:
    from c2bench.leaderboard.experiment import load_experiment
    from c2bench.leaderboard.runner import select_runs
    from c2bench.leaderboard.sweep_status import describe_status, sweep_status

    try:
        experiment = load_experiment(args.experiment)
        selected = select_runs(experiment, args.out, **_selection(args))
    except (OSError, ValueError) as err:
        print(f"c2 bench run: error: {err}", file=sys.stderr)
        return EXIT_INPUT
    print(f"{experiment.name} (dry run: nothing is started)")
    # Every run is read once; the complete ones of the whole sweep time the selected ones.
    everything = {run.spec.label: run for run in sweep_status(experiment, args.out)}
    runs = [everything[spec.label] for spec in selected]
    timed = list(everything.values())
    for other in args.timed_by:  # another sweep's complete runs set the pace too
        if not other.is_dir():
            print(f"c2 bench run: error: --timed-by {other} is not a directory", file=sys.stderr)
            return EXIT_INPUT
        timed += [r for r in sweep_status(experiment, other) if r.status == "complete"]
    workers = args.workers or os.cpu_count() or 1
    lines = describe_status(runs, timed, workers if args.launcher == "local" else 1)
    print("\n".join(lines))
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from c2bench.leaderboard.reading import find_run_dirs
    from c2bench.leaderboard.report import ReportProblems, write_report

    if not args.dir.is_dir():
        print(f"c2 bench report: error: {args.dir} is not a directory", file=sys.stderr)
        return EXIT_INPUT
    if not find_run_dirs(args.dir):
        print(
            f"c2 bench report: error: no runs under {args.dir} (no folder holds a run's "
            "config.json, designs.jsonl or summary.json): nothing written",
            file=sys.stderr,
        )
        return EXIT_INPUT
    try:
        _check_writable(args.dir, plots=not args.no_plots)  # before anything is written
        report = write_report(
            args.dir, plots=not args.no_plots, strict=args.strict, complete_only=args.complete_only
        )
    except ReportProblems as err:
        for problem in err.report.problems:
            print(f"c2 bench report: error: {problem.text(args.dir)}", file=sys.stderr)
        print(f"c2 bench report: {err} (--strict): nothing written", file=sys.stderr)
        return EXIT_FAILED
    except OSError as err:  # a read-only folder, a full disk
        where = f" ({err.filename})" if err.filename else ""
        print(
            f"c2 bench report: error: cannot write the report into {args.dir}: "
            f"{err.strerror or err}{where}",
            file=sys.stderr,
        )
        return EXIT_INPUT
    for problem in report.problems:
        print(f"c2 bench report: problem: {problem.text(args.dir)}", file=sys.stderr)
    partial = [r for r in report.runs if not r.complete]
    print(
        f"{args.dir / 'LEADERBOARD.md'}: {len(report.runs)} runs ({len(partial)} partial"
        + (f": {', '.join(r.label for r in partial)}" if partial else "")
        + f"), {len(report.problems)} problem(s)"
    )
    return 0


def _check_writable(root: Path, *, plots: bool) -> None:
    """Raise ``OSError`` if the report's folders take no file (a read-only folder)."""
    import tempfile

    folders = [root] + ([root / "plots"] if plots and (root / "plots").is_dir() else [])
    for folder in folders:
        try:
            with tempfile.TemporaryFile(dir=folder):
                pass
        except OSError as err:  # named by the folder, not by the probe's random name
            raise OSError(err.errno, err.strerror, str(folder)) from None


def main(argv: list[str] | None = None) -> int:
    """Standalone entry point with ``c2``'s arguments: ``bench run ...``, ``bench report ...``."""
    parser = argparse.ArgumentParser(prog="c2")
    add_bench_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
