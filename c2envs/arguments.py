"""Checks of the env constructors' numeric arguments, run before any simulation is built.

Gymnasium's MuJoCo envs and PyBullet take these arguments as they come: ``frame_skip=0``
ends in a ``ZeroDivisionError`` (``dt`` is 0), ``frame_skip=-1`` gives a simulator that never
advances (and a negative ``dt``) while the episode runs on, and ``reset_noise_scale=nan``
passes construction and fails at the first reset with NumPy's ``OverflowError``. Each env
refuses them at construction instead, with a ``ValueError`` that names the argument, the
value and the allowed range:

=====================  =========================================================
``frame_skip``         an integer in ``[1, inf)`` (physics steps per env step)
``reset_noise_scale``  a finite number in ``[0, inf)``
``physics_dt``         a finite number in ``(0, inf)`` (the PyBullet quadruped)
any other number       not NaN (MuJoCo envs: finite)
=====================  =========================================================
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from typing import Any

__all__ = [
    "check_frame_skip",
    "check_numbers",
    "check_positive_finite",
    "check_scale",
    "check_v5_arguments",
]


def _is_real(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _shown(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else f"{text[: limit - 3]}..."


def _finite(value: Any) -> bool:
    try:
        return math.isfinite(value)
    except OverflowError:  # an int too large for a float
        return False


def check_frame_skip(value: Any, name: str = "frame_skip") -> int:
    """``value`` as an ``int`` if it is an integer >= 1, else ``ValueError``."""
    if not isinstance(value, numbers.Integral) or isinstance(value, bool):
        raise ValueError(
            f"{name} = {_shown(value)} must be an integer in [1, inf): physics steps per env step"
        )
    if value < 1:
        raise ValueError(
            f"{name} = {value} is outside the allowed range [1, inf): physics steps per env step"
        )
    return int(value)


def check_scale(value: Any, name: str = "reset_noise_scale") -> float:
    """``value`` as a ``float`` if it is a finite number >= 0, else ``ValueError``."""
    if not _is_real(value) or not _finite(value) or value < 0:
        raise ValueError(f"{name} = {_shown(value)} must be a finite number in [0, inf)")
    return float(value)


def check_positive_finite(value: Any, name: str) -> float:
    """``value`` as a ``float`` if it is a finite number > 0, else ``ValueError``."""
    if not _is_real(value) or not _finite(value) or value <= 0:
        raise ValueError(f"{name} = {_shown(value)} must be a finite number in (0, inf)")
    return float(value)


def check_numbers(arguments: Mapping[str, Any], *, finite: bool) -> None:
    """Refuse a NaN (``finite``: or an infinity) among the scalar numbers of ``arguments``;
    anything else (bools, strings, tuples, arrays) is left to the constructor."""
    for name, value in arguments.items():
        if not _is_real(value):
            continue
        bad = not _finite(value) if finite else value != value  # NaN is not equal to itself
        if bad:
            kind = "a finite number" if finite else "a number (not NaN)"
            raise ValueError(f"{name} = {_shown(value)} must be {kind}")


def check_v5_arguments(kwargs: Mapping[str, Any]) -> None:
    """The checks of a Gymnasium v5 MuJoCo env's (or :class:`~c2envs.mjcf_env.MJCFEnv`'s)
    keyword arguments: ``frame_skip``, ``reset_noise_scale`` and every other scalar finite
    (no v5 scalar argument means anything when infinite: its reward weights would make every
    reward infinite)."""
    if "frame_skip" in kwargs:
        check_frame_skip(kwargs["frame_skip"])
    if "reset_noise_scale" in kwargs:
        check_scale(kwargs["reset_noise_scale"])
    check_numbers(kwargs, finite=True)
