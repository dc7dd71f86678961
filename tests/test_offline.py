"""Offline machinery: dataset conversion, sampling in place, Pendulum from a scripted dataset, copy_weights."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure

from c2algos import BCQ, TD3BC, AdaptiveBCTD3, copy_weights, replay_buffer_from_dataset

PENDULUM = gym.make("Pendulum-v1")


def swing_up(obs: np.ndarray) -> float:
    """Energy-pumping swing-up with a PD catch near the top (about -140 per episode)."""
    cos, sin, speed = obs
    if cos > 0.85:
        return float(np.clip(-(10.0 * np.arctan2(sin, cos) + 2.0 * speed), -2.0, 2.0))
    # theta'' = 15 sin(theta) + 3 u, so E = speed^2 / 2 + 15 cos(theta) is 15 upright at rest.
    energy = 0.5 * speed**2 + 15.0 * cos
    return 2.0 if speed * (15.0 - energy) >= 0 else -2.0


@pytest.fixture(scope="module")
def pendulum_data():
    """100 episodes (20k transitions) of the controller with N(0, 0.5) torque noise."""
    env, rng = gym.make("Pendulum-v1"), np.random.default_rng(0)
    rows = {key: [] for key in ("observations", "actions", "rewards", "next_observations", "dones")}
    for episode in range(100):
        obs, _ = env.reset(seed=episode)
        for _ in range(200):
            action = np.clip(swing_up(obs) + 0.5 * rng.normal(), -2.0, 2.0)
            next_obs, reward, terminated, _, _ = env.step([action])
            # Time-limit truncations are not terminal: only `terminated` goes to dones.
            for key, value in zip(rows, (obs, [action], reward, next_obs, terminated), strict=True):
                rows[key].append(value)
            obs = next_obs
    return {key: np.asarray(value, dtype=np.float32) for key, value in rows.items()}


def mean_return(model, episodes=5):
    env, returns = gym.make("Pendulum-v1"), []
    for episode in range(episodes):
        obs, _ = env.reset(seed=1000 + episode)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(model.predict(obs)[0])
            total, done = total + reward, terminated or truncated
        returns.append(total)
    return float(np.mean(returns))


# A uniformly random policy scores about -1200 on Pendulum-v1, the scripted data about -210; the
# trained policies reach -80 to -400 here (BCQ fluctuates more), so -700 leaves room for seeds.
@pytest.mark.parametrize(
    "algo, kwargs, steps",
    [
        (TD3BC, dict(policy_kwargs=dict(net_arch=[64, 64])), 5000),
        (BCQ, dict(batch_size=256, policy_kwargs=dict(net_arch=[64, 64], vae_arch=[64, 64])), 2000),
    ],
)
def test_offline_pendulum_beats_random_clearly(pendulum_data, algo, kwargs, steps):
    model = algo.from_spaces(PENDULUM.observation_space, PENDULUM.action_space, seed=0, **kwargs)
    buffer = replay_buffer_from_dataset(
        pendulum_data, PENDULUM.observation_space, PENDULUM.action_space
    )
    model.learn_offline(buffer, gradient_steps=steps)
    score = mean_return(model)
    print(f"{algo.__name__}: {score:.0f} after {steps} gradient steps")
    assert score > -700


def test_dataset_conversion_scales_and_clips_actions():
    action_space = gym.spaces.Box(
        np.array([0.0, -4.0], np.float32), np.array([1.0, 4.0], np.float32)
    )
    obs_space = gym.spaces.Box(-1, 1, (3,), np.float32)
    actions = np.array([[0.0, -4.0], [0.5, 0.0], [1.0, 2.0], [1.5, -8.0]])
    data = dict(
        observations=np.ones((4, 3)),
        actions=actions,
        rewards=np.arange(4),
        next_observations=np.zeros((4, 3)),
        dones=[0, 0, 0, 1],
    )
    buffer = replay_buffer_from_dataset(data, obs_space, action_space)
    np.testing.assert_allclose(buffer.actions[:, 0], [[-1, -1], [0, 0], [1, 0.5], [1, -1]])
    assert buffer.size() == 4 and buffer.full
    np.testing.assert_array_equal(buffer.dones[:, 0], [0, 0, 0, 1])
    samples = buffer.sample(64)
    assert samples.observations.shape == (64, 3) and samples.rewards.shape == (64, 1)
    with pytest.raises(ValueError, match="dones"):
        replay_buffer_from_dataset(
            {k: v for k, v in data.items() if k != "dones"}, obs_space, action_space
        )
    with pytest.raises(ValueError, match="one length"):
        replay_buffer_from_dataset({**data, "rewards": np.zeros(3)}, obs_space, action_space)


class CountChunks(BaseCallback):
    def __init__(self, stop_after=None):
        super().__init__()
        self.stop_after, self.timesteps = stop_after, []

    def _on_step(self):
        self.timesteps.append(self.num_timesteps)
        return self.stop_after is None or self.n_calls < self.stop_after


def test_learn_offline_samples_the_given_buffer_in_place_and_honours_callbacks(pendulum_data):
    model = TD3BC.from_spaces(
        PENDULUM.observation_space,
        PENDULUM.action_space,
        buffer_size=10,
        policy_kwargs=dict(net_arch=[32, 32]),
    )
    own = model.replay_buffer
    buffer = replay_buffer_from_dataset(
        pendulum_data, PENDULUM.observation_space, PENDULUM.action_space
    )
    calls = []
    sample = buffer.sample
    buffer.sample = lambda *args, **kwargs: calls.append(1) or sample(*args, **kwargs)

    callback = CountChunks()
    model.learn_offline(buffer, gradient_steps=25, batch_size=16, callback=callback, chunk_size=10)
    assert callback.timesteps == [10, 20, 25] and len(calls) == 25 == model._n_updates
    assert model.replay_buffer is own  # the model's buffer is untouched, the dataset not copied

    stopper = CountChunks(stop_after=1)
    model.learn_offline(buffer, gradient_steps=100, batch_size=16, callback=stopper, chunk_size=10)
    assert stopper.timesteps == [35] and model._n_updates == 35

    wrong = gym.spaces.Box(-1, 1, (4,), np.float32)
    with pytest.raises(ValueError, match="expects"):
        TD3BC.from_spaces(wrong, PENDULUM.action_space).learn_offline(buffer, 1)


def test_policy_value_is_q1_of_the_actor_action():
    model = TD3BC.from_spaces(
        PENDULUM.observation_space, PENDULUM.action_space, policy_kwargs=dict(net_arch=[32, 32])
    )
    obs = th.rand(6, 3) * 2 - 1
    values = model.policy_value(obs)
    assert values.shape == (6,) and not values.requires_grad
    with th.no_grad():
        th.testing.assert_close(values, model.critic.q1_forward(obs, model.actor(obs)).flatten())


def trained(model):
    rng = np.random.default_rng(0)
    model.replay_buffer = replay_buffer_from_dataset(
        dict(
            observations=rng.uniform(-1, 1, (300, 3)),
            actions=rng.uniform(-2, 2, (300, 1)),
            rewards=rng.normal(size=300),
            next_observations=rng.uniform(-1, 1, (300, 3)),
            dones=np.zeros(300),
        ),
        PENDULUM.observation_space,
        PENDULUM.action_space,
    )
    model.set_logger(
        configure(folder=None, format_strings=[])
    )  # SB3's TD3/SAC log only inside learn()
    model.train(gradient_steps=4, batch_size=32)
    return model


def optimizers(model):
    return [m.optimizer for m in model.policy.modules() if hasattr(m, "optimizer")]


@pytest.mark.parametrize(
    "make_source, make_target",
    [
        (
            lambda kw: TD3BC("MlpPolicy", "Pendulum-v1", **kw),
            lambda kw: AdaptiveBCTD3(
                "MlpPolicy", "Pendulum-v1", beta_controller=dict(target_return=0.0), **kw
            ),
        ),
        (
            lambda kw: TD3("MlpPolicy", "Pendulum-v1", **kw),
            lambda kw: TD3("MlpPolicy", "Pendulum-v1", **kw),
        ),
        (
            lambda kw: SAC("MlpPolicy", "Pendulum-v1", **kw),
            lambda kw: SAC("MlpPolicy", "Pendulum-v1", **kw),
        ),
        (
            lambda kw: BCQ(
                "MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[32, 32], vae_arch=[16])
            ),
            lambda kw: BCQ(
                "MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[32, 32], vae_arch=[16])
            ),
        ),
    ],
    ids=["td3bc->adaptive", "td3->td3", "sac->sac", "bcq->bcq"],
)
def test_copy_weights_copies_every_network_and_resets_optimisers(make_source, make_target):
    kw = dict(policy_kwargs=dict(net_arch=[32, 32]))
    source, target = trained(make_source(kw)), trained(make_target(kw))
    assert all(opt.state for opt in optimizers(target))
    copy_weights(source, target)
    source_state, target_state = source.policy.state_dict(), target.policy.state_dict()
    assert any(".target" in name or "_target" in name for name in target_state)
    for name, tensor in source_state.items():
        th.testing.assert_close(target_state[name], tensor, msg=name)
    assert not any(opt.state for opt in optimizers(target))
    trained(target)  # optimisers still drive the copied parameters
    assert any(
        not th.equal(target.policy.state_dict()[name], tensor)
        for name, tensor in source_state.items()
    )


def test_copy_weights_rejects_other_architectures():
    small = TD3("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[32, 32]))
    with pytest.raises(ValueError, match="shapes"):
        copy_weights(small, TD3("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[16, 16])))
    with pytest.raises(ValueError, match="policy classes"):
        copy_weights(small, SAC("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[32, 32])))
    with pytest.raises(ValueError, match="architectures differ"):
        copy_weights(
            small, TD3("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[32, 32, 32]))
        )
    with pytest.raises(ValueError, match="activation"):
        copy_weights(
            small,
            TD3(
                "MlpPolicy",
                "Pendulum-v1",
                policy_kwargs=dict(net_arch=[32, 32], activation_fn=th.nn.Tanh),
            ),
        )


def small_dataset(n=64, seed=0):
    rng = np.random.default_rng(seed)
    return dict(
        observations=rng.uniform(-1, 1, (n, 3)).astype(np.float32),
        actions=rng.uniform(-2, 2, (n, 1)),
        rewards=rng.normal(size=n),
        next_observations=rng.uniform(-1, 1, (n, 3)).astype(np.float32),
        dones=np.zeros(n),
    )


@pytest.mark.parametrize("key", ["rewards", "observations", "next_observations", "actions"])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_learn_offline_refuses_a_dataset_with_nan_or_inf_and_leaves_the_model_as_it_was(key, bad):
    model = TD3BC.from_spaces(
        PENDULUM.observation_space, PENDULUM.action_space, policy_kwargs=dict(net_arch=[16])
    )
    weights = {k: v.clone() for k, v in model.policy.state_dict().items()}
    data = small_dataset()
    data[key] = np.array(data[key], dtype=np.float64)
    data[key][7] = bad
    with pytest.raises(
        ValueError,
        match=rf"dataset '{key}' holds NaN or infinite values in 1 of "
        rf"64 rows \(first: row 7, {bad}\); every value must be finite",
    ):
        model.learn_offline(data, gradient_steps=3, batch_size=8)
    # Refused before any gradient step: the weights and the counters are untouched, and the
    # model trains on a good dataset afterwards.
    assert model.n_updates == 0 and model.num_timesteps == 0
    assert all(th.equal(weights[k], v) for k, v in model.policy.state_dict().items())
    model.learn_offline(small_dataset(), gradient_steps=3, batch_size=8)
    assert model.n_updates == 3
    assert all(th.isfinite(v).all() for v in model.policy.state_dict().values())


def test_learn_offline_refuses_a_replay_buffer_with_nan_in_its_filled_rows():
    model = TD3BC.from_spaces(
        PENDULUM.observation_space, PENDULUM.action_space, policy_kwargs=dict(net_arch=[16])
    )
    buffer = replay_buffer_from_dataset(
        small_dataset(), PENDULUM.observation_space, PENDULUM.action_space
    )
    buffer.rewards[10, 0] = np.nan
    with pytest.raises(ValueError, match=r"replay buffer's 'rewards' holds NaN .*row 10"):
        model.learn_offline(buffer, gradient_steps=2, batch_size=8)
    assert model.n_updates == 0
    # Rows beyond the filled part are never sampled, so they are not looked at.
    buffer.rewards[10, 0] = 0.0
    buffer.full, buffer.pos = False, 40
    buffer.rewards[50, 0] = np.nan
    model.learn_offline(buffer, gradient_steps=2, batch_size=8)
    assert model.n_updates == 2


def test_a_dataset_for_an_unbounded_action_space_is_refused():
    unbounded = gym.spaces.Box(-np.inf, np.inf, (1,), np.float32)
    half = gym.spaces.Box(np.float32(-1.0), np.float32(np.inf), (1,), np.float32)
    for space in (unbounded, half):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # refused, not a NumPy warning and NaN actions
            with pytest.raises(ValueError, match=r"action_space must be a Box with finite bounds"):
                replay_buffer_from_dataset(small_dataset(), PENDULUM.observation_space, space)
    with pytest.raises(ValueError, match=r"action_space must be a Box with finite bounds"):
        replay_buffer_from_dataset(
            small_dataset(), PENDULUM.observation_space, gym.spaces.Discrete(3)
        )
