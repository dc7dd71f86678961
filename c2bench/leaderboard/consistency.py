"""Cross-checks of one run directory: its place, its files against each other, the experiment.

Every file of a run can be read without error and still not describe one run: a
``summary.json`` that says complete over a ``designs.jsonl`` cut short, a ``config.json``
copied from another seed, a row of an iteration the config does not have. The leaderboard
counts a run only when these agree; :func:`check_run` returns each disagreement, which
:mod:`~c2bench.leaderboard.reading` lists under "Problems" and leaves out of every statistic.

===================  ===========================================================================
kind                 what disagrees
===================  ===========================================================================
misplaced            the folder is not ``ENV/METHOD/seedS`` of ``config.json`` (under ``runs/``
                     of a sweep: not the experiment's own place for that run)
not-in-experiment    the experiment's group does not plan the env, method or seed
settings-differ      ``config.json``'s profile, experiment overrides or env_kwargs are not the
                     experiment's for that run
summary-differs      ``summary.json`` names another env, method, seed or profile
truncated-designs    ``summary.json`` says complete, ``designs.jsonl`` lacks iterations
extra-iteration      a design record or episode row of an iteration >= ``design_iterations``
truncated-episodes   a finished iteration has fewer ``episodes.csv`` rows than the schedule
                     (``initial_episodes`` / ``episodes_per_design``) or than its record says
episode-order        an iteration's rows are not episodes 0, 1, ... in order (repeated, more
                     than the schedule, or rows of an iteration not begun)
steps-differ         a record's ``env_steps`` (or the summary's) is not the sum of the episode
                     lengths until then
best-differs         ``summary.json``'s best design is not ``designs.jsonl``'s best record
eval-differs         ``eval_return`` is not the mean of ``eval_returns``, or their count or
                     ``eval_seeds`` are not the config's
unknown-env          the env id is not registered (or does not build with the env_kwargs), so
                     the designs cannot be checked
unknown-coordinates  a design's coordinate names are not the env's ``morph_names``
out-of-bounds        a design coordinate outside the env's ``morph_space``
tampered             ``designs.jsonl``, ``episodes.csv``, ``probe.jsonl`` or a policy file
                     differs from the line count and SHA-256 that ``summary.json`` records
                     (``integrity``, runs finished since it is written): any edit of a value
===================  ===========================================================================

Nothing is imported that a run directory names (:mod:`c2bench.registries`): a ``module:EnvId``
whose module is not imported is ``unknown-env``.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import re
from collections import defaultdict, namedtuple
from pathlib import Path
from typing import Any

import gymnasium as gym

from c2algos.codesign import METHODS, RunConfig
from c2algos.codesign.loop import eval_seeds
from c2algos.codesign.records import (
    BEST_KEYS,
    RUN_KEYS,
    DesignRecord,
    EpisodeRecord,
    SummaryRecord,
)
from c2bench.leaderboard.experiment import Experiment, run_dir_for
from c2bench.registries import check_env_id
from c2bench.rundir import RunDirectory, finite

KINDS = (
    "misplaced",
    "not-in-experiment",
    "settings-differ",
    "summary-differs",
    "truncated-designs",
    "extra-iteration",
    "truncated-episodes",
    "episode-order",
    "steps-differ",
    "best-differs",
    "eval-differs",
    "unknown-env",
    "unknown-coordinates",
    "out-of-bounds",
    "tampered",
)

Finding = tuple[str, Path, str]  # (kind, the file that shows it, what disagrees)
_SEED_FOLDER = re.compile(r"^seed\d+$")
_BOUND_SLACK = 1e-9  # JSON round trips are exact; this only absorbs a last-bit difference


# The files of one run as read (``config`` with the defaults of keys it predates).
_Run = namedtuple("_Run", "directory config designs episodes summary complete")


def check_run(
    directory: RunDirectory,
    config: dict[str, Any],
    designs: list[DesignRecord],
    episodes: list[EpisodeRecord],
    summary: SummaryRecord | None,
    *,
    root: Path,
    group: str = "",
    experiment: Experiment | None = None,
    recorded: dict[str, Any] | None = None,
) -> list[Finding]:
    """Every disagreement between the run's place, its files (as read by ``directory``) and
    ``experiment`` (see the table).

    ``config`` has a value for every key (what the run did for a key it predates: its legacy
    value, else its default; :func:`~c2algos.codesign.config.saved_values`); ``recorded``
    (default ``config``) only those the run's files or a legacy value vouch for: the settings
    compared with the experiment's, since an experiment file may set a key that the run's code
    did not have.
    """
    complete = summary is not None and summary.complete
    run = _Run(directory, config, designs, episodes, summary, complete)
    return [
        *_place(run, Path(root), group, experiment),
        *_plan(run, group, experiment, config if recorded is None else recorded),
        *_summary(run),
        *_iterations(run),
        *_evaluations(run),
        *_designs(run),
        *_integrity(run),
    ]


def _integrity(run: _Run) -> list[Finding]:
    """The files against the hashes ``summary.json`` records (runs made before it did: none)."""
    if run.summary is None or "integrity" not in run.summary:
        return []
    problems = run.directory.integrity_problems(run.summary["integrity"])
    return [("tampered", path, message) for path, message in problems]


# ----------------------------------------------------------------------------- place, plan
def _place(run: _Run, root: Path, group: str, experiment: Experiment | None) -> list[Finding]:
    config, folder = run.config, run.directory.root
    label = f"{config['env_id']}/{config['method']}/seed{config['seed']}"
    runs = root / "runs"
    if experiment is not None and folder.is_relative_to(runs):
        if experiment.grouped and not group:
            groups = [g.name for g in experiment.groups]
            where = f"`{folder.relative_to(root).as_posix()}`"
            return [
                ("misplaced", run.directory.config, f"{where} is in no group's folder {groups}")
            ]
        own = run_dir_for(root, group, config["env_id"], config["method"], config["seed"])
        if folder != own:
            return [
                (
                    "misplaced",
                    run.directory.config,
                    f"names {label}, whose folder in this sweep is "
                    f"`{own.relative_to(root).as_posix()}`",
                )
            ]
        return []
    # Elsewhere a folder says what it holds only in the parts laid out as ENV/METHOD/seedS: a
    # seedS folder, under a registered method's name, under a registered env id's.
    parts = folder.parts[-3:]
    if len(parts) < 3 or not _SEED_FOLDER.match(parts[2]):
        return []
    env_folder, method_folder, seed_folder = parts
    differ = seed_folder != f"seed{config['seed']}"
    differ |= method_folder in METHODS and method_folder != config["method"]
    differ |= env_folder in gym.registry and env_folder != config["env_id"]
    if differ:
        return [
            (
                "misplaced",
                run.directory.config,
                f"names {label}, but the folder is `{'/'.join(parts)}`",
            )
        ]
    return []


def _profile_name(profile: str) -> str:
    """The name a run records for ``--profile`` (a ``.toml`` path records its stem)."""
    return Path(profile).stem if profile.endswith(".toml") else profile


def _plan(
    run: _Run, group_name: str, experiment: Experiment | None, recorded: dict[str, Any]
) -> list[Finding]:
    if experiment is None:
        return []
    try:
        group = experiment.group(group_name)
    except KeyError:  # a grouped sweep's run outside every group's folder: misplaced says so
        return []
    config, path = run.config, run.directory.config
    found = []
    for key, planned in (("env_id", group.envs), ("method", group.methods), ("seed", group.seeds)):
        if config[key] not in planned:
            where = f"group {group.name!r}" if group.name else "the experiment"
            found.append(
                ("not-in-experiment", path, f"{key} = {config[key]!r} is not in {where}'s "
                 f"{list(planned)}")
            )  # fmt: skip
    expected = {
        "profile": _profile_name(group.profile),
        **group.config_overrides(config["method"]),
        "env_kwargs": group.env_kwargs,
    }
    differ = [k for k, v in expected.items() if k in recorded and recorded[k] != v]
    if differ:
        shown = ", ".join(f"{k} = {recorded[k]!r} (experiment: {expected[k]!r})" for k in differ)
        found.append(("settings-differ", path, shown))
    return found


# ----------------------------------------------------------------------------- summary
def _summary(run: _Run) -> list[Finding]:
    summary, config = run.summary, run.config
    if summary is None:
        return []
    path = run.directory.summary
    found = []
    differ = [
        f"{k} = {summary[k]!r} ({run.directory.config.name}: {config.get(k)!r})"
        for k in (*RUN_KEYS, "profile")
        if k in summary and summary[k] != config.get(k)
    ]
    if differ:
        found.append(("summary-differs", path, ", ".join(differ)))
    if run.complete and len(run.designs) < config["design_iterations"]:
        found.append(
            (
                "truncated-designs",
                run.directory.designs,
                f"{len(run.designs)} design iterations, but {path.name} says complete and "
                f"the config has {config['design_iterations']}",
            )
        )
    best = summary.get("best")
    if isinstance(best, dict) and run.designs:
        found += _best(run, best)
    if "env_steps" in summary and run.designs:
        last = run.designs[-1].get("env_steps")
        if summary["env_steps"] != last:
            found.append(
                (
                    "steps-differ",
                    path,
                    f"env_steps = {summary['env_steps']!r}, the last design record's {last!r}",
                )
            )
    return found


def _best(run: _Run, best: dict[str, Any]) -> list[Finding]:
    """The loop's best is the first record of the highest ``eval_return``."""
    returns = [r["eval_return"] for r in run.designs]
    first_max = max(range(len(returns)), key=lambda i: (returns[i], -i))
    iteration = best.get("iteration")
    path = run.directory.summary
    if iteration != first_max:
        return [
            (
                "best-differs",
                path,
                f"best iteration {iteration!r}, {run.directory.designs.name}'s best is {first_max} "
                f"(eval return {returns[first_max]!r})",
            )
        ]
    record = run.designs[first_max]
    differ = [k for k in BEST_KEYS if k != "iteration" and k in best and best[k] != record[k]]
    if differ:
        return [
            (
                "best-differs",
                path,
                f"best {differ} differ from {run.directory.designs.name} line {first_max + 1}",
            )
        ]
    return []


