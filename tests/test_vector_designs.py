"""SB3's set_attr reaches the env through the factories of c2envs.design_env_fns."""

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
