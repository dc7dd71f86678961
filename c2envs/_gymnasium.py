"""The one place where c2envs relies on Gymnasium internals that are not public API.

Checked against Gymnasium 1.4.0 (``pyproject.toml`` requires ``gymnasium>=1.0,<2``; the
private names below have been stable since 0.26). If Gymnasium renames them, only this module
changes, and ``tests/test_contract.py`` (pickling of every env) fails first.

``gymnasium.utils.EzPickle`` pickles an env as its constructor arguments, kept in the instance
attributes ``_ezpickle_args`` / ``_ezpickle_kwargs`` and in the state dict under the same
keys, and rebuilds the env from them. c2envs needs them to pickle an env for the design that
is set (a constructor argument, ``morph``) rather than the one it was built with.
"""

from __future__ import annotations

from typing import Any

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
