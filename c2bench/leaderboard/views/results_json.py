"""The JSON view: the dict written as ``results.json`` (:func:`report_to_dict`).

It is ``dataclasses.asdict`` of the :class:`~c2bench.leaderboard.model.Report`, made plain
for JSON (:func:`plain`), with the layout's version first (:data:`SCHEMA_VERSION`): every field
of the model, and so every field added to it, is in the file under its own name, with no list
of keys here. What the report computes from the runs is a field (:attr:`MethodStats.returns`,
:attr:`PairCheck.appears`, ...); the runs themselves are not (their summaries are
:attr:`Report.run_summaries`), nor the words, which are the Markdown view's.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from c2bench.leaderboard.model import Report

SCHEMA_VERSION = 2
"""The layout of ``results.json``: 2 is ``dataclasses.asdict`` of the model; 1, the layout
before it, had no ``schema_version`` key and was written key by key."""


def plain(value: Any, root: Path) -> Any:
    """``value`` (what ``dataclasses.asdict`` returns) as JSON writes and reads it back: dict
    keys as strings, tuples and lists as lists, sets as sorted lists, numpy arrays and scalars
    as lists and numbers, paths under ``root`` relative to it (others as given)."""
    if isinstance(value, dict):
        return {str(k): plain(v, root) for k, v in value.items()}
    if isinstance(value, set | frozenset):
        return [plain(v, root) for v in sorted(value)]
    if isinstance(value, list | tuple):
        return [plain(v, root) for v in value]
    if isinstance(value, Path):
        inside = value != root and value.is_relative_to(root)
        return (value.relative_to(root) if inside else value).as_posix()
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return value.tolist()
    return value


def report_to_dict(report: Report) -> dict[str, Any]:
    """The content of ``results.json``: ``{"schema_version": 2, **asdict(report)}``, plain."""
    data = plain(dataclasses.asdict(report), Path(report.root))
    return {"schema_version": SCHEMA_VERSION, **data}
