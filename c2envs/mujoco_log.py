"""MuJoCo's warnings through Python's :mod:`logging`, not into ``MUJOCO_LOG.TXT``.

MuJoCo's default warning handler prints each warning (``Nan, Inf or huge value in QACC ...``,
the first of each kind per ``mjData``) and appends it to ``MUJOCO_LOG.TXT`` in the current
working directory: any folder a user runs an env in gains that file. MuJoCo reads no
environment variable for the path (its log configuration, ``mju_setLogConfig``, has no
Python binding); a user warning handler replaces the default one, print and file both.
So, at import, c2envs sets :func:`mujoco.set_mju_user_warning` to :func:`log_warning`, which
logs the message at ``WARNING`` level on the ``c2envs.mujoco`` logger (shown on stderr by
Python's last-resort handler when logging is not configured) -- unless a handler is set
already, which is left as it is. MuJoCo counts the warnings in ``mjData.warning`` whatever
the handler (the envs' ``info["physics_error"]`` reads them there).
"""

from __future__ import annotations

import logging

import mujoco

LOGGER = logging.getLogger("c2envs.mujoco")


def log_warning(message: str) -> None:
    """MuJoCo's warning handler of c2envs: ``message`` on the ``c2envs.mujoco`` logger."""
    LOGGER.warning("MuJoCo warning: %s", message)


def route_mujoco_warnings() -> bool:
    """Make :func:`log_warning` MuJoCo's warning handler unless one is set; whether it is."""
    current = mujoco.get_mju_user_warning()
    if current is None:
        mujoco.set_mju_user_warning(log_warning)
        return True
    return current is log_warning
