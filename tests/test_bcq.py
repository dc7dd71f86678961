"""BCQ: perturbation bound, action selection, deterministic policy_value, a bandit, training
paths and persistence."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th

from c2algos import BCQ, replay_buffer_from_dataset

OBS_SPACE = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
ACTION_SPACE = gym.spaces.Box(-2.0, 2.0, (2,), np.float32)
SMALL = dict(policy_kwargs=dict(net_arch=[32, 32], vae_arch=[32, 32]), seed=0)


def make_model(**kwargs):
    return BCQ.from_spaces(OBS_SPACE, ACTION_SPACE, **{**SMALL, **kwargs})


def random_data(n=400, seed=0):
    rng = np.random.default_rng(seed)
    return dict(
        observations=rng.uniform(-1, 1, (n, 3)),
        actions=rng.uniform(-2, 2, (n, 2)),
        rewards=rng.normal(size=n),
        next_observations=rng.uniform(-1, 1, (n, 3)),
        dones=rng.random(n) < 0.05,
    )


def test_perturbation_is_bounded_by_phi():
    model = make_model(phi=0.05)
    features, actions = th.rand(256, 3) * 2 - 1, th.rand(256, 2) * 1.8 - 0.9
    moved = model.actor(features, actions)
    assert (moved - actions).abs().max() <= 0.05 + 1e-6
    assert (moved - actions).abs().max() > 0


def test_action_is_the_best_of_n_perturbed_vae_samples():
    model = make_model(n_inference_samples=7)
    assert (model.n_action_samples, make_model().n_inference_samples) == (10, 100)  # Fujimoto's
    obs = th.rand(5, 3) * 2 - 1
    th.manual_seed(1)
    with th.no_grad():
        chosen = model.policy(obs)
    th.manual_seed(1)
    repeated = obs.repeat_interleave(7, dim=0)
    with th.no_grad():
        candidates = model.actor(repeated, model.vae.decode(repeated))
        q = model.critic.q1_forward(repeated, candidates).view(5, 7)
    th.testing.assert_close(chosen, candidates.view(5, 7, 2)[th.arange(5), q.argmax(dim=1)])


def test_policy_value_is_deterministic_q1_of_the_decoder_action_at_z0():
    model = make_model()
    model.learn_offline(random_data(), gradient_steps=5, batch_size=32)
    obs = th.rand(6, 3) * 2 - 1
    values = model.policy_value(obs)
    assert values.shape == (6,) and not values.requires_grad
    th.testing.assert_close(model.policy_value(obs), values)  # no random draw involved
    with th.no_grad():
        mode = model.actor(obs, model.vae.decode(obs, th.zeros(6, model.vae.latent_dim)))
        th.testing.assert_close(values, model.critic.q1_forward(obs, mode).flatten())
    th.testing.assert_close(model.policy_action(obs), mode)


def bandit_data(n=1000, seed=0):
    """One-step bandit: actions uniform in [-1, 1], reward peaking at a = 0.8, all terminal."""
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (n, 1))
    observations = rng.uniform(-1, 1, (n, 2))
    return dict(
        observations=observations,
        actions=actions,
        rewards=1.0 - 2.0 * (actions[:, 0] - 0.8) ** 2,
        next_observations=observations,
        dones=np.ones(n),
    )


@pytest.mark.parametrize("seed", [0, 1])
def test_bandit_acts_near_the_optimum_its_generator_covers(seed):
    space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    data, obs = bandit_data(seed=seed), np.random.default_rng(9).uniform(-1, 1, (20, 2))

    def trained(**policy_kwargs):
        model = BCQ.from_spaces(
            space,
            action_space,
            seed=seed,
            policy_kwargs=dict(net_arch=[32, 32], vae_arch=[32, 32], **policy_kwargs),
        )
        return model.learn_offline(data, gradient_steps=300)

    # With a latent clip of 2 the decoder spans about [-0.95, 0.95]: BCQ finds the optimum.
    wide = trained(latent_clip=2.0)
    assert wide.predict(obs)[0].min() > 0.6
    # Fujimoto's clip (0.5) spans the central ~38 % of uniform data, about [-0.38, 0.38]:
    # BCQ then takes the best action of that support, on the optimum's side.
    fujimoto = trained()
    actions = fujimoto.predict(obs)[0]
    assert actions.min() > 0.25
    with th.no_grad():
        assert actions.mean() > fujimoto.policy_action(th.as_tensor(obs, dtype=th.float32)).mean()


def test_learn_offline_trains_every_network_and_logs():
    model = make_model()
    names = ("vae", "actor", "actor_target", "critic", "critic_target")

    def flat(name):
        return th.cat([p.detach().flatten() for p in getattr(model.policy, name).parameters()])

    before = {name: flat(name) for name in names}
    model.learn_offline(random_data(), gradient_steps=20, batch_size=32, chunk_size=20)
    for name in names:
        assert not th.equal(flat(name), before[name]), name
    assert model._n_updates == 20 and model.num_timesteps == 20
    model.replay_buffer = replay_buffer_from_dataset(random_data(), OBS_SPACE, ACTION_SPACE)
    model.train(gradient_steps=2, batch_size=32)  # the co-design loop's path; logs before any dump
    assert {
        "train/vae_loss",
        "train/critic_loss",
        "train/actor_loss",
    } <= model.logger.name_to_value.keys()


def test_online_learn():
    model = BCQ("MlpPolicy", "Pendulum-v1", learning_starts=50, **SMALL)
    model.learn(total_timesteps=120)
    assert model._n_updates == 70
    assert model.predict(np.zeros(3, np.float32))[0].shape == (1,)


def test_save_load_round_trip(tmp_path):
    model = make_model(phi=0.1, lmbda=0.6, n_action_samples=4, n_inference_samples=6, kl_weight=0.3)
    model.learn_offline(random_data(), gradient_steps=10, batch_size=32)
    model.save(tmp_path / "bcq.zip")
    loaded = BCQ.load(tmp_path / "bcq.zip")
    assert (loaded.phi, loaded.lmbda, loaded.n_action_samples, loaded.kl_weight) == (
        0.1,
        0.6,
        4,
        0.3,
    )
    assert loaded.policy.max_perturbation == 0.1 and loaded.policy.n_inference_samples == 6
    obs = np.random.default_rng(0).uniform(-1, 1, (8, 3)).astype(np.float32)
    th.manual_seed(0)
    expected = model.predict(obs)[0]
    th.manual_seed(0)
    np.testing.assert_array_equal(loaded.predict(obs)[0], expected)
    loaded.learn_offline(random_data(), gradient_steps=5, batch_size=32)  # optimisers restored


@pytest.mark.parametrize(
    "space", [gym.spaces.Discrete(3), gym.spaces.Dict({"x": OBS_SPACE})], ids=["Discrete", "Dict"]
)
def test_an_observation_space_that_is_no_box_is_refused(space):
    with pytest.raises(ValueError, match=r"observation_space must be a Box .*got (Discrete|Dict)"):
        BCQ.from_spaces(space, ACTION_SPACE, **SMALL)


def test_a_dataset_with_nan_rewards_is_refused_and_the_model_stays_usable():
    model = make_model()
    before = {k: v.clone() for k, v in model.policy.state_dict().items()}
    data = random_data()
    data["rewards"][[5, 9]] = [np.nan, np.inf]
    with pytest.raises(ValueError, match=r"dataset 'rewards' holds NaN .* 2 of 400 rows .*row 5"):
        model.learn_offline(data, gradient_steps=5)
    assert model.n_updates == 0
    assert all(th.equal(before[k], v) for k, v in model.policy.state_dict().items())
    model.learn_offline(random_data(), gradient_steps=5)  # the model is still usable
    weights = th.cat([p.flatten() for p in model.policy.parameters()])
    assert model.n_updates == 5 and th.isfinite(weights).all()
