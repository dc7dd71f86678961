"""Design quality by retraining (``c2 bench retrain RESULTS``): each run's chosen body, trained
from scratch with one schedule for every method, beside the stock body and random bodies.

A co-design run's returns mix the quality of its designs with the progress of one controller
that has trained on every design before: a later design's return is that seed's controller
after a few more episodes. Retraining separates them: for every complete run under
``RESULTS``, its *chosen design* (the later design with the best evaluation return) gets a
fresh controller trained from scratch, on the same schedule whatever the method, and is
evaluated; each robot's default design and a few uniformly random designs get the same, as
references, so the report answers "does any method choose a body better than the stock robot,
and better than chance?".

The schedule: a co-design run of one design iteration of the method ``c2_no_copy`` (a TD3
individual from random weights) with no population updates, no population warm-up and no
batch mix (so plain TD3 on the design), for the run's profile's ``initial_episodes`` episodes
(its initial-design budget: 30 at ``tenth``) with the profile's networks, batch, gradient steps
per episode and evaluation episodes (:func:`retrain_config`); the env arguments are the run's
(a HalfCheetah run with ``mass_model = "fixed_total"`` retrains with it). Every design is
trained with the same training seeds (``train_seeds``, default ``(0,)``), so two designs differ
only by the body. The TD3 settings come from the profile and the env's facts, not from the run:
``c2_official``'s policy delay and gradient clamp do not follow its design.

===============================================  ===========================================
``RUN/retrain.json``                             the run's chosen design retrained: one entry
                                                 per training seed (the run's own records are
                                                 never touched)
``RESULTS/retrain_references_ENV.json``          per robot: the default design and
                                                 ``n_random`` uniform designs (seeded by their
                                                 index), one entry per training seed, each
                                                 with the env arguments and profile it ran at
===============================================  ===========================================

**Another ground** (``--env-kwargs KEY=VALUE``, :func:`retrain_results`'s ``env_kwargs``): the
designs train and are evaluated with these env arguments over each run's own (``terrain=flat``
retrains the designs chosen on rough ground on flat ground: the cross-evaluation of designs
made for different terrains, :mod:`c2envs.terrain`). Those results go to files of their own,
named by the arguments, beside the own-ground files (which the report reads) and never into
them: ``RUN/retrain_on_terrain-flat.json`` and
``RESULTS/retrain_references_ENV_on_terrain-flat.json``, with the same entries (the schedule
holds the env arguments used).

Each entry holds the design, the training seed, the schedule, the evaluation returns and seeds
and the wall time; a file is rewritten atomically after every entry, and an entry whose design,
seed and schedule are already there is skipped, so an interrupted retrain continues where it
stopped. A file made with another schedule is an error, not mixed in.

**Workers** (``--workers N``): the designs train in ``N`` processes at once (each with the
thread count of one, as the runs of ``c2 bench run --workers N``); every entry is the same as
with one worker, timings aside (each design's training is seeded by itself alone), and an
entry is written as soon as its design is done, so a file's entries are in the order they
finished: the report and the resume read them by design, seed and schedule, never by place.
"""

from __future__ import annotations

import json
import re
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from c2algos.codesign.config import RunConfig
from c2algos.codesign.records import SOURCE_INITIAL, DesignRecord, EpisodeRecord
from c2bench.leaderboard.reading import RunRecord, read_experiment, read_runs
from c2bench.rundir import atomic_write_text

RETRAIN_JSON = "retrain.json"
REFERENCE_PREFIX = "retrain_references_"
RETRAIN_METHOD = "c2_no_copy"  # a TD3 individual from random weights
# What makes the retrain plain TD3 on one design, whatever the profile.
_FIXED = {
    "design_iterations": 1,
    "n_initial_designs": 1,
    "pop_updates_per_episode": 0,
    "pop_warmup_episodes": 0,
    "ind_pop_mix": 0.0,
    "probe_designs": 0,
    "eval_population": False,
    "alternate_random_designs": False,
    "design_sequence": [],
}
_SCHEDULE_KEYS = (
    "episode_length",
    "initial_episodes",
    "ind_updates_per_episode",
    "batch_size",
    "net_arch",
    "learning_rate",
    "eval_episodes",
)


