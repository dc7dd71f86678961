"""Surrogate fidelity from ``probe.jsonl`` (:attr:`Table.probes`, ``probe_comparisons``)."""

from __future__ import annotations

from collections import defaultdict
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from c2bench.leaderboard.analyses.common import _mean_or_none, pair_check
from c2bench.leaderboard.model import MethodStats, PairCheck, ProbeStats
from c2bench.leaderboard.reading import Problem, RunRecord
from c2bench.leaderboard.stats import spearman
from c2bench.rundir import RunDataError, RunDirectory, finite


# ----------------------------------------------------------------------------- surrogate probe
def _mean_scale(design: dict[str, Any]) -> float | None:
    """The mean of a probe design's coordinates (its overall size); ``None`` without one."""
    morph = design.get("morph")
    if not isinstance(morph, list) or not morph or not all(finite(v) for v in morph):
        return None
    return float(np.mean(morph))


def _probe_iteration(
    designs: list[dict[str, Any]],
) -> tuple[float | None, float | None, float | None]:
    """Spearman(score, zero-shot return), mean(score - discounted return) and
    Spearman(mean design scale, zero-shot return) of one record's probe designs (those with
    finite values)."""
    keys = ("score", "return", "discounted_return")
    rows = [
        [float(d[k]) for k in keys]
        for d in designs
        if isinstance(d, dict) and all(finite(d.get(k)) for k in keys)
    ]
    sized = [
        (_mean_scale(d), float(d["return"]))
        for d in designs
        if isinstance(d, dict) and finite(d.get("return")) and _mean_scale(d) is not None
    ]
    size_rho = spearman(*np.array(sized).T) if len(sized) > 1 else None
    if not rows:
        return None, None, size_rho
    score, ret, discounted = np.array(rows).T
    return spearman(score, ret), float(np.mean(score - discounted)), size_rho


def probe_stats(
    methods: dict[str, MethodStats], probes: dict[Path, list[dict[str, Any]]]
) -> dict[str, ProbeStats]:
    """The surrogate probe of every method with at least one run that has ``probe.jsonl``
    (``probes``: run directory -> its records); runs without one are left out."""
    out = {}
    for m, s in methods.items():
        rho: dict[int, dict[int, float]] = defaultdict(dict)
        over: dict[int, dict[int, float]] = defaultdict(dict)
        size: dict[int, dict[int, float]] = defaultdict(dict)
        n_designs, seconds = 0, []
        for run in s.runs:
            for record in probes.get(run.run_dir, []):
                iteration = record.get("iteration")
                if not isinstance(iteration, int) or isinstance(iteration, bool):
                    continue  # read_probe vouches for "designs" only
                r, o, z = _probe_iteration(record["designs"])
                n_designs = max(n_designs, len(record["designs"]))
                if finite(record.get("seconds")):
                    seconds.append(float(record["seconds"]))
                if r is not None:
                    rho[iteration][run.seed] = r
                if o is not None:
                    over[iteration][run.seed] = o
                if z is not None:
                    size[iteration][run.seed] = z
        if not rho and not over:
            continue

        def by_seed(table: dict[int, dict[int, float]]) -> dict[int, float]:
            seeds: dict[int, list[float]] = defaultdict(list)
            for values in table.values():
                for seed, v in values.items():
                    seeds[seed].append(v)
            return {seed: float(np.mean(v)) for seed, v in sorted(seeds.items())}

        every = [v for values in rho.values() for v in values.values()]
        out[m] = ProbeStats(
            method=m,
            rho=dict(sorted(rho.items())),
            overestimation=dict(sorted(over.items())),
            seed_rho=by_seed(rho),
            seed_overestimation=by_seed(over),
            positive=float(np.mean(np.array(every) > 0)) if every else None,
            n_designs=n_designs,
            seconds=_mean_or_none(seconds),
            seed_size_rho=by_seed(size),
        )
    return out


def probe_comparisons(env_id: str, probes: dict[str, ProbeStats]) -> list[PairCheck]:
    """Welch's test on the per-seed mean Spearman between every two methods with a probe."""
    per_seed = {m: p.seed_rho for m, p in probes.items() if p.seed_rho}
    names = list(per_seed)
    return [
        replace(pair_check(env_id, a, b, per_seed), paper_p=None)
        for i, a in enumerate(names)
        for b in names[i + 1 :]
    ]


def read_probes(runs: list[RunRecord]) -> tuple[dict[Path, list[dict[str, Any]]], list[Problem]]:
    """Each run's ``probe.jsonl`` records (through :meth:`RunDirectory.read_probe`); a malformed
    file is a problem and its run is left out of the probe tables."""
    probes, problems = {}, []
    for run in runs:
        try:
            records = RunDirectory(run.run_dir).read_probe()
        except RunDataError as err:
            path = RunDirectory(run.run_dir).probe
            message = str(err).removeprefix(f"{path}:")
            problems.append(Problem("malformed", path, f"line {message}; left out of the probe"))
            continue
        if records:
            probes[run.run_dir] = records
    return probes, problems
