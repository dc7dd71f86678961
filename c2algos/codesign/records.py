"""The rows a co-design run records: one typed record per row, the one definition of their keys.

==========================  ==========================================================
record                      one per (the run directory's files: :mod:`c2bench.rundir`)
==========================  ==========================================================
:class:`EpisodeRecord`      training episode (a row of the episode table, CSV)
:class:`DesignRecord`       finished design iteration (a line of the design table)
:class:`ProbeRecord`        design iteration, with ``probe_designs`` (the probe table)
:class:`SummaryRecord`      finished run (the summary, written last)
==========================  ==========================================================

The loop (:class:`~c2algos.codesign.CoDesign`) builds the records, the run directory
(:class:`c2bench.rundir.RunDirectory`) writes each with :meth:`Record.to_row` and reads it back
with :meth:`Record.from_row`, which checks it: a missing required key, a key no record of that
kind has, or a value of the wrong type raises :class:`RecordError` naming the key and the row.

A field's place in its class is its key's place in the row (the rows' bytes are the format;
their key order, and the episode table's column order, never change). A field is one of:

* required: every row has it, since the first version;
* nullable: every row has it, ``null`` where it has no value (``surrogate`` before any data);
* optional: added later, or set only by some writers: a row without it reads as ``None``, and a
  record whose value is ``None`` writes no key (so the rows of older runs read back as they are).

A record also reads as a read-only mapping of its row (``record["eval_return"]``, ``"policy" in
record``), so code written against the rows' keys works on records unchanged.

``SCHEMA_VERSION``: the version of each row's format. No row carries it (none did before it
was defined, and a row's bytes stay what they were); raise it with a change that older readers
cannot read (a removed or retyped key), and say in the CHANGELOG how older rows read.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

__all__ = [
    "BEST_KEYS",
    "DesignRecord",
    "EpisodeRecord",
    "ProbeDesign",
    "ProbeRecord",
    "RUN_KEYS",
    "RecordError",
    "SOURCES",
    "SOURCE_INITIAL",
    "SOURCE_OPTIMIZED",
    "SOURCE_RANDOM",
    "SOURCE_SEQUENCE",
    "SummaryRecord",
    "TIMING_KEYS",
]

#: The config keys that name a run: its env, its method and its seed (a run directory's
#: identity, the summary's, a sweep's run folder ``ENV/METHOD/seedS`` and the report's rows
#: add to these).
RUN_KEYS = ("env_id", "method", "seed")

#: The design record's ``source``: how the loop chose the design. A design search
#: (:class:`~c2algos.codesign.search.SearchSpec`) names one of these, or a word of its own.
SOURCE_INITIAL = "initial"  # an initial design (the default design, a listed or drawn one)
SOURCE_OPTIMIZED = "optimized"  # the argmax of a search over the Q-surrogate
SOURCE_RANDOM = "random"  # a uniformly random design
SOURCE_SEQUENCE = "sequence"  # the next design of the config's design_sequence
SOURCES = (SOURCE_INITIAL, SOURCE_OPTIMIZED, SOURCE_RANDOM, SOURCE_SEQUENCE)

#: What a design or probe record records of time: it differs between two runs of the same code
#: (what a comparison of two runs' records leaves out).
TIMING_KEYS = ("timing_s", "wall_time_s", "seconds")

#: What the loop keeps of its best design record (its state's ``best``, the summary's).
BEST_KEYS = ("iteration", "morph", "eval_return")

_REQUIRED, _NULLABLE, _OPTIONAL = "required", "nullable", "optional"
_NAMES = {int: "an int", float: "a number", str: "a string", dict: "an object", list: "a list"}


class RecordError(ValueError):
    """A row that is not a record of its kind: a missing or unknown key, or a mistyped value."""


def _field(kind: type, presence: str = _OPTIONAL, key: str | None = None, *, doc: str) -> Any:
    """A record field: its value's type, its presence (required, nullable, optional), its row
    key where that is no Python name (``return``) and what it is (the docs' field tables)."""
    default = {} if presence == _REQUIRED else {"default": None}
    meta = {"kind": kind, "presence": presence, "key": key, "doc": doc}
    return field(**default, metadata=meta)


def _typed(value: Any, kind: type, text: bool) -> Any:
    """``value`` if it is of ``kind`` (a number for ``float``; from text, where ``text``), else
    raise ``TypeError``."""
    if text and isinstance(value, str) and kind in (int, float):
        return kind(value)  # ValueError for text that is no such number
    if kind is float:
        ok = isinstance(value, int | float) and not isinstance(value, bool)
    else:
        ok = isinstance(value, kind) and not (kind is int and isinstance(value, bool))
    if not ok:
        raise TypeError(f"got {type(value).__name__} {value!r}")
    return value


R = TypeVar("R", bound="Record")


class Record(Mapping[str, Any]):
    """What every record has: :meth:`to_row`, :meth:`from_row` and its row as a mapping."""

    KIND: ClassVar[str]  # what the row is, for messages ("design record")
    SCHEMA_VERSION: ClassVar[int] = 1
    _TEXT: ClassVar[bool] = False  # rows of text (CSV): numbers are parsed

    @classmethod
    def keys_of(cls) -> tuple[str, ...]:
        """The row's keys, in their order."""
        return tuple(f.metadata["key"] or f.name for f in dataclasses.fields(cls))

    @classmethod
    def required_keys(cls) -> tuple[str, ...]:
        """The keys every row has."""
        return tuple(
            f.metadata["key"] or f.name
            for f in dataclasses.fields(cls)
            if f.metadata["presence"] == _REQUIRED
        )

    def to_row(self) -> dict[str, Any]:
        """The row as written: every key in its place, an optional one only where it has a
        value, a nested record as its row."""
        row = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value is None and f.metadata["presence"] == _OPTIONAL:
                continue
            if isinstance(value, list) and value and isinstance(value[0], Record):
                value = [item.to_row() for item in value]
            row[f.metadata["key"] or f.name] = value
        return row

    @classmethod
    def from_row(cls: type[R], row: Mapping[str, Any], where: str | None = None) -> R:
        """The record of a row read back, checked.

        Args:
            row: the row (a JSON object, or a CSV row of text).
            where: what names the row in a message, e.g. its file and line (default: its kind).

        Raises:
            RecordError: naming ``where`` and the missing, unknown or mistyped key.
        """
        where = where or cls.KIND
        if not isinstance(row, Mapping):
            raise RecordError(f"{where}: expected an object, got {type(row).__name__}")
        fields = {f.metadata["key"] or f.name: f for f in dataclasses.fields(cls)}
        unknown = [k for k in row if k not in fields]
        if unknown:
            raise RecordError(
                f"{where}: unknown key {unknown[0]!r} (a {cls.KIND} has {list(fields)})"
            )
        values = {}
        for key, f in fields.items():
            value = row.get(key)
            if cls._TEXT and value == "":
                value = None
            if value is None:
                if f.metadata["presence"] == _REQUIRED:
                    raise RecordError(
                        f"{where}: no {key!r} (a {cls.KIND} needs {list(cls.required_keys())})"
                    )
                values[f.name] = cls._absent(f.name)
                continue
            try:
                value = _typed(value, f.metadata["kind"], cls._TEXT)
                values[f.name] = cls._nested(f.name, value, f"{where}: {key}")
            except (TypeError, ValueError) as err:
                if isinstance(err, RecordError):
                    raise
                raise RecordError(
                    f"{where}: {key} must be {_NAMES[f.metadata['kind']]} ({err})"
                ) from None
        return cls(**values)

    @classmethod
    def _absent(cls, name: str) -> Any:
        """What a row without the key reads as (``None``; a record may say otherwise)."""
        return None

    @classmethod
    def _nested(cls, name: str, value: Any, where: str) -> Any:
        """A field's checked value as the record holds it (a nested row as its record)."""
        return value

    # A record reads as the mapping of its row.
    def __getitem__(self, key: str) -> Any:
        return self.to_row()[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self.to_row())

    def __len__(self) -> int:
        return len(self.to_row())


@dataclass(kw_only=True)
class EpisodeRecord(Record):
    """One training episode: a row of the episode table (CSV; the columns in this order)."""

    KIND: ClassVar[str] = "episode row"
    _TEXT: ClassVar[bool] = True

    iteration: int = _field(int, _REQUIRED, doc="the design iteration")
    episode: int = _field(int, _REQUIRED, doc="the episode within it, from 0")
    return_: float = _field(float, _REQUIRED, key="return", doc="the undiscounted episode return")
    length: int = _field(int, _REQUIRED, doc="its env steps")
    beta: float | None = _field(
        float, _NULLABLE, doc="the adaptive BC weight after the episode (empty: no such weight)"
    )
    collector: str | None = _field(
        str,
        doc="the policy that collected it: `individual`, or `population` (`pop_warmup_episodes`); "
        "tables from before the column read as `individual`",
    )

    @classmethod
    def _absent(cls, name: str) -> Any:
        return "individual" if name == "collector" else None


@dataclass(kw_only=True)
class DesignRecord(Record):
    """One finished design iteration: a line of the design table."""

    KIND: ClassVar[str] = "design record"

    iteration: int = _field(int, _REQUIRED, doc="the design iteration, consecutive from 0")
    morph: dict[str, float] = _field(
        dict, _REQUIRED, doc="the design: its value per name of the env's `morph_names`"
    )
    source: str = _field(
        str, _REQUIRED, doc="how it was chosen: one of `SOURCES`, or a plug-in search's word"
    )
    surrogate: float | None = _field(
        float, _NULLABLE, doc="the Q-surrogate's score of it (Eq. 10); null before the first data"
    )
    eval_return: float = _field(float, _REQUIRED, doc="the mean of `eval_returns`")
    eval_returns: list[float] | None = _field(
        list, doc="the return of each deterministic evaluation episode"
    )
    eval_seeds: list[int] | None = _field(
        list, doc="their reset seeds (`c2algos.codesign.loop.eval_seeds`)"
    )
    eval_reward_terms: list[dict[str, float]] | None = _field(
        list, doc="per evaluation episode, the sum of each reward term the env reports in `info`"
    )
    eval_return_population: float | None = _field(
        float, _NULLABLE, doc="the population policy's mean evaluation return (`eval_population`)"
    )
    episodes: int | None = _field(int, doc="training episodes of the iteration")
    env_steps: int | None = _field(int, doc="training env steps of the run so far")
    timing_s: dict[str, float] | None = _field(
        dict,
        doc="seconds by phase: `env_steps` (all rollouts), `rollout_inference`, "
        "`rollout_physics`, `individual_updates`, `population_updates`, "
        "`surrogate_and_search`, `study_save`, `evaluation`, `checkpointing`",
    )
    wall_time_s: float | None = _field(float, doc="the iteration's seconds, all phases")
    policy: str | None = _field(str, doc="its individual policy's zip, in the run directory")
    policy_class: str | None = _field(str, doc="that policy's class, as `module:QualName`")

    def best(self) -> dict[str, Any]:
        """What the loop keeps of it as the best design so far (:data:`BEST_KEYS`)."""
        return {k: self[k] for k in BEST_KEYS}


@dataclass(kw_only=True)
class ProbeDesign(Record):
    """One probe design of a :class:`ProbeRecord` (:mod:`c2algos.codesign.probe`)."""

    KIND: ClassVar[str] = "probe design"

    morph: list[float] = _field(list, _REQUIRED, doc="the design, in `morph_names`' order")
    score: float = _field(float, _REQUIRED, doc="the run's Q-surrogate score of it")
    return_: float = _field(float, _REQUIRED, key="return", doc="its zero-shot episode return")
    discounted_return: float = _field(
        float, _REQUIRED, doc="that episode's return, discounted with the run's `gamma`"
    )


@dataclass(kw_only=True)
class ProbeRecord(Record):
    """The surrogate probe of one design iteration: a line of the probe table."""

    KIND: ClassVar[str] = "probe record"

    iteration: int = _field(int, _REQUIRED, doc="the design iteration just finished")
    designs: list[ProbeDesign] = _field(
        list, _REQUIRED, doc="every probe design, in order (`ProbeDesign`)"
    )
    seconds: float | None = _field(float, doc="what the probe took")

    @classmethod
    def _nested(cls, name: str, value: Any, where: str) -> Any:
        if name != "designs":
            return value
        return [ProbeDesign.from_row(d, f"{where}[{i}]") for i, d in enumerate(value)]


@dataclass(kw_only=True)
class SummaryRecord(Record):
    """A finished run: the run directory's summary, written last."""

    KIND: ClassVar[str] = "summary"

    status: str = _field(str, _REQUIRED, doc="`complete`")
    env_id: str | None = _field(str, doc="the run's env id (`RUN_KEYS`: as its config's)")
    method: str | None = _field(str, doc="its method")
    seed: int | None = _field(int, doc="its seed")
    profile: str | None = _field(str, doc="the profile its config came from")
    best: dict[str, Any] | None = _field(dict, doc="the best design record's `BEST_KEYS`")
    best_design_file: str | None = _field(str, doc="the best design as the env exports it")
    best_design_export: dict[str, Any] | None = _field(
        dict, doc="what the env's export says of itself"
    )
    individual_class: str | None = _field(str, doc="the individual policy's class name")
    policy_class: str | None = _field(str, doc="that class, as `module:QualName`")
    best_policy: str | None = _field(str, doc="the best design's policy (`best_individual.zip`)")
    env_steps: int | None = _field(int, doc="training env steps of the run")
    integrity: dict[str, Any] | None = _field(
        dict,
        doc="each table's line count and chained SHA-256, each policy's SHA-256 "
        "(`RunDirectory.integrity`)",
    )
    precision: str | None = _field(str, doc="the config's `precision`")
    precision_effective: str | None = _field(
        str, doc="the precision the networks ran in, where it is not `precision`"
    )

    @property
    def complete(self) -> bool:
        """Whether the run finished (``status`` is ``complete``)."""
        return self.status == "complete"
