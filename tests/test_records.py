"""The records a run writes (c2algos.codesign.records): their rows, their checks, old rows."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from c2algos.codesign.records import (
    RUN_KEYS,
    SOURCES,
    DesignRecord,
    EpisodeRecord,
    ProbeDesign,
    ProbeRecord,
    RecordError,
    SummaryRecord,
)
from c2bench.rundir import EPISODE_COLUMNS, IDENTITY_KEYS, RunDataError, RunDirectory

RESULTS = Path(__file__).parents[1] / "benchmarks" / "results"

EPISODE = {
    "iteration": 1,
    "episode": 0,
    "return": -3.25,
    "length": 40,
    "beta": 0.4,
    "collector": "population",
}
DESIGN = {
    "iteration": 2,
    "morph": {"bthigh": 1.0, "bshin": 0.75},
    "source": "optimized",
    "surrogate": 12.5,
    "eval_return": 3.0,
    "eval_returns": [2.0, 4.0],
    "eval_seeds": [11, 12],
    "eval_reward_terms": [{"forward": 2.5, "ctrl": -0.5}, {"forward": 4.5, "ctrl": -0.5}],
    "eval_return_population": None,
    "episodes": 2,
    "env_steps": 240,
    "timing_s": {"env_steps": 0.5, "evaluation": 0.25, "checkpointing": 0.125},
    "wall_time_s": 1.5,
    "policy": "policies/iteration-002.zip",
    "policy_class": "c2algos.td3:TD3",
}
PROBE = {
    "iteration": 0,
    "designs": [
        {"morph": [1.0, 0.5], "score": 2.0, "return": 1.5, "discounted_return": 1.25},
        {"morph": [0.5, 1.0], "score": 1.0, "return": 0.5, "discounted_return": 0.25},
    ],
    "seconds": 0.75,
}
SUMMARY = {
    "status": "complete",
    "env_id": "C2HalfCheetah-v0",
    "method": "c2",
    "seed": 0,
    "profile": "smoke",
    "best": {"iteration": 2, "morph": {"bthigh": 1.0}, "eval_return": 3.0},
    "best_design_file": "best_design.xml",
    "best_design_export": {"format": "mjcf"},
    "individual_class": "TD3",
    "policy_class": "c2algos.td3:TD3",
    "best_policy": "best_individual.zip",
    "env_steps": 240,
    "integrity": {"policies": {}},
    "precision": "fp32",
}
ROWS = [
    (EpisodeRecord, EPISODE),
    (DesignRecord, DESIGN),
    (ProbeRecord, PROBE),
    (SummaryRecord, SUMMARY),
]


@pytest.mark.parametrize("kind, row", ROWS, ids=lambda v: getattr(v, "__name__", ""))
def test_every_record_round_trips_its_row_key_for_key_in_order(kind, row):
    record = kind.from_row(row)
    assert record.to_row() == row
    assert list(record.to_row()) == list(row)  # the row's key order is the fields' order
    assert json.dumps(record.to_row()) == json.dumps(row)  # so the bytes written are the same
    assert kind.from_row(record.to_row()) == record
    assert dict(record) == row  # and a record reads as the mapping of its row
    assert isinstance(kind.SCHEMA_VERSION, int) and "schema_version" not in record.to_row()


def test_records_built_by_field_write_the_rows_the_loop_wrote():
    probe = ProbeRecord(
        iteration=0,
        designs=[
            ProbeDesign(morph=[1.0, 0.5], score=2.0, return_=1.5, discounted_return=1.25),
            ProbeDesign(morph=[0.5, 1.0], score=1.0, return_=0.5, discounted_return=0.25),
        ],
        seconds=0.75,
    )
    assert probe.to_row() == PROBE and probe["designs"][0]["return"] == 1.5
    episode = EpisodeRecord(
        iteration=1, episode=0, return_=-3.25, length=40, beta=0.4, collector="population"
    )
    assert episode.to_row() == EPISODE and episode["return"] == -3.25
    assert EpisodeRecord.keys_of() == EPISODE_COLUMNS  # the CSV's columns, in order


def test_a_missing_key_names_the_key_and_the_row():
    row = {k: v for k, v in DESIGN.items() if k != "eval_return"}
    with pytest.raises(RecordError, match=r"^designs.jsonl:3: no 'eval_return' \(a design record"):
        DesignRecord.from_row(row, "designs.jsonl:3")
    with pytest.raises(RecordError, match=r"^probe record: designs\[1\]: no 'score'"):
        ProbeRecord.from_row({**PROBE, "designs": [PROBE["designs"][0], {"morph": [1.0]}]})
    with pytest.raises(RecordError, match=r"^summary: no 'status'"):
        SummaryRecord.from_row({"env_id": "C2Ant-v0"})


@pytest.mark.parametrize(
    "kind, row, key",
    [
        (DesignRecord, {**DESIGN, "eval_return": "3.0"}, "eval_return"),
        (DesignRecord, {**DESIGN, "iteration": True}, "iteration"),  # a bool is no int
        (DesignRecord, {**DESIGN, "morph": [1.0, 0.75]}, "morph"),
        (DesignRecord, {**DESIGN, "eval_seeds": 11}, "eval_seeds"),
        (EpisodeRecord, {**EPISODE, "length": "forty"}, "length"),
        (ProbeRecord, {**PROBE, "seconds": "fast"}, "seconds"),
        (SummaryRecord, {**SUMMARY, "seed": 0.5}, "seed"),
    ],
)
def test_a_mistyped_value_names_its_key(kind, row, key):
    with pytest.raises(RecordError, match=rf"^{kind.KIND}: {key} must be "):
        kind.from_row(row)


def test_an_unknown_key_is_refused_by_name():
    with pytest.raises(RecordError, match=r"unknown key 'eval_retrun'"):
        DesignRecord.from_row({**DESIGN, "eval_retrun": 3.0})
    with pytest.raises(RecordError, match=r"expected an object, got list"):
        DesignRecord.from_row([1, 2])


def test_an_old_row_reads_with_its_missing_optional_keys_and_writes_back_as_it_was():
    old = {
        "iteration": 0,
        "morph": {"bthigh": 1.0},
        "source": "initial",
        "surrogate": None,
        "eval_return": 1.0,
        "eval_returns": [1.0],
        "wall_time_s": 2.0,
        "episodes": 2,
        "env_steps": 80,
        "timing_s": {"env_steps": 1.0},
    }
    record = DesignRecord.from_row(old)
    assert record.eval_seeds is None and record.eval_reward_terms is None
    assert "eval_seeds" not in record and record.get("policy") is None
    assert record.to_row() == {**old, "eval_return_population": None}  # nullable: always there
    # An episode table from before the collector column: every episode was the individual's.
    text = "iteration,episode,return,length,beta\n0,0,1.5,40,\n"
    (row,) = csv.DictReader(text.splitlines())
    episode = EpisodeRecord.from_row(row)
    assert (episode.beta, episode.collector, episode.return_) == (None, "individual", 1.5)


def test_the_run_directory_writes_rows_and_names_file_and_line_of_a_bad_one(tmp_path):
    rundir = RunDirectory(tmp_path)
    lines = rundir.append_episode(EpisodeRecord.from_row(EPISODE))
    assert lines == [",".join(EPISODE_COLUMNS), "1,0,-3.25,40,0.4,population"]
    record = DesignRecord.from_row({**DESIGN, "iteration": 0})
    assert rundir.append_design(record) == [json.dumps(record.to_row())]
    assert rundir.read_designs() == [record] and rundir.read_episodes()[0].beta == 0.4
    rundir.summary.write_text(json.dumps({**SUMMARY, "env_steps": "240"}))
    with pytest.raises(RunDataError, match=r"summary.json: env_steps must be an int"):
        rundir.read_summary()
    with rundir.designs.open("a") as f:
        f.write(json.dumps({"iteration": 1, "morph": {}, "source": "random"}) + "\n")
    with pytest.raises(RunDataError, match=r"designs.jsonl:2: no 'eval_return'"):
        rundir.read_designs()


def test_one_definition_of_the_run_keys_and_the_sources():
    assert RUN_KEYS == ("env_id", "method", "seed")
    assert IDENTITY_KEYS[:3] == RUN_KEYS
    assert SOURCES == ("initial", "optimized", "random", "sequence")
    from c2algos.codesign import SEARCHES

    assert {s.source for s in SEARCHES.values()} <= set(SOURCES)


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines()


def test_every_committed_row_reads_and_one_in_field_order_writes_back_byte_for_byte():
    """The committed runs (benchmarks/results) read through the records; a row whose keys are
    in the record's order (every run since the order was fixed) is written back as it was."""
    counts = dict.fromkeys(("designs", "probe", "episodes", "summary", "same"), 0)
    for path in sorted(RESULTS.rglob("designs.jsonl")):
        rundir = RunDirectory(path.parent)
        for kind, table, lines in (
            (DesignRecord, "designs", _lines(rundir.designs)),
            (ProbeRecord, "probe", _lines(rundir.probe) if rundir.probe.exists() else []),
        ):
            for line in lines:
                row = json.loads(line)
                record = kind.from_row(row)
                counts[table] += 1
                if list(row) == list(record.to_row()):
                    assert json.dumps(record.to_row()) == line, path
                    counts["same"] += 1
        if rundir.episodes.exists():
            counts["episodes"] += len(rundir.read_episodes())
        if rundir.summary.exists():
            summary = json.loads(rundir.summary.read_text())
            assert list(SummaryRecord.from_row(summary).to_row().items()) == list(summary.items())
            counts["summary"] += 1
    assert min(counts.values()) > 0, counts
