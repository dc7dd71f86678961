"""The report's views are views of one model: ``results.json`` is ``dataclasses.asdict`` of the
:class:`~c2bench.leaderboard.model.Report` (a field added to the model is in the JSON with no
other edit), and ``results.csv`` is a flat view of that dict whose value columns are the
model's :class:`Cell` and :class:`Interval` fields."""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_report import HC, write_run

from c2algos.codesign.records import ProbeRecord
from c2bench.leaderboard.aggregate import build_report
from c2bench.leaderboard.experiment import run_dir_for
from c2bench.leaderboard.model import Cell, Report
from c2bench.leaderboard.report import write_report
from c2bench.leaderboard.stats import Interval
from c2bench.leaderboard.views.results_csv import (
    CELL_COLUMNS,
    CSV_FIELDS,
    INTERVAL_COLUMNS,
    csv_rows,
)
from c2bench.leaderboard.views.results_json import SCHEMA_VERSION, report_to_dict


def assert_written_as(value: Any, data: Any, root: Path, where: str = "report") -> None:
    """``data`` is ``value`` as the JSON view writes it: each dataclass a dict of exactly its
    fields in their order, dict keys as strings, sequences and arrays as lists, paths under
    ``root`` relative to it, the rest as is."""
    if dataclasses.is_dataclass(value):
        names = [f.name for f in dataclasses.fields(value)]
        assert list(data) == names, where
        for name in names:
            assert_written_as(getattr(value, name), data[name], root, f"{where}.{name}")
    elif isinstance(value, dict):
        assert list(data) == [str(k) for k in value], where
        for k, v in value.items():
            assert_written_as(v, data[str(k)], root, f"{where}[{k!r}]")
    elif isinstance(value, set):
        assert data == sorted(value), where
    elif isinstance(value, list | tuple | np.ndarray):
        assert isinstance(data, list) and len(data) == len(value), where
        for i, (v, d) in enumerate(zip(value, data, strict=True)):
            assert_written_as(v, d, root, f"{where}[{i}]")
    elif isinstance(value, Path):
        assert data == (value.relative_to(root) if value != root else value).as_posix(), where
    else:
        assert type(data) is type(value.item() if hasattr(value, "item") else value), where
        assert data == value, where


@pytest.fixture
def root(tmp_path: Path) -> Path:
    """c2 and random, two complete seeds each with a surrogate probe, and a partial run."""
    rng = np.random.default_rng(0)
    for method, later in (("c2", [3.0, 4.0]), ("random", [1.0, 0.5])):
        for seed in (0, 1):
            returns = [1.0, 2.0 + seed, *(r + seed for r in later)]
            run = write_run(run_dir_for(tmp_path, "", HC, method, seed), HC, method, seed, returns)
            for i in range(len(returns)):
                scores, realised = rng.normal(size=(2, 5))
                designs = [
                    {"morph": [1.0 + k], "score": float(s), "return": float(r),
                     "discounted_return": float(r / 2)}
                    for k, (s, r) in enumerate(zip(scores, realised, strict=True))
                ]  # fmt: skip
                run.append_probe(
                    ProbeRecord.from_row({"iteration": i, "designs": designs, "seconds": 1.0})
                )
    write_run(run_dir_for(tmp_path, "", HC, "random", 2), HC, "random", 2, [5.0], complete=False)
    return tmp_path


@pytest.fixture
def report(root: Path) -> Report:
    return build_report(root)


