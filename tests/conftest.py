"""Shared test setup."""

import os

# Headless rendering for the MuJoCo envs (EGL with Mesa); CI exports the same.
os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402
import torch as th  # noqa: E402

# One torch thread, as `c2 run` uses by default: on a small shared CPU (and with pytest -n 2),
# intra-op threads contend and slow small networks down many-fold, and a run made in-process
# (a module-scoped fixture's, before any function fixture applies) must give the same floats
# as the same run through the CLI.
th.set_num_threads(1)


@pytest.fixture(autouse=True)
def one_torch_thread():
    """Undo a test's own thread count (``c2_main(["run", "--threads", "2", ...])``)."""
    yield
    th.set_num_threads(1)


@pytest.fixture
def in_tmp_dir(tmp_path, monkeypatch):
    """The test runs in its own empty working directory: MuJoCo appends its warnings
    (settotalmass in the stock HalfCheetah XML, instabilities) to MUJOCO_LOG.TXT in the working
    directory. A module of MuJoCo tests opts in with
    ``pytestmark = pytest.mark.usefixtures("in_tmp_dir")``."""
    monkeypatch.chdir(tmp_path)
    return tmp_path
