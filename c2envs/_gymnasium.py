"""The one place where c2envs relies on Gymnasium internals that are not public API.

Checked against Gymnasium 1.4.0 (``pyproject.toml`` requires ``gymnasium>=1.0,<2``; the
private names below have been stable since 0.26). If Gymnasium renames them, only this module
changes, and ``tests/test_contract.py`` (pickling of every env) fails first.

``gymnasium.utils.EzPickle`` pickles an env as its constructor arguments, kept in the instance
attributes ``_ezpickle_args`` / ``_ezpickle_kwargs`` and in the state dict under the same
keys, and rebuilds the env from them. c2envs needs them to pickle an env for the design that
is set (a constructor argument, ``morph``) rather than the one it was built with.

The MuJoCo envs' private hooks and fields that c2envs uses are at the end of the module, each
with why; ``tests/test_mujoco_envs.py`` and ``tests/test_architecture.py`` fail first if they
change.
"""

from __future__ import annotations

from typing import Any, TypeVar

from gymnasium.utils import EzPickle

_ARGS = "_ezpickle_args"
_KWARGS = "_ezpickle_kwargs"


def ezpickle_args(env: EzPickle) -> tuple[tuple[Any, ...], dict[str, Any]]:
    """The positional and keyword constructor arguments ``EzPickle.__init__`` recorded."""
    return tuple(getattr(env, _ARGS)), dict(getattr(env, _KWARGS))


def ezpickle_state_args(state: Any) -> tuple[tuple[Any, ...], dict[str, Any]] | None:
    """The constructor arguments in an ``EzPickle`` pickle state, or ``None`` if it is not one."""
    if not isinstance(state, dict) or not isinstance(state.get(_KWARGS), dict):
        return None
    return tuple(state.get(_ARGS, ())), dict(state[_KWARGS])


def with_ezpickle_kwargs(state: dict[str, Any], **kwargs: Any) -> dict[str, Any]:
    """A copy of the pickle state ``state`` with constructor keyword arguments replaced."""
    return {**state, _KWARGS: {**state[_KWARGS], **kwargs}}


# ------------------------------------------------------------------ MuJoCo envs
# Gymnasium's MujocoEnv builds its model in the private ``_initialize_simulation`` (called by its
# ``__init__``) and asks ``_get_reset_info`` for the info of ``reset()``; its v5 robots build the
# observation in ``_get_obs`` (called by their ``step`` and ``reset_model``) and keep the
# healthy torso height range in ``_healthy_z_range`` (read by ``is_healthy``).

Env = TypeVar("Env", bound=type)


def mujoco_hooks(cls: Env) -> Env:
    """Class decorator: Gymnasium's private MuJoCo hooks call the class's methods of c2envs' names.

    =================================  ==================================================
    the class defines                  Gymnasium calls
    =================================  ==================================================
    ``_compile_model()``               ``_initialize_simulation()``: ``(MjModel, MjData)``
                                       in ``MujocoEnv.__init__``
    ``_reset_info()``                  ``_get_reset_info()``: the info dict of ``reset()``
    ``_extend_observation(obs)``       ``_get_obs()`` (the robot's ``step`` and
                                       ``reset_model``): the observation of the class's
                                       base, extended
    ``_whole_observation()``           ``_get_obs()``: the whole observation, built without
                                       the base's (a faster path of the same values)
    =================================  ==================================================

    The hooks are set on the class itself, so its bases and MRO stay as they are.
    """
    own = vars(cls)
    if "_compile_model" in own:

        def _initialize_simulation(self: Any) -> tuple[Any, Any]:
            return self._compile_model()

        cls._initialize_simulation = _initialize_simulation  # type: ignore[attr-defined]
    if "_reset_info" in own:

        def _get_reset_info(self: Any) -> dict[str, Any]:
            return self._reset_info()

        cls._get_reset_info = _get_reset_info  # type: ignore[attr-defined]
    if "_extend_observation" in own:

        def _get_obs(self: Any) -> Any:
            return self._extend_observation(super(cls, self)._get_obs())

        cls._get_obs = _get_obs  # type: ignore[attr-defined]
    if "_whole_observation" in own:

        def _get_obs(self: Any) -> Any:
            return self._whole_observation()

        cls._get_obs = _get_obs  # type: ignore[attr-defined]
    return cls


def v5_excludes_root_position(env: Any) -> bool:
    """Whether a v5 robot leaves its root's x (and y) position out of the observation
    (``exclude_current_positions_from_observation``, kept as
    ``_exclude_current_positions_from_observation``)."""
    return env._exclude_current_positions_from_observation


def v5_healthy_z_range(env: Any) -> tuple[float, float] | None:
    """The healthy torso height range a v5 robot checks (``_healthy_z_range``), None for a robot
    without one."""
    return getattr(env, "_healthy_z_range", None)


def set_v5_healthy_z_range(env: Any, value: tuple[float, float]) -> None:
    """Set the range that the v5 robot's ``is_healthy`` reads (see :func:`v5_healthy_z_range`)."""
    env._healthy_z_range = value
