"""C2Quadruped-v0 observation options for learning gaits (issue 12, part 4); no training."""

from __future__ import annotations

import copy
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import c2envs  # noqa: F401  (registers the ids)
from c2envs.quadruped import GAITS, C2QuadrupedEnv

ENV_ID = "C2Quadruped-v0"
JOINT_VEL = np.r_[16:20, 28:36]  # hip velocities and their history in the full 46 numbers


def _rollout(env: gym.Env, steps: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """Observations and rewards of a walk with a switch of gait halfway."""
    obs, _ = env.reset(seed=3)
    observations, rewards = [obs], []
    for t in range(steps):
        obs, reward, *_ = env.step(GAITS["walk"] if t < steps // 2 else GAITS["trot"])
        observations.append(obs)
        rewards.append(reward)
    return np.array(observations), np.array(rewards)


@pytest.fixture(scope="module")
def reference() -> tuple[np.ndarray, np.ndarray]:
    env = gym.make(ENV_ID)
    out = _rollout(env)
    env.close()
    return out


@pytest.mark.parametrize(
    ("kwargs", "size"),
    [
        ({"exclude_current_positions_from_observation": True}, 44),
        ({"normalize_joint_velocities": True}, 46),
        (
            {
                "exclude_current_positions_from_observation": True,
                "normalize_joint_velocities": True,
            },
            44,
        ),
    ],
)
def test_observation_options_transform_the_same_state(
    kwargs: dict, size: int, reference: tuple[np.ndarray, np.ndarray]
) -> None:
    env = gym.make(ENV_ID, **kwargs)
    u = env.unwrapped
    assert env.observation_space.shape == (size,)
    assert sum(u.observation_structure.values()) == size
    assert list(u.observation_structure)[-1] == "morph"
    np.testing.assert_array_equal(env.observation_space.low[-6:], 0.5)
    observations, rewards = _rollout(env)
    env.close()
    full, full_rewards = reference
    # Same simulation and reward: the options only change what the agent sees.
    np.testing.assert_array_equal(rewards, full_rewards)
    expected = full.copy()
    if kwargs.get("normalize_joint_velocities"):
        expected[:, JOINT_VEL] /= u._servo_speed
    if kwargs.get("exclude_current_positions_from_observation"):
        expected = expected[:, 2:]
    np.testing.assert_allclose(observations, expected, rtol=0, atol=1e-12)
    assert all(env.observation_space.contains(o) for o in observations)


def test_excluded_positions_start_with_height(reference: tuple[np.ndarray, np.ndarray]) -> None:
    env = C2QuadrupedEnv(exclude_current_positions_from_observation=True)
    assert list(env.observation_structure)[:2] == ["body_z", "body_rpy"]
    obs, info = env.reset(seed=3)
    assert obs[0] == reference[0][0, 2]  # body height
    assert "x_position" in info and "y_position" in info  # still reported
    _, _, _, _, info = env.step(GAITS["walk"])
    assert info["x_position"] == pytest.approx(info["x_velocity"] * env.dt, abs=1e-12)
    env.close()


def test_normalized_joint_velocities_are_within_unit_range() -> None:
    # The servo's speed limit bounds the hip speeds (up to a small overshoot at contacts).
    env = C2QuadrupedEnv(normalize_joint_velocities=True)
    env.reset(seed=0)
    observations = [env.step(GAITS["walk"])[0] for _ in range(100)]
    velocities = np.array(observations)[:, JOINT_VEL]
    assert 0.9 < np.abs(velocities).max() < 1.1
    env.close()


def test_options_survive_pickle_and_pass_the_checker() -> None:
    env = C2QuadrupedEnv(
        exclude_current_positions_from_observation=True, normalize_joint_velocities=True
    )
    for clone in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        assert clone.observation_space.shape == (44,)
        assert clone.exclude_current_positions_from_observation
        assert clone.normalize_joint_velocities
        clone.close()
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity.*")  # unbounded physical obs
        check_env(env)
    env.close()


def test_cpg_state_observation(reference: tuple[np.ndarray, np.ndarray]) -> None:
    env = C2QuadrupedEnv(include_cpg_state_in_observation=True)
    structure = list(env.observation_structure)
    assert structure[-3:] == ["cpg_phase", "cpg_lock_error", "morph"]
    assert env.observation_space.shape == (58,)
    observations, rewards = _rollout(env)
    np.testing.assert_array_equal(rewards, reference[1])
    # The paper's numbers and the design are unchanged around the inserted CPG state.
    np.testing.assert_array_equal(observations[:, :40], reference[0][:, :40])
    np.testing.assert_array_equal(observations[:, -6:], reference[0][:, -6:])
    cos, sin, lock = observations[:, 40:44], observations[:, 44:48], observations[:, 48:52]
    np.testing.assert_allclose(cos**2 + sin**2, 1.0)
    np.testing.assert_allclose(lock.sum(axis=1), 0.0, atol=1e-9)
    np.testing.assert_allclose(cos[-1], np.cos(env.cpg.phase))
    # Locked to a held gait, the lock error is small; flipping an offset from +1 to -1 (the
    # same gait) starts a slip of one cycle, which shows up as a lock error near 2 pi * 3/4.
    env.reset(seed=0)
    for _ in range(50):
        obs, *_ = env.step(GAITS["trot"])
    assert np.abs(obs[48:52]).max() < 0.05
    flipped = GAITS["trot"].copy()
    flipped[1] = -1.0
    obs, *_ = env.step(flipped)
    assert obs[49] > 1.0
    env.close()
