"""Bring your own robot: a design space stated as data turned into a co-design env.

``make_morph_env(base, spec, **kwargs)`` builds an env that follows the whole c2envs
contract (``morph_space``, ``morph_names``, ``default_morph``, ``morph``,
``reset(options={"morph": ...})``, the design at the end of the observation,
``observation_structure``, ``export_design``, ``ValueError`` for bad designs,
``info["physics_error"]``, a tracking camera for ``rgb_array``) from

* a Gymnasium MuJoCo env class (``HopperEnv``, ``ReacherEnv``, any ``MujocoEnv`` subclass
  whose ``_get_obs()`` returns the observation): its dynamics, reward, termination and
  arguments, with the design parameters of ``spec``; ``observation_structure`` is the
  class's own (v5 locomotion envs) or, for a class that states none, one part
  ``"observation"`` before ``"morph"``; or
* the path of an MJCF file: the robot in :class:`~c2envs.mjcf_env.MJCFEnv`'s
  forward-locomotion task.

``register_morph_env(env_id, base, spec, ...)`` registers such an env with Gymnasium, so
that ``gymnasium.make(env_id)`` and the co-design loop (``c2 run --env env_id``) use it.
The spec is a :class:`~c2envs.morph_spec.MorphSpec`, a dict or a TOML file path or string
(see :mod:`c2envs.morph_spec` for its keys).
"""

from __future__ import annotations

import functools
import os
from collections.abc import Mapping
from typing import Any

from gymnasium.envs.mujoco import MujocoEnv
from gymnasium.envs.registration import WrapperSpec, register

from c2envs.mjcf_env import MJCFEnv
from c2envs.morph_spec import MorphSpec, load_morph_spec
from c2envs.mujoco_base import MujocoMorphologyMixin, morph_env_class

# Outermost in gymnasium.make: exposes the design and refuses a bad reset(options={"morph":
# ...}) before TimeLimit restarts its step count (see c2envs.morphology.MorphWrapper).
DESIGN_WRAPPERS = (WrapperSpec("MorphWrapper", "c2envs.morphology:MorphWrapper", {}),)

SpecLike = MorphSpec | Mapping[str, Any] | str | os.PathLike[str]
BaseLike = type[MujocoEnv] | str | os.PathLike[str]


def make_morph_env(base: BaseLike, spec: SpecLike, **kwargs: Any) -> MujocoMorphologyMixin:
    """An env with the design space ``spec`` on ``base`` (not wrapped: no time limit).

    Args:
        base: a Gymnasium MuJoCo env class (e.g. ``gymnasium.envs.mujoco.hopper_v5.HopperEnv``,
            any ``MujocoEnv`` subclass with ``_get_obs``) or the path of an MJCF file (its robot runs in :class:`~c2envs.mjcf_env.MJCFEnv`).
        spec: the design space: a :class:`~c2envs.morph_spec.MorphSpec`, a dict or a TOML
            file path or string.
        **kwargs: constructor arguments: ``morph``, ``clip_morph``, ``mass_model`` and those
            of ``base`` (for an MJCF path, of :class:`~c2envs.mjcf_env.MJCFEnv`).

    Raises:
        ValueError: a bad spec entry (named in the message), a bad design or argument.
        TypeError: ``base`` is a class the contract cannot be built on.
    """
    morph_spec = load_morph_spec(spec)
    if isinstance(base, type):
        _check_base(base)
        return morph_env_class(base, morph_spec)(**kwargs)
    return morph_env_class(MJCFEnv, morph_spec)(xml_file=_mjcf_path(base), **kwargs)


def register_morph_env(
    env_id: str,
    base: BaseLike,
    spec: SpecLike,
    *,
    max_episode_steps: int | None = 1000,
    **kwargs: Any,
) -> None:
    """Register ``make_morph_env(base, spec, **kwargs)`` with Gymnasium as ``env_id``.

    Args:
        env_id: the Gymnasium id, e.g. ``"MyRobot-v0"``.
        base, spec: as :func:`make_morph_env` (the spec's form is checked now, its names
            against the model when an env is made).
        max_episode_steps: the ``TimeLimit`` of ``gymnasium.make`` (``None``: none).
        **kwargs: default constructor arguments (``gymnasium.make`` arguments override them).

    Raises:
        ValueError: a bad spec entry (named in the message).
        TypeError: ``base`` is a class the contract cannot be built on (see
            :func:`make_morph_env`), refused here rather than at ``gymnasium.make``.
    """
    morph_spec = load_morph_spec(spec)
    if isinstance(base, type):
        _check_base(base)
    else:
        base = _mjcf_path(base)  # the file, wherever gymnasium.make is called from later
    register(
        id=env_id,
        entry_point=functools.partial(make_morph_env, base, morph_spec),
        max_episode_steps=max_episode_steps,
        additional_wrappers=DESIGN_WRAPPERS,
        kwargs=kwargs,
    )


def _check_base(base: type) -> None:
    """Refuse a class the design contract cannot be built on, in one line."""
    # The design is appended to what _get_obs returns (MujocoMorphologyMixin._extend_observation).
    if not issubclass(base, MujocoEnv) or not callable(getattr(base, "_get_obs", None)):
        raise TypeError(
            "base must be an MJCF path or a gymnasium MujocoEnv subclass with a _get_obs() "
            f"that returns the observation (every Gymnasium v5 MuJoCo env qualifies), not {base}"
        )


def _mjcf_path(path: str | os.PathLike[str]) -> str:
    path = os.path.abspath(os.fspath(path))
    if not os.path.isfile(path):
        raise FileNotFoundError(f"MJCF file {path} does not exist")
    return path
