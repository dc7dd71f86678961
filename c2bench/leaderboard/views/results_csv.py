"""The CSV view: the long-format rows of ``results.csv`` (:func:`csv_rows`), a flat view of the
JSON view's dict (``dataclasses.asdict`` of the model, :mod:`.results_json`).

A row is one statistic: the model's :class:`~c2bench.leaderboard.model.Cell` (mean, std, n) or
:class:`~c2bench.leaderboard.stats.Interval` (point, low, high) of a method, its fields in the
columns :data:`CELL_COLUMNS` and :data:`INTERVAL_COLUMNS` name.
"""

from __future__ import annotations

import csv
import io
from typing import Any

from c2bench.leaderboard.model import Report
from c2bench.leaderboard.views.results_json import report_to_dict

KEY_COLUMNS = ("source", "group", "env_id", "method", "statistic")
CELL_COLUMNS = {"n": "n_seeds", "mean": "value", "std": "std"}
"""Field of :class:`~c2bench.leaderboard.model.Cell` -> its column."""
INTERVAL_COLUMNS = {"point": "value", "low": "ci_low", "high": "ci_high"}
"""Field of :class:`~c2bench.leaderboard.stats.Interval` -> its column (``n_seeds``: the
method's)."""
CSV_FIELDS = (*KEY_COLUMNS, *dict.fromkeys([*CELL_COLUMNS.values(), *INTERVAL_COLUMNS.values()]))


def _columns(value: dict[str, Any], names: dict[str, str]) -> dict[str, Any]:
    """A Cell's or Interval's dict under its columns' names."""
    return {names[k]: v for k, v in value.items()}


def csv_rows(report: Report | dict[str, Any]) -> list[dict[str, Any]]:
    """Long-format rows of ``results.csv``: ours and the paper's, one statistic per row, read
    from the JSON view's dict (:func:`~c2bench.leaderboard.views.results_json.report_to_dict`;
    a :class:`Report` is turned into it first), so the CSV says nothing the JSON does not.

    Our statistics: ``iteration_K`` (0-based), ``mean``, ``mean_initial``, ``mean_later``,
    ``iqm``, ``iqm_later``, ``probe_spearman`` and ``probe_overestimation`` (over seeds of
    each seed's mean over its iterations, where runs have a probe), ``best_so_far_at_N`` (env
    steps); the paper's: ``#K`` as it prints them (1-based) and ``mean``.
    """
    data = report_to_dict(report) if isinstance(report, Report) else report
    rows = []
    for t in data["tables"]:
        for m, s in t["methods"].items():
            base = {"source": "ours", "group": t["group"], "env_id": t["env_id"], "method": m}

            def add(statistic: str, c: dict[str, Any] | None, base=base) -> None:
                if c is not None:
                    rows.append({**base, "statistic": statistic, **_columns(c, CELL_COLUMNS)})

            for k in t["columns"]:
                add(f"iteration_{k}", s["cells"].get(str(k)))
            add("mean", s["all"])
            add("mean_initial", s["initial"])
            add("mean_later", s["later"])
            for name, interval in (("iqm", s["iqm"]), ("iqm_later", s["later_iqm"])):
                if interval is not None:
                    columns = _columns(interval, INTERVAL_COLUMNS)
                    rows.append({**base, "statistic": name, "n_seeds": s["n_seeds"], **columns})
            if m in t["probes"]:
                add("probe_spearman", t["probes"][m]["mean_rho"])
                add("probe_overestimation", t["probes"][m]["mean_overestimation"])
            if t["budget_matched"] is not None:
                budget = t["budget_matched"]
                for point, c in zip(budget["points"], budget["cells"][m], strict=True):
                    add(f"best_so_far_at_{point}", c)
    paper = data["paper"]
    for env_id, table in paper["table"].items():
        for m, r in table.items():
            base = {"source": "paper", "group": "", "env_id": env_id, "method": m}
            for k, mean, std in zip(paper["iterations"], r["means"], r["stds"], strict=True):
                rows.append({**base, "statistic": f"#{k}", "value": mean, "std": std})
            rows.append({**base, "statistic": "mean", "value": r["mean"]})
    return rows


def csv_text(data: dict[str, Any]) -> str:
    """The text of ``results.csv``: :data:`CSV_FIELDS` and :func:`csv_rows` of ``data``."""
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=CSV_FIELDS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(csv_rows(data))
    return text.getvalue()
