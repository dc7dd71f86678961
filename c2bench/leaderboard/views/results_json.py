"""The JSON view: the dict written as ``results.json`` (:func:`report_to_dict`)."""

from __future__ import annotations

import dataclasses
from typing import Any

from c2bench.leaderboard.analyses.registry import json_parts
from c2bench.leaderboard.model import Cell, MethodStats, PairCheck, Report, relative
from c2bench.leaderboard.paper_table import (
    PAPER_BUDGET,
    PAPER_ITERATIONS,
    PAPER_P_VALUES,
    PAPER_TABLE,
    paper_ordering,
)
from c2bench.leaderboard.views.words import (
    NORMALISED_NOTE,
    STATISTICS_NOTE,
    ablation_sentence,
    describe_budget,
    ordering_sentence,
)


# ----------------------------------------------------------------------------- machine-readable
def _cell_dict(c: Cell | None) -> dict[str, Any] | None:
    return None if c is None else vars(c)


def _seeds(values: dict[int, float]) -> dict[str, float]:
    return {str(k): v for k, v in values.items()}


def _pair_dict(c: PairCheck) -> dict[str, Any]:
    extra = {"underpowered": c.underpowered}
    return {**dataclasses.asdict(c), "same_order": c.same_order, "appears": c.appears, **extra}


