"""The Python entry points follow ``c2 run``'s torch thread policy (one thread unless asked)
and give the caller's setting back (issue 49, item 3)."""

import pytest
import torch as th
from budgets import TINY

import c2envs  # noqa: F401  (registers the ids)
from c2bench import RunDirectory, resolve_run, run_codesign
from c2bench.threads import torch_threads

SHORT = {**TINY, "design_iterations": 1, "episodes_per_design": 1}


@pytest.fixture
def settings():
    return resolve_run("C2HalfCheetah-v0", "c2", "smoke", 0, "cpu", SHORT)


def test_run_codesign_runs_on_one_thread_and_restores_the_callers(settings, tmp_path):
    th.set_num_threads(3)
    run_codesign(settings, tmp_path / "default", progress=False)
    assert RunDirectory(tmp_path / "default").torch_threads() == 1  # what the run ran on
    assert th.get_num_threads() == 3
    run_codesign(settings, tmp_path / "two", progress=False, threads=2)
    assert RunDirectory(tmp_path / "two").torch_threads() == 2
    assert th.get_num_threads() == 3
    run_codesign(settings, tmp_path / "callers", progress=False, threads=None)
    assert RunDirectory(tmp_path / "callers").torch_threads() == 3


def test_torch_threads_restores_after_an_error_and_refuses_a_bad_count():
    th.set_num_threads(2)
    with pytest.raises(KeyError), torch_threads() as inside:
        assert inside == th.get_num_threads() == 1
        raise KeyError("boom")
    assert th.get_num_threads() == 2
    for bad in (0, -1, 1.5, True, "2"):
        with (
            pytest.raises(ValueError, match="threads = .* must be an integer >= 1 or None"),
            torch_threads(bad),
        ):
            pass
    assert th.get_num_threads() == 2
