"""The CSV view: the long-format rows of ``results.csv`` (:func:`csv_rows`), read from the JSON
view's dict."""

from __future__ import annotations

import dataclasses
from typing import Any

from c2bench.leaderboard.model import Report, cell
from c2bench.leaderboard.views.results_json import report_to_dict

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
        probes = t.get("probe", {}).get("methods", {})
        for m, s in t["methods"].items():
            base = {"source": "ours", "group": t["group"], "env_id": t["env_id"], "method": m}

            def add(statistic: str, c: dict[str, Any] | None, base=base) -> None:
                if c is not None:
                    rows.append(
                        {
                            **base,
                            "statistic": statistic,
                            "n_seeds": c["n"],
                            "value": c["mean"],
                            "std": c["std"],
                        }
                    )

            for k in t["columns"]:
                add(f"iteration_{k}", s["cells"].get(str(k)))
            add("mean", s["all"])
            add("mean_initial", s["initial"])
            add("mean_later", s["later"])
            for name, interval in (("iqm", s["iqm"]), ("iqm_later", s["later_iqm"])):
                if interval is not None:
                    rows.append(
                        {
                            **base,
                            "statistic": name,
                            "n_seeds": s["n_seeds"],
                            "value": interval["point"],
                            "ci_low": interval["low"],
                            "ci_high": interval["high"],
                        }
                    )
            if m in probes:  # ProbeStats.mean_rho / mean_overestimation, from the seed means
                for name, key in (
                    ("spearman", "seed_spearman"),
                    ("overestimation", "seed_overestimation"),
                ):
                    c = cell(list(probes[m][key].values()))
                    add(f"probe_{name}", None if c is None else dataclasses.asdict(c))
            if "budget_matched" in t:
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
