"""The surrogate probe (issue 29, item 4): held-out designs scored and tried zero-shot."""

import json

import numpy as np
import pytest
from budgets import tiny_config

import c2envs  # noqa: F401  (registers the envs)
from c2algos.codesign.probe import probe_designs
from c2algos.codesign.records import DesignRecord, ProbeRecord
from c2bench import RunDirectory, run_codesign


def config(method="c2", **extra):
    return tiny_config(method=method, **extra)


def without_timing(path):
    rows = [json.loads(line) for line in path.read_text().splitlines()]
    for row in rows:
        row.pop("timing_s"), row.pop("wall_time_s")
    return rows


def test_probe_designs_are_fixed_per_env_and_inside_the_box():
    low, high = np.full(6, 0.5), np.full(6, 1.5)
    a = probe_designs("C2HalfCheetah-v0", low, high, 16)
    assert a.shape == (16, 6) and np.all((a >= low) & (a <= high))
    np.testing.assert_array_equal(a, probe_designs("c2envs:C2HalfCheetah-v0", low, high, 16))
    assert not np.allclose(a, probe_designs("C2Ant-v0", low, high, 16))
    assert len(np.unique(a[:, 0])) == 16


@pytest.mark.parametrize("method", ["c2", "coadapt_tb"])
def test_the_probe_does_not_change_the_run(tmp_path, method):
    run_codesign(config(method), tmp_path / "plain", progress=False)
    run_codesign(config(method, probe_designs=4), tmp_path / "probed", progress=False)
    plain, probed = RunDirectory(tmp_path / "plain"), RunDirectory(tmp_path / "probed")
    assert without_timing(plain.designs) == without_timing(probed.designs)
    assert plain.episodes.read_bytes() == probed.episodes.read_bytes()
    assert plain.read_probe() == []
    records = probed.read_probe()
    assert [r["iteration"] for r in records] == [0, 1, 2]
    designs = probe_designs("C2HalfCheetah-v0", np.full(6, 0.5), np.full(6, 1.5), 4)
    for record in records:
        assert [d["morph"] for d in record["designs"]] == designs.tolist()
        for d in record["designs"]:
            assert all(np.isfinite(d[k]) for k in ("score", "return", "discounted_return"))
            assert d["discounted_return"] != d["return"]  # gamma < 1 discounts it
    # The surrogate is the population's: it changes as the population trains.
    assert records[0]["designs"][0]["score"] != records[2]["designs"][0]["score"]


def test_the_probe_is_reproducible(tmp_path):
    cfg = config(probe_designs=3)
    runs = []
    for name in ("a", "b"):
        run_codesign(cfg, tmp_path / name, progress=False)
        records = RunDirectory(tmp_path / name).read_probe()
        runs.append([{k: v for k, v in r.items() if k != "seconds"} for r in records])
    assert runs[0] == runs[1]


def test_a_resume_drops_probe_rows_that_the_checkpoint_does_not_cover(tmp_path):
    # The probe row of an iteration is written just before its design row: a kill between the
    # two leaves one probe row more, which the resume drops (and the loop writes again).
    rundir = RunDirectory(tmp_path)
    rundir.root.mkdir(exist_ok=True)
    for i in range(3):
        rundir.append_probe(ProbeRecord.from_row({"iteration": i, "designs": []}))
        if i < 2:
            rundir.append_design(
                DesignRecord.from_row(
                    {"iteration": i, "morph": {}, "source": "x", "eval_return": 0}
                )
            )
    rundir.restore({"design_rows": 2, "episode_rows": 0, "chunks": {}})
    assert [r["iteration"] for r in rundir.read_probe()] == [0, 1]
