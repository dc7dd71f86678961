"""The co-design buffers: float32, growing with what is filled, SB3-compatible sampling."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import TD3
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.logger import configure

from c2algos import TD3BC, AdaptiveBCTD3
from c2algos.batches import BlockSampler, step_batches
from c2algos.codesign.buffers import GrowingReplayBuffer, MixedSampler, StateBuffer

OBS = spaces.Box(-np.inf, np.inf, (5,), np.float64)
ACT = spaces.Box(-1.0, 1.0, (2,), np.float32)


def block(n, start=0):
    idx = np.arange(start, start + n, dtype=np.float64)
    obs = np.repeat(idx[:, None], 5, axis=1)
    return obs, obs + 0.5, np.zeros((n, 2)), idx, np.zeros(n), np.zeros(n)


def test_memory_grows_with_what_is_filled_not_with_the_capacity():
    buffer = GrowingReplayBuffer(10_000_000, OBS, ACT, "cpu", initial_capacity=16)
    assert buffer.observations.dtype == np.float32
    assert buffer.observations.nbytes < 1_000  # not 10 million rows
    buffer.extend(*block(100))
    assert buffer.size() == 100 and 100 <= buffer.capacity_allocated <= 256
    np.testing.assert_array_equal(buffer.rewards[:100, 0], np.arange(100))
    np.testing.assert_array_equal(buffer.next_observations[:100, 0, 0], np.arange(100) + 0.5)


def test_full_buffer_overwrites_the_oldest_transitions():
    buffer = GrowingReplayBuffer(50, OBS, ACT, "cpu", initial_capacity=8)
    buffer.extend(*block(30))
    buffer.extend(*block(40, start=30))  # wraps around
    assert buffer.full and buffer.size() == 50 and buffer.capacity_allocated == 50
    assert sorted(buffer.rewards[:, 0].tolist()) == list(range(20, 70))
    buffer.reset()
    assert buffer.size() == 0


def test_it_is_an_sb3_replay_buffer_built_by_its_own_init():
    buffer = GrowingReplayBuffer(1000, OBS, ACT, "cpu", initial_capacity=4)
    assert isinstance(buffer, ReplayBuffer) and buffer.max_size == 1000
    assert buffer.handle_timeout_termination and not buffer.optimize_memory_usage
    assert buffer.n_envs == 1 and buffer.observation_space is OBS
    for _ in range(3):
        buffer.extend(*block(7))
        # SB3's invariant: buffer_size is the arrays' length; not full before max_size rows.
        assert buffer.buffer_size == len(buffer.observations) == len(buffer.timeouts)
        assert not buffer.full and buffer.size() == buffer.pos
    assert buffer.size() == 21 and buffer.capacity_allocated < 1000
    with pytest.raises(ValueError, match="buffer_size"):
        GrowingReplayBuffer(0, OBS, ACT, "cpu")


def test_samples_are_float32_rows_with_timeouts_masked_from_dones():
    buffer = GrowingReplayBuffer(100, OBS, ACT, "cpu")
    obs, nxt, act, rew, _, _ = block(40)
    dones = (np.arange(40) % 4 == 3).astype(float)  # every 4th step ends an episode
    timeouts = (np.arange(40) % 8 == 7).astype(float)  # half of them by truncation
    buffer.extend(obs, nxt, np.full((40, 2), 0.25), rew, dones, timeouts)
    batch = buffer.sample(500)
    for tensor in batch[:5]:
        assert isinstance(tensor, th.Tensor) and tensor.dtype == th.float32
    index = batch.rewards[:, 0].long()  # reward i belongs to transition i
    assert batch.observations.shape == (500, 5) and batch.rewards.shape == (500, 1)
    th.testing.assert_close(batch.observations[:, 0], index.float())
    th.testing.assert_close(batch.next_observations[:, 0], index.float() + 0.5)
    assert th.all(batch.actions == 0.25)
    expected_done = ((index % 4 == 3) & (index % 8 != 7)).float()  # terminations only
    th.testing.assert_close(batch.dones[:, 0], expected_done)


def test_per_step_add_matches_extend():
    a = GrowingReplayBuffer(100, OBS, ACT, "cpu", initial_capacity=2)
    b = GrowingReplayBuffer(100, OBS, ACT, "cpu", initial_capacity=2)
    obs, nxt, act, rew, done, _ = block(20)
    for i in range(20):
        a.add(obs[i], nxt[i], act[i], rew[i : i + 1], done[i : i + 1], [{}])
    b.extend(*block(20))
    for name in ("observations", "next_observations", "actions", "rewards", "dones"):
        np.testing.assert_array_equal(getattr(a, name)[:20], getattr(b, name)[:20])


def test_sb3_td3_trains_from_it():
    model = TD3("MlpPolicy", _Env(), buffer_size=1, policy_kwargs={"net_arch": [16]}, device="cpu")
    model.replay_buffer = GrowingReplayBuffer(1000, OBS, ACT, "cpu")
    model.replay_buffer.extend(*block(64))
    model.set_logger(configure(None, []))
    model.train(gradient_steps=3, batch_size=16)
    assert model._n_updates == 3


def test_mixed_sampler_draws_its_share_from_the_second_buffer():
    primary = GrowingReplayBuffer(1000, OBS, ACT, "cpu")
    secondary = GrowingReplayBuffer(1000, OBS, ACT, "cpu")
    primary.extend(*block(100))  # rewards 0..99
    secondary.extend(*block(100, start=1000))  # rewards 1000..1099
    batch = MixedSampler(primary, secondary, 0.1).sample(200)
    rewards = batch.rewards.flatten()
    assert rewards.shape == (200,) and int((rewards >= 1000).sum()) == 20
    assert isinstance(batch.observations, th.Tensor)


def test_state_buffer_is_a_bounded_fifo():
    d_init = StateBuffer(capacity=3, obs_dim=2)
    with pytest.raises(ValueError, match="empty"):
        d_init.sample(2, np.random.default_rng(0))
    for i in range(5):
        d_init.add(np.full(2, i))
    assert len(d_init) == 3
    states = d_init.sample(100, np.random.default_rng(0))
    assert set(states[:, 0].tolist()) == {2.0, 3.0, 4.0}


class _Env(gym.Env):
    observation_space, action_space = OBS, ACT

    def reset(self, *, seed=None, options=None):
        return np.zeros(5), {}

    def step(self, action):
        return np.zeros(5), 0.0, False, False, {}


class _CopyingBuffer(GrowingReplayBuffer):
    """Keeps its device tensors as copies even on the CPU: the path a GPU run takes."""

    def _shares_host_memory(self) -> bool:
        return False


def _filled(buffer_class):
    buffer = buffer_class(50, OBS, ACT, "cpu", initial_capacity=2)
    obs, nxt, _, rew, _, _ = block(70)
    dones = (np.arange(70) % 4 == 3).astype(float)
    timeouts = (np.arange(70) % 8 == 7).astype(float)
    act = np.stack([np.sin(rew), np.cos(rew)], axis=1)
    buffer.extend(obs[:9], nxt[:9], act[:9], rew[:9], dones[:9], timeouts[:9])  # grows
    for i in range(9, 12):  # SB3's per-step add
        info = {"TimeLimit.truncated": bool(timeouts[i])}
        buffer.add(obs[i], nxt[i], act[i], rew[i : i + 1], dones[i : i + 1], [info])
    buffer.extend(obs[12:], nxt[12:], act[12:], rew[12:], dones[12:], timeouts[12:])  # wraps
    return buffer


@pytest.mark.parametrize("buffer_class", [GrowingReplayBuffer, _CopyingBuffer])
def test_device_samples_are_the_numpy_rows_drawn_by_numpys_global_generator(buffer_class):
    # The batch gathered on the device is, bit for bit, what SB3's NumPy path gives for the
    # indices np.random draws (so a CPU run samples what it sampled before the device tensors).
    buffer = _filled(buffer_class)
    assert buffer.full and buffer.size() == 50
    np.random.seed(3)
    batch = buffer.sample(64)
    np.random.seed(3)
    index = np.random.randint(0, 50, size=64)
    expected = (
        buffer.observations[index, 0],
        buffer.actions[index, 0],
        buffer.next_observations[index, 0],
        buffer.dones[index] * (1.0 - buffer.timeouts[index]),
        buffer.rewards[index],
    )
    for tensor, array in zip(batch[:5], expected, strict=True):
        assert tensor.dtype == th.float32 and tensor.is_contiguous()
        assert tensor.numpy().tobytes() == array.astype(np.float32).tobytes()
    # 70 rows through a 50-row buffer: the oldest 20 were overwritten.
    assert sorted(buffer.rewards[:, 0].tolist()) == list(range(20, 70))


def test_on_the_cpu_the_device_tensors_are_views_of_the_numpy_rows():
    buffer = _filled(GrowingReplayBuffer)
    column = buffer._device_columns["observations"]
    assert column.data_ptr() == buffer.observations.ctypes.data  # no second copy


def test_state_buffer_sample_tensor_is_sample_on_the_device():
    d_init = StateBuffer(capacity=5, obs_dim=3, device="cpu")
    for i in range(8):
        d_init.add(np.arange(3.0) + i)
    tensor = d_init.sample_tensor(4, np.random.default_rng(1))
    array = d_init.sample(4, np.random.default_rng(1))
    assert isinstance(tensor, th.Tensor) and tensor.dtype == th.float32
    np.testing.assert_array_equal(tensor.numpy(), array)
    assert d_init.sample(10, np.random.default_rng(0)).shape == (5, 3)  # all of them


def _rows(buffer, index):
    """The batch of rows ``index`` as SB3's NumPy path gathers it (the reference)."""
    return (
        buffer.observations[index, 0],
        buffer.actions[index, 0],
        buffer.next_observations[index, 0],
        buffer.dones[index] * (1.0 - buffer.timeouts[index]),
        buffer.rewards[index],
    )