def ground_suffix(env_kwargs: dict[str, Any] | None) -> str:
    """``"_on_terrain-flat"`` for the env arguments of another ground; ``""`` for none."""
    if not env_kwargs:
        return ""
    parts = (
        f"{k}-{v if isinstance(v, str) else json.dumps(v)}" for k, v in sorted(env_kwargs.items())
    )
    return "_on_" + re.sub(r"[^A-Za-z0-9.=-]+", "-", "_".join(parts).replace("=", "-"))


def reference_file(root: Path, env_id: str, ground: dict[str, Any] | None = None) -> Path:
    """The per-robot file of the reference designs under the results root (``ground``: the
    env arguments of another ground, :func:`ground_suffix`)."""
    name = f"{REFERENCE_PREFIX}{env_id.rsplit(':', 1)[-1]}{ground_suffix(ground)}.json"
    return Path(root) / name


def retrain_file(run_dir: Path, ground: dict[str, Any] | None = None) -> Path:
    """A run's retrain file: ``retrain.json``, or ``retrain_on_....json`` on another ground."""
    if not ground:
        return Path(run_dir) / RETRAIN_JSON
    return Path(run_dir) / f"retrain{ground_suffix(ground)}.json"


def chosen_design(run: RunRecord) -> dict[str, Any] | None:
    """The run's best-evaluated later design record (``None``: the run has no later design)."""
    later = [d for d in run.designs if d.get("source") != SOURCE_INITIAL]
    return max(later, key=lambda d: float(d["eval_return"])) if later else None


def retrain_config(
    env_id: str,
    profile: str,
    morph: Sequence[float],
    seed: int,
    env_kwargs: dict[str, Any] | None = None,
    overrides: dict[str, Any] | None = None,
) -> RunConfig:
    """The config of one retrain: ``profile``'s settings for ``env_id``, one design, plain TD3
    for the profile's ``initial_episodes`` (``overrides``: e.g. a shorter schedule)."""
    from c2bench.profiles import resolve_config

    values = {**_FIXED, "initial_designs": [list(map(float, morph))], **(overrides or {})}
    return resolve_config(env_id, RETRAIN_METHOD, profile, seed, "cpu", values, env_kwargs)


def schedule_of(config: RunConfig) -> dict[str, Any]:
    """What a retrain's result depends on besides the design and the seed."""
    return {k: getattr(config, k) for k in _SCHEDULE_KEYS} | {"env_kwargs": config.env_kwargs}


class _Collect:
    """The CoDesign callback of a retrain: keeps the one design record."""

    def __init__(self) -> None:
        self.record: DesignRecord | None = None

    def on_episode(self, row: EpisodeRecord, chunk: Any) -> None:
        pass

    def on_design(self, record: DesignRecord, is_best: bool) -> None:
        self.record = record

    def should_stop(self) -> bool:
        return False


def retrain_design(config: RunConfig) -> dict[str, Any]:
    """Train a fresh controller on ``config``'s one design and evaluate it: the entry."""
    from c2algos.codesign.loop import CoDesign

    start = time.perf_counter()
    loop = CoDesign(config)
    try:
        callback = _Collect()
        loop.run(callback)
    finally:
        loop.trainer.close()
        loop.env.close()
    record = callback.record
    return {
        "morph": record.morph,
        "train_seed": config.seed,
        "schedule": schedule_of(config),
        "eval_return": record.eval_return,
        "eval_returns": record.eval_returns,
        "eval_seeds": record.eval_seeds,
        "env_steps": record.env_steps,
        "wall_time_s": time.perf_counter() - start,
    }


def _read(path: Path) -> list[dict[str, Any]]:
    if not path.is_file():
        return []
    entries = json.loads(path.read_text())["entries"]
    if not isinstance(entries, list):
        raise ValueError(f"{path}: 'entries' must be a list")
    return entries


def _write(path: Path, entries: list[dict[str, Any]]) -> None:
    atomic_write_text(path, json.dumps({"entries": entries}, indent=2) + "\n")


