"""The actor's output squashing: ``inward`` is tanh forwards and lets inward gradients pass."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from torch import nn

from c2algos import TD3, AdaptiveBCTD3
from c2algos.codesign.config import RunConfig
from c2algos.codesign.methods import LEARNERS
from c2algos.squash import InwardTanh, inward_tanh

SPACE = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
ACTIONS = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)


def test_inward_tanh_is_tanh_forwards_and_undamped_only_inwards():
    z = th.tensor([12.0, 12.0, -12.0, -12.0, 0.5], requires_grad=True)
    th.testing.assert_close(inward_tanh(z), th.tanh(z))
    # Loss gradients +1 at a = +1 and -1 at a = -1 ask for a smaller |a| (inwards) and pass;
    # the others ask for a larger |a| and are damped as by tanh (its derivative is 0 in float32
    # at |z| = 12).
    grad = th.tensor([1.0, -1.0, -1.0, 1.0, -1.0])
    inward_tanh(z).backward(grad)
    a = float(th.tanh(th.tensor(0.5)))
    th.testing.assert_close(z.grad, th.tensor([1.0, 0.0, -1.0, 0.0, -(1.0 - a * a)]))


def test_a_saturated_actor_recovers_with_inward_and_not_with_tanh():
    """Gradient descent on (a - 0)^2 from z = 12: tanh's gradient vanishes, inward's does not."""
    for squash, moves in ((th.tanh, False), (inward_tanh, True)):
        z = th.tensor([12.0], requires_grad=True)
        optimiser = th.optim.SGD([z], lr=1.0)
        for _ in range(20):
            optimiser.zero_grad()
            squash(z).pow(2).sum().backward()
            optimiser.step()
        assert (z.item() < 11.0) is moves


def test_td3_option_swaps_both_actors_acts_as_tanh_and_survives_save(tmp_path):
    inward = TD3.from_spaces(SPACE, ACTIONS, actor_squash="inward", seed=0)
    plain = TD3.from_spaces(SPACE, ACTIONS, seed=0)
    assert isinstance(inward.actor.mu[-1], InwardTanh)
    assert isinstance(inward.actor_target.mu[-1], InwardTanh)
    assert isinstance(plain.actor.mu[-1], nn.Tanh)
    plain.policy.load_state_dict(inward.policy.state_dict())  # same parameters
    obs = np.random.default_rng(0).uniform(-1, 1, (16, 3)).astype(np.float32)
    np.testing.assert_array_equal(inward.predict(obs)[0], plain.predict(obs)[0])
    inward.save(tmp_path / "model.zip")
    loaded = TD3.load(tmp_path / "model.zip")
    assert loaded.actor_squash == "inward" and isinstance(loaded.actor.mu[-1], InwardTanh)


def test_bad_squash_is_refused_by_the_algorithm_and_the_config():
    with pytest.raises(ValueError, match="actor_squash must be one of"):
        TD3.from_spaces(SPACE, ACTIONS, actor_squash="sigmoid")
    with pytest.raises(ValueError, match="actor_squash"):
        RunConfig(env_id="C2HalfCheetah-v0", actor_squash="sigmoid").validate()


def test_the_loop_builds_its_td3_family_learners_with_the_config_squash():
    env = gym.make("Pendulum-v1")
    config = RunConfig(env_id="Pendulum-v1", actor_squash="inward", net_arch=[16])
    individual = LEARNERS["adaptive_bc"](env, config, "cpu")
    assert isinstance(individual, AdaptiveBCTD3) and individual.actor_squash == "inward"
    assert isinstance(individual.actor.mu[-1], InwardTanh)
    assert not hasattr(LEARNERS["sac"](env, config, "cpu"), "actor_squash")


def test_actor_output_init_starts_both_actors_near_zero_and_is_checked():
    """DDPG's U(-3e-3, 3e-3) output layer: a new actor's actions are near 0, SB3's are not."""
    obs = th.as_tensor(np.random.default_rng(0).uniform(-1, 1, (256, 3)), dtype=th.float32)
    small = TD3.from_spaces(SPACE, ACTIONS, actor_output_init=3e-3, seed=0)
    plain = TD3.from_spaces(SPACE, ACTIONS, seed=0)
    with th.no_grad():
        assert small.actor(obs).abs().max() < 0.03 and plain.actor(obs).abs().max() > 0.1
        th.testing.assert_close(small.actor_target(obs), small.actor(obs))
    output = small.actor.mu[-2]
    assert output.weight.abs().max() <= 3e-3 and output.bias.abs().max() <= 3e-3
    for bad in (0.0, -1.0):
        with pytest.raises(ValueError, match="actor_output_init must be > 0"):
            TD3.from_spaces(SPACE, ACTIONS, actor_output_init=bad)
        with pytest.raises(ValueError, match="actor_output_init"):
            RunConfig(env_id="C2HalfCheetah-v0", actor_output_init=bad).validate()


def test_config_passes_actor_output_init_to_the_td3_family_only():
    env = gym.make("Pendulum-v1")
    config = RunConfig(env_id="Pendulum-v1", net_arch=[8], actor_output_init=1e-3)
    assert LEARNERS["adaptive_bc"](env, config, "cpu").actor_output_init == 1e-3
    assert LEARNERS["td3bc"](env, config, "cpu").actor_output_init == 1e-3
    assert not hasattr(LEARNERS["sac"](env, config, "cpu"), "actor_output_init")
    env.close()
