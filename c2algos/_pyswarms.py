"""pyswarms without its logging side effects (checked against pyswarms 1.3.0).

Every pyswarms ``Reporter`` (one is built when ``pyswarms.backend`` is imported, others by each
optimiser and its handlers) applies a logging config to the whole process: by default it
replaces the root logger's handlers with its own at level INFO, one of them a file
``report.log`` in the working directory. It reads the config from the YAML file that the
environment variable ``LOG_CFG`` names, where one is set; :func:`quiet` names a config that
changes nothing while pyswarms is imported and its optimisers are built, so a user's logging
stays as it was and no file appears. A ``LOG_CFG`` the user set is left to do what they chose.
:func:`warnings_only` keeps pyswarms' INFO lines quiet while an optimisation runs and puts its
logger's level back after.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator
from importlib import resources

_CONFIG = "pyswarms_logging.yaml"


@contextlib.contextmanager
def quiet() -> Iterator[None]:
    """Import pyswarms and build its optimisers inside this block."""
    if "LOG_CFG" in os.environ:  # the user's own config of pyswarms' logging
        yield
        return
    with resources.as_file(resources.files("c2algos") / _CONFIG) as path:
        os.environ["LOG_CFG"] = str(path)
        try:
            yield
        finally:
            del os.environ["LOG_CFG"]


@contextlib.contextmanager
def warnings_only() -> Iterator[None]:
    """pyswarms' logger at WARNING inside the block (also a decorator: ``@warnings_only()``),
    and at the level it had after: its INFO line per optimisation is not printed, and the
    process's logging is left as it was."""
    logger = logging.getLogger("pyswarms")
    previous = logger.level
    logger.setLevel(logging.WARNING)
    try:
        yield
    finally:
        logger.setLevel(previous)
