"""A run directory's identity, resumes that verify before they modify, paths that never leave
the run directory, and the small CLI faults (issue 27 items 1, 2, 3, 6; issue 28 items 2, 9,
12).

Every refused resume is checked to leave the directory byte-identical: every file's SHA-256
and every folder, before and after.
"""

import hashlib
import io
import json
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
import torch as th
from test_reliability import TINY, cli_args, killed_run

import c2envs  # noqa: F401
from c2bench import RunDirectory, RunSettings, resolve_config, run_codesign
from c2bench.cli import main as c2_main
from c2bench.leaderboard.cli import main as bench_main
from c2bench.rundir import RunDataError, tree_snapshot

SMALL = {**TINY, "design_iterations": 2}


def config(seed=1, env="C2HalfCheetah-v0", **overrides):
    return resolve_config(env, "c2", "smoke", seed, "cpu", {**SMALL, **overrides})


def args(out, *extra, seed=1):
    return cli_args(out, *extra, seed=seed, **SMALL)


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """Finished runs to copy: seed 1 and seed 2 of C2HalfCheetah-v0, seed 1 of C2Ant-v0."""
    root = tmp_path_factory.mktemp("finished")
    for name, cfg in {"hc1": config(1), "hc2": config(2), "ant1": config(1, "C2Ant-v0")}.items():
        run_codesign(cfg, root / name, progress=False)
    return root


