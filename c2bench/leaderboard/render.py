"""Rendering a :class:`~c2bench.leaderboard.model.Report`: ``LEADERBOARD.md``,
``results.json`` and ``results.csv``. Every sentence the report says is built by the views,
from the numbers :mod:`~c2bench.leaderboard.analyses` computed (the figures are
:mod:`~c2bench.leaderboard.plots`'s, passed in as paths).

The headlines are worded by one rule (:func:`pair_verdict`): a pair of the paper's ordering
"appears" only where our seeds put it in the paper's order and both Welch's test and the exact
Mann-Whitney test give p < 0.05; otherwise it is "same order, not significant" or "reversed",
with its p-values, and where so few seeds ran that the exact test cannot go below 0.05 the
verdict says that instead of reading anything into the p-values.
The views live in :mod:`~c2bench.leaderboard.views` (words, markdown, results_json,
results_csv); this module re-exports each of their public names from where it was before.
"""

from __future__ import annotations

from c2bench.leaderboard.analyses.common import arm_of
from c2bench.leaderboard.model import (
    SIGNIFICANT,
    AblationStats,
    Cell,
    ClaimCheck,
    MethodStats,
    OrderingCheck,
    PairCheck,
    Report,
    RunRecord,
    Table,
    cell,
    relative,
)
from c2bench.leaderboard.views.markdown import render_markdown
from c2bench.leaderboard.views.results_csv import (
    CSV_FIELDS,
    csv_rows,
    csv_text,
)
from c2bench.leaderboard.views.results_json import (
    SCHEMA_VERSION,
    plain,
    report_to_dict,
)
from c2bench.leaderboard.views.words import (
    NORMALISED_NOTE,
    PROBE_NOTE,
    RETRAIN_NOTE,
    STATISTICS_NOTE,
    TERMS_NOTE,
    ablation_quantity,
    ablation_sentence,
    describe_budget,
    initial_note,
    ordering_sentence,
    pair_verdict,
    settings_lines,
    underpowered_text,
)

__all__ = [
    "CSV_FIELDS",
    "NORMALISED_NOTE",
    "PROBE_NOTE",
    "RETRAIN_NOTE",
    "SCHEMA_VERSION",
    "STATISTICS_NOTE",
    "TERMS_NOTE",
    "ablation_quantity",
    "ablation_sentence",
    "csv_rows",
    "csv_text",
    "describe_budget",
    "initial_note",
    "ordering_sentence",
    "pair_verdict",
    "plain",
    "render_markdown",
    "report_to_dict",
    "settings_lines",
    "underpowered_text",
    # the model's names render imported before, importable from here as they were
    "SIGNIFICANT",
    "AblationStats",
    "Cell",
    "ClaimCheck",
    "MethodStats",
    "OrderingCheck",
    "PairCheck",
    "Report",
    "RunRecord",
    "Table",
    "arm_of",
    "cell",
    "relative",
]
