"""Morphology-conditioned Gymnasium environments for robot co-design.

Importing the package registers ``C2HalfCheetah-v0``, ``C2Ant-v0`` (MuJoCo) and
``C2Quadruped-v0`` (PyBullet). ``gymnasium.make("c2envs:C2Ant-v0")`` imports it by itself.
"""

from gymnasium.envs.registration import register, registry

from c2envs.morphology import MorphologyMixin

__all__ = ["MorphologyMixin", "ENV_IDS"]

ENV_IDS = ("C2HalfCheetah-v0", "C2Ant-v0", "C2Quadruped-v0")

_ENTRY_POINTS = {
    "C2HalfCheetah-v0": "c2envs.half_cheetah:C2HalfCheetahEnv",
    "C2Ant-v0": "c2envs.ant:C2AntEnv",
    "C2Quadruped-v0": "c2envs.quadruped:C2QuadrupedEnv",
}

for _env_id, _entry_point in _ENTRY_POINTS.items():
    if _env_id not in registry:
        register(id=_env_id, entry_point=_entry_point, max_episode_steps=1000)
