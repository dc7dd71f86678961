"""The CSV view: the long-format rows of ``results.csv`` (:func:`csv_rows`)."""

from __future__ import annotations

from typing import Any

from c2bench.leaderboard.model import Cell, Report
from c2bench.leaderboard.paper_table import PAPER_ITERATIONS, PAPER_TABLE

CSV_FIELDS = (
    "source",
    "group",
    "env_id",
    "method",
    "statistic",
    "n_seeds",
    "value",
    "std",
    "ci_low",
    "ci_high",
)


def csv_rows(report: Report) -> list[dict[str, Any]]:
    """Long-format rows of ``results.csv``: ours and the paper's, one statistic per row.

    Our statistics: ``iteration_K`` (0-based), ``mean``, ``mean_initial``, ``mean_later``,
    ``iqm``, ``iqm_later``, ``probe_spearman`` and ``probe_overestimation`` (over seeds of
    each seed's mean over its iterations, where runs have a probe), ``best_so_far_at_N`` (env
    steps); the paper's: ``#K`` as it prints them (1-based) and ``mean``.
    """
    rows = []
    for t in report.tables:
        for m, s in t.methods.items():
            base = {"source": "ours", "group": t.group, "env_id": t.env_id, "method": m}

            def add(statistic: str, c: Cell | None, base=base) -> None:
                if c is not None:
                    rows.append(
                        {
                            **base,
                            "statistic": statistic,
                            "n_seeds": c.n,
                            "value": c.mean,
                            "std": c.std,
                        }
                    )

            for k in t.columns:
                add(f"iteration_{k}", s.cells.get(k))
            add("mean", s.all)
            add("mean_initial", s.initial)
            add("mean_later", s.later)
            for name, interval in (("iqm", s.iqm), ("iqm_later", s.later_iqm)):
                if interval is not None:
                    rows.append(
                        {
                            **base,
                            "statistic": name,
                            "n_seeds": s.n_seeds,
                            "value": interval.point,
                            "ci_low": interval.low,
                            "ci_high": interval.high,
                        }
                    )
            if m in t.probes:
                add("probe_spearman", t.probes[m].mean_rho)
                add("probe_overestimation", t.probes[m].mean_overestimation)
            if t.budget_matched is not None:
                for point, c in zip(
                    t.budget_matched.points, t.budget_matched.cells[m], strict=True
                ):
                    add(f"best_so_far_at_{point}", c)
    for env_id, table in PAPER_TABLE.items():
        for m, r in table.items():
            base = {"source": "paper", "group": "", "env_id": env_id, "method": m}
            for k, mean, std in zip(PAPER_ITERATIONS, r.means, r.stds, strict=True):
                rows.append({**base, "statistic": f"#{k}", "value": mean, "std": std})
            rows.append({**base, "statistic": "mean", "value": r.mean})
    return rows
