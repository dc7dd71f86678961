"""The ``c2`` console script (:mod:`c2bench.console`, :mod:`c2bench.startup`): a SIGINT while ``c2`` is still importing
torch and the rest prints one line and exits 130, not a ``KeyboardInterrupt`` traceback
(issue 49 item 15); ``import c2bench`` imports nothing heavy, so the handler comes first."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import tomllib

ROOT = Path(__file__).resolve().parents[1]


def _catches(pid: int, signum: int) -> bool:
    """Whether process ``pid`` has a handler for ``signum`` (Linux's /proc/PID/status)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = next(line for line in status.splitlines() if line.startswith("SigCgt:"))
    return bool(int(caught.split()[1], 16) >> (signum - 1) & 1)


def test_the_c2_script_is_the_console_module_and_cli_main_stays_public():
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"c2": "c2bench.console:main"}
    from c2bench.cli import main as cli_main
    from c2bench.console import main

    assert callable(cli_main) and callable(main)


def test_importing_c2bench_imports_no_torch_until_a_name_is_used():
    code = (
        "import sys, c2bench, c2bench.console, c2bench.cli\n"
        "print('torch' in sys.modules)\n"
        "from c2bench import RunDirectory, run_codesign\n"
        "print('torch' in sys.modules, 'smoke' in c2bench.PROFILES)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    assert out.stdout.split() == ["False", "True", "True"]
    import c2bench

    with pytest.raises(AttributeError, match="module 'c2bench' has no attribute 'nonesuch'"):
        c2bench.nonesuch  # noqa: B018


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux's /proc")
@pytest.mark.parametrize("module", ["c2bench.console", "c2bench.cli"])
def test_sigint_while_c2_imports_prints_one_line_and_exits_130(module: str, tmp_path: Path):
    """``c2 --version`` and ``python -m c2bench.cli`` (a sweep's child run) interrupted as
    soon as the start-up handler is in place: torch and the rest are still importing."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, "-m", module, "--version"],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        # Python catches SIGINT from its start; SIGTERM only once c2's handler is installed.
        while proc.poll() is None and not _catches(proc.pid, signal.SIGTERM):
            time.sleep(0.001)
        assert proc.poll() is None, "c2 finished before its handler was seen"
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert err.strip() == "c2: interrupted (SIGINT) while starting; nothing was run"
    assert out == "" and os.listdir(tmp_path) == []


def test_after_the_imports_the_callers_handlers_are_back():
    from c2bench.startup import import_quietly

    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    import_quietly(("json",))
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
