"""The analyses a report runs on every table beyond the built-in ones: the one place to add one.

An :class:`Analysis` is a name, a ``compute(table)`` that returns a dataclass of numbers (or
``None``: nothing to say about that table) and, optionally, a ``markdown(part)`` that words it.
:func:`~c2bench.leaderboard.aggregate.build_table` calls each registered analysis once the
table's built-in parts are filled (so ``compute`` reads ``table.methods``, their runs, ...) and
stores the result in ``table.extras[name]``; ``results.json``, ``dataclasses.asdict`` of the
report, then has it under ``tables[i]["extras"][name]``, and the Markdown view appends
``markdown(part)`` at the end of the table's section. No other file changes: the model, the
views and the CSV stay as they are.

==============  ===========================================================================
``name``        the key in ``Table.extras`` and in ``extras`` of the table's entry of
                ``results.json``; an identifier that is no field of :class:`Table`
``compute``     ``(Table) -> dataclass | None``; numbers only (int-keyed dicts are fine: JSON
                writes their keys as strings)
``markdown``    ``(part) -> list[str]``: the lines of its Markdown section (``None``: JSON only)
==============  ===========================================================================

A module of this package defines its dataclass, its ``compute`` and its ``markdown`` and ends
with ``register(Analysis("name", compute, markdown))``; its name goes into :data:`MODULES` so
that the report imports it.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from c2bench.leaderboard.model import Table

# The modules of this package that register an analysis, imported by :func:`analyses`.
MODULES: tuple[str, ...] = ()

# The built-in parts of a table, which no analysis may be named like.
RESERVED = frozenset(f.name for f in dataclasses.fields(Table))


@dataclass(frozen=True)
class Analysis:
    """One analysis of every table (see the module's table)."""

    name: str
    compute: Callable[[Any], Any]
    markdown: Callable[[Any], list[str]] | None = None


_REGISTERED: dict[str, Analysis] = {}


def register(analysis: Analysis) -> Analysis:
    """Add ``analysis`` to every report made from now on; returns it.

    Raises:
        ValueError: its name is not an identifier, is a field of :class:`Table` or is
            registered already (nothing is registered).
    """
    name = analysis.name
    if not name.isidentifier() or name in RESERVED or name in _REGISTERED:
        taken = "a built-in key" if name in RESERVED else "registered already"
        why = "not an identifier" if not name.isidentifier() else taken
        raise ValueError(f"analysis name {name!r}: {why}; use a new identifier")
    _REGISTERED[name] = analysis
    return analysis


def unregister(name: str) -> None:
    """Remove the analysis ``name`` (no error where it is not registered)."""
    _REGISTERED.pop(name, None)


def analyses() -> list[Analysis]:
    """The registered analyses, in the order they were registered (:data:`MODULES` first)."""
    for module in MODULES:
        importlib.import_module(f"c2bench.leaderboard.analyses.{module}")
    return list(_REGISTERED.values())


def compute_extras(table: Any) -> dict[str, Any]:
    """Each registered analysis's part of ``table`` (those that return ``None`` left out).

    Raises:
        TypeError: an analysis returned something that is not a dataclass instance.
    """
    out = {}
    for analysis in analyses():
        part = analysis.compute(table)
        if part is None:
            continue
        if not dataclasses.is_dataclass(part) or isinstance(part, type):
            raise TypeError(
                f"analysis {analysis.name!r}: compute returned {type(part).__name__}, "
                "not a dataclass instance (or None)"
            )
        out[analysis.name] = part
    return out


def markdown_sections(extras: dict[str, Any]) -> list[str]:
    """The Markdown lines of a table's registered parts, in their analyses' order."""
    lines: list[str] = []
    for analysis in analyses():
        if analysis.name in extras and analysis.markdown is not None:
            lines += analysis.markdown(extras[analysis.name])
    return lines
