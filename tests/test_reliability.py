"""Run directories never lose, mix or blindly trust data (issue: reliability).

Each test reproduces one failure seen on the first version: two runs on one directory, a kill
before the first checkpoint, damaged checkpoints and tables, a crafted pickle, CLI faults.
"""

import hashlib
import io
import json
import os
import signal
import stat
import subprocess
import sys
import time
import warnings

import pytest
import torch as th
from budgets import TINY

import c2envs  # noqa: F401
from c2algos.codesign.records import DesignRecord
from c2bench import CoDesignRun, RunDirectory, resolve_config, run_codesign
from c2bench import rundir as rundir_module
from c2bench.cli import main as c2_main
from c2bench.run import Interrupted
from c2bench.rundir import RunDataError


def cli_args(out, *extra, seed=1, **overrides):
    values = {**TINY, **overrides}
    args = ["run", "--env", "C2HalfCheetah-v0", "--method", "c2", "--profile", "smoke"]
    args += ["--seed", str(seed), "--device", "cpu", "--out", str(out), "--no-progress"]
    args += [f"--override={k}={v}".replace("'", '"') for k, v in values.items()]
    return [*args, *extra]


def config(**overrides):
    return resolve_config("C2HalfCheetah-v0", "c2", "smoke", 1, "cpu", {**TINY, **overrides})


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted run every damaged-and-resumed run must reproduce."""
    out = tmp_path_factory.mktemp("reference") / "run"
    run_codesign(config(), out, progress=False)
    rundir = RunDirectory(out)
    return rundir.read_designs(), rundir.read_episodes()


def same_results(out, reference):
    designs, episodes = RunDirectory(out).read_designs(), RunDirectory(out).read_episodes()
    ref_designs, ref_episodes = reference
    assert [d["morph"] for d in designs] == [d["morph"] for d in ref_designs]
    assert [d["eval_return"] for d in designs] == [d["eval_return"] for d in ref_designs]
    assert episodes == ref_episodes


def kill_at_checkpoint(monkeypatch, n):
    """Make the ``n``-th checkpoint write die like a kill -9 before it starts."""
    calls = {"n": 0}
    original = RunDirectory.save_checkpoint

    def save(self, state, coverage):
        calls["n"] += 1
        if calls["n"] == n:
            raise SystemExit("killed")
        original(self, state, coverage)

    monkeypatch.setattr(RunDirectory, "save_checkpoint", save)


def killed_run(monkeypatch, out, n, cfg=None):
    """Start a run in ``out`` that dies at its ``n``-th checkpoint write, then undo the kill."""
    kill_at_checkpoint(monkeypatch, n)
    with pytest.raises(SystemExit):
        run_codesign(cfg or config(), out, progress=False)
    monkeypatch.undo()


def test_a_second_run_on_a_held_directory_is_refused(tmp_path, capsys, reference):
    out = tmp_path / "run"
    first = subprocess.Popen(
        [sys.executable, "-m", "c2bench.cli", *cli_args(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    deadline = time.time() + 120
    while time.time() < deadline and not (out / "episodes.csv").exists():
        time.sleep(0.02)
    assert first.poll() is None, "the first run ended before the second started"
    assert c2_main(cli_args(out, "--resume")) == 3
    assert f"PID {first.pid}" in capsys.readouterr().err
    assert first.wait(timeout=240) == 0
    same_results(out, reference)  # the first run is unharmed


def test_kill_before_the_first_checkpoint_resumes_cleanly(tmp_path, monkeypatch, reference):
    out = tmp_path / "run"
    kill_at_checkpoint(monkeypatch, 2)  # #1 at the start, #2 after the first episode's row
    with pytest.raises(SystemExit):
        run_codesign(config(), out, progress=False)
    assert len(RunDirectory(out).read_episodes()) == 1  # a row the checkpoint does not cover
    monkeypatch.undo()
    run_codesign(config(), out, resume=True, progress=False)
    same_results(out, reference)


def test_a_resume_under_another_torch_thread_count_warns(tmp_path, monkeypatch):
    out = tmp_path / "run"
    killed_run(monkeypatch, out, 2)
    assert RunDirectory(out).torch_threads() == 1  # conftest's count
    th.set_num_threads(2)
    with pytest.warns(UserWarning, match="started with 1 torch threads and resumes with 2"):
        CoDesignRun(config(), out, resume=True, progress=False)._stack.close()
    th.set_num_threads(1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the count it started with: no warning
        run_codesign(config(), out, resume=True, progress=False)


def test_resume_with_the_checkpoints_deleted_starts_over(tmp_path, reference):
    out = tmp_path / "run"
    run_codesign(config(), out, progress=False)
    (out / "summary.json").unlink()
    for name in ("state.pt", "state.pt.sha256", "state.prev.pt", "state.prev.pt.sha256"):
        (out / "checkpoints" / name).unlink()
    run_codesign(config(), out, resume=True, progress=False)
    same_results(out, reference)  # 3 design lines and 8 episode rows, not 4 and 12


def test_a_fresh_run_ignores_a_checkpoint_left_without_a_config(tmp_path, monkeypatch, reference):
    out = tmp_path / "run"
    other = resolve_config("C2HalfCheetah-v0", "c2", "smoke", 2, "cpu", TINY)
    killed_run(monkeypatch, out, 4, other)  # another run's partial state
    (out / "config.json").unlink()
    assert (out / "checkpoints" / "state.pt").exists()
    run_codesign(config(), out, progress=False)
    same_results(out, reference)


@pytest.mark.parametrize("damage", ["flip_byte", "truncate"])
def test_a_damaged_checkpoint_falls_back_to_the_previous_one(
    tmp_path, monkeypatch, reference, damage
):
    out = tmp_path / "run"
    killed_run(monkeypatch, out, 5)
    state = out / "checkpoints" / "state.pt"
    data = bytearray(state.read_bytes())
    if damage == "flip_byte":
        data[len(data) // 2] ^= 0x01
    else:
        data = data[: len(data) // 3]
    state.write_bytes(bytes(data))
    with pytest.warns(
        UserWarning, match="state.pt fails its SHA-256 check: resuming from state.prev"
    ):
        run = CoDesignRun(config(), out, resume=True, progress=False)
    run.run()
    same_results(out, reference)


def test_a_kill_between_the_renames_of_a_checkpoint_rotation_resumes(
    tmp_path, monkeypatch, reference
):
    # Seen in CI under load: a SIGKILL after state.pt had moved to state.prev.pt but before its
    # hash file followed left state.prev.pt with the older hash, and no checkpoint verified.
    out = tmp_path / "run"
    killed_run(monkeypatch, out, 5)
    checkpoints = out / "checkpoints"
    os.replace(checkpoints / "state.pt", checkpoints / "state.prev.pt")  # the first rename only
    run_codesign(config(), out, resume=True, progress=False)
    same_results(out, reference)


def test_a_kill_inside_the_first_checkpoint_write_starts_over(tmp_path, monkeypatch, reference):
    # Die after the first of the first checkpoint's two files: with the checkpoint written
    # before its hash, that left an unhashed state.pt and --resume refused the run.
    out = tmp_path / "run"
    writes = {"n": 0}
    original = rundir_module.atomic_write_bytes

    def write(path, data):
        if path.parent.name == "checkpoints" and path.name.startswith("state.pt"):
            writes["n"] += 1
            if writes["n"] == 2:
                raise SystemExit("killed")
        original(path, data)

    monkeypatch.setattr(rundir_module, "atomic_write_bytes", write)
    with pytest.raises(SystemExit):
        run_codesign(config(), out, progress=False)
    monkeypatch.undo()
    run_codesign(config(), out, resume=True, progress=False)
    same_results(out, reference)


def test_unusable_checkpoints_and_damaged_tables_stop_with_one_line(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"
    killed_run(monkeypatch, out, 4)
    rundir = RunDirectory(out)
    chunk = sorted(rundir.chunks.glob("*.npz"))[0]
    chunk.unlink()  # a deleted episode chunk: resuming would train on different data
    assert c2_main(cli_args(out, "--resume")) == 2
    err = capsys.readouterr().err.strip()
    assert "missing episode chunk" in err and len(err.splitlines()) == 1
    for name in ("state.pt", "state.prev.pt"):
        (out / "checkpoints" / name).write_bytes(b"garbage")
    assert c2_main(cli_args(out, "--resume")) == 2
    assert "no usable checkpoint" in capsys.readouterr().err


def test_a_truncated_design_line_is_refused_on_resume(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"
    killed_run(monkeypatch, out, 6)  # after the first design line
    designs = out / "designs.jsonl"
    designs.write_text(designs.read_text()[:40] + "\n")
    assert c2_main(cli_args(out, "--resume")) == 2
    assert "designs.jsonl:1: malformed line" in capsys.readouterr().err


class Payload:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_a_crafted_checkpoint_pickle_does_not_execute(tmp_path, capsys):
    out = tmp_path / "run"
    run_codesign(config(design_iterations=1), out, progress=False)
    (out / "summary.json").unlink()
    marker = tmp_path / "pwned"
    buffer = io.BytesIO()
    th.save({"state": Payload(marker), "coverage": {}}, buffer)
    for name in ("state.pt", "state.prev.pt"):
        path = out / "checkpoints" / name
        path.write_bytes(buffer.getvalue())
        (out / "checkpoints" / f"{name}.sha256").write_text(
            hashlib.sha256(buffer.getvalue()).hexdigest()
        )
    assert c2_main(cli_args(out, "--resume", design_iterations=1)) == 2
    assert "does not load" in capsys.readouterr().err
    assert not marker.exists()


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("seed=3", "use the command-line flag"),
        ("env_id='C2Ant-v0'", "use the command-line flag"),
        ("method='random'", "use the command-line flag"),
        ("profile='quick'", "use the command-line flag"),
        ("initial_designs=[[1,1]]", "initial_designs\\[0\\]"),
        ("beta_init=[1]", "beta_init = \\[1\\] must be of type float"),
        ("precision='fp16'", "precision = 'fp16' must be one of"),
    ],
)
def test_bad_overrides_are_refused_before_anything_is_written(tmp_path, capsys, override, message):
    out = tmp_path / "run"
    assert c2_main([*cli_args(out), f"--override={override}".replace("'", '"')]) == 2
    import re

    assert re.search(message, capsys.readouterr().err)
    assert not out.exists()


def test_a_listed_per_step_target_override_works(tmp_path):
    cfg = resolve_config(
        "C2HalfCheetah-v0", "c2", "smoke", overrides={"beta_target_return_per_step": 5}
    )
    assert cfg.beta_target_return == 5 * cfg.episode_length


def test_cli_faults_give_one_line(tmp_path, capsys):
    assert c2_main(cli_args(tmp_path / "missing", "--resume")) == 2
    assert "holds no run to resume" in capsys.readouterr().err
    assert not (tmp_path / "missing").exists()
    locked = tmp_path / "readonly"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if os.access(locked, os.W_OK):  # root ignores permissions
            pytest.skip("running as a user that can write anywhere")
        assert c2_main(cli_args(locked / "run")) == 2
        err = capsys.readouterr().err.strip()
        assert "Permission denied" in err and len(err.splitlines()) == 1
    finally:
        locked.chmod(0o700)


def test_sigint_checkpoints_and_prints_how_to_resume(tmp_path, reference):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "c2bench.cli", *cli_args(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 120
    while time.time() < deadline and not (out / "episodes.csv").exists():
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted (SIGINT); resume with: c2 run" in err and "Traceback" not in err
    assert not (out / "summary.json").exists()
    assert c2_main(cli_args(out, "--resume")) == 0
    same_results(out, reference)


def test_files_have_normal_permissions_and_stray_temps_are_removed(tmp_path, monkeypatch):
    out = tmp_path / "run"
    killed_run(monkeypatch, out, 3)
    stray = out / "checkpoints" / ".state.pt.x1y2.tmp"
    stray.write_bytes(b"half a checkpoint")
    run_codesign(config(), out, resume=True, progress=False)
    assert not stray.exists()
    umask = os.umask(0)
    os.umask(umask)
    for name in ("config.json", "summary.json", "checkpoints/state.pt", "designs.jsonl"):
        mode = stat.S_IMODE((out / name).stat().st_mode)
        assert mode == 0o666 & ~umask, (name, oct(mode))


def test_read_designs_names_the_damaged_line(tmp_path):
    rundir = RunDirectory(tmp_path)
    rundir.append_design(
        DesignRecord.from_row(
            {"iteration": 0, "morph": {}, "source": "initial", "eval_return": 1.0}
        )
    )
    rundir.append_design(
        DesignRecord.from_row(
            {"iteration": 2, "morph": {}, "source": "initial", "eval_return": 1.0}
        )
    )
    with pytest.raises(RunDataError, match=r"designs.jsonl:2: iteration 2, expected 1"):
        rundir.read_designs()


# ----------------------------------------------------------------------------- issue 49
def _user_folder(root):
    """A folder of the user's, with names a run also writes and temp files of its own."""
    root.mkdir()
    (root / "notes.txt").write_text("mine")
    (root / "designs.jsonl").write_text("my own table\n")
    (root / "checkpoints").mkdir()
    (root / "checkpoints" / "mine.bin").write_bytes(b"\x00")
    (root / "data").mkdir()
    (root / "data" / ".draft.abc123.tmp").write_text("an editor's temp file")
    return rundir_module.tree_snapshot(root)


