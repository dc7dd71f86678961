"""Morphology-conditioned Gymnasium environments for robot co-design.

Importing the package registers the MuJoCo envs ``C2HalfCheetah-v0``, ``C2Ant-v0``,
``C2Hopper-v0``, ``C2Walker2d-v0``, ``C2Swimmer-v0``, ``C2Humanoid-v0`` and the PyBullet
``C2Quadruped-v0``, and (``MIXED_ENV_IDS``) their mixed-space variants
``C2HalfCheetahMixed-v0``, ``C2AntMixed-v0`` and ``C2QuadrupedMixed-v0`` (stepped limbs,
catalogue motors: see :mod:`c2envs.mixed`). ``gymnasium.make("c2envs:C2Ant-v0")`` imports it by itself. Without a
display and without ``MUJOCO_GL``, importing it sets ``MUJOCO_GL`` to ``egl`` (or ``osmesa``)
so that ``render_mode="rgb_array"`` works headless (see :mod:`c2envs.rendering`), and, unless
a warning handler is set, routes MuJoCo's warnings to the ``c2envs.mujoco`` logger instead of
``MUJOCO_LOG.TXT`` in the working folder (see :mod:`c2envs.mujoco_log`).

A robot of your own: state its design space as a spec (a dict or TOML, see
:mod:`c2envs.morph_spec`) and call :func:`make_morph_env` or :func:`register_morph_env`.
"""

from gymnasium.envs.registration import register, registry

from c2envs.morph_env import DESIGN_WRAPPERS, make_morph_env, register_morph_env
from c2envs.morph_spec import MorphSpec, MorphSpecError, load_morph_spec
from c2envs.morphology import DesignVariable, MixedBox, MorphologyMixin, MorphWrapper
from c2envs.mujoco_log import route_mujoco_warnings
from c2envs.rendering import set_default_gl_backend
from c2envs.vector import design_env_fns, set_morphs

# Gymnasium reads MUJOCO_GL when an env first renders: EGL or OSMesa when it is unset and
# there is no display.
set_default_gl_backend()
# MuJoCo's warnings to the c2envs.mujoco logger, not to MUJOCO_LOG.TXT in the working folder.
route_mujoco_warnings()

__all__ = [
    "ENV_IDS",
    "MIXED_ENV_IDS",
    "DesignVariable",
    "MixedBox",
    "MorphSpec",
    "MorphSpecError",
    "MorphWrapper",
    "MorphologyMixin",
    "design_env_fns",
    "load_morph_spec",
    "make_morph_env",
    "register_morph_env",
    "set_morphs",
]

_ENTRY_POINTS = {
    "C2HalfCheetah-v0": "c2envs.half_cheetah:C2HalfCheetahEnv",
    "C2Ant-v0": "c2envs.ant:C2AntEnv",
    "C2Hopper-v0": "c2envs.hopper:C2HopperEnv",
    "C2Walker2d-v0": "c2envs.walker2d:C2Walker2dEnv",
    "C2Swimmer-v0": "c2envs.swimmer:C2SwimmerEnv",
    "C2Humanoid-v0": "c2envs.humanoid:C2HumanoidEnv",
    "C2Quadruped-v0": "c2envs.quadruped:C2QuadrupedEnv",
}
ENV_IDS = tuple(_ENTRY_POINTS)
# Mixed design spaces: stepped limbs and catalogue motors (c2envs.mixed). Apart from ENV_IDS,
# whose envs take any design in their box (the contract tests and env pages iterate them).
_MIXED_ENTRY_POINTS = {
    "C2HalfCheetahMixed-v0": "c2envs.mixed:C2HalfCheetahMixedEnv",
    "C2AntMixed-v0": "c2envs.mixed:C2AntMixedEnv",
    "C2QuadrupedMixed-v0": "c2envs.mixed:C2QuadrupedMixedEnv",
}
MIXED_ENV_IDS = tuple(_MIXED_ENTRY_POINTS)

for _env_id, _entry_point in {**_ENTRY_POINTS, **_MIXED_ENTRY_POINTS}.items():
    if _env_id not in registry:
        register(
            id=_env_id,
            entry_point=_entry_point,
            max_episode_steps=1000,
            additional_wrappers=DESIGN_WRAPPERS,
        )
