"""``c2 bench report``: read the runs under a root, aggregate them, draw and write the report.

Writes ``LEADERBOARD.md``, ``results.json``, ``results.csv`` and ``plots/`` into the root.
The steps are separate modules: :mod:`~c2bench.leaderboard.reading` (run directories, through
:class:`~c2bench.rundir.RunDirectory`, and their problems), :mod:`~c2bench.leaderboard.aggregate`
(the runs grouped into tables, each part computed by one of :mod:`~c2bench.leaderboard.analyses`
into the dataclasses of :mod:`~c2bench.leaderboard.model`), :mod:`~c2bench.leaderboard.plots`
(figures) and :mod:`~c2bench.leaderboard.views` (the Markdown, JSON and CSV views: the JSON is
``dataclasses.asdict`` of the model, the CSV rows are read from that dict); each imports only
the ones before it.
"""

from __future__ import annotations

import json
from pathlib import Path

from c2bench.leaderboard.aggregate import build_report
from c2bench.leaderboard.model import Report
from c2bench.leaderboard.views.markdown import render_markdown
from c2bench.leaderboard.views.results_csv import csv_text
from c2bench.leaderboard.views.results_json import report_to_dict
from c2bench.rundir import atomic_write_text


class ReportProblems(Exception):
    """``strict`` and the runs have problems; ``report.problems`` lists them."""

    def __init__(self, report: Report) -> None:
        super().__init__(f"{len(report.problems)} problem(s) in the run directories")
        self.report = report


def write_report(
    root: Path, *, plots: bool = True, strict: bool = False, complete_only: bool = False
) -> Report:
    """Build the report of ``root`` and write LEADERBOARD.md, results.json, results.csv, plots/
    (``complete_only``: of the complete runs only, see :func:`build_report`).

    Raises:
        ReportProblems: ``strict`` and a run directory has a problem (nothing is written).
    """
    root = Path(root)
    report = build_report(root, complete_only=complete_only)
    if strict and report.problems:
        raise ReportProblems(report)
    images = {}
    if plots:
        from c2bench.leaderboard.plots import make_plots  # matplotlib only when drawing

        images = make_plots(report, root / "plots")
    atomic_write_text(root / "LEADERBOARD.md", render_markdown(report, images))
    data = report_to_dict(report)  # results.json; results.csv is read from the same dict
    atomic_write_text(root / "results.json", json.dumps(data, indent=2) + "\n")
    atomic_write_text(root / "results.csv", csv_text(data))
    return report
