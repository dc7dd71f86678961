"""The GPU path: the whole co-design loop on ``cuda``, where a GPU is present.

Skipped on a machine without CUDA (the reason is printed with ``pytest -rs``). On a GPU it
checks what the CPU suite cannot: a tiny run of ``c2`` and of ``coadapt_sp`` (SAC) completes on
``cuda`` with every network, replay buffer and D_init on the device, a sampled batch is the
buffer's rows gathered on the device (and a ``train()`` call's block of batches the per-step
samples), and the surrogate scores designs there. CUDA kernels are not bit-identical to the
CPU's, so records are compared for shape and sanity, not bytes.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch as th
from budgets import TINY
from gymnasium import spaces

import c2envs  # noqa: F401  (registers the envs)
from c2algos.batches import step_batches
from c2algos.codesign import CoDesign
from c2algos.codesign.buffers import GrowingReplayBuffer
from c2bench import resolve_config, run_codesign

pytestmark = pytest.mark.skipif(
    not th.cuda.is_available(),
    reason="no CUDA device here (torch.cuda.is_available() is False): the GPU path is "
    "tested on a machine with a GPU (python -m pytest tests/test_cuda.py)",
)


def cuda_config(method: str = "c2", **extra):
    return resolve_config("C2HalfCheetah-v0", method, "smoke", 0, "cuda", {**TINY, **extra})


@pytest.mark.parametrize("method", ["c2", "coadapt_sp"])
def test_the_whole_loop_runs_on_cuda(tmp_path, method):
    config = cuda_config(method, probe_designs=2)
    run_codesign(config, tmp_path / "run", progress=False)
    designs = [json.loads(line) for line in (tmp_path / "run" / "designs.jsonl").open()]
    assert [d["iteration"] for d in designs] == list(range(config.design_iterations))
    assert all(np.isfinite(d["eval_return"]) for d in designs)
    assert designs[-1]["source"] != "initial" and designs[-1]["surrogate"] is not None
    timing = designs[-1]["timing_s"]
    assert timing["rollout_inference"] + timing["rollout_physics"] <= timing["env_steps"]
    probes = (tmp_path / "run" / "probe.jsonl").read_text().splitlines()
    assert len(probes) == config.design_iterations
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["status"] == "complete"


def test_networks_buffers_and_d_init_live_on_the_device():
    loop = CoDesign(cuda_config())
    trainer = loop.trainer
    try:
        trainer.start_design(loop.choose_design(0)["morph"])
        for episode in range(2):
            trainer.train_episode(episode, update=episode > 0)
        for model in (trainer.individual, trainer.population):
            assert model.device.type == "cuda"
            assert all(p.is_cuda for p in model.policy.parameters())
        for buffer in (trainer.d_pop, trainer.d_ind):
            assert all(t.is_cuda for t in buffer._device_columns.values())
            batch = buffer.sample(64)
            assert all(t.is_cuda for t in batch[:5])
        # A train() call's block of batches (indices copied to the GPU once) is the per-step
        # samples' rows, draw for draw, the individual's mixed batch included.
        models = [trainer.population, trainer.individual]
        np.random.seed(2)
        blocks = list(step_batches(models, 3, 64))
        np.random.seed(2)
        for batches in blocks:
            for batch, model in zip(batches, models, strict=True):
                expected = model.replay_buffer.sample(64)
                assert all(
                    x.is_cuda and th.equal(x, y)
                    for x, y in zip(batch[:5], expected[:5], strict=True)
                )
        states = trainer.d_init.sample_tensor(4, np.random.default_rng(0))
        assert states.is_cuda and states.shape == (2, trainer.env.observation_space.shape[0])
        scores = trainer.surrogate(4, np.random.default_rng(0))(
            np.ones((3, len(trainer.env.unwrapped.morph_names)))
        )
        assert scores.shape == (3,) and np.isfinite(scores).all()
    finally:
        loop.close()


def test_a_cuda_sample_is_the_numpy_rows_np_random_draws():
    obs_space = spaces.Box(-np.inf, np.inf, (5,), np.float64)
    act_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
    buffer = GrowingReplayBuffer(50, obs_space, act_space, "cuda", initial_capacity=2)
    rng = np.random.default_rng(0)
    for n in (9, 30, 31):  # grows, then wraps
        obs = rng.normal(size=(n, 5))
        buffer.extend(obs, obs + 1, rng.uniform(-1, 1, (n, 2)), rng.normal(size=n),
                      rng.random(n) < 0.3, rng.random(n) < 0.1)  # fmt: skip
    np.random.seed(1)
    batch = buffer.sample(128)
    np.random.seed(1)
    index = np.random.randint(0, buffer.size(), size=128)
    expected = (
        buffer.observations[index, 0],
        buffer.actions[index, 0],
        buffer.next_observations[index, 0],
        buffer.dones[index] * (1.0 - buffer.timeouts[index]),
        buffer.rewards[index],
    )
    for tensor, array in zip(batch[:5], expected, strict=True):
        assert tensor.is_cuda
        assert tensor.cpu().numpy().tobytes() == array.astype(np.float32).tobytes()