def test_the_json_view_is_asdict_of_the_model(report: Report) -> None:
    data = report_to_dict(report)
    assert list(data)[0] == "schema_version" and data.pop("schema_version") == SCHEMA_VERSION
    assert data["problems"] == [] and {t.env_id for t in report.tables} == {HC}
    assert any(t.probes for t in report.tables) and any(t.budget_matched for t in report.tables)
    assert_written_as(report, data, report.root)
    assert json.loads(json.dumps(data)) == data  # what a reader of the file gets: the same
    # What the report derives is a field, so it is in the JSON: the runs' returns, verdicts.
    (table, *_) = report.tables
    entry = data["tables"][0]
    assert entry["methods"]["c2"]["returns"]["1"] == [1.0, 3.0, 4.0, 5.0]
    assert entry["methods"]["random"]["partial_seeds"] == [2]
    assert entry["comparisons"][0]["underpowered"] is table.comparisons[0].underpowered is True
    assert entry["probes"]["c2"]["mean_rho"]["n"] == 2
    assert [r["status"] for r in data["run_summaries"]] == [
        "complete" if r.complete else "partial" for r in report.runs
    ]
    assert "runs" not in entry and "runs" not in data  # the raw records are not written


def test_a_field_added_to_the_model_is_in_the_json(report: Report) -> None:
    @dataclasses.dataclass
    class CellWithMedian(Cell):
        median: float = 0.0

    stats = report.tables[0].methods["c2"]
    stats.all = CellWithMedian(stats.all.mean, stats.all.std, stats.all.n, median=4.0)
    data = report_to_dict(report)
    assert data["tables"][0]["methods"]["c2"]["all"] == {
        "mean": stats.all.mean,
        "std": stats.all.std,
        "n": stats.all.n,
        "median": 4.0,
    }


def test_the_csv_columns_come_from_the_model(report: Report) -> None:
    # Its value columns are the fields of Cell and Interval: a field added there is a column
    # to name here (csv_rows fails on a key it has no column for).
    assert set(CELL_COLUMNS) == {f.name for f in dataclasses.fields(Cell)}
    assert set(INTERVAL_COLUMNS) == {f.name for f in dataclasses.fields(Interval)}
    assert set(CSV_FIELDS) == {
        "source", "group", "env_id", "method", "statistic",
        *CELL_COLUMNS.values(), *INTERVAL_COLUMNS.values(),
    }  # fmt: skip
    rows = [r for r in csv_rows(report) if r["source"] == "ours"]
    assert rows and all(set(r) <= set(CSV_FIELDS) for r in rows)
    tables = {t.group: t for t in report.tables}
    seen = set()
    for row in rows:
        stats = tables[row["group"]].methods[row["method"]]
        statistic = row["statistic"]
        if statistic in ("iqm", "iqm_later"):
            interval = stats.iqm if statistic == "iqm" else stats.later_iqm
            expected = {c: getattr(interval, f) for f, c in INTERVAL_COLUMNS.items()}
            assert row == {**row, **expected, "n_seeds": stats.n_seeds}, row
        else:
            probe = tables[row["group"]].probes.get(row["method"])
            c = {
                "mean": stats.all,
                "mean_initial": stats.initial,
                "mean_later": stats.later,
                "probe_spearman": probe and probe.mean_rho,
                "probe_overestimation": probe and probe.mean_overestimation,
            }.get(statistic)
            if statistic.startswith("iteration_"):
                c = stats.cells[int(statistic.removeprefix("iteration_"))]
            if statistic.startswith("best_so_far_at_"):
                budget = tables[row["group"]].budget_matched
                point = int(statistic.removeprefix("best_so_far_at_"))
                c = budget.cells[row["method"]][budget.points.index(point)]
            assert c is not None, statistic
            assert row == {**row, **{col: getattr(c, f) for f, col in CELL_COLUMNS.items()}}
        seen.add(statistic.split("_")[0])
    assert {"iteration", "mean", "iqm", "probe", "best"} <= seen


def test_the_written_files_are_the_views(root: Path) -> None:
    report = write_report(root, plots=False)
    data = json.loads((root / "results.json").read_text())
    assert data == report_to_dict(report)
    with open(root / "results.csv", newline="") as f:
        written = list(csv.DictReader(f))
    assert list(written[0]) == list(CSV_FIELDS)
    expected = [
        {k: "" if r.get(k) is None else str(r[k]) for k in CSV_FIELDS} for r in csv_rows(data)
    ]
    assert written == expected
