"""A run shows its figures and co-design scalars after every design iteration, not only at
its end (issue 49, item 6)."""

import csv
import sys

import pytest
from budgets import TINY
from PIL import Image

import c2bench.live as live
import c2envs  # noqa: F401  (registers the ids)
from c2bench import RunDirectory, resolve_run, run_codesign

SHORT = {**TINY, "design_iterations": 3, "episodes_per_design": 1}


def test_figures_and_scalars_after_every_design_iteration(tmp_path, monkeypatch):
    seen = []
    real = live.after_design

    def spy(run, record):  # the real hook, then what a user would see at this moment
        real(run, record)
        root = run.dir.root
        seen.append(
            (
                record["iteration"],
                run.dir.plot.is_file(),
                (root / live.DESIGN_PLOT).is_file(),
                run.dir.summary.exists(),
            )
        )

    monkeypatch.setattr(live, "after_design", spy)
    settings = resolve_run("C2HalfCheetah-v0", "c2", "smoke", 0, "cpu", SHORT)
    run_codesign(settings, tmp_path / "run", progress=False)
    # Both figures exist from the first iteration on, long before the summary.
    assert seen == [(0, True, True, False), (1, True, True, False), (2, True, True, False)]
    directory = RunDirectory(tmp_path / "run")
    assert Image.open(directory.root / live.DESIGN_PLOT).size[0] > 300
    (log,) = directory.logs.glob("session-*/codesign/progress.csv")
    rows = list(csv.DictReader(log.open()))
    records = directory.read_designs()
    assert [float(r["codesign/eval_return"]) for r in rows] == pytest.approx(
        [r["eval_return"] for r in records]
    )
    assert [float(r["design/back_thigh"]) for r in rows] == pytest.approx(
        [r["morph"]["back_thigh"] for r in records]
    )
    surrogate = [r["codesign/surrogate"] for r in rows]
    assert surrogate[0] == "" and float(surrogate[-1]) == pytest.approx(records[-1]["surrogate"])
    episodes = directory.read_episodes()
    assert float(rows[-1]["codesign/beta"]) == pytest.approx(episodes[-1]["beta"])
    assert float(rows[-1]["codesign/search_s"]) >= 0.0
    assert not list(directory.root.glob(".*.tmp"))  # every figure renamed into place
    if "tensorboard" in sys.modules or _has_tensorboard():
        assert list(directory.logs.glob("session-*/codesign/events.out.tfevents.*"))


def _has_tensorboard() -> bool:
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        return False
    return True


def test_design_scalars_leave_out_what_a_record_lacks():
    record = {"eval_return": -3.5, "eval_return_population": None, "surrogate": float("nan"),
              "timing_s": {"surrogate_and_search": 0.25}, "env_steps": 80, "morph": {"a": 1.25}}  # fmt: skip
    assert live.design_scalars(record, beta=0.4) == {
        "codesign/eval_return": -3.5,
        "codesign/beta": 0.4,
        "codesign/search_s": 0.25,
        "codesign/env_steps": 80.0,
        "design/a": 1.25,
    }


def test_a_failing_figure_warns_and_the_run_goes_on(tmp_path, monkeypatch):
    def broken(*args, **kwargs):
        raise OSError("No space left on device")

    monkeypatch.setattr(live, "plot_designs", broken)
    settings = resolve_run(
        "C2HalfCheetah-v0", "c2", "smoke", 0, "cpu", {**SHORT, "design_iterations": 1}
    )
    with pytest.warns(RuntimeWarning, match="live plots or scalars of iteration 0 failed"):
        summary = run_codesign(settings, tmp_path / "run", progress=False)
    assert summary["status"] == "complete"