def report_to_dict(report: Report) -> dict[str, Any]:
    """The content of ``results.json``."""

    def stats_dict(s: MethodStats) -> dict[str, Any]:
        return {
            "n_seeds": s.n_seeds,
            "partial_seeds": s.partial_seeds,
            "cells": {str(k): vars(c) for k, c in s.cells.items()},
            "seed_means": _seeds(s.seed_means),
            "initial_means": _seeds(s.initial_means),
            "later_means": _seeds(s.later_means),
            "all": _cell_dict(s.all),
            "initial": _cell_dict(s.initial),
            "later": _cell_dict(s.later),
            "iqm": vars(s.iqm),
            "later_iqm": None if s.later_iqm is None else vars(s.later_iqm),
            "best": _seeds(s.best),
            "returns": {str(r.seed): r.returns.tolist() for r in s.runs},
        }

    tables = []
    for t in report.tables:
        entry: dict[str, Any] = {
            "group": t.group,
            "env_id": t.env_id,
            "slug": t.slug,
            "budget": describe_budget(t.runs),
            "columns": t.columns,
            "methods": {m: stats_dict(s) for m, s in t.methods.items()},
            "comparisons": [
                {**dataclasses.asdict(c), "underpowered": c.underpowered} for c in t.comparisons
            ],
            "ordering": t.ordering,
            "paper_ordering": paper_ordering(t.env_id),
            "ordering_sentence": ordering_sentence(t),
            "paper_pairs": [_pair_dict(c) for c in t.paper_pairs],
            "paper_layout_means": {m: _cell_dict(c) for m, c in t.paper_means.items()},
        }
        if t.budget_matched is not None:
            entry["budget_matched"] = {
                "budget": t.budget_matched.budget,
                "points": t.budget_matched.points,
                "cells": {
                    m: [_cell_dict(c) for c in cells] for m, cells in t.budget_matched.cells.items()
                },
            }
        entry["beta"] = {
            m: {
                "episodes": b.n,
                "inside_0_1": b.inside,
                "mean": b.mean,
                "mean_initial": b.initial_mean,
                "mean_later": b.later_mean,
            }
            for m, b in t.betas.items()
        }
        if t.return_terms:
            entry["return_terms"] = {
                m: {
                    "forward": _seeds(r.forward),
                    "survival": _seeds(r.survival),
                    "other": _seeds(r.other),
                    "return": _seeds(r.total),
                    "survival_share": r.share(r.survival),
                    "forward_share": r.share(r.forward),
                }
                for m, r in t.return_terms.items()
            }
        if t.retrain is not None:
            entry["retrain"] = {
                "chosen": {m: _seeds(v) for m, v in t.retrain.methods.items()},
                "in_the_run": {m: _seeds(v) for m, v in t.retrain.run_returns.items()},
                "default": t.retrain.default,
                "random": t.retrain.random,
                "schedule": t.retrain.schedule,
                "p_above_default": {
                    m: None if i is None else vars(i) for m, i in t.retrain.vs_default.items()
                },
                "p_above_random": {
                    m: None if i is None else vars(i) for m, i in t.retrain.vs_random.items()
                },
            }
        if t.probes:
            entry["probe"] = {
                "methods": {
                    m: {
                        "n_designs": p.n_designs,
                        "spearman": {str(i): _seeds(v) for i, v in p.rho.items()},
                        "overestimation": {str(i): _seeds(v) for i, v in p.overestimation.items()},
                        "seed_spearman": _seeds(p.seed_rho),
                        "seed_size_spearman": _seeds(p.seed_size_rho),
                        "seed_overestimation": _seeds(p.seed_overestimation),
                        "share_positive": p.positive,
                        "seconds_per_iteration": p.seconds,
                    }
                    for m, p in t.probes.items()
                },
                "comparisons": [_pair_dict(c) for c in t.probe_comparisons],
            }
        if t.ablation is not None:
            ab = t.ablation
            entry["ablation"] = {
                "kind": ab.kind,
                "read_iterations": ab.read,
                "scores": {
                    m: {str(k): v for k, v in s.score.items()} for m, s in ab.methods.items()
                },
                "claims": [
                    {
                        "a": c.a,
                        "b": c.b,
                        "mean_a": c.mean_a,
                        "mean_b": c.mean_b,
                        "holds": c.holds,
                        "p_value": c.p_value,
                    }
                    for c in ab.claims
                ],  # fmt: skip
                "sentence": ablation_sentence(ab),
            }
        entry.update(json_parts(t.extras))  # the registered analyses' parts
        tables.append(entry)
    return {
        "name": report.name,
        "root": str(report.root),
        "generated_utc": report.generated,
        "statistics": STATISTICS_NOTE,
        "problems": [
            {"kind": p.kind, "path": relative(report, p.path), "message": p.message}
            for p in report.problems
        ],
        "tables": tables,
        "runs": [
            {
                "group": r.group,
                "env_id": r.env_id,
                "method": r.method,
                "seed": r.seed,
                "profile": r.profile,
                "status": "complete" if r.complete else "partial",
                "design_iterations": len(r.designs),
                "eval_returns": r.returns.tolist(),
                "run_dir": relative(report, r.run_dir),
            }
            for r in report.runs
        ],
        "missing_runs": report.missing,
        "cross_ground": [dataclasses.asdict(part) for part in report.cross_ground],
        "normalised": None
        if report.normalised is None
        else {
            "note": NORMALISED_NOTE,
            "tables": report.normalised.tables,
            "scale": {
                slug: {"zero": z, "one": o, "best": b}
                for slug, (z, o, b) in report.normalised.scale.items()
            },
            "per_table": {
                slug: {m: _cell_dict(c) for m, c in cells.items()}
                for slug, cells in report.normalised.per_table.items()
            },
            "aggregate": {m: vars(i) for m, i in report.normalised.aggregate.items()},
            "robots": report.normalised.robots,
            "ill_conditioned": sorted(report.normalised.ill_conditioned),
        },
        "paper": {
            "budget": PAPER_BUDGET,
            "iterations": list(PAPER_ITERATIONS),
            "table": {
                env_id: {m: vars(row) for m, row in rows.items()}
                for env_id, rows in PAPER_TABLE.items()
            },
            "p_values": {
                env_id: [{"a": a, "b": b, "p_value": p} for (a, b), p in pv.items()]
                for env_id, pv in PAPER_P_VALUES.items()
            },
        },
    }