def test_a_fresh_run_never_writes_into_a_folder_of_the_users(tmp_path, capsys):
    out = tmp_path / "mine"
    before = _user_folder(out)
    assert c2_main(cli_args(out)) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "holds files that are not a run's" in err
    assert "notes.txt" in err and "choose another --out" in err
    assert rundir_module.tree_snapshot(out) == before
    assert c2_main(cli_args(out, "--overwrite")) == 2  # not a run: nothing to replace
    assert rundir_module.tree_snapshot(out) == before


def test_an_empty_out_is_refused_with_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "notes.txt").write_text("mine")
    assert c2_main(cli_args("")) == 2
    err = capsys.readouterr().err.strip()
    assert err == "c2: error: --out '' is empty (an unset variable?): name the run directory"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]
    with pytest.raises(ValueError, match="out_dir = '' is empty"):
        CoDesignRun(config(), "", progress=False)


def test_cleanup_deletes_only_the_runs_own_files(tmp_path):
    rundir = RunDirectory(tmp_path)
    ours = [tmp_path / ".designs.jsonl.k2j4_x9a.tmp", tmp_path / "checkpoints" / ".state.pt.tmp"]
    theirs = [tmp_path / "sub" / ".designs.jsonl.k2j4_x9a.tmp", tmp_path / ".notes.md.tmp"]
    theirs += [tmp_path / "checkpoints" / "mine.txt", tmp_path / "policies" / "readme.txt"]
    for path in ours + theirs:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("x")
    (tmp_path / "policies" / "iteration-000.zip").write_text("ours")
    assert sorted(rundir.remove_stray_temps()) == sorted(ours)
    rundir.start_over()
    assert all(p.exists() for p in theirs)
    assert not (tmp_path / "policies" / "iteration-000.zip").exists()
    assert [str(p) for p in rundir.foreign_entries()] == [
        ".notes.md.tmp", "sub", "checkpoints/mine.txt", "policies/readme.txt",
    ]  # fmt: skip


