"""TD3BC: the actor loss of Eq. 9, its limits, training paths, logging and persistence."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.logger import KVWriter, Logger

from c2algos import TD3BC

OBS_SPACE = gym.spaces.Box(-1.0, 1.0, (4,), np.float32)
ACTION_SPACE = gym.spaces.Box(np.array([-2.0, 0.0], np.float32), np.array([2.0, 1.0], np.float32))
SMALL = dict(policy_kwargs=dict(net_arch=[32, 32]), seed=0)


def make_model(**kwargs):
    return TD3BC.from_spaces(OBS_SPACE, ACTION_SPACE, **{**SMALL, **kwargs})


def batch(n=128, seed=0):
    gen = th.Generator().manual_seed(seed)
    return th.rand(n, 4, generator=gen) * 2 - 1, th.rand(n, 2, generator=gen) * 2 - 1


@pytest.mark.parametrize("q_normaliser", ["policy", "data"])
def test_actor_loss_is_eq9_by_hand(q_normaliser):
    model = make_model(alpha=0.7, q_normaliser=q_normaliser)
    obs, actions = batch()
    got = model.actor_loss(obs, actions)
    with th.no_grad():
        pi = model.actor(obs)
        q = model.critic.q1_forward(obs, pi)
        reference = q if q_normaliser == "policy" else model.critic.q1_forward(obs, actions)
        mean_abs_q = reference.abs().mean()
        mse = ((pi - actions) ** 2).mean()  # over batch and action dimensions
        expected = -q.mean() / mean_abs_q + 0.7 * mse
    th.testing.assert_close(got.loss.detach(), expected)
    th.testing.assert_close(got.bc_loss.detach(), mse)
    th.testing.assert_close(got.q_normaliser, mean_abs_q)


def test_alpha_zero_gives_td3_actor_gradient_scaled_by_the_normaliser():
    model = make_model(alpha=0.0)
    obs, actions = batch()

    def actor_grads(loss):
        model.actor.optimizer.zero_grad()
        loss.backward()
        return th.cat([p.grad.flatten() for p in model.actor.parameters()])

    result = model.actor_loss(obs, actions)
    g_bc = actor_grads(result.loss)
    g_td3 = actor_grads(-model.critic.q1_forward(obs, model.actor(obs)).mean())
    # The normaliser is a positive constant: same direction, magnitude divided by mean|Q|.
    assert result.q_normaliser > 0
    th.testing.assert_close(g_bc * result.q_normaliser, g_td3)


def test_large_alpha_clones_the_dataset_actions():
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, (2000, 4)).astype(np.float32)
    w = rng.normal(size=(4, 2))
    scaled = np.tanh(obs @ w)
    low, high = ACTION_SPACE.low, ACTION_SPACE.high
    env_actions = low + (scaled + 1) / 2 * (high - low)  # the dataset is in env units
    data = dict(
        observations=obs,
        actions=env_actions,
        rewards=rng.normal(size=2000),
        next_observations=rng.uniform(-1, 1, (2000, 4)),
        dones=np.zeros(2000),
    )
    model = make_model(
        alpha=100.0, learning_rate=1e-3, policy_delay=1, policy_kwargs=dict(net_arch=[64, 64])
    )
    error_before = np.abs(model.predict(obs)[0] - env_actions).mean()
    model.learn_offline(data, gradient_steps=1500)
    error_after = np.abs(model.predict(obs)[0] - env_actions).mean()
    assert error_after < 0.05 < error_before


class RecordingWriter(KVWriter):
    def __init__(self):
        self.rows = []

    def write(self, key_values, key_excluded, step=0):
        self.rows.append((step, dict(key_values)))


def test_train_directly_and_learn_offline_log_through_the_sb3_logger():
    model = make_model()
    rng = np.random.default_rng(0)
    buffer = model.replay_buffer
    for _ in range(300):  # the co-design loop fills the buffer and calls train() itself
        buffer.add(
            rng.uniform(-1, 1, (1, 4)),
            rng.uniform(-1, 1, (1, 4)),
            rng.uniform(-1, 1, (1, 2)),
            [0.5],
            [0.0],
            [{}],
        )
    model.train(gradient_steps=4, batch_size=32)  # no learn(), no set_logger()
    assert model._n_updates == 4
    assert {
        "train/actor_loss",
        "train/bc_loss",
        "train/q_normaliser",
        "train/alpha",
    } <= model.logger.name_to_value.keys()

    writer = RecordingWriter()
    model.set_logger(Logger(folder=None, output_formats=[writer]))
    model.learn_offline(buffer, gradient_steps=20, chunk_size=10)
    model.learn_offline(buffer, gradient_steps=10, chunk_size=10, progress_bar=True)
    assert [step for step, _ in writer.rows] == [10, 20, 30]
    for key in (
        "train/actor_loss",
        "train/critic_loss",
        "train/bc_loss",
        "train/q_normaliser",
        "train/alpha",
    ):
        assert all(np.isfinite(row[key]) for _, row in writer.rows)
    assert writer.rows[-1][1]["train/n_updates"] == 34 == model._n_updates
    assert model.replay_buffer is buffer


def test_online_learn_like_td3():
    model = TD3BC("MlpPolicy", "Pendulum-v1", learning_starts=50, **SMALL)
    model.learn(total_timesteps=150)
    assert model.num_timesteps == 150 and model._n_updates == 100
    assert model.replay_buffer.pos == 150


def test_save_load_round_trip(tmp_path):
    model = make_model(alpha=1.3, q_normaliser="data", policy_delay=3, target_policy_noise=0.1)
    obs, actions = batch(500)
    data = dict(
        observations=obs,
        actions=actions,
        rewards=th.randn(500),
        next_observations=obs,
        dones=th.zeros(500),
    )
    model.learn_offline({k: v.numpy() for k, v in data.items()}, gradient_steps=30)
    model.save(tmp_path / "pop.zip")
    loaded = TD3BC.load(tmp_path / "pop.zip")
    assert (loaded.alpha, loaded.q_normaliser, loaded.policy_delay, loaded.target_policy_noise) == (
        1.3,
        "data",
        3,
        0.1,
    )
    assert loaded._n_updates == 30
    np.testing.assert_array_equal(loaded.predict(obs.numpy())[0], model.predict(obs.numpy())[0])
    th.testing.assert_close(loaded.policy_value(obs), model.policy_value(obs))


def test_construction_without_env():
    model = TD3BC(
        "MlpPolicy", env=None, observation_space=OBS_SPACE, action_space=ACTION_SPACE, **SMALL
    )
    assert model.env is None and model.n_envs == 1
    assert model.predict(OBS_SPACE.sample())[0].shape == (2,)
    with pytest.raises(ValueError, match="observation_space and action_space"):
        TD3BC("MlpPolicy", env=None, observation_space=OBS_SPACE)
    with pytest.raises(ValueError, match="alpha"):
        make_model(alpha=-0.1)
    with pytest.raises(ValueError, match="q_normaliser"):
        make_model(q_normaliser="value")