# ----------------------------------------------------------------------------- tables
def _scheduled(config: dict[str, Any], iteration: int) -> int:
    """Training episodes of ``iteration`` (as :meth:`c2algos.codesign.CoDesign.episodes_for`)."""
    initial = iteration < config["n_initial_designs"]
    return config["initial_episodes"] if initial else config["episodes_per_design"]


def _iterations(run: _Run) -> list[Finding]:
    config, designs, episodes = run.config, run.designs, run.episodes
    total = config["design_iterations"]
    found: list[Finding] = []
    if len(designs) > total:
        found.append(
            (
                "extra-iteration",
                run.directory.designs,
                f"line {total + 1}: iteration {total}, the config has {total} (design_iterations)",
            )
        )
    rows: dict[int, list[int]] = defaultdict(list)
    for n, row in enumerate(episodes, start=2):  # line 1 is the header
        it = row["iteration"]
        if it >= total:
            found.append(
                ("extra-iteration", run.directory.episodes, f"line {n}: iteration {it}, the "
                 f"config has {total} (design_iterations)")
            )  # fmt: skip
            break
        if it < 0 or (it > len(designs) or (it == len(designs) and run.complete)):
            found.append(
                ("episode-order", run.directory.episodes, f"line {n}: iteration {it}, but "
                 f"{run.directory.designs.name} records {len(designs)} finished iteration(s)"
                 + (" of a complete run" if run.complete else ""))
            )  # fmt: skip
            break
        if rows and it < max(rows):
            found.append(
                ("episode-order", run.directory.episodes, f"line {n}: iteration {it} after "
                 f"iteration {max(rows)}")
            )  # fmt: skip
            break
        rows[it].append(row["episode"])
    if found:
        return found
    for it in range(len(designs) + 1):
        have, planned = rows.get(it, []), _scheduled(config, it)
        finished = it < len(designs)
        if not finished and it >= total:
            break
        recorded = designs[it].get("episodes", planned) if finished else planned
        if have != list(range(len(have))) or len(have) > planned:
            found.append(
                ("episode-order", run.directory.episodes, f"iteration {it}: episodes {have}, "
                 f"expected 0 to {planned - 1} in order")
            )  # fmt: skip
        elif finished and (len(have) < planned or recorded != planned):
            found.append(
                ("truncated-episodes", run.directory.episodes, f"iteration {it}: "
                 f"{len(have)} episode rows, the schedule has {planned} and its design "
                 f"record {recorded!r}")
            )  # fmt: skip
    if found:
        return found
    return _steps(run)