def _key(entry: dict[str, Any]) -> tuple:
    return (
        entry["design"],
        entry["train_seed"],
        json.dumps(entry["schedule"], sort_keys=True),
        entry.get("profile"),
    )


def _done(entries: list[dict[str, Any]], path: Path, entry: dict[str, Any]) -> bool:
    """Whether ``entry`` (design, seed, schedule) is already in ``entries``; an entry of the
    same design and seed at another schedule is an error."""
    for e in entries:
        if _key(e) == _key(entry):
            return True
        same = (e["design"], e["train_seed"], e.get("profile")) == (
            entry["design"],
            entry["train_seed"],
            entry.get("profile"),
        )
        env_same = e["schedule"].get("env_kwargs") == entry["schedule"].get("env_kwargs")
        if same and env_same:
            raise ValueError(
                f"{path} holds {entry['design']!r} (seed {entry['train_seed']}) retrained with "
                f"another schedule ({e['schedule']}); remove the file or retrain with the same "
                "overrides"
            )
    return False


def reference_designs(
    low: np.ndarray, high: np.ndarray, default: np.ndarray, n_random: int
) -> list[tuple[str, list[float]]]:
    """``("default", design)`` and ``("random-K", design)``: the K-th uniform design of the box,
    drawn from ``default_rng(K)`` (the same designs in every results folder)."""
    designs = [("default", [float(v) for v in default])]
    for k in range(n_random):
        u = np.random.default_rng(k).uniform(size=len(low))
        designs.append((f"random-{k}", [float(v) for v in low + u * (high - low)]))
    return designs


