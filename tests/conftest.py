"""Shared test setup."""

import os

# Headless rendering for the MuJoCo envs (EGL with Mesa); CI exports the same.
os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402
import torch as th  # noqa: E402


@pytest.fixture(autouse=True)
def one_torch_thread():
    # On a small shared CPU (and with pytest -n 2), intra-op threads contend and slow small
    # networks down many-fold.
    threads = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(threads)
