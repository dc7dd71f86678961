"""Designs for terrain: each run's chosen design retrained on its own ground and on the others
(:attr:`Report.cross_ground`; the files are :mod:`~c2bench.leaderboard.retrain`'s, read by
:func:`~c2bench.leaderboard.retrain.read_ground_retrains`).

``c2 bench retrain DIR`` retrains every complete run's chosen design on the run's own ground
(``RUN/retrain.json``); ``c2 bench retrain DIR --env-kwargs terrain=rough`` on another
(``RUN/retrain_on_terrain-rough.json``), with the references (the default design and uniform
random designs) on each ground beside them. This analysis puts them in one table per robot:
a row per method and ground it was designed on (``GROUP/METHOD, designed on GROUND``), a
column per ground
retrained on, and the references' rows; and, on each ground, the probability that the
method's designs made for that ground beat the same method's designs made for another
(rliable's P(X > Y), :func:`~c2bench.leaderboard.stats.probability_of_improvement`).

A ground is what an entry's env arguments (its ``schedule["env_kwargs"]``) set of the ground
arguments of :mod:`c2envs.terrain`, as the env checks them (defaults filled in, so
``terrain=rough`` and ``terrain=rough, terrain_seed=0`` are one ground; a flat ground's
``terrain_height`` and ``terrain_seed`` shape nothing and are dropped); the other env arguments
(``mass_model``, ...) make the robot's task, one table each. A robot gets a table only where
a chosen design was retrained on a ground other than its run's; entries are compared only at one
schedule (the env arguments aside), and duplicates of one design, seed and ground (two runs'
reference sets that meet on one ground) count once.
"""

from __future__ import annotations

import functools
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from c2bench.leaderboard.model import CrossGround
from c2bench.leaderboard.reading import RunRecord
from c2bench.leaderboard.retrain import read_ground_retrains
from c2bench.leaderboard.stats import probability_of_improvement
from c2bench.rundir import finite

FLAT = "flat"  # the label of the stock ground


def _ground_keys() -> tuple[str, ...]:
    from c2envs.terrain import GROUND_DEFAULTS

    return (*GROUND_DEFAULTS, "terrain_height")


@functools.lru_cache(maxsize=64)
def ground_label(env_id: str, kwargs_json: str) -> str:
    """The ground that the env arguments ``kwargs_json`` (JSON) give ``env_id``, as a label:
    ``"flat"`` or the checked ground arguments that differ from the env's defaults."""
    kwargs = json.loads(kwargs_json)
    ground = {k: v for k, v in kwargs.items() if k in _ground_keys()}
    if not ground:
        return FLAT
    import gymnasium as gym

    import c2envs  # noqa: F401  (registers the ids)

    def checked(**arguments: Any) -> Any:
        env = gym.make(env_id, **arguments)
        try:
            return env.unwrapped.ground
        finally:
            env.close()

    default_height = checked().terrain_height
    changed = checked(**ground).arguments(default_height)
    if changed.get("terrain", "flat") == "flat":
        changed.pop("terrain_height", None)
        changed.pop("terrain_seed", None)
    shown = (f"{k}={v if isinstance(v, str) else json.dumps(v)}" for k, v in changed.items())
    return ", ".join(shown) or FLAT


def _split(env_id: str, env_kwargs: dict[str, Any] | None) -> tuple[str, str]:
    """``(task, ground)``: the env arguments besides the ground's (JSON), and the ground."""
    kwargs = dict(env_kwargs or {})
    task = {k: v for k, v in kwargs.items() if k not in _ground_keys()}
    return json.dumps(task, sort_keys=True), ground_label(env_id, json.dumps(kwargs))


def _schedule(entry: dict[str, Any]) -> str:
    """An entry's schedule without the env arguments, as one comparable string."""
    rest = {k: v for k, v in entry["schedule"].items() if k != "env_kwargs"}
    return json.dumps(rest, sort_keys=True)


def cross_ground(root: Path, runs: list[RunRecord]) -> list[CrossGround]:
    """One :class:`CrossGround` per robot and task where a run's chosen design was retrained
    on another ground than its own (none where every retrain ran on its run's own ground)."""
    per_run, references = read_ground_retrains(root, runs)
    # (env id, task) -> row -> ground -> seed -> training seed -> return
    chosen: dict[tuple[str, str], dict[str, dict[str, dict[int, dict[int, float]]]]]
    chosen = defaultdict(lambda: defaultdict(lambda: defaultdict(lambda: defaultdict(dict))))
    designed_on: dict[tuple[str, str], dict[str, str]] = defaultdict(dict)
    methods: dict[tuple[str, str], dict[str, str]] = defaultdict(dict)
    schedules: dict[tuple[str, str], set[str]] = defaultdict(set)
    for run in runs:
        entries = [e for e in per_run.get(run.run_dir, []) if e.get("design") == "chosen"]
        if not entries:
            continue
        task, own = _split(run.env_id, run.config.get("env_kwargs"))
        key = (run.env_id, task)
        row = f"{run.group}/{run.method}" if run.group else run.method
        row = f"{row}, designed on {own}"
        designed_on[key][row] = own
        methods[key][row] = run.method
        for e in entries:
            if finite(e.get("eval_return")):
                _, ground = _split(run.env_id, e["schedule"].get("env_kwargs"))
                chosen[key][row][ground][run.seed][int(e["train_seed"])] = float(e["eval_return"])
                schedules[key].add(_schedule(e))
    out = []
    for key, rows in chosen.items():
        env_id, task = key
        if all(set(by_ground) == {designed_on[key][row]} for row, by_ground in rows.items()):
            continue  # every design on its own ground only: the retrain section's table
        grounds = sorted({g for by_ground in rows.values() for g in by_ground}, key=_flat_first)
        default, random = _references(
            references.get(env_id.rsplit(":", 1)[-1], []), key, schedules[key]
        )
        returns = {
            row: {
                g: {seed: float(np.mean(list(t.values()))) for seed, t in sorted(s.items())}
                for g, s in by_ground.items()
            }
            for row, by_ground in sorted(rows.items())
        }
        shared = schedules[key]
        part = CrossGround(
            env_id=env_id,
            task=", ".join(
                f"{k}={v if isinstance(v, str) else json.dumps(v)}"
                for k, v in json.loads(task).items()
            ),
            grounds=grounds,
            designed_on=dict(sorted(designed_on[key].items())),
            methods=dict(sorted(methods[key].items())),
            returns=returns,
            default=default,
            random=random,
            schedule=json.loads(next(iter(shared))) if len(shared) == 1 else None,
        )
        part.own_vs_other = _own_vs_other(part)
        out.append(part)
    return out