def test_overwrite_replaces_only_a_run_of_ours(tmp_path, capsys, reference):
    out = tmp_path / "run"
    assert c2_main(cli_args(out, seed=2)) == 0
    assert c2_main(cli_args(out)) == 2
    assert (
        "already holds a run; pass --resume to continue it, --overwrite" in capsys.readouterr().err
    )
    (out / "notes.txt").write_text("mine")
    before = rundir_module.tree_snapshot(out)
    assert c2_main(cli_args(out, "--overwrite")) == 2
    assert "notes.txt" in capsys.readouterr().err
    assert rundir_module.tree_snapshot(out) == before
    (out / "notes.txt").unlink()
    old_id = RunDirectory(out).identity()["run_id"]
    assert c2_main(cli_args(out, "--overwrite")) == 0
    same_results(out, reference)
    assert RunDirectory(out).identity()["run_id"] != old_id
    with pytest.raises(ValueError, match="exclude each other"):
        CoDesignRun(config(), out, resume=True, overwrite=True)


def test_a_start_killed_before_its_config_can_be_started_again(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"

    def killed(self, *args, **kwargs):
        raise SystemExit("killed")

    monkeypatch.setattr(RunDirectory, "create", killed)
    with pytest.raises(SystemExit):
        run_codesign(config(), out, progress=False)
    monkeypatch.undo()
    (out / ".lock").write_text("99999999\n")  # what a kill -9 leaves
    assert not (out / "config.json").exists()
    assert c2_main(cli_args(out, "--resume")) == 2
    err = capsys.readouterr().err.strip()
    assert "start the run there again without --resume" in err and len(err.splitlines()) == 1
    assert c2_main(cli_args(out)) == 0
    assert not (out / ".lock").exists()


def test_a_full_disk_names_the_file_and_how_to_resume(tmp_path, monkeypatch, capsys, reference):
    out = tmp_path / "run"
    calls = {"n": 0}
    fsync = os.fsync

    def full(fd):
        calls["n"] += 1
        if calls["n"] == 12:
            raise OSError(28, "No space left on device")
        fsync(fd)

    monkeypatch.setattr(rundir_module.os, "fsync", full)
    assert c2_main(cli_args(out)) == 2
    monkeypatch.undo()
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"c2: error: No space left on device: {out}/"), err
    assert "; free some space, then run c2 run " in err and err.endswith(" --resume")
    assert c2_main(cli_args(out, "--resume")) == 0
    same_results(out, reference)


