"""Labels that say what ran (issue 49, item 7): the effective precision beside the requested
one, and a dry run's time estimate for runs not started."""

import json
import warnings

import pytest
import torch
from budgets import TINY

import c2algos.precision as precision
import c2envs  # noqa: F401  (registers the ids)
from c2bench import RunDirectory, RunSettings, resolve_run, run_codesign

SHORT = {**TINY, "design_iterations": 1, "episodes_per_design": 1}


def test_bf16_without_bf16_records_the_requested_and_the_effective_precision(tmp_path, monkeypatch):
    monkeypatch.setattr(precision, "_cpu_flags", lambda: frozenset({"avx2"}))
    settings = resolve_run(
        "C2HalfCheetah-v0", "c2", "smoke", 0, "cpu", {**SHORT, "precision": "bf16"}
    )
    with pytest.warns(RuntimeWarning, match="running in fp32"):
        run_codesign(settings, tmp_path / "run", progress=False)
    saved = RunDirectory(tmp_path / "run").read_config()
    assert (saved["precision"], saved["precision_effective"]) == ("bf16", "fp32")
    summary = RunDirectory(tmp_path / "run").read_summary()
    assert (summary["precision"], summary["precision_effective"]) == ("bf16", "fp32")
    # Read back as saved, whatever the machine that reads it has.
    monkeypatch.setattr(precision, "_cpu_flags", lambda: frozenset({"avx512_bf16"}))
    again = RunSettings.from_saved(saved)
    assert again.precision_effective == "fp32" and again.to_dict() == saved
    assert again.config.precision == "bf16"


def test_a_run_that_ran_as_asked_has_no_effective_label_in_its_summary(tmp_path):
    settings = resolve_run("C2HalfCheetah-v0", "c2", "smoke", 0, "cpu", SHORT)
    run_codesign(settings, tmp_path / "run", progress=False)
    summary = RunDirectory(tmp_path / "run").read_summary()
    assert summary["precision"] == "fp32" and "precision_effective" not in summary


def test_a_run_that_ran_as_asked_has_no_effective_label(monkeypatch):
    monkeypatch.setattr(precision, "_cpu_flags", lambda: frozenset({"avx512_bf16"}))
    bf16 = resolve_run("C2HalfCheetah-v0", "c2", "smoke", 0, "cpu", {"precision": "bf16"})
    assert "precision_effective" not in bf16.to_dict()
    assert bf16.effective_precision() == "bf16"
    fp32 = resolve_run("C2HalfCheetah-v0", "c2", "smoke", 0, "cpu")
    monkeypatch.setattr(precision, "_cpu_flags", lambda: frozenset())
    assert "precision_effective" not in fp32.to_dict()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # says, does not warn
        assert precision.effective_precision("bf16", "cpu") == "fp32"
        if not torch.cuda.is_available():  # "auto" is the CPU then
            assert precision.effective_precision("bf16", "auto") == "fp32"
    with pytest.raises(ValueError, match="precision_effective = 3 must be a string"):
        RunSettings.from_saved({**json.loads(json.dumps(fp32.to_dict())), "precision_effective": 3})
