"""SB3's set_attr reaches the env through the factories of c2envs.design_env_fns."""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from c2envs import MorphWrapper, design_env_fns

pytestmark = pytest.mark.usefixtures("in_tmp_dir")  # MuJoCo writes MUJOCO_LOG.TXT


def test_set_attr_reaches_the_env_through_the_wrappers_of_design_env_fns():
    designs = np.array([[0.8] * 6, [1.2] * 6])
    fns = design_env_fns("C2HalfCheetah-v0", designs, wrappers=[Monitor], max_episode_steps=5)
    v = DummyVecEnv(fns)
    assert v.env_is_wrapped(Monitor) == [True, True]
    assert all(isinstance(env, MorphWrapper) for env in v.envs)  # outermost, outside Monitor
    v.set_attr("morph", [1.3] * 6, indices=[0])
    assert np.array_equal(v.get_attr("pending_morph", indices=[0])[0], np.full(6, 1.3))
    assert np.array_equal(v.reset()[:, -6:], np.array([[1.3] * 6, [1.2] * 6]))
    for _ in range(6):  # through an autoreset: the designs persist
        obs, *_ = v.step(np.zeros((2, 6), dtype=np.float32))
    assert np.array_equal(obs[:, -6:], np.array([[1.3] * 6, [1.2] * 6]))
    v.close()


def test_design_env_fns_without_wrappers_add_none():
    (fn,) = design_env_fns("C2HalfCheetah-v0", [[1.1] * 6])
    env = fn()
    assert isinstance(env, MorphWrapper) and not isinstance(env.env, MorphWrapper)
    env.close()


class ResetThroughSuper(MorphWrapper):
    """A MorphWrapper of one's own, whose reset runs through ``super().reset``."""

    def reset(self, **kwargs):
        return super().reset(**kwargs)


@pytest.mark.parametrize("inner", [None, ResetThroughSuper])
def test_set_attr_on_a_monitor_outside_the_morph_wrapper_is_refused_not_ignored(inner):
    # SB3's set_attr assigns with setattr on the outermost wrapper, here the Monitor: the design
    # must not be silently ignored (SB3's get_attr would even report it).
    def make():
        env = gym.make("C2HalfCheetah-v0", max_episode_steps=5)
        return Monitor(env if inner is None else inner(env))

    v = DummyVecEnv([make, make])
    v.set_attr("morph", [1.3] * 6, indices=[0])
    assert np.array_equal(v.get_attr("morph", indices=[0])[0], [1.3] * 6)  # on the Monitor
    with pytest.raises(ValueError, match=r"morph was assigned on the wrapper Monitor.*unchanged"):
        v.reset()
    assert "morph" not in vars(v.envs[0])  # removed: the env goes on, on its own design
    assert np.array_equal(v.reset()[:, -6:], np.ones((2, 6)))
    v.env_method("set_morph", [1.3] * 6, indices=[0])
    assert np.array_equal(v.reset()[:, -6:], np.array([[1.3] * 6, [1.0] * 6]))
    v.close()


def test_a_design_on_any_wrapper_between_the_morph_wrapper_and_the_caller_is_refused():
    env = gym.wrappers.RecordEpisodeStatistics(Monitor(gym.make("C2HalfCheetah-v0")))
    env.reset(seed=0)
    env.env.pending_morph = [1.2] * 6  # the Monitor, inside RecordEpisodeStatistics
    with pytest.raises(ValueError, match="pending_morph was assigned on the wrapper Monitor"):
        env.reset(seed=0)
    assert np.array_equal(env.reset(seed=0)[0][-6:], np.ones(6))
    # A wrapper beneath the MorphWrapper is not one SB3's set_attr assigns on: never refused.
    inner = gym.make("C2HalfCheetah-v0")
    inner.env.morph = [1.2] * 6  # on TimeLimit, beneath the registered id's MorphWrapper
    assert np.array_equal(inner.reset(seed=0)[0][-6:], np.ones(6))
