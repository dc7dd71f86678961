"""Shared initial-design phases (c2bench.leaderboard.prefixes): which methods share one, and a
branched run's records are those of the same run from scratch (a real tiny sweep)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from c2algos.codesign.methods import METHODS, SEARCH_ONLY_KEYS, initial_phase_key
from c2bench.cli import main as c2_main
from c2bench.leaderboard.experiment import parse_experiment, plan_runs
from c2bench.leaderboard.prefixes import (
    branch_run,
    phase_end,
    prefix_savings,
    shares_initial_phase,
)
from c2bench.leaderboard.runner import run_experiment
from c2bench.profiles import resolve_config, resolve_run
from c2bench.run import CoDesignRun
from c2bench.rundir import RunDirectory, tree_snapshot

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "record_parity.py"
_spec = importlib.util.spec_from_file_location("record_parity", SCRIPT)
record_parity = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(record_parity)

ENV = "C2HalfCheetah-v0"
N_INITIAL = 1
OVERRIDES = {
    "episode_length": 30,
    "design_iterations": 3,
    "n_initial_designs": N_INITIAL,
    "initial_episodes": 2,
    "episodes_per_design": 1,
    "pop_warmup_episodes": 1,
    "net_arch": [16, 16],
    "batch_size": 16,
    "ind_updates_per_episode": 5,
    "pop_updates_per_episode": 5,
    "search_random_steps": 3,
    "search_bo_steps": 1,
    "surrogate_states": 4,
    "eval_episodes": 1,
    "probe_designs": 2,
}


def _config(method: str, **overrides) -> dict:
    return resolve_config(ENV, method, "smoke", overrides=overrides).to_dict()


def _records(run_dir: Path) -> dict[str, str]:
    return {
        name: record_parity.normalised(name, (run_dir / name).read_text())
        for name in record_parity.RECORD_FILES
    }


def _settings(method: str):
    return resolve_run(ENV, method, "smoke", 0, overrides=OVERRIDES)


# ----------------------------------------------------------------------------- the rule
def test_which_methods_share_their_initial_phase():
    c2, random = _config("c2"), _config("random")
    assert shares_initial_phase(c2, random)
    assert shares_initial_phase(_config("coadapt_tb"), _config("coadapt_tp"))
    assert not shares_initial_phase(c2, _config("coadapt_tb"))  # other learners
    assert not shares_initial_phase(c2, _config("c2_direct_copy"))  # another individual
    assert not shares_initial_phase(c2, _config("c2_official"))  # the method's own settings
    # The search's settings act after the phase only; anything else ends the sharing.
    assert shares_initial_phase(c2, _config("random", search_bo_steps=7, pso_w=0.1))
    assert shares_initial_phase(c2, _config("c2", design_guard="trust-region", guard_lcb_k=2.0))
    assert not shares_initial_phase(c2, _config("c2", initial_design_rule="sobol"))
    assert not shares_initial_phase(c2, _config("random", batch_size=17))
    assert not shares_initial_phase(_config("c2", n_initial_designs=0), _config("random"))
    assert set(SEARCH_ONLY_KEYS) <= set(c2)
    # Derived from the registry: every method with c2's learners and no settings of its own
    # shares c2's phase, whatever its search (random designs, the mixed-space searches, ...).
    same = {m for m in METHODS if initial_phase_key(_config(m)) == initial_phase_key(c2)}

    def learners(spec):
        return spec.individual, spec.population, spec.copy_population, dict(spec.settings)

    expected = {m for m, s in METHODS.items() if learners(s) == learners(METHODS["c2"])}
    assert same == expected and {"c2", "random"} <= same
    assert not same & {"coadapt_tb", "coadapt_tp", "coadapt_sp", "c2_direct_copy", "c2_official"}


# ----------------------------------------------------------------------------- a real sweep
@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    """``random`` run from scratch through the real command line."""
    out = tmp_path_factory.mktemp("scratch") / "random"
    command = ["run", "--env", ENV, "--method", "random", "--profile", "smoke", "--seed", "0"]
    command += ["--out", str(out), "--no-progress"]
    for key, value in OVERRIDES.items():
        command += ["--override", f"{key}={json.dumps(value)}"]
    assert c2_main(command) == 0
    return out


def test_sweep_branches_random_from_c2s_initial_phase(tmp_path, scratch):
    experiment = parse_experiment(
        {
            "name": "prefixes",
            "profile": "smoke",
            "envs": [ENV],
            "methods": ["c2", "random"],
            "seeds": [0],
            "overrides": OVERRIDES,
        },
        source="test",
    )
    lines: list[str] = []
    results = run_experiment(
        experiment, tmp_path, workers=2, share_prefixes=True, echo=lines.append
    )
    assert [r.returncode for r in results] == [0, 0], lines
    c2_spec, random_spec = plan_runs(experiment, tmp_path)
    assert any("branched from" in line for line in lines), lines
    assert _records(random_spec.run_dir) == _records(scratch)
    branched = RunDirectory(random_spec.run_dir).branched_from()
    donor = RunDirectory(c2_spec.run_dir)
    assert branched["method"] == "c2"
    assert branched["run_id"] == donor.identity()["run_id"]
    assert branched["design_rows"] == N_INITIAL
    assert (random_spec.run_dir / branched["run_dir"]).resolve() == c2_spec.run_dir.resolve()
    assert donor.branched_from() is None
    assert RunDirectory(random_spec.run_dir).identity()["run_id"] != donor.identity()["run_id"]
    # The donor's own records are a plain run's: its phase rows are the branch's.
    mine = (c2_spec.run_dir / "designs.jsonl").read_text().splitlines()[:N_INITIAL]
    theirs = (random_spec.run_dir / "designs.jsonl").read_text().splitlines()[:N_INITIAL]
    assert mine == theirs
    savings = prefix_savings(tmp_path)  # what sharing saved, from the runs' own timing
    assert savings["runs"] == 2 and savings["mismatched"] == []
    (shared,) = savings["sets"]
    assert shared["runs"] == [c2_spec.label, random_spec.label]
    first = json.loads(theirs[0])["wall_time_s"]
    assert shared["saved_s"] == pytest.approx(first) and savings["total_s"] > first
    assert (random_spec.run_dir / "designs.jsonl").read_text() != (
        c2_spec.run_dir / "designs.jsonl"
    ).read_text()  # the later designs are the methods' own


def test_branch_refuses_and_resumes_after_a_kill(tmp_path, scratch):
    donor, branch = tmp_path / "c2", tmp_path / "random"
    CoDesignRun(_settings("c2"), donor, progress=False).run_until(N_INITIAL)
    assert phase_end(donor, N_INITIAL)
    before = tree_snapshot(tmp_path)
    with pytest.raises(ValueError, match="do not share"):
        branch_run(donor, _settings("coadapt_tb"), tmp_path / "coadapt_tb")
    assert tree_snapshot(tmp_path) == before  # a refused branch writes nothing
    record = branch_run(donor, _settings("random"), branch)
    assert record["method"] == "c2" and RunDirectory(branch).branched_from() == record
    # The donor's checkpoint would not resume the branch: its identity is another run's.
    donor_state = (donor / "checkpoints" / "state.pt").read_bytes()
    assert (branch / "checkpoints" / "state.pt").read_bytes() != donor_state
    # Run one iteration past the phase, then a kill mid-episode: a torn row and a stray chunk.
    CoDesignRun(_settings("random"), branch, resume=True, progress=False).run_until(N_INITIAL + 1)
    with pytest.raises(ValueError, match="not the end of its initial-design phase"):
        branch_run(branch, _settings("c2"), tmp_path / "c2_again")  # past its phase now
    assert not (tmp_path / "c2_again").exists()
    with (branch / "episodes.csv").open("a") as f:
        f.write("3,0,12.5,")
    (branch / "checkpoints" / "episodes" / "it0003_ep00000.npz").write_bytes(b"torn")
    CoDesignRun(_settings("random"), branch, resume=True, progress=False).run()
    assert _records(branch) == _records(scratch)
    assert RunDirectory(branch).is_complete()


def test_the_option_is_off_by_default_and_reaches_the_resume_hint_and_the_phase_child():
    import sys

    from c2bench.cli import build_parser
    from c2bench.leaderboard import cli as bench_cli
    from c2bench.leaderboard.prefixes import PhaseRunSpec, sharing_sets

    plain = build_parser().parse_args(["bench", "run", "e.toml", "--out", "o"])
    assert plain.share_prefixes is False
    args = build_parser().parse_args(["bench", "run", "e.toml", "--out", "o", "--share-prefixes"])
    assert bench_cli._resume_hint(args) == "c2 bench run e.toml --out o --share-prefixes"
    experiment = parse_experiment(
        {
            "name": "x",
            "profile": "smoke",
            "envs": [ENV],
            "seeds": 2,
            "methods": ["c2", "coadapt_tb", "random", "coadapt_tp", "coadapt_sp"],
        },
        source="test",
    )
    specs = plan_runs(experiment, Path("out"))
    configs = [(s, _config(s.method)) for s in specs]
    sets = [[(s.method, s.seed) for s in group] for group in sharing_sets(configs)]
    assert sorted(sets) == [
        [("c2", 0), ("random", 0)],
        [("c2", 1), ("random", 1)],
        [("coadapt_tb", 0), ("coadapt_tp", 0)],
        [("coadapt_tb", 1), ("coadapt_tp", 1)],
    ]
    # Arms of one question in groups of their own (a guard's group beside the plain one) share
    # too; another initial-design rule does not.
    arms = parse_experiment(
        {
            "name": "x",
            "profile": "smoke",
            "envs": [ENV],
            "seeds": 1,
            "methods": ["c2"],
            "groups": {
                "plain": {},
                "guard": {"overrides": {"design_guard": "trust-region"}},
                "sobol": {"overrides": {"initial_design_rule": "sobol"}},
            },
        },
        source="test",
    )
    arm_specs = plan_runs(arms, Path("out"))
    arm_configs = [
        (s, _config(s.method, **{k: json.loads(v) for k, v in s.overrides})) for s in arm_specs
    ]
    assert [[s.group for s in group] for group in sharing_sets(arm_configs)] == [["plain", "guard"]]
    from dataclasses import asdict

    phase = PhaseRunSpec(**asdict(specs[0]), iterations=5)
    command = phase.command(["c2", "--import=my_methods"], resume=False)
    assert command[:5] == [
        sys.executable,
        "-m",
        "c2bench.leaderboard.prefixes",
        "--iterations",
        "5",
    ]
    assert command[5:] == ["--import=my_methods", *specs[0].command([], resume=False)]
