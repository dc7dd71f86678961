"""Shared initial-design phases in a sweep: train them once, branch each method from there.

The first ``n_initial_designs`` iterations of a run take the initial designs: no search runs,
so two methods with the same learners and the same config but for the search's settings
compute the same records there, bit for bit (``c2`` and ``random``; ``coadapt_tb`` and
``coadapt_tp``). With ``c2 bench run --share-prefixes`` the sweep (:mod:`.runner`) trains that
phase once per set of such runs and branches the others from its checkpoint:

1. per (env, seed), the runs to do (of every group: arms of one question that differ only in
   their search, such as ``design_guard``, sit in groups of their own) are split into sets of
   equal :func:`c2algos.codesign.methods.initial_phase_key` (the resolved config without ``method``,
   ``device`` and :data:`~c2algos.codesign.methods.SEARCH_ONLY_KEYS`, plus the method's
   individual and population learners and copy flag, read from its
   :class:`~c2algos.codesign.MethodSpec`: no list of method names);
2. the set's first run in plan order (the donor) runs its phase and stops at the checkpoint
   written after the design row of iteration ``n_initial_designs - 1`` (a child process of
   this module, :func:`main`, ``CoDesignRun.run_until``);
3. every other run of the set that has no directory yet is made from that checkpoint by
   :func:`branch_run` (:meth:`c2bench.rundir.RunDirectory.branch`: the files copied, the
   checkpoint re-stamped for the new run, ``identity.json``'s ``branched_from`` naming the
   donor);
4. every run then runs (or resumes) as in a sweep without the option.

A branch's ``designs.jsonl``, ``episodes.csv`` and ``probe.jsonl`` are those of the same run
from scratch, timings aside (the donor's phase timings are copied: its rows of the phase time
the donor's process); ``tests/test_prefixes.py`` checks it on a real tiny sweep. A set whose
donor is already past its phase (a sweep rerun over finished runs), or whose donor's phase
fails, is run from scratch; so is a set of one. Off by default: without the option a sweep
does what it always did.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from c2algos.codesign.records import TIMING_KEYS
from c2bench.leaderboard.experiment import RunSpec, plan_runs
from c2bench.plugins import load_plugins
from c2bench.rundir import RunDataError, RunDirectory

PREFIX_MODULE = "c2bench.leaderboard.prefixes"


def shares_initial_phase(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether two resolved configs (:meth:`RunConfig.to_dict`) compute the same records in
    their initial-design phase (see the module docstring); ``False`` without one."""
    from c2algos.codesign.methods import initial_phase_key

    if int(a["n_initial_designs"]) < 1 or int(b["n_initial_designs"]) < 1:
        return False
    return initial_phase_key(a) == initial_phase_key(b)


def sharing_sets(configs: Sequence[tuple[RunSpec, dict[str, Any]]]) -> list[list[RunSpec]]:
    """The runs of ``configs`` (each with its resolved config) split into sets that share
    their initial-design phase (same env and seed, equal phase keys, whatever their groups),
    each in the order given, sets of two or more only."""
    from c2algos.codesign.methods import initial_phase_key

    sets: dict[tuple, list[RunSpec]] = {}
    for spec, config in configs:
        if int(config["n_initial_designs"]) < 1:
            continue
        key = (spec.env_id, spec.seed, initial_phase_key(config))
        sets.setdefault(key, []).append(spec)
    return [specs for specs in sets.values() if len(specs) > 1]


def phase_end(run_dir: Path | str, iterations: int) -> bool:
    """Whether ``run_dir``'s newest checkpoint is the one written after the design row of
    iteration ``iterations - 1`` (the end of the initial-design phase), reading only."""
    directory = RunDirectory(run_dir)
    if not directory.exists():
        return False
    try:
        loaded = directory.load_checkpoint()
    except RunDataError:
        return False
    if loaded is None:
        return False
    progress = loaded[0]["progress"]
    return (
        loaded[1]["design_rows"] == iterations
        and progress["iteration"] == iterations
        and progress["episode"] == 0
        and progress["design"] is None
    )