def test_a_torn_journal_line_is_dropped_on_resume(tmp_path, monkeypatch, reference):
    out = tmp_path / "run"
    killed_run(monkeypatch, out, 6)  # after iteration 1's search saved its study
    journal = out / "optuna.journal"
    whole = journal.read_bytes()
    assert whole.endswith(b"\n") and len(whole.splitlines()) > 3
    journal.write_bytes(whole + b'{"op_code": 5, "worker_id": "a-b", "study_id": 1, "va')
    with pytest.warns(UserWarning, match=r"optuna.journal: dropped 53 bytes \(1 line\(s\)\)"):
        run_codesign(config(), out, resume=True, progress=False)
    same_results(out, reference)
    for line in journal.read_bytes().splitlines():
        json.loads(line)  # every line whole: Optuna reads it again


def test_an_unreadable_journal_is_named(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"
    killed_run(monkeypatch, out, 6)
    journal = out / "optuna.journal"
    journal.write_bytes(b'{"op_code": 99, "worker_id": "x"}\n' + journal.read_bytes())
    assert c2_main(cli_args(out, "--resume")) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"c2: error: {journal}: unreadable") and len(err.splitlines()) == 1


def test_a_second_sigint_stops_at_once_and_keeps_the_checkpoint(
    tmp_path, monkeypatch, capsys, reference
):
    out = tmp_path / "run"
    writes = {"n": 0}
    original = rundir_module.atomic_write_bytes

    def write(path, data):
        if path.name in ("state.pt.sha256", "state.pt"):
            writes["n"] += 1
            if writes["n"] in (9, 10):  # the 5th checkpoint: before its hash, then its file
                os.kill(os.getpid(), signal.SIGINT)
        original(path, data)

    monkeypatch.setattr(rundir_module, "atomic_write_bytes", write)
    with pytest.raises(Interrupted) as info:
        run_codesign(config(), out, progress=False)
    monkeypatch.undo()
    assert str(info.value) == "SIGINT, twice: stopped at once, from the last checkpoint"
    err = capsys.readouterr().err
    assert "c2: SIGINT: finishing this episode, then saving a checkpoint; Ctrl-C again" in err
    assert not (out / "checkpoints" / "state.pt").exists()  # cut between hash and file
    assert not (out / ".lock").exists()
    run_codesign(config(), out, resume=True, progress=False)
    same_results(out, reference)


