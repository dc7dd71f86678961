"""The ``c2`` command line: ``c2 run`` (one co-design run) and ``c2 bench`` (the leaderboard).

Exit codes: 0 done, 2 bad input or an OS error (one line on stderr), 3 the run directory is
held by another process, 130 stopped by SIGINT/SIGTERM after a checkpoint (``--resume``
continues).
"""

from __future__ import annotations

import argparse
import errno
import os
import re
import shlex
import signal
import sys
from importlib import metadata
from pathlib import Path

from c2bench.exit_codes import EXIT_INPUT, EXIT_INTERRUPTED, EXIT_LOCKED
from c2bench.plugins import PLUGIN_GROUPS, load_plugins  # noqa: F401 (public here too)


def _version() -> str:
    try:
        return metadata.version("c2-codesign")
    except metadata.PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "unknown"


def _epilog() -> str:
    from c2algos.codesign import METHODS
    from c2bench.profiles import available_profiles

    methods = "\n".join(f"  {name:<16}{spec.description}" for name, spec in METHODS.items())
    return (
        "envs:\n  any registered env following the c2envs contract, e.g. C2HalfCheetah-v0, "
        "C2Ant-v0,\n  C2Quadruped-v0, or module:EnvId\n"
        f"methods:\n{methods}\n"
        f"profiles:\n  {', '.join(available_profiles())} (or the path of a .toml profile file)\n"
        "config keys (--override KEY=VALUE, VALUE a TOML value):\n"
        f"{_config_help()}\n\n"
        "example:\n  c2 run --env C2HalfCheetah-v0 --method c2 --profile smoke --seed 0 --out runs/demo"
    )


def _config_help() -> str:
    from c2algos.codesign.config import field_docs
    from c2bench.profiles import IDENTITY_KEYS

    return "\n".join(
        f"  {name:<26}{doc}" for name, doc in field_docs().items() if name not in IDENTITY_KEYS
    )