def branch_run(source: Path | str, settings: Any, out: Path | str) -> dict[str, Any]:
    """Make ``out`` a run of ``settings`` (:class:`~c2bench.run_settings.RunSettings`) that
    continues ``source``'s initial-design phase; returns ``identity.json``'s
    ``branched_from``. ``c2 run --resume`` (a sweep) then runs it to its end.

    Raises:
        ValueError: the two configs do not share their initial-design phase, or ``source``'s
            newest checkpoint is not the phase's end (nothing is written).
        FileExistsError, RunDataError, RunLockedError: as
            :meth:`c2bench.rundir.RunDirectory.branch`.
    """
    from c2bench.run_settings import RunSettings

    donor = RunDirectory(source)
    theirs = RunSettings.from_saved(donor.read_config()).config.to_dict()
    mine = settings.config.to_dict()
    if not shares_initial_phase(theirs, mine):
        raise ValueError(
            f"{donor.root} ({theirs['method']}) and the run of {mine['method']} do not share "
            "their initial-design phase (c2algos.codesign.methods.initial_phase_key differs)"
        )
    iterations = int(mine["n_initial_designs"])
    if not phase_end(donor.root, iterations):
        raise ValueError(
            f"{donor.root}: its newest checkpoint is not the end of its initial-design phase "
            f"(after the design row of iteration {iterations - 1}): nothing to branch from"
        )
    note = {"phase": "initial designs", "iterations": iterations}
    return RunDirectory(out).branch(donor, settings.to_dict(), note=note)


@dataclass(frozen=True)
class PhaseRunSpec(RunSpec):
    """A donor's initial-design phase: the run of ``RunSpec`` stopped at the phase's end, as a
    child process of this module (:func:`main`) with the same ``c2 run`` arguments."""

    iterations: int = 0

    @property
    def label(self) -> str:
        return f"{super().label} (initial designs)"

    def command(self, base: list[str], resume: bool) -> list[str]:
        imports = [item for item in base if item.startswith("--import=")]
        run = RunSpec.command(self, [], resume)
        return [sys.executable, "-m", PREFIX_MODULE, "--iterations", str(self.iterations)] + [
            *imports,
            *run,
        ]


def _parser() -> argparse.ArgumentParser:
    """The phase child's arguments: ``--iterations N``, ``--import=M`` and the ``run ...``
    arguments :meth:`RunSpec.command` gives ``c2 run``."""
    parser = argparse.ArgumentParser(prog=f"python -m {PREFIX_MODULE}")
    parser.add_argument("--iterations", type=int, required=True)
    parser.add_argument("--import", dest="imports", action="append", default=[])
    parser.add_argument("command", choices=("run",))
    parser.add_argument("--env", required=True)
    parser.add_argument("--method", required=True)
    parser.add_argument("--profile", required=True)
    parser.add_argument("--seed", type=int, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--device", default="auto")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--resume", action="store_true")
    parser.add_argument("--no-progress", action="store_true")
    parser.add_argument("--override", action="append", default=[])
    parser.add_argument("--env-kwargs", action="append", default=[])
    return parser


