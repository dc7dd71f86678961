"""A run directory's names, looked up in the registries: nothing a run directory names is imported.

``config.json`` names an env id and a method, and ``designs.jsonl`` a policy class. Gymnasium's
``make`` imports the module of a ``module:EnvId`` id, and a class named by a string is found
by importing its module, so a run directory from someone else could choose code to run. These
lookups accept only what is registered already: by ``c2envs``, ``c2algos``, an installed
entry point (``c2envs.envs``, ``c2algos.methods``) or a module the user names with
``c2 --import MODULE``.
"""

from __future__ import annotations

import sys

import gymnasium as gym

import c2envs  # noqa: F401  (the shipped env ids are registered ones)
from c2algos.codesign import MethodSpec, get_method

IMPORT_HINT = "c2 --import MODULE"


def check_env_id(env_id: str) -> None:
    """Raise ``ValueError`` unless ``env_id`` is a registered Gymnasium id, and, for Gymnasium's
    ``module:EnvId`` form, ``module`` is already imported (so ``gym.make`` imports nothing)."""
    module, _, name = env_id.rpartition(":")
    if module and module not in sys.modules:
        raise ValueError(
            f"env_id {env_id!r} names the module {module!r}, which is not imported; a run "
            f"directory imports nothing: pass `c2 --import {module}` if you trust that module"
        )
    if name not in gym.registry:
        raise ValueError(
            f"env_id {env_id!r} is not a registered env id (a plug-in env: {IMPORT_HINT})"
        )


def registered_method(name: str) -> MethodSpec:
    """The registered method ``name``; ``ValueError`` naming the registered ones otherwise."""
    try:
        return get_method(name)
    except ValueError as err:
        raise ValueError(f"{err} (a plug-in method: {IMPORT_HINT})") from None