def _learners(d_pop, d_ind, mix=0.1):
    """The co-design pair: the population on D_pop, the individual on D_ind mixed with D_pop."""
    kwargs = {"policy_kwargs": {"net_arch": [8]}, "buffer_size": 1, "device": "cpu"}
    population = TD3BC.from_spaces(OBS, ACT, **kwargs)
    individual = AdaptiveBCTD3.from_spaces(OBS, ACT, **kwargs)
    population.replay_buffer = d_pop
    individual.replay_buffer = MixedSampler(d_ind, d_pop, mix)
    for model in (population, individual):
        model.set_logger(configure(None, []))
    return population, individual


@pytest.mark.parametrize("buffer_class", [GrowingReplayBuffer, _CopyingBuffer])
def test_a_block_of_batches_is_the_step_by_step_batches_in_the_same_draw_order(buffer_class):
    # The stacked path's pair: every step draws the population's D_pop rows, then the
    # individual's D_ind share, then its D_pop share; the bounds differ (50 vs 23 rows), so
    # drawing in another order (buffer-major, all primaries first, ...) gives other rows.
    d_pop = _filled(buffer_class)
    d_ind = buffer_class(100, OBS, ACT, "cpu")
    obs, nxt, act, rew, done, timeout = block(23, start=500)
    d_ind.extend(obs, nxt, act + 0.5, rew, done, timeout)
    models = _learners(d_pop, d_ind)
    assert all(isinstance(m.replay_buffer, BlockSampler) for m in models)
    np.random.seed(11)
    blocks = list(step_batches(models, 6, 40))
    after = np.random.get_state()[1].copy()
    np.random.seed(11)
    assert len(blocks) == 6
    for pop_batch, ind_batch in blocks:
        expected_pop = _rows(d_pop, np.random.randint(0, 50, size=40))
        ind_rows = _rows(d_ind, np.random.randint(0, 23, size=36))
        pop_rows = _rows(d_pop, np.random.randint(0, 50, size=4))
        expected_ind = [np.concatenate([a, b]) for a, b in zip(ind_rows, pop_rows, strict=True)]
        for batch, expected in ((pop_batch, expected_pop), (ind_batch, expected_ind)):
            for tensor, array in zip(batch[:5], expected, strict=True):
                assert tensor.numpy().tobytes() == array.astype(np.float32).tobytes()
    np.testing.assert_array_equal(np.random.get_state()[1], after)  # nothing more drawn
    # The block path is the per-step sample() (what SB3's own train() calls), draw for draw.
    np.random.seed(11)
    for pop_batch, ind_batch in blocks:
        for batch, model in ((pop_batch, models[0]), (ind_batch, models[1])):
            for x, y in zip(batch, model.replay_buffer.sample(40), strict=True):
                assert (x is None and y is None) or th.equal(x, y)


class _RecordingBuffer(_CopyingBuffer):
    """A device-copy buffer that keeps the index tensors its batches are gathered from."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.indices = []

    def gather(self, index):
        self.indices.append(index)
        return super().gather(index)


def test_a_train_call_copies_its_indices_to_the_device_once_and_gathers_each_step_there():
    d_pop, d_ind = _filled(_RecordingBuffer), _filled(_RecordingBuffer)
    population, individual = _learners(d_pop, d_ind, mix=0.25)
    population.train(gradient_steps=5, batch_size=16)
    assert len(d_pop.indices) == 5 and population.n_updates == 5
    d_pop.indices.clear()
    individual.train(gradient_steps=4, batch_size=16)
    assert len(d_ind.indices) == len(d_pop.indices) == 4  # a mixed step gathers from both
    for buffer, rows in ((d_ind, 12), (d_pop, 4)):
        for index in buffer.indices:
            assert index.device == buffer.device and index.dtype == th.int64
            assert index.shape == (rows,)
    # All of the call's index slices are views of one tensor: one host-to-device copy per
    # train() call, none per gradient step.
    storages = {i.untyped_storage().data_ptr() for i in d_ind.indices + d_pop.indices}
    assert len(storages) == 1
