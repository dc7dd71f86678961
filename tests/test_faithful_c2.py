"""C2 as its paper and its official code define it: the settings of issue 29 in the loop."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th

import c2envs  # noqa: F401  (registers the envs)
from c2algos import TD3, AdaptiveBCTD3
from c2algos.codesign import ConcurrentTrainer, get_method
from c2bench import resolve_config

TINY = {
    "episode_length": 30,
    "ind_updates_per_episode": 5,
    "pop_updates_per_episode": 5,
    "batch_size": 16,
    "net_arch": [16, 16],
}


def trainer(method="c2", **overrides):
    config = resolve_config(
        "C2HalfCheetah-v0",
        method,
        "smoke",
        0,
        "cpu",
        {**TINY, "pop_warmup_episodes": 0, **overrides},
    )
    env = gym.make(config.env_id, max_episode_steps=config.episode_length)
    return ConcurrentTrainer(env, get_method(method), config)


def test_grad_clamp_bounds_every_gradient_element():
    env = gym.make("Pendulum-v1")
    clamped = TD3("MlpPolicy", env, grad_clamp=1e-3, policy_kwargs=dict(net_arch=[8]), seed=0)
    free = TD3("MlpPolicy", env, policy_kwargs=dict(net_arch=[8]), seed=0)
    obs = th.as_tensor(np.random.default_rng(0).normal(size=(64, 3)), dtype=th.float32)
    for model in (clamped, free):
        loss = 1e3 * model.critic.q1_forward(obs, model.actor(obs)).pow(2).mean()
        loss.backward()
    params = [*clamped.actor.parameters(), *clamped.critic.parameters()]
    assert max(p.grad.abs().max().item() for p in params if p.grad is not None) <= np.float32(1e-3)
    free_params = [*free.actor.parameters(), *free.critic.parameters()]
    assert max(p.grad.abs().max().item() for p in free_params if p.grad is not None) > 1e-2
    with pytest.raises(ValueError, match="grad_clamp must be > 0 or None, got 0"):
        TD3("MlpPolicy", env, grad_clamp=0)


def test_grad_clamp_survives_save_and_load(tmp_path):
    model = TD3("MlpPolicy", "Pendulum-v1", grad_clamp=0.5, policy_kwargs=dict(net_arch=[8]))
    model.save(tmp_path / "m.zip")
    loaded = TD3.load(tmp_path / "m.zip")
    obs = th.zeros(4, 3)
    (1e6 * loaded.actor(obs).sum()).backward()
    assert loaded.grad_clamp == 0.5
    assert max(p.grad.abs().max().item() for p in loaded.actor.parameters()) <= 0.5


def test_the_run_config_reaches_the_individual():
    t = trainer(q_normaliser="policy", grad_clamp=2.0)
    assert isinstance(t.individual, AdaptiveBCTD3)
    assert (t.individual.q_normaliser, t.individual.grad_clamp) == ("policy", 2.0)
    assert t.population.q_normaliser == "policy"  # TD3+BC's, whatever the individual's
    default = trainer()
    assert default.individual.q_normaliser == "data"
    assert default.individual.beta_controller.rule == "derived"


@pytest.mark.parametrize("clear", [True, False])
def test_clear_ind_buffer_decides_whether_d_ind_starts_empty(clear):
    t = trainer(clear_ind_buffer=clear)
    t.start_design(np.ones(6))
    t.train_episode(seed=0)
    assert t.d_ind.size() == 30
    t.start_design(np.full(6, 0.7))
    assert t.d_ind.size() == (0 if clear else 30)
    assert t.d_pop.size() == 30


@pytest.mark.parametrize("method", ["c2", "c2_no_copy_adaptive"])
def test_a_new_design_keeps_what_the_derived_rule_learnt(method):
    if method == "c2_no_copy_adaptive":
        from c2algos.codesign import MethodSpec, register_method

        register_method(
            MethodSpec(method, "test", "adaptive_bc", "td3bc", "bo", copy_population=False),
            overwrite=True,
        )
    t = trainer(method)
    t.start_design(np.ones(6))
    returns = [float(t.train_episode(seed=s)["episode_return"]) for s in range(3)]
    controller = t.individual.beta_controller
    assert controller.beta < 0.4  # the first design: beta falls
    t.start_design(np.full(6, 0.7))
    controller = t.individual.beta_controller
    assert controller.beta == 0.4 and controller.run_best == max(returns)