def main(argv: list[str] | None = None) -> int:
    """``python -m c2bench.leaderboard.prefixes --iterations N [--import=M] run ARGS``: the
    ``c2 run ARGS`` run (:meth:`RunSpec.command`'s arguments), stopped at the end of its first
    ``N`` design iterations (exit 0 there, 130 on a signal, 2 on bad input or a run already
    past that point, 3 when locked)."""
    import torch

    from c2bench.exit_codes import EXIT_INPUT, EXIT_INTERRUPTED, EXIT_LOCKED
    from c2bench.profiles import parse_assignment, resolve_run
    from c2bench.run import CoDesignRun, Interrupted
    from c2bench.rundir import RunLockedError

    args = _parser().parse_args(argv)
    try:
        load_plugins(args.imports)
        import c2envs  # noqa: F401  (registers the C2 envs)

        torch.set_num_threads(args.threads)
        overrides = dict(parse_assignment(item) for item in args.override)
        env_kwargs = dict(parse_assignment(item, "--env-kwargs") for item in args.env_kwargs)
        settings = resolve_run(
            args.env, args.method, args.profile, args.seed, args.device, overrides, env_kwargs
        )
        run = CoDesignRun(settings, args.out, resume=args.resume, progress=False)
        run.run_until(args.iterations)
    except RunLockedError as err:
        print(f"c2: error: {err}", file=sys.stderr)
        return EXIT_LOCKED
    except (Interrupted, KeyboardInterrupt) as err:  # a signal before the run's handler
        print(f"c2: interrupted ({err or 'SIGINT'})", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (ValueError, FileExistsError, FileNotFoundError, RunDataError) as err:
        print(f"c2: error: {err}", file=sys.stderr)
        return EXIT_INPUT
    print(f"c2: {args.out}: initial-design phase done ({args.iterations} iterations)")
    return 0


if __name__ == "__main__":
    sys.exit(main())


def prefix_savings(out: Path | str) -> dict[str, Any]:
    """What ``--share-prefixes`` would have saved on the sweep in ``out``, from its runs'
    own timing: per sharing set of complete runs, the ``wall_time_s`` of the initial-design
    iterations of every run but the first (the donor trains them once for all). Also checks
    that those runs' records of the phase agree (design rows and their probe rows, timings
    aside, and episode rows): ``mismatched`` lists the sets where they do not.

    Returns ``{"runs", "total_s", "saved_s", "sets", "mismatched"}``: the complete runs
    counted, the wall time of their iterations, what sharing saves of it, and per set its
    labels and seconds saved. The committed ``tenth`` sweep: 98 runs, 57.9 h, 9.8 h saved.
    """
    import json as _json

    from c2bench.leaderboard.experiment import EXPERIMENT_JSON, Experiment
    from c2bench.run_settings import RunSettings

    out = Path(out)
    experiment = Experiment.from_dict(_json.loads((out / EXPERIMENT_JSON).read_text()))
    found = []
    total = 0.0
    for spec in plan_runs(experiment, out):
        directory = RunDirectory(spec.run_dir)
        if not directory.is_complete():
            continue
        designs = directory.read_designs()
        total += sum(float(r["wall_time_s"]) for r in designs)
        config = RunSettings.from_saved(directory.read_config()).config.to_dict()
        found.append((spec, config))

    def phase_records(spec: RunSpec, n: int) -> tuple:
        directory = RunDirectory(spec.run_dir)
        rows = [
            {k: v for k, v in r.items() if k not in TIMING_KEYS} for r in directory.read_designs()
        ]
        probe = directory.probe.read_text().splitlines()[:n] if directory.probe.exists() else []
        probe_rows = [
            {k: v for k, v in _json.loads(p).items() if k not in TIMING_KEYS} for p in probe
        ]
        episodes = [r for r in directory.read_episodes() if int(r["iteration"]) < n]
        return rows[:n], probe_rows, episodes

    sets, mismatched, saved = [], [], 0.0
    for specs in sharing_sets(found):
        n = int(dict(found)[specs[0]]["n_initial_designs"])
        reference = phase_records(specs[0], n)
        seconds = 0.0
        for spec in specs[1:]:
            if phase_records(spec, n) != reference:
                mismatched.append([s.label for s in specs])
            rows = RunDirectory(spec.run_dir).read_designs()[:n]
            seconds += sum(float(r["wall_time_s"]) for r in rows)
        saved += seconds
        sets.append({"runs": [s.label for s in specs], "saved_s": seconds})
    return {
        "runs": len(found),
        "total_s": total,
        "saved_s": saved,
        "sets": sets,
        "mismatched": mismatched,
    }