def _env_box(env_id: str, env_kwargs: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    import gymnasium as gym

    import c2envs  # noqa: F401  (registers the ids)

    env = gym.make(env_id, **env_kwargs)
    try:
        u = env.unwrapped
        return u.morph_space.low, u.morph_space.high, np.asarray(u.default_morph, float)
    finally:
        env.close()


def retrain_results(
    root: Path | str,
    *,
    train_seeds: Sequence[int] = (0,),
    n_random: int = 3,
    overrides: dict[str, Any] | None = None,
    env_kwargs: dict[str, Any] | None = None,
    log: Callable[[str], None] = print,
    threads: int | None = 1,
    workers: int = 1,
    imports: Sequence[str] = (),
) -> int:
    """Retrain every complete run's chosen design under ``root`` and each robot's references.

    ``env_kwargs``: train and evaluate on another ground, these env arguments over each run's
    own, into the files of :func:`retrain_file` and :func:`reference_file` for that ground.
    ``threads``: torch's thread count for each training (1, as each run of ``c2 bench run``;
    ``None``: leave it). ``workers``: designs trained at once, each in a process of its own
    (``imports``: the ``--import`` modules those processes load, for plug-in envs). Returns the
    number of designs trained now (the ones already done are skipped).
    """
    if workers < 1:
        raise ValueError(f"workers = {workers} must be >= 1")
    ground = dict(env_kwargs or {})
    root = Path(root)
    experiment, _ = read_experiment(root)
    runs, _ = read_runs(root, experiment)
    # Seed-major order (every method's seed 0, then seed 1, ...) with the references first: an
    # interrupted sweep already compares every method with the stock and random bodies.
    runs = sorted((r for r in runs if r.complete), key=lambda r: (r.seed, r.label))
    files: dict[Path, list[dict[str, Any]]] = {}
    plan: list[_Task] = []

    def add(path: Path, entry: dict[str, Any], config: RunConfig, label: str) -> None:
        entries = files.setdefault(path, _read(path))
        if not _done(entries, path, entry):
            plan.append(_Task(path, entry, config, label))

    references: dict[tuple, RunRecord] = {}
    for run in runs:
        env_kwargs = {**(run.config.get("env_kwargs") or {}), **ground}
        references.setdefault(
            (run.env_id, run.profile, json.dumps(env_kwargs, sort_keys=True)), run
        )
    for (env_id, profile, kwargs_json), _run in references.items():
        env_kwargs = json.loads(kwargs_json)
        low, high, default = _env_box(env_id, env_kwargs)
        for name, morph in reference_designs(low, high, default, n_random):
            for seed in train_seeds:
                config = retrain_config(env_id, profile, morph, seed, env_kwargs, overrides)
                entry = {
                    "design": name,
                    "profile": profile,
                    "train_seed": seed,
                    "schedule": schedule_of(config),
                }
                label = f"{env_id} ({profile}, {env_kwargs or 'default env'}): {name}, seed {seed}"
                add(reference_file(root, env_id, ground), entry, config, label)
    for run in runs:
        env_kwargs = {**(run.config.get("env_kwargs") or {}), **ground}
        chosen = chosen_design(run)
        if chosen is None:
            continue
        morph = list(chosen["morph"].values())
        for seed in train_seeds:
            config = retrain_config(run.env_id, run.profile, morph, seed, env_kwargs, overrides)
            entry = {
                "design": "chosen",
                "iteration": chosen["iteration"],
                "run_eval_return": chosen["eval_return"],
                "profile": run.profile,
                "train_seed": seed,
                "schedule": schedule_of(config),
            }
            label = f"{run.label}: chosen design (iteration {chosen['iteration']}), seed {seed}"
            add(retrain_file(run.run_dir, ground), entry, config, label)
    for task, result in _trained(plan, workers, threads, tuple(imports), log):
        entries = files[task.path]
        entries.append({**task.entry, **result})
        _write(task.path, entries)
    return len(plan)


@dataclass(frozen=True)
class _Task:
    """One design to retrain: its file, the entry's identity, its config and its log label."""

    path: Path
    entry: dict[str, Any]
    config: RunConfig
    label: str


def _trained(
    plan: Sequence[_Task],
    workers: int,
    threads: int | None,
    imports: tuple[str, ...],
    log: Callable[[str], None],
) -> Iterator[tuple[_Task, dict[str, Any]]]:
    """``(task, its result)`` for every task of ``plan``: in order, in this process, with one
    worker; as they finish, in ``workers`` processes, with more (the queued ones cancelled if
    one fails or the caller stops)."""
    if workers == 1 or len(plan) < 2:
        _set_threads(threads)
        for task in plan:
            log(f"retrain {task.label}")
            yield task, retrain_design(task.config)
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    n = min(workers, len(plan))
    pool = ProcessPoolExecutor(
        n,
        mp_context=multiprocessing.get_context("spawn"),  # no fork of a process holding torch
        initializer=_start_worker,
        initargs=(threads, imports),
    )
    try:
        futures = {pool.submit(retrain_design, task.config): task for task in plan}
        log(f"retrain: {len(plan)} design(s), {n} at a time")
        for future in as_completed(futures):
            task = futures[future]
            result = future.result()
            log(f"retrained {task.label}: eval return {result['eval_return']:.1f}")
            yield task, result
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _set_threads(threads: int | None) -> None:
    if threads is not None:
        import torch

        torch.set_num_threads(threads)


def _start_worker(threads: int | None, imports: tuple[str, ...]) -> None:
    """A retrain worker process: the envs registered (ours, the installed plug-ins' and the
    ``--import`` modules'), torch at the retrain's thread count."""
    import c2envs  # noqa: F401  (registers the ids)
    from c2bench.plugins import load_plugins

    load_plugins(imports)
    _set_threads(threads)


def read_retrains(
    root: Path, runs: list[RunRecord]
) -> tuple[dict[Path, list[dict[str, Any]]], dict[str, list[dict[str, Any]]]]:
    """``(run directory -> its retrain entries, env id -> its reference entries)`` of what
    exists under ``root`` (nothing where no retrain ran)."""
    per_run = {}
    for run in runs:
        path = run.run_dir / RETRAIN_JSON
        if path.is_file():
            per_run[run.run_dir] = _read(path)
    refs = {}
    for path in sorted(Path(root).glob(f"{REFERENCE_PREFIX}*.json")):
        refs[path.stem.removeprefix(REFERENCE_PREFIX)] = _read(path)
    return per_run, refs


def read_ground_retrains(
    root: Path, runs: list[RunRecord]
) -> tuple[dict[Path, list[dict[str, Any]]], dict[str, list[dict[str, Any]]]]:
    """Every retrain entry under ``root``, own ground and other grounds together (``RUN/
    retrain.json`` and ``RUN/retrain_on_*.json``; ``retrain_references_ENV.json`` and
    ``retrain_references_ENV_on_*.json``): ``(run directory -> its entries, env id -> its
    reference entries)``. Each entry's ``schedule["env_kwargs"]`` names the ground it ran on."""
    per_run: dict[Path, list[dict[str, Any]]] = {}
    for run in runs:
        own = retrain_file(run.run_dir)
        for path in [own, *sorted(run.run_dir.glob(f"{own.stem}_on_*.json"))]:
            if path.is_file():
                per_run.setdefault(run.run_dir, []).extend(_read(path))
    refs: dict[str, list[dict[str, Any]]] = {}
    for path in sorted(Path(root).glob(f"{REFERENCE_PREFIX}*.json")):
        env_name = path.stem.removeprefix(REFERENCE_PREFIX).split("_on_", 1)[0]
        refs.setdefault(env_name, []).extend(_read(path))
    return per_run, refs


# ----------------------------------------------------------------------------- command line
def add_retrain_parser(sub: Any) -> None:
    """Add ``bench retrain`` to ``c2 bench``'s subparsers."""
    retrain = sub.add_parser(
        "retrain",
        help="retrain each complete run's chosen design from scratch (design quality)",
        description="For every complete run under DIR: train a fresh TD3 controller on its "
        "chosen design (the best-evaluated later design) with one schedule for every method, "
        "evaluate it and write RUN/retrain.json; the same for each robot's default design and "
        "uniform random designs (DIR/retrain_references_ENV.json). Resumable: designs already "
        "retrained at the same schedule are skipped. Then run `c2 bench report DIR`.",
    )
    retrain.add_argument("dir", type=Path, help="sweep directory (the --out of bench run)")
    retrain.add_argument(
        "--train-seed",
        dest="train_seeds",
        action="append",
        type=int,
        default=None,
        metavar="N",
        help="training seed of every design (repeatable; default 0)",
    )
    retrain.add_argument(
        "--random-designs",
        type=int,
        default=3,
        metavar="K",
        help="uniform random reference designs per robot (default 3)",
    )
    retrain.add_argument(
        "--override",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a schedule setting over the profile's (e.g. initial_episodes=5); repeatable",
    )
    retrain.add_argument(
        "--env-kwargs",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="retrain on another ground: an env argument over each run's own (e.g. "
        "terrain=flat), repeatable; results go to RUN/retrain_on_KEY-VALUE.json and "
        "DIR/retrain_references_ENV_on_KEY-VALUE.json, not into the files the report reads",
    )
    retrain.add_argument(
        "--workers",
        type=int,
        default=1,
        metavar="N",
        help="designs trained at once, one process and one torch thread each (default 1; "
        "entries as with one, timings aside)",
    )
    retrain.set_defaults(func=_cmd_retrain)


def _cmd_retrain(args: Any) -> int:
    import sys

    from c2bench.exit_codes import EXIT_INPUT
    from c2bench.profiles import parse_assignment

    if not args.dir.is_dir():
        print(f"c2 bench retrain: error: {args.dir} is not a directory", file=sys.stderr)
        return EXIT_INPUT
    if args.random_designs < 0:
        print("c2 bench retrain: error: --random-designs must be >= 0", file=sys.stderr)
        return EXIT_INPUT
    if args.workers < 1:
        print(f"c2 bench retrain: error: --workers {args.workers} must be >= 1", file=sys.stderr)
        return EXIT_INPUT
    try:
        overrides = dict(parse_assignment(item) for item in args.override)
        ground = dict(parse_assignment(item, "--env-kwargs") for item in args.env_kwargs)
        n = retrain_results(
            args.dir,
            train_seeds=tuple(args.train_seeds or (0,)),
            n_random=args.random_designs,
            overrides=overrides,
            env_kwargs=ground,
            workers=args.workers,
            imports=getattr(args, "imports", None) or (),
        )
    except (OSError, ValueError) as err:
        print(f"c2 bench retrain: error: {err}", file=sys.stderr)
        return EXIT_INPUT
    print(f"{n} design(s) retrained; report: c2 bench report {args.dir}")
    return 0