SIGNAL_SCRIPT = """
import os, signal, sys
from c2bench import RunDirectory
from c2bench.run import CoDesignRun
from c2bench.cli import main
target, kills = sys.argv[1], int(sys.argv[2])
cls = RunDirectory if target == "create" else CoDesignRun
original = getattr(cls, target)
def patched(self, *args, **kwargs):
    for _ in range(kills):
        os.kill(os.getpid(), signal.SIGTERM)
    return original(self, *args, **kwargs)
setattr(cls, target, patched)
sys.exit(main(sys.argv[3:]))
"""


@pytest.mark.parametrize(
    ("target", "kills", "code", "message"),
    [
        ("create", 1, 130, "it stopped before the run started: run the same command again"),
        ("_finish", 1, 0, "c2: SIGTERM: writing the summary; Ctrl-C again to stop now"),
        ("_finish", 2, 130, "SIGTERM, twice: stopped at once"),
    ],
)
def test_signals_while_a_run_starts_or_finishes(tmp_path, target, kills, code, message):
    out = tmp_path / "run"
    argv = [sys.executable, "-c", SIGNAL_SCRIPT, target, str(kills), *cli_args(out)]
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=300)
    assert proc.returncode == code, proc.stderr
    assert message in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    assert not (out / ".lock").exists()
    if code == 130:  # the command it prints completes the run
        resume = [] if target == "create" else ["--resume"]
        assert c2_main(cli_args(out, *resume)) == 0
    assert RunDirectory(out).is_complete()
