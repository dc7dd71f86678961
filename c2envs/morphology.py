"""The design-space contract shared by every c2envs environment.

A *design* (morphology) is a vector of scale factors relative to the stock robot. Every
environment exposes, on ``env.unwrapped``:

==================  ==========================================================
``morph_names``     tuple of parameter names, in vector order
``morph_space``     ``gymnasium.spaces.Box`` of allowed designs
``default_morph``   the stock robot (all ones)
``morph``           the current design (a copy); assigning to it validates and
                    rebuilds the robot, which takes effect at the next reset
``set_morph(m)``    same as assigning ``morph``
==================  ==========================================================

A design is given as an array-like of length ``len(morph_names)`` or as a dict
``{name: value}`` whose missing names keep their current value. Invalid designs raise
``ValueError`` naming the parameter, its value and the allowed range, and leave the env
untouched. With ``clip_morph=True`` out-of-range (but finite) values are clipped instead.

Concrete envs call :meth:`MorphologyMixin._init_morphology` in their constructor, implement
:meth:`MorphologyMixin._apply_morph` (rebuild the simulation for ``self._morph``) and call
:meth:`MorphologyMixin._morph_from_reset_options` at the top of ``reset``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

MorphLike = Sequence[float] | np.ndarray | Mapping[str, float]

MORPH_LOW = 0.5
MORPH_HIGH = 1.5


class MorphologyMixin:
    """Validation, storage and reset-time handling of a scale-factor design vector."""

    morph_names: tuple[str, ...]
    morph_space: spaces.Box
    default_morph: np.ndarray
    clip_morph: bool
    _morph: np.ndarray

    def _init_morphology(
        self,
        names: Sequence[str],
        morph: MorphLike | None = None,
        *,
        low: float = MORPH_LOW,
        high: float = MORPH_HIGH,
        clip_morph: bool = False,
    ) -> None:
        """Set up the design space; ``morph`` (default: all ones) is validated here."""
        self.morph_names = tuple(names)
        n = len(self.morph_names)
        self.morph_space = spaces.Box(
            low=np.full(n, low, dtype=np.float64),
            high=np.full(n, high, dtype=np.float64),
            dtype=np.float64,
        )
        self.default_morph = np.ones(n, dtype=np.float64)
        self.clip_morph = bool(clip_morph)
        self._morph = self.default_morph.copy()
        if morph is not None:
            self._morph = self.validate_morph(morph)

    # ------------------------------------------------------------------ public API
    @property
    def morph(self) -> np.ndarray:
        """The current design (a copy)."""
        return self._morph.copy()

    @morph.setter
    def morph(self, value: MorphLike) -> None:
        self.set_morph(value)

    def set_morph(self, value: MorphLike) -> None:
        """Validate ``value`` and rebuild the robot; the new body is used from the next reset."""
        new = self.validate_morph(value)
        if not np.array_equal(new, self._morph):
            old = self._morph
            self._morph = new
            try:
                self._apply_morph()
            except Exception:
                self._morph = old
                self._apply_morph()
                raise

    def morph_dict(self, morph: np.ndarray | None = None) -> dict[str, float]:
        """The design as ``{name: value}`` (the current one by default)."""
        vec = self._morph if morph is None else np.asarray(morph)
        return {name: float(v) for name, v in zip(self.morph_names, vec, strict=True)}

    def validate_morph(self, value: MorphLike) -> np.ndarray:
        """Return ``value`` as a float64 design vector, or raise ``ValueError``."""
        low, high = self.morph_space.low, self.morph_space.high
        if isinstance(value, Mapping):
            unknown = [k for k in value if k not in self.morph_names]
            if unknown:
                raise ValueError(
                    f"unknown morphology parameter(s) {unknown}; "
                    f"allowed names are {list(self.morph_names)}"
                )
            vec = self._morph.copy()
            for i, name in enumerate(self.morph_names):
                if name in value:
                    vec[i] = self._as_float(name, value[name])
        else:
            arr = np.asarray(value, dtype=object).reshape(-1)
            if arr.shape[0] != len(self.morph_names):
                raise ValueError(
                    f"morph has length {arr.shape[0]}, expected {len(self.morph_names)} "
                    f"values for {list(self.morph_names)}"
                )
            vec = np.array(
                [self._as_float(n, v) for n, v in zip(self.morph_names, arr, strict=True)],
                dtype=np.float64,
            )
        for i, name in enumerate(self.morph_names):
            if not np.isfinite(vec[i]):
                raise ValueError(
                    f"morphology parameter {name!r} = {vec[i]} is not finite; "
                    f"allowed range is [{low[i]}, {high[i]}]"
                )
            if vec[i] < low[i] or vec[i] > high[i]:
                if self.clip_morph:
                    vec[i] = np.clip(vec[i], low[i], high[i])
                else:
                    raise ValueError(
                        f"morphology parameter {name!r} = {vec[i]} is outside the allowed "
                        f"range [{low[i]}, {high[i]}]"
                    )
        return vec

    # ------------------------------------------------------------------ for subclasses
    def _apply_morph(self) -> None:
        """Rebuild the simulated robot for ``self._morph``."""
        raise NotImplementedError

    def _morph_from_reset_options(self, options: dict[str, Any] | None) -> None:
        """Apply ``options["morph"]`` if present (validated before anything changes)."""
        if options and options.get("morph") is not None:
            self.set_morph(options["morph"])

    @staticmethod
    def _as_float(name: str, value: Any) -> float:
        try:
            return float(value)
        except (TypeError, ValueError):
            raise ValueError(f"morphology parameter {name!r} = {value!r} is not a number") from None