def build_parser() -> argparse.ArgumentParser:
    from c2bench.profiles import DEFAULT_PROFILE

    parser = argparse.ArgumentParser(
        prog="c2",
        description="Robot co-design with concurrent networks (C2) and its baselines.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    parser.add_argument(
        "--import",
        dest="imports",
        action="append",
        default=[],
        metavar="MODULE",
        help="import MODULE first (it may register envs and methods); repeatable",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser(
        "run",
        help="one co-design run (resumable)",
        epilog=_epilog(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    run.add_argument("--env", required=True, help="environment id, e.g. C2HalfCheetah-v0")
    run.add_argument("--method", default="c2", help="co-design method (default: c2)")
    run.add_argument("--profile", default=DEFAULT_PROFILE, help="profile name or .toml path")
    run.add_argument(
        "--seed",
        type=_seed,
        default=0,
        help="seed of every random draw of the run: an integer in [0, 2**32-1] (default 0)",
    )
    run.add_argument(
        "--out",
        default=None,
        help="run directory: a new or empty folder (default: a new runs/ENV-METHOD-seedS-N, "
        "N counting up)",
    )
    run.add_argument("--resume", action="store_true", help="continue the run in --out")
    run.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the run in --out (its files only; a folder holding other files is refused)",
    )
    run.add_argument("--device", default="auto", help="auto, cpu, cuda or cuda:N")
    run.add_argument(
        "--override",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="set a config key (VALUE: a TOML value), repeatable; keys listed below",
    )
    run.add_argument(
        "--env-kwargs",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="an env constructor argument (VALUE: a TOML value), repeatable; saved in "
        "the run's config and used for every env of the run",
    )
    run.add_argument(
        "--threads",
        type=_positive_int,
        default=1,
        help="torch intra-op threads (default 1: fastest for these small networks on a CPU; "
        "resume with the same count to reproduce a run exactly)",
    )
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.set_defaults(func=_cmd_run)
    ev = sub.add_parser(
        "eval",
        help="replay a design of a run with its saved policy (optionally to an MP4)",
        description="Replays the chosen design with its saved policy on the recorded "
        "evaluation seeds and prints the returns. The policy is rebuilt from the run's method and "
        "config and only its weights are read from the SB3 zip (torch.load(weights_only=True)); "
        "the env id and method must be registered (c2 --import MODULE for a plug-in).",
    )
    ev.add_argument("run_dir", type=Path, help="a run directory of c2 run")
    ev.add_argument("--design", default="best", help="best (default) or an iteration number")
    ev.add_argument(
        "--episodes",
        type=_positive_int,
        default=None,
        help="how many episodes: an integer >= 1 (default: the recorded count)",
    )
    ev.add_argument(
        "--video",
        type=Path,
        default=None,
        metavar="PATH",
        help="write the episodes, one after another, into this one MP4 (with a progress bar)",
    )
    ev.add_argument(
        "--video-size",
        default=None,
        metavar="WxH",
        help="frame size of --video (default 320x240; the run's env_kwargs width/height win)",
    )
    ev.add_argument(
        "--video-every",
        type=_positive_int,
        default=None,
        metavar="K",
        help="render every K-th step for --video, played at the env's fps / K (default 2; "
        "1: every step, slower)",
    )
    ev.add_argument("--no-progress", action="store_true", help="no progress bar for --video")
    ev.set_defaults(func=_cmd_eval)
    export = sub.add_parser(
        "export-dataset",
        help="write a run's transitions (D_pop) as a Minari dataset",
        description="Writes every training episode of a run (the design in each observation, "
        "the design iteration in each episode's infos) as a Minari dataset under OUT; load it "
        "with MINARI_DATASETS_PATH=OUT and minari.load_dataset(ID).",
    )
    export.add_argument("run_dir", type=Path, help="a run directory of c2 run")
    export.add_argument("out", type=Path, help="the datasets root folder")
    export.add_argument("--dataset-id", default=None, help="default: c2/ENV-METHOD-seedS-v0")
    export.set_defaults(func=_cmd_export)
    from c2bench.leaderboard.cli import add_bench_parser

    add_bench_parser(sub)
    return parser


def _positive_int(text: str) -> int:
    """``--threads``, ``--episodes``, ...: an integer >= 1 (argparse names the flag in its
    error)."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}")
    return value


def _seed(text: str) -> int:
    """``--seed``: an integer in [0, 2**32-1], NumPy's seed range (argparse names the flag)."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 2**32 - 1:
        raise argparse.ArgumentTypeError(
            f"must be an integer in [0, 2**32-1] (0 to {2**32 - 1}), got {text[:40]!r}"
        )
    return value


def new_run_dir(env_id: str, method: str, seed: int, parent: Path = Path("runs")) -> Path:
    """The first free ``parent/ENV-METHOD-seedS-N`` (N = 1, 2, ...): ``c2 run`` without
    ``--out`` starts a new run there, so the same command can be run again as written."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", f"{env_id}-{method}-seed{seed}")
    n = 1
    while (parent / f"{stem}-{n}").exists():
        n += 1
    return parent / f"{stem}-{n}"


def _resume_command(args: argparse.Namespace) -> str:
    """The ``c2 run ... --resume`` line that continues this run."""
    argv = [*(f"--import={m}" for m in args.imports), "run", "--env", args.env]
    argv += ["--method", args.method, "--profile", args.profile, "--seed", str(args.seed)]
    argv += ["--out", str(args.out), "--device", args.device, "--threads", str(args.threads)]
    argv += [f"--override={item}" for item in args.override]
    argv += [f"--env-kwargs={item}" for item in args.env_kwargs]
    return shlex.join(["c2", *argv, "--resume"])


class _Stopped(BaseException):
    """SIGINT/SIGTERM while ``c2 run`` starts or ends, outside the run's own handler."""


def _stop(signum: int, frame: object) -> None:
    raise _Stopped(signal.Signals(signum).name)


def _cmd_run(args: argparse.Namespace) -> int:
    """``c2 run``: SIGINT and SIGTERM raise from its first line on (so that the run directory's
    lock is released and no traceback is printed) and the run's own handler takes over while
    it runs (:class:`~c2bench.run.CoDesignRun`)."""
    previous = {s: signal.signal(s, _stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        return _run(args)
    except _Stopped as stop:
        from c2bench.rundir import RunDirectory

        named = args.out is not None and str(args.out).strip()
        rundir = RunDirectory(args.out) if named else None
        if rundir is not None and rundir.is_complete():
            where = f"the run had completed: its files are in {args.out}"
        elif rundir is not None and rundir.exists():
            where = f"resume with: {_resume_command(args)}"
        else:
            where = "it stopped before the run started: run the same command again"
        print(f"\nc2: interrupted ({stop}); {where}", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _run(args: argparse.Namespace) -> int:
    import torch

    import c2envs  # noqa: F401  (registers the C2 envs)
    from c2bench.profiles import parse_assignment, resolve_run
    from c2bench.run import CoDesignRun, Interrupted
    from c2bench.rundir import RunDataError, RunLockedError

    torch.set_num_threads(args.threads)
    try:  # every input error surfaces here, before anything is written
        overrides = dict(parse_assignment(item) for item in args.override)
        env_kwargs = dict(parse_assignment(item, "--env-kwargs") for item in args.env_kwargs)
        settings = resolve_run(
            args.env, args.method, args.profile, args.seed, args.device, overrides, env_kwargs
        )
        if args.out is None:
            if args.resume:
                raise ValueError("--resume needs --out: the run directory to continue")
            args.out = new_run_dir(args.env, args.method, args.seed)
            print(f"c2: run directory {args.out}", file=sys.stderr)
        elif not str(args.out).strip():
            raise ValueError(
                f"--out {str(args.out)!r} is empty (an unset variable?): name the run directory"
            )
        args.out = Path(args.out)
        run = CoDesignRun(
            settings,
            args.out,
            resume=args.resume,
            progress=not args.no_progress,
            overwrite=args.overwrite,
        )
        summary = run.run()
    except RunLockedError as err:
        print(f"c2: error: {err}", file=sys.stderr)
        return EXIT_LOCKED
    except Interrupted as err:
        print(f"\nc2: interrupted ({err}); resume with: {_resume_command(args)}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (ValueError, FileExistsError, FileNotFoundError, RunDataError) as err:
        print(f"c2: error: {err}", file=sys.stderr)
        return EXIT_INPUT
    except OSError as err:
        message = f"c2: error: {err.strerror or err}: {err.filename or ''}".rstrip(": ")
        if err.errno in (errno.ENOSPC, errno.EDQUOT) and args.out is not None:
            from c2bench.rundir import RunDirectory

            again = _resume_command(args) if RunDirectory(args.out).exists() else "the same command"
            message += f"; free some space, then run {again}"
        print(message, file=sys.stderr)
        return EXIT_INPUT
    best = summary.best
    print(f"\nbest design (iteration {best['iteration']}, eval return {best['eval_return']:.2f}):")
    for name, value in best["morph"].items():
        print(f"  {name:<20} {value:.4f}")
    print(f"files in {args.out}:")
    files = run.dir
    for path in (files.designs, files.plot, files.beta_plot, files.best_policy, files.study):
        print(f"  {path}")
    print(f"  {files.root / summary.best_design_file}")
    return 0


def _cmd_eval(args: argparse.Namespace) -> int:

    if args.video and "DISPLAY" not in os.environ:  # headless: MuJoCo renders through EGL
        os.environ.setdefault("MUJOCO_GL", "egl")
    import c2envs  # noqa: F401  (registers the C2 envs)
    from c2bench.evaluate import evaluate_run
    from c2bench.rundir import RunDataError
    from c2bench.video import parse_size

    try:
        size = None if args.video_size is None else parse_size(args.video_size)
        result = evaluate_run(
            args.run_dir,
            args.design,
            args.episodes,
            args.video,
            video_size=size,
            video_every=args.video_every,
            progress=not args.no_progress,
        )
    except (ValueError, RunDataError, OSError, RuntimeError) as err:
        print(f"c2 eval: error: {err}", file=sys.stderr)
        return EXIT_INPUT
    record = result["record"]
    print(
        f"iteration {record.iteration} ({record.source}): recorded eval return "
        f"{record.eval_return:.4f} over {len(record.eval_seeds)} episodes"
    )
    for seed, ret in zip(result["seeds"], result["returns"], strict=True):
        print(f"  seed {seed}: return {ret:.4f}")
    mean = sum(result["returns"]) / len(result["returns"])
    print(f"mean return {mean:.4f}")
    for path in result["videos"]:
        print(f"video: {path}")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    import c2envs  # noqa: F401  (registers the C2 envs)
    from c2bench.dataset import export_dataset
    from c2bench.rundir import RunDataError

    try:
        dataset = export_dataset(args.run_dir, args.out, args.dataset_id)
    except (ValueError, RunDataError, RuntimeError, OSError) as err:
        print(f"c2 export-dataset: error: {err}", file=sys.stderr)
        return EXIT_INPUT
    print(
        f"{dataset.spec.dataset_id}: {dataset.total_episodes} episodes, {dataset.total_steps} "
        f"steps in {args.out} (MINARI_DATASETS_PATH={args.out})"
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    # Plug-ins first, so that the help and the validation know their envs and methods.
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--import", dest="imports", action="append", default=[])
    try:
        load_plugins(pre.parse_known_args(argv)[0].imports)
    except ValueError as err:
        print(f"c2: error: {err}", file=sys.stderr)
        return EXIT_INPUT
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":  # python -m c2bench.cli: started as the c2 script is
    from c2bench.startup import import_quietly

    import_quietly()
    sys.exit(main())
