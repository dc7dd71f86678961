"""The rule every c2envs env applies after a step: is what it returns physically meaningful?

A step whose observation or reward is not finite, or larger in magnitude than
:data:`ABSURD`, has no meaning (a huge action makes a control cost of 1e60 while MuJoCo
clips the control itself, an unstable simulation diverges). Every env then ends the
episode as truncated, with the reason in ``info["physics_error"]``, the last valid
observation and a reward of 0, instead of handing the numbers to a learner.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

# MuJoCo's own bound for a sane state (mjMAXVAL: beyond it mj_checkPos/Vel/Acc warn and reset).
ABSURD = 1e10


def step_problem(obs: ArrayLike, reward: float) -> str | None:
    """What makes ``(obs, reward)`` meaningless, or ``None`` if they are fine."""
    values = np.asarray(obs, dtype=np.float64).ravel()
    # The hot path (every step): one dot product. It is at most ABSURD**2 whenever every value
    # is within +-ABSURD/sqrt(n), and it fails on NaN (every comparison does) and on inf; a
    # state it lets through is fine, and one it stops is looked at value by value below.
    if abs(reward) <= ABSURD and float(values @ values) <= ABSURD * ABSURD:
        return None
    reports = []
    if not np.isfinite(values).all():
        reports.append(
            f"non-finite observation at indices {np.flatnonzero(~np.isfinite(values)).tolist()}"
        )
    elif values.size and np.abs(values).max() > ABSURD:
        worst = int(np.abs(values).argmax())
        reports.append(f"observation[{worst}] = {values.flat[worst]:.3g} beyond +-{ABSURD:g}")
    if not math.isfinite(reward):
        reports.append(f"non-finite reward {reward}")
    elif abs(reward) > ABSURD:
        reports.append(f"reward {reward:.3g} beyond +-{ABSURD:g}")
    return ", ".join(reports) or None
