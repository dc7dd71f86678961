"""Plug-ins: the envs and methods of installed packages (entry points) and of ``--import``
modules. Shared by the ``c2`` command and the child processes a sweep starts."""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from importlib import metadata

PLUGIN_GROUPS = ("c2envs.envs", "c2algos.methods")


def load_plugins(modules: Sequence[str] = ()) -> None:
    """Import the ``c2envs.envs`` / ``c2algos.methods`` entry points of installed packages
    and ``modules`` (``--import``): importing registers their envs and methods; an entry point
    that names a callable is called."""
    import importlib

    if modules and os.getcwd() not in sys.path and "" not in sys.path:
        sys.path.insert(0, os.getcwd())  # as ``python -m`` does: modules of the current folder
    for module in modules:
        try:
            importlib.import_module(module)
        except ImportError as err:
            raise ValueError(f"--import {module}: {err}") from None
    for group in PLUGIN_GROUPS:
        for entry in metadata.entry_points(group=group):
            loaded = entry.load()
            if callable(loaded):
                loaded()
