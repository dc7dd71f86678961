"""What a hostile (or careless) user types: one line, exit 2, nothing written, no traceback.

Each case went wrong before: a traceback (``OverflowError``, ``ZeroDivisionError``,
``OSError``), a run that started on a frozen simulator, or a message without the flag.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import tempfile
from pathlib import Path

import pytest
from test_report import HC, write_experiment, write_run

from c2bench.cli import main
from c2bench.leaderboard.experiment import run_dir_for


def one_error_line(capsys: pytest.CaptureFixture) -> str:
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    return err


@pytest.fixture(autouse=True)
def _in_tmp_dir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a run without --out would start under ./runs


def run_args(out: Path, *extra: str) -> list[str]:
    return ["run", "--env", "C2HalfCheetah-v0", "--method", "c2", "--profile", "smoke",
            "--out", str(out), "--no-progress", *extra]  # fmt: skip


# ----------------------------------------------------------------------------- c2 run
@pytest.mark.parametrize("seed", ["4294967296", "-1", "1e3"])
def test_a_seed_outside_numpys_range_names_the_flag_and_the_range(tmp_path, capsys, seed):
    with pytest.raises(SystemExit) as caught:
        main(run_args(tmp_path / "run", "--seed", seed))
    assert caught.value.code == 2
    err = capsys.readouterr().err
    assert (
        f"argument --seed: must be an integer in [0, 2**32-1] (0 to 4294967295), got {seed!r}"
        in err
    )
    assert not (tmp_path / "run").exists()


def test_the_help_states_the_seed_range(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert (
        "--seed SEED seed of every random draw of the run: an integer in [0, 2**32-1]" in help_text
    )


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["--env-kwargs", "frame_skip=-1"],
            "frame_skip = -1 is outside the allowed range [1, inf)",
        ),
        (["--env-kwargs", "frame_skip=0"], "frame_skip = 0 is outside the allowed range [1, inf)"),
        (["--env-kwargs", "reset_noise_scale=nan"], "reset_noise_scale = nan must be a finite"),
        (["--override", f"episode_length={10**400}"], "(401 digits) is too large: at most 2**63"),
        (["--override", "ucb_kappa=1e308"], "ucb_kappa = 1e+308 is outside the allowed range"),
        (["--override", "net_arch=[100000000, 100000000]"], "ints in [1, 4096]"),
    ],
)
def test_bad_env_kwargs_and_overrides_are_one_line_and_write_nothing(
    tmp_path, capsys, args, message
):
    out = tmp_path / "run"
    assert main(run_args(out, *args)) == 2
    err = one_error_line(capsys)
    assert err.startswith("c2: error: ") and message in err, err
    assert not out.exists() and not (tmp_path / "runs").exists()


def test_a_profile_with_a_1000_digit_value_is_one_line(tmp_path, capsys):
    profile = tmp_path / "big.toml"
    profile.write_text(f"ucb_kappa = {10**1000}\n")
    out = tmp_path / "run"
    args = run_args(out)
    args[args.index("smoke")] = str(profile)
    assert main(args) == 2
    err = one_error_line(capsys)
    assert "ucb_kappa = 1000" in err and "(1001 digits) must be a finite number" in err
    assert len(err) < 300 and not out.exists()


# ----------------------------------------------------------------------------- c2 bench report
@pytest.fixture
def sweep(tmp_path: Path) -> Path:
    root = tmp_path / "sweep"
    root.mkdir()
    write_experiment(
        root, {"name": "ro", "profile": "smoke", "envs": [HC], "methods": ["c2"], "seeds": [0, 1]}
    )
    for seed in (0, 1):
        write_run(run_dir_for(root, "", HC, "c2", seed), HC, "c2", seed, [1.0, 2.0, 3.0])
    return root


def _writable(folder: Path) -> bool:
    try:
        with tempfile.TemporaryFile(dir=folder):
            return True
    except OSError:
        return False


@contextlib.contextmanager
def read_only(folder: Path):
    """``folder`` read-only: by its mode, or (as root, whom modes do not stop) by a read-only
    bind mount onto itself; the test is skipped where neither works."""
    mode = folder.stat().st_mode
    folder.chmod(0o555)
    mounted = False
    try:
        if _writable(folder):
            mounts = (
                ["mount", "--bind", str(folder), str(folder)],
                ["mount", "-o", "remount,ro,bind", str(folder)],
            )
            for command in mounts:
                done = subprocess.run(command, capture_output=True, check=False)
                if done.returncode != 0:
                    pytest.skip(f"cannot make a read-only folder here: {done.stderr!r}")
                mounted = True
            if _writable(folder):
                pytest.skip("cannot make a read-only folder here")
        yield folder
    finally:
        if mounted:
            subprocess.run(["umount", str(folder)], capture_output=True, check=False)
        folder.chmod(mode)


@pytest.mark.parametrize("plots", [True, False])
def test_a_report_on_a_read_only_folder_is_one_line_and_exit_2(sweep, capsys, plots):
    before = sorted(os.listdir(sweep))
    with read_only(sweep):
        code = main(["bench", "report", str(sweep)] + ([] if plots else ["--no-plots"]))
    assert code == 2
    err = one_error_line(capsys)
    assert err == (
        f"c2 bench report: error: cannot write the report into {sweep}: Read-only file system "
        f"({sweep})"
    ) or err == (
        f"c2 bench report: error: cannot write the report into {sweep}: Permission denied ({sweep})"
    )
    assert sorted(os.listdir(sweep)) == before
    assert main(["bench", "report", str(sweep), "--no-plots"]) == 0  # writable again: it works
    assert (sweep / "LEADERBOARD.md").is_file()


def test_a_report_that_cannot_write_a_file_is_one_line_and_exit_2(sweep, capsys):
    (sweep / "LEADERBOARD.md").mkdir()  # something in the way of the report's file
    assert main(["bench", "report", str(sweep), "--no-plots"]) == 2
    err = one_error_line(capsys)
    assert err.startswith(f"c2 bench report: error: cannot write the report into {sweep}: ")
    assert "LEADERBOARD.md" in err