def copy_run(finished, name, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(finished / name, out, symlinks=True)
    return out


def refused(out, capsys, *extra, seed=1) -> str:
    """Resume ``out`` through the CLI, expect exit 2 with one line and nothing changed."""
    before = tree_snapshot(out)
    assert c2_main(args(out, "--resume", *extra, seed=seed)) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert tree_snapshot(out) == before
    return err


# ----------------------------------------------------------------------------- 27.1 identity
@pytest.mark.parametrize(
    ("other", "message"),
    [
        ("hc2", "seed 2 (this run: 1)"),  # 27.1: another seed's checkpoints, copied in
        ("ant1", "env_id 'C2Ant-v0' (this run: 'C2HalfCheetah-v0')"),  # 27.2: no size mismatch
    ],
)
def test_checkpoints_of_another_run_are_refused_naming_what_differs(
    finished, tmp_path, capsys, other, message
):
    out = copy_run(finished, "hc1", tmp_path)
    (out / "summary.json").unlink()
    shutil.rmtree(out / "checkpoints")
    shutil.copytree(finished / other / "checkpoints", out / "checkpoints")
    err = refused(out, capsys)
    assert "belongs to another run" in err and message in err


def test_a_checkpoint_of_another_creation_is_refused(finished, tmp_path, capsys):
    # Same env, method, seed and config, started again in another folder: only the creation
    # id tells the two runs apart.
    out = copy_run(finished, "hc1", tmp_path)
    (out / "summary.json").unlink()
    rundir = RunDirectory(out)
    rundir.create(rundir.read_config())  # what a new `c2 run` of the same command writes
    err = refused(out, capsys)
    assert "belongs to another run: run_id" in err and "seed" not in err


def test_a_checkpoint_of_another_config_is_refused_naming_the_keys(finished, tmp_path, capsys):
    out = copy_run(finished, "hc1", tmp_path)
    (out / "summary.json").unlink()
    config = json.loads((out / "config.json").read_text())
    (out / "config.json").write_text(json.dumps({**config, "batch_size": 48}))
    before = tree_snapshot(out)
    assert c2_main(cli_args(out, "--resume", seed=1, **{**SMALL, "batch_size": 48})) == 2
    assert "belongs to another run: config differs in ['batch_size']" in capsys.readouterr().err
    assert tree_snapshot(out) == before


def test_identity_is_written_once_and_carried_by_every_checkpoint(finished, tmp_path):
    rundir = RunDirectory(copy_run(finished, "hc1", tmp_path))
    identity = rundir.identity()
    assert identity["env_id"] == "C2HalfCheetah-v0" and identity["seed"] == 1
    assert identity["method"] == "c2" and len(identity["run_id"]) == 32
    named = ("env_id", "method", "seed", "device")
    settings = {k: v for k, v in rundir.read_config().items() if k not in named}
    for path in (rundir.checkpoint, rundir.previous_checkpoint):
        stamp = th.load(path, weights_only=True)["identity"]
        keys = ("env_id", "method", "seed", "run_id")
        assert {k: stamp[k] for k in keys} == {k: identity[k] for k in keys}
        assert stamp["settings"] == settings  # as saved: a later version resolves them itself
    assert RunDirectory(finished / "hc2").identity()["run_id"] != identity["run_id"]


def test_runs_without_an_identity_still_read(finished, tmp_path):
    # Runs made before identities (the committed results) have no identity.json.
    rundir = RunDirectory(copy_run(finished, "hc1", tmp_path))
    rundir.identity_file.unlink()
    assert rundir.identity() is None
    assert len(rundir.read_designs()) == 2 and rundir.is_complete()
    with pytest.raises(RunDataError, match="has a run identity and this run has none"):
        rundir.load_checkpoint()


# ----------------------------------------------------------------------------- 27.2 verify first
def test_a_foreign_state_in_a_finished_run_changes_nothing(finished, tmp_path, capsys):
    # The case: truncated designs.jsonl 3 -> 1 lines, deleted chunks, then refused.
    out = copy_run(finished, "hc1", tmp_path)
    (out / "summary.json").unlink()
    for name in ("state.pt", "state.pt.sha256", "state.prev.pt", "state.prev.pt.sha256"):
        shutil.copy(finished / "hc2" / "checkpoints" / name, out / "checkpoints" / name)
    refused(out, capsys)


def test_tensor_shapes_are_checked_against_the_env(finished, tmp_path, capsys):
    # An Ant state under this run's identity (a checkpoint of the previous format, or one
    # crafted): the shapes, not a `RuntimeError: size mismatch` traceback, refuse it.
    out = copy_run(finished, "hc1", tmp_path)
    (out / "summary.json").unlink()
    ant = th.load(finished / "ant1" / "checkpoints" / "state.pt", weights_only=True)
    ours = th.load(out / "checkpoints" / "state.pt", weights_only=True)
    buffer = io.BytesIO()
    th.save({**ant, "identity": ours["identity"], "coverage": ours["coverage"]}, buffer)
    for name in ("state.pt", "state.prev.pt"):
        (out / "checkpoints" / name).write_bytes(buffer.getvalue())
        digest = hashlib.sha256(buffer.getvalue()).hexdigest()
        (out / "checkpoints" / f"{name}.sha256").write_text(digest + "\n")
    err = refused(out, capsys)
    assert "has shape" in err and "this run's" in err


@pytest.mark.parametrize("damage", ["chunk", "designs", "episodes", "policies"])
def test_damage_a_checkpoint_covers_is_found_before_any_change(finished, tmp_path, capsys, damage):
    out = copy_run(finished, "hc1", tmp_path)
    (out / "summary.json").unlink()
    rundir = RunDirectory(out)
    if damage == "chunk":
        chunk = sorted(rundir.chunks.glob("*.npz"))[-1]
        data = bytearray(chunk.read_bytes())
        data[len(data) // 2] ^= 0xFF
        chunk.write_bytes(bytes(data))
        message = "fails its SHA-256"
    elif damage == "designs":
        rundir.designs.write_text(rundir.designs.read_text().splitlines(keepends=True)[0])
        message = "designs.jsonl: 1 lines, the checkpoint covers 2"
    elif damage == "episodes":
        lines = rundir.episodes.read_text().splitlines(keepends=True)
        rundir.episodes.write_text("".join(lines[:-1]))
        message = "episodes.csv:"
    else:  # 27.6: the policies designs.jsonl points at cannot be recreated
        shutil.rmtree(rundir.policies)
        message = "iteration-000.zip: missing (the policy of designs.jsonl line 1)"
    assert message in refused(out, capsys)


def test_a_deleted_best_policy_is_recreated(finished, tmp_path):
    out = copy_run(finished, "hc1", tmp_path)
    best = json.loads((out / "summary.json").read_text())["best"]["iteration"]
    (out / "best_individual.zip").unlink()
    run_codesign(config(), out, resume=True, progress=False)
    policy = RunDirectory(out).policy_path(best)
    assert (out / "best_individual.zip").read_bytes() == policy.read_bytes()


# ----------------------------------------------------------------------------- 27.3 containment
def test_a_symlinked_chunk_folder_is_refused_and_left_alone(finished, tmp_path, capsys):
    out = copy_run(finished, "hc1", tmp_path)
    (out / "summary.json").unlink()
    outside = tmp_path / "elsewhere"
    shutil.move(out / "checkpoints" / "episodes", outside)
    (outside / "it9999_ep00000.npz").write_bytes(b"someone else's file")
    (out / "checkpoints" / "episodes").symlink_to(outside)
    before = tree_snapshot(outside)
    err = refused(out, capsys)
    assert "leads outside the run directory" in err and "episodes" in err
    assert tree_snapshot(outside) == before


def test_a_symlinked_design_table_gets_no_rows(finished, tmp_path, capsys):
    out = copy_run(finished, "hc1", tmp_path)
    (out / "summary.json").unlink()
    outside = tmp_path / "outside.jsonl"
    shutil.move(out / "designs.jsonl", outside)
    (out / "designs.jsonl").symlink_to(outside)
    before = outside.read_bytes()
    assert "leads outside the run directory" in refused(out, capsys)
    assert outside.read_bytes() == before
    # A fresh start in such a folder is refused too (it would delete through the link).
    shutil.rmtree(out / "checkpoints")
    (out / "config.json").unlink()
    assert c2_main(args(out)) == 2
    assert "leads outside" in capsys.readouterr().err and outside.read_bytes() == before


def test_every_reader_refuses_a_path_that_leaves_the_run(tmp_path):
    outside = tmp_path / "outside.json"
    outside.write_text("{}")
    rundir = RunDirectory(tmp_path / "run")
    rundir.root.mkdir()
    rundir.summary.symlink_to(outside)
    with pytest.raises(RunDataError, match="summary.json leads outside"):
        rundir.read_summary()
    with pytest.raises(RunDataError, match="summary.json leads outside"):
        rundir.check_contained()
    (tmp_path / "policies").mkdir()
    rundir.policies.symlink_to(tmp_path / "policies")  # c2 eval reads its zips through this
    with pytest.raises(RunDataError, match="iteration-000.zip leads outside"):
        rundir.policy_path(0)
    inside = tmp_path / "run" / "real.json"
    inside.write_text('{"status": "complete"}')
    rundir.summary.unlink()
    rundir.summary.symlink_to(inside)  # a link that stays inside is fine
    assert rundir.read_summary().complete


def test_the_report_lists_a_symlinked_run_folder_under_problems(finished, tmp_path, capsys):
    root = tmp_path / "sweep"
    shutil.copytree(finished / "hc1", root / "hc1")
    (root / "linked").symlink_to(finished / "hc2")
    assert bench_main(["bench", "report", str(root), "--no-plots"]) == 0
    err = capsys.readouterr().err
    assert "[outside] linked:" in err and "symbolic link" in err
    board = (root / "LEADERBOARD.md").read_text()
    assert "[outside] linked" in board[board.index("## Problems") :]
    assert bench_main(["bench", "report", str(root), "--no-plots", "--strict"]) == 1


# ----------------------------------------------------------------------------- 27.6 small ones
def test_a_non_integer_episode_length_is_one_line(tmp_path, capsys):
    out = tmp_path / "run"
    assert c2_main([*args(out), '--override=episode_length="abc"']) == 2
    err = capsys.readouterr().err.strip()
    assert "episode_length = 'abc'" in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_zero_threads_is_refused_naming_the_flag(tmp_path, capsys):
    out = tmp_path / "run"
    with pytest.raises(SystemExit) as exit_info:
        c2_main([*args(out), "--threads", "0"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "argument --threads: must be an integer >= 1" in err and "Traceback" not in err
    assert not out.exists()


@pytest.mark.skipif(th.cuda.is_available(), reason="this machine has CUDA")
def test_a_refused_device_leaves_nothing(tmp_path, capsys):
    out = tmp_path / "run"
    assert c2_main([*args(out), "--device", "cuda"]) == 2
    assert "CUDA is not available" in capsys.readouterr().err
    assert not out.exists()
    out.mkdir()  # an existing empty folder stays empty
    assert c2_main([*args(out), "--device", "cuda"]) == 2
    assert list(out.iterdir()) == []


def test_a_refused_start_after_the_lock_removes_its_folder(tmp_path, monkeypatch):
    out = tmp_path / "run"
    monkeypatch.setattr(RunDirectory, "study_storage", lambda self: 1 / 0)
    with pytest.raises(ZeroDivisionError):
        run_codesign(config(), out, progress=False)
    assert not out.exists()


def test_a_finished_run_leaves_no_lock(finished):
    assert not RunDirectory(finished / "hc1").lock_file.exists()


def test_a_resumed_run_is_byte_identical_but_for_timings(finished, tmp_path, monkeypatch):
    out = tmp_path / "run"
    killed_run(monkeypatch, out, 3, config())  # between the second episode's row and its checkpoint
    # A label is not a setting: resumed under the profile's name, the run keeps its own.
    run_codesign(RunSettings(config(), "smoke"), out, resume=True, progress=False)
    reference = RunDirectory(finished / "hc1")
    ours = RunDirectory(out)
    assert ours.read_config()["profile"] == ours.read_summary()["profile"] == "custom"
    assert ours.episodes.read_bytes() == reference.episodes.read_bytes()
    assert b"\r" not in ours.episodes.read_bytes()

    def untimed(rundir):
        return [replace(r, wall_time_s=None, timing_s=None) for r in rundir.read_designs()]

    assert untimed(ours) == untimed(reference)


# ----------------------------------------------------------------------------- 28.2 / 28.9 / 28.12
def test_chunk_names_are_parsed_by_the_run_directory():
    rundir = RunDirectory("run")
    assert rundir.chunk_key(rundir.chunk_path(12, 345).name) == (12, 345)
    with pytest.raises(RunDataError, match="not an episode chunk"):
        rundir.chunk_key("it12_ep3.npz")


C2 = str(Path(sys.executable).parent / "c2")


def test_import_finds_a_module_in_the_working_directory(tmp_path):
    (tmp_path / "my_robots.py").write_text(
        "from pathlib import Path\nPath('imported').write_text('yes')\n"
    )
    done = subprocess.run(
        [C2, "--import", "my_robots", "run", "--help"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "imported").read_text() == "yes"


def test_c2_run_without_out_can_be_run_twice(tmp_path):
    command = [C2, *args(tmp_path / "unused")]
    command = command[: command.index("--out")] + command[command.index("--out") + 2 :]
    for n in (1, 2):
        done = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        folder = f"runs/C2HalfCheetah-v0-c2-seed1-{n}"
        assert f"run directory {folder}" in done.stderr
        assert RunDirectory(tmp_path / folder).is_complete()
    assert c2_main([*command[1 : command.index("--no-progress")], "--resume"]) == 2


# ----------------------------------------------------------------------------- issue 49.12
def test_an_out_inside_or_around_another_run_is_refused(finished, tmp_path, capsys):
    out = copy_run(finished, "hc1", tmp_path)
    before = tree_snapshot(tmp_path)
    assert c2_main(args(out / "logs" / "nested")) == 2
    err = capsys.readouterr().err.strip()
    assert f"is inside the run folder {out.resolve()}" in err and len(err.splitlines()) == 1
    assert c2_main(args(tmp_path)) == 2  # around: the folder holds the run folder run/
    err = capsys.readouterr().err.strip()
    assert "(the run folders run)" in err and len(err.splitlines()) == 1
    assert tree_snapshot(tmp_path) == before


def test_the_report_reads_nested_runs_and_names_folders_without_a_config(finished, tmp_path):
    from c2bench.leaderboard.reading import read_runs

    root = tmp_path / "sweep"
    shutil.copytree(finished / "hc2", root)  # a run made at the root, as `c2 run --out ROOT` did
    shutil.copytree(finished / "hc1", root / "C2HalfCheetah-v0" / "c2" / "seed1")
    shutil.copytree(finished / "ant1", root / "killed")
    (root / "killed" / "config.json").unlink()  # killed before it wrote its config
    runs, problems = read_runs(root)
    assert sorted(str(r.run_dir.relative_to(root)) for r in runs) == [
        ".", "C2HalfCheetah-v0/c2/seed1",
    ]  # fmt: skip
    assert [(p.kind, p.path.relative_to(root).as_posix()) for p in problems] == [
        ("bad-config", "killed/config.json")
    ]


# ----------------------------------------------------------------------------- issue 49.13
def _edit_line(name, index, edit):
    def damage(out):
        path = out / name
        lines = path.read_text().splitlines()
        lines[index] = edit(lines[index])
        path.write_text("".join(line + "\n" for line in lines))

    return damage


def _json_edit(edit):
    def change(line):
        record = json.loads(line)
        edit(record)
        return json.dumps(record)

    return change


def _csv_return(line):
    fields = line.split(",")
    fields[2] = repr(float(fields[2]) + 1.0)
    return ",".join(fields)


def _morph(record):
    name, value = next(iter(record["morph"].items()))
    record["morph"][name] = 1.0 if value != 1.0 else 1.01


def _swap_policy(out):
    (out / "policies" / "iteration-001.zip").write_bytes(
        (out / "policies" / "iteration-000.zip").read_bytes()
    )


@pytest.mark.parametrize(
    ("damage", "named"),
    [
        (_edit_line("episodes.csv", 2, _csv_return), "episodes.csv: its first 5 lines"),
        (_edit_line("designs.jsonl", 0, _json_edit(_morph)), "designs.jsonl: its first 2 lines"),
        (
            _edit_line("designs.jsonl", 1, _json_edit(lambda r: r.update(surrogate=0.5))),
            "designs.jsonl: its first 2 lines",
        ),
        (_swap_policy, "iteration-001.zip: not the policy the run saved"),
    ],
    ids=["episode-return", "in-bounds-morph", "surrogate", "replaced-policy"],
)
def test_a_single_edit_of_what_the_checkpoint_covers_is_refused(
    finished, tmp_path, capsys, damage, named
):
    out = copy_run(finished, "hc1", tmp_path)
    damage(out)
    assert named in refused(out, capsys)


def test_c2_eval_warns_of_a_replaced_policy(finished, tmp_path, capsys):
    out = copy_run(finished, "hc1", tmp_path)
    assert c2_main(["eval", str(out), "--design", "1"]) == 0
    assert "not the policy the run saved" not in capsys.readouterr().err
    _swap_policy(out)
    with pytest.warns(UserWarning, match=r"iteration-001.zip: not the policy the run saved"):
        assert c2_main(["eval", str(out), "--design", "1"]) == 0
    (out / "summary.json").unlink()  # a partial run: checked against the checkpoint
    with pytest.warns(UserWarning, match="not the policy the run saved"):
        assert c2_main(["eval", str(out), "--design", "1"]) == 0


def test_a_checkpoint_without_hashes_still_resumes(finished, tmp_path, monkeypatch):
    out = tmp_path / "run"
    killed_run(monkeypatch, out, 5, config())  # after iteration 0's design row
    rundir = RunDirectory(out)
    loaded = th.load(rundir.checkpoint, weights_only=True)
    del loaded["coverage"]["sha256"], loaded["coverage"]["policies"]  # as written before
    buffer = io.BytesIO()
    th.save(loaded, buffer)
    rundir.checkpoint.write_bytes(buffer.getvalue())
    digest = hashlib.sha256(buffer.getvalue()).hexdigest()
    (out / "checkpoints" / "state.pt.sha256").write_text(digest + "\n")
    run_codesign(config(), out, resume=True, progress=False)
    reference = RunDirectory(finished / "hc1")
    assert rundir.episodes.read_bytes() == reference.episodes.read_bytes()
    assert rundir.integrity_problems(rundir.read_summary()["integrity"]) == []