def _steps(run: _Run) -> list[Finding]:
    """A record's ``env_steps`` counts every training step until its iteration ends."""
    lengths: dict[int, int] = defaultdict(int)
    for row in run.episodes:
        lengths[row["iteration"]] += row["length"]
    steps = 0
    for n, record in enumerate(run.designs, start=1):
        steps += lengths[record["iteration"]]
        if record.get("env_steps") != steps:
            return [
                (
                    "steps-differ",
                    run.directory.designs,
                    f"line {n}: env_steps = {record.get('env_steps')!r}, {run.directory.episodes.name}'s "
                    f"lengths sum to {steps} by then",
                )
            ]
    return []


def _evaluations(run: _Run) -> list[Finding]:
    config = run.config
    n_eval = config["eval_episodes"]
    seed_config = dataclasses.replace(RunConfig(), seed=config["seed"], eval_episodes=n_eval)
    for n, record in enumerate(run.designs, start=1):
        returns, seeds = record.get("eval_returns"), record.get("eval_seeds")
        problem = None
        if returns is not None:
            ok = isinstance(returns, list) and len(returns) == n_eval
            if not ok:
                problem = f"{_count(returns)} eval_returns, the config's eval_episodes is {n_eval}"
            elif all(finite(r) for r in returns) and not math.isclose(
                sum(returns) / n_eval, record["eval_return"], rel_tol=1e-9, abs_tol=1e-9
            ):
                problem = f"eval_return {record['eval_return']!r} is not the mean of eval_returns"
        if (
            problem is None
            and seeds is not None
            and seeds != eval_seeds(seed_config, record["iteration"])
        ):
            problem = (
                f"eval_seeds {seeds!r} are not seed {config['seed']}'s for iteration "
                f"{record['iteration']}"
            )
        if problem is not None:
            return [("eval-differs", run.directory.designs, f"line {n}: {problem}")]
    return []