def _flat_first(ground: str) -> tuple[bool, str]:
    return (ground != FLAT, ground)


def _references(
    entries: list[dict[str, Any]], key: tuple[str, str], schedules: set[str]
) -> tuple[dict[str, list[float]], dict[str, list[float]]]:
    """``(ground -> the default design's returns, ground -> each random design's mean)`` of
    the robot's reference entries at the task and the chosen designs' schedules."""
    env_id, task = key
    seen: dict[tuple[str, str, int], float] = {}
    for e in entries:
        if not finite(e.get("eval_return")) or _schedule(e) not in schedules:
            continue
        entry_task, ground = _split(env_id, e["schedule"].get("env_kwargs"))
        if entry_task == task:
            seen.setdefault(
                (ground, str(e["design"]), int(e["train_seed"])), float(e["eval_return"])
            )
    default: dict[str, list[float]] = defaultdict(list)
    by_random: dict[tuple[str, str], list[float]] = defaultdict(list)
    for (ground, design, _), value in sorted(seen.items()):
        if design == "default":
            default[ground].append(value)
        elif design.startswith("random-"):
            by_random[(ground, design)].append(value)
    random: dict[str, list[float]] = defaultdict(list)
    for (ground, _), values in sorted(by_random.items()):
        random[ground].append(float(np.mean(values)))
    return dict(default), dict(random)


def _own_vs_other(part: CrossGround) -> list[tuple[str, str, str, Any]]:
    """On each ground: each method's designs made for it against the same method's designs
    made for another ground."""
    out = []
    for ground in part.grounds:
        for own, own_ground in part.designed_on.items():
            if own_ground != ground or ground not in part.returns[own]:
                continue
            for other, other_ground in part.designed_on.items():
                same_method = part.methods[other] == part.methods[own]
                if other_ground == ground or not same_method or ground not in part.returns[other]:
                    continue
                x = list(part.returns[own][ground].values())
                y = list(part.returns[other][ground].values())
                out.append((ground, own, other, probability_of_improvement(x, y)))
    return out


def _cell(values: list[float]) -> str:
    if not values:
        return "–"
    if len(values) == 1:
        return f"{values[0]:.1f} (1)"
    return f"{np.mean(values):.1f} ± {np.std(values, ddof=1):.1f} ({len(values)})"


def markdown(part: CrossGround) -> list[str]:
    """The Markdown section of one robot's cross-evaluation."""
    title = f"{part.env_id} ({part.task})" if part.task else part.env_id
    lines = [
        f"## Designs for terrain: {title}, retrained on each ground",
        "",
        "From `c2 bench retrain` and `c2 bench retrain --env-kwargs ...`: each complete run's "
        "chosen design (its best-evaluated later design) trained from scratch on each ground "
        "with one schedule, mean ± std over the runs' seeds (n; each the mean over training "
        "seeds); the default design over training seeds and the random designs over designs, "
        "trained the same way. Compare down a column (one ground, one difficulty), not "
        "across.",
        "",
    ]
    if part.schedule is None:
        lines += ["The entries were retrained on different schedules: read with care.", ""]
    header = ["Designs", *(f"on {g}" for g in part.grounds)]
    rows = [
        [row] + [_cell(list(by_ground.get(g, {}).values())) for g in part.grounds]
        for row, by_ground in part.returns.items()
    ]
    rows.append(["default design", *(_cell(part.default.get(g, [])) for g in part.grounds)])
    rows.append(["random designs", *(_cell(part.random.get(g, [])) for g in part.grounds)])
    lines += [
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
        *("| " + " | ".join(r) + " |" for r in rows),
        "",
    ]
    for ground, own, other, p in part.own_vs_other:
        chance = "–" if p is None else f"{p.point:.2f} [{p.low:.2f}, {p.high:.2f}]"
        lines.append(f"- on {ground}: P({own} > {other}) = {chance} (its own ground's designs)")
    if part.own_vs_other:
        lines.append("")
    return lines