def _count(values: Any) -> str:
    return str(len(values)) if isinstance(values, list) else repr(values)


# ----------------------------------------------------------------------------- designs
@functools.cache
def design_space(env_id: str, env_kwargs: str) -> tuple[tuple[str, ...], list[float], list[float]]:
    """``(morph_names, low, high)`` of ``env_id`` built with ``env_kwargs`` (JSON text).

    Raises:
        ValueError: the env id is not registered (:func:`~c2bench.registries.check_env_id`) or
            the env does not build, or lacks the design contract.
    """
    check_env_id(env_id)  # imports nothing the run names
    try:
        env = gym.make(env_id, **json.loads(env_kwargs))
    except Exception as err:  # noqa: BLE001 - whatever the constructor raises, it does not build
        raise ValueError(
            f"env {env_id!r} does not build with env_kwargs {env_kwargs} ({err})"
        ) from None
    try:
        unwrapped = env.unwrapped
        space = unwrapped.morph_space
        return tuple(unwrapped.morph_names), space.low.tolist(), space.high.tolist()
    except AttributeError as err:
        raise ValueError(f"env {env_id!r} does not follow the design contract ({err})") from None
    finally:
        env.close()


def _designs(run: _Run) -> list[Finding]:
    config, path = run.config, run.directory.designs
    try:
        names, low, high = design_space(
            config["env_id"], json.dumps(config.get("env_kwargs") or {}, sort_keys=True)
        )
    except ValueError as err:
        return [("unknown-env", run.directory.config, f"{err}; its designs cannot be checked")]
    for n, record in enumerate(run.designs, start=1):
        morph = record["morph"]
        if not isinstance(morph, dict) or set(morph) != set(names):
            shown = sorted(morph) if isinstance(morph, dict) else repr(morph)
            return [
                (
                    "unknown-coordinates",
                    path,
                    f"line {n}: design coordinates {shown}, {config['env_id']}'s are {list(names)}",
                )
            ]
        for name, lo, hi in zip(names, low, high, strict=True):
            value = morph[name]
            if not finite(value) or not lo - _BOUND_SLACK <= value <= hi + _BOUND_SLACK:
                return [
                    (
                        "out-of-bounds",
                        path,
                        f"line {n}: {name} = {value!r} is outside {config['env_id']}'s "
                        f"[{lo}, {hi}]",
                    )
                ]
    return []
