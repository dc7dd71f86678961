"""The design-space contract shared by every c2envs environment.

A *design* (morphology) is a vector of scale factors relative to the stock robot. Every
environment exposes, on ``env.unwrapped``:

===================  ==========================================================
``morph_names``      tuple of parameter names, in vector order
``morph_space``      ``gymnasium.spaces.Box`` of allowed designs
``default_morph``    the stock robot (all ones)
``morph``            the active design (a copy): the body being simulated
``pending_morph``    the design set but not built yet (a copy), or ``None``
``set_morph(m)``     validate ``m``; it becomes active at the next reset
``validate_morph``   ``m`` as a float64 design vector, or ``ValueError``
``morph_problem``    the ``ValueError`` message for ``m``, or ``None`` if it is valid
===================  ==========================================================

**What a design may be.** An array-like of exactly ``len(morph_names)`` real numbers (a list,
tuple, 1-D NumPy array or 1-D tensor: a ``torch`` tensor is detached first, so one that
requires grad is fine; c2envs itself does not import torch), or a dict ``{name: value}``
whose missing names keep their current value. Refused with a ``ValueError`` that names the
parameter, the value and the allowed range: any other shape (a 2-D design such as
``[[1.0] * 6]`` is not flattened), bools, strings and bytes (as elements or dict values),
NaN, infinities, unknown names, and values outside ``morph_space`` (unless
``clip_morph=True``, which clips finite values instead). A refused design changes nothing.

**Mixed design spaces.** A design variable is *continuous* (any value in its range, the
default), *stepped* (``low, low + step, ..., high``: lengths from a catalogue of parts) or
*categorical* (a catalogue of choices, such as motors; its value is the index ``0 .. K-1`` of
the choice, so the design stays a flat float vector and the observation carries that index,
see :class:`DesignVariable`). An env with a stepped or categorical variable has a
:class:`MixedBox` as ``morph_space``: still a ``Box`` (the continuous relaxation, which SB3,
the observation bounds and the searches use), whose ``sample()`` draws only valid designs,
whose ``contains()`` checks the grid and whose ``round(m)`` gives the nearest valid design.
A value off the grid or not in the catalogue is refused with a ``ValueError`` naming the
variable and its allowed values (``clip_morph=True`` clips and rounds it instead). Envs whose
variables are all continuous keep a plain ``Box``.

**When a design takes effect.** ``set_morph`` (and assigning ``morph``, which calls it)
stores the design as ``pending_morph``; the robot is rebuilt for it at the next
``reset()``, where it becomes ``morph``. Until then ``morph``, ``morph_dict()`` and the
observations describe the active body (an episode in progress runs to its end on it), while
pickling and ``deepcopy`` keep the pending design (the copy builds it at its first reset).
``reset(options={"morph": m})`` sets ``m`` and builds it in that reset. ``export_design()``
builds a pending design first, as a reset would (the body is back in its rest pose, so reset
before stepping on). The design persists across later resets without options, so
autoreset and vector envs keep it.

**Through wrappers.** Read the design with ``env.unwrapped.morph`` or
``env.get_wrapper_attr("morph")``, set it with ``env.unwrapped.set_morph(m)``. Gymnasium's
``set_wrapper_attr("morph", m)`` and its vector envs' ``set_attr("morph", ...)`` reach the
env. SB3's ``VecEnv.set_attr`` assigns on the outermost wrapper: it reaches the env when that
wrapper is a :class:`MorphWrapper` (``make_vec_env(..., wrapper_class=MorphWrapper)``); on
SB3's own ``Monitor`` it creates an attribute that nothing reads, which the next ``reset()``
refuses with a ``ValueError`` (and removes). :func:`c2envs.vector.set_morphs` (any vector env,
all or nothing) and ``env_method("set_morph", m)`` work through any wrapper. c2envs patches no
Gymnasium or SB3 class.

**Reset options and TimeLimit.** ``gymnasium.make`` puts ``TimeLimit`` around the env, and
``TimeLimit.reset`` zeroes its step counter before it calls the env. The registered ids add
:class:`MorphOptionsChecker` outermost, which refuses a bad ``options["morph"]`` (and
``options`` that are not a dict, with a ``TypeError``) before any wrapper beneath it resets, so
the episode in progress continues with its step count.

Concrete envs call :meth:`MorphologyMixin._init_morphology` in their constructor, implement
:meth:`MorphologyMixin._apply_morph` (rebuild the simulation for ``self._morph``, the design
being built) and call :meth:`MorphologyMixin._morph_from_reset_options` at the top of
``reset``. ``self._morph`` is always the design the simulation was built for (``morph``);
:meth:`MorphologyMixin._latest_morph` is the design last set, built or not, which a custom
``__reduce__`` must keep.
"""

from __future__ import annotations

import functools
import inspect
import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import RecordConstructorArgs

from c2envs._gymnasium import ezpickle_state_args, with_ezpickle_kwargs

# Also accepted: tensors (anything with ``detach()`` and ``tolist()``) and NumPy-like arrays.
MorphLike = Sequence[float] | np.ndarray | Mapping[str, float]

MORPH_LOW = 0.5
MORPH_HIGH = 1.5

#: The kinds of design variable (see :class:`DesignVariable`).
VARIABLE_KINDS = ("continuous", "stepped", "categorical")
# A stepped value this close to a grid point is on it (0.1 * 3 is not 0.3 in binary).
_GRID_TOLERANCE = 1e-9


@dataclass(frozen=True)
class DesignVariable:
    """One design variable: its name, kind, range and, for the discrete kinds, its values.

    ==============  ================================================================
    kind            allowed values
    ==============  ================================================================
    ``continuous``  any real number in ``[low, high]``
    ``stepped``     ``low, low + step, ..., high`` (``(high - low) / step`` an integer)
    ``categorical`` the choice indices ``0, 1, ..., len(choices) - 1``; ``choices``
                    names them (the catalogue's entries, in order)
    ==============  ================================================================

    A categorical's value in the design vector (and in the observation) is the index of its
    choice: an ordinal code. The Q-surrogate scores a design by writing it into the
    observation's last entries, so the observation must carry the design vector itself; a
    one-hot or the choice's attributes would make it longer than the design. Catalogues list
    their choices in order of strength (gear and mass grow together), so the index is
    monotone in each attribute and the continuous relaxation that GP-UCB and PSO search is
    meaningful.
    """

    name: str
    kind: str = "continuous"
    low: float = MORPH_LOW
    high: float = MORPH_HIGH
    step: float | None = None
    choices: tuple[str, ...] = ()
    default: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in VARIABLE_KINDS:
            raise ValueError(
                f"design variable {self.name!r}: kind={self.kind!r}; allowed kinds are "
                f"{list(VARIABLE_KINDS)}"
            )
        if self.kind == "categorical":
            if not self.choices:
                raise ValueError(f"design variable {self.name!r}: a categorical needs choices")
            object.__setattr__(self, "low", 0.0)
            object.__setattr__(self, "high", float(len(self.choices) - 1))
        if self.kind == "stepped":
            step = self.step
            if step is None or not (0.0 < step < math.inf):
                raise ValueError(
                    f"design variable {self.name!r}: step = {step} must be in (0, inf)"
                )
            n = (self.high - self.low) / step
            if abs(n - round(n)) > 1e-6:
                raise ValueError(
                    f"design variable {self.name!r}: the range [{self.low}, {self.high}] is not "
                    f"a whole number of steps of {step}"
                )
        values = self.values
        if values is not None and not np.any(np.abs(values - self.default) <= _GRID_TOLERANCE):
            raise ValueError(
                f"design variable {self.name!r}: the default {self.default} is not one of its "
                f"allowed values {self.allowed_text()}"
            )

    @property
    def values(self) -> np.ndarray | None:
        """The allowed values of a stepped or categorical variable (``None``: continuous)."""
        if self.kind == "categorical":
            return np.arange(len(self.choices), dtype=np.float64)
        if self.kind == "stepped":
            n = int(round((self.high - self.low) / self.step))
            return np.round(self.low + self.step * np.arange(n + 1), 12)
        return None

    def nearest(self, value: float) -> float:
        """The allowed value nearest to ``value`` (clipped to the range first)."""
        value = float(np.clip(value, self.low, self.high))
        values = self.values
        if values is None:
            return value
        return float(values[int(np.argmin(np.abs(values - value)))])

    def allows(self, value: float) -> bool:
        """Whether ``value`` is one of the allowed values."""
        if not self.low <= value <= self.high:
            return False
        values = self.values
        return values is None or bool(np.any(np.abs(values - value) <= _GRID_TOLERANCE))

    def allowed_text(self) -> str:
        """The allowed values in words, for error messages."""
        if self.kind == "categorical":
            return ", ".join(f"{i} ({name})" for i, name in enumerate(self.choices))
        if self.kind == "stepped":
            return f"{self.low} to {self.high} in steps of {self.step}"
        return f"[{self.low}, {self.high}]"


class MixedBox(spaces.Box):
    """A design space with stepped or categorical variables, as a ``Box`` with rounding.

    It is the ``Box`` of the continuous relaxation (``low``, ``high``: a categorical spans
    ``[0, K - 1]``), so everything that reads a ``Box`` keeps working, with:

    * ``sample()``: a valid design (uniform over each variable's allowed values);
    * ``contains(m)``: inside the box *and* on every variable's grid;
    * ``round(m)``: the nearest valid design (clipped, then each variable rounded to its
      nearest allowed value or catalogue index);
    * ``variables``: the :class:`DesignVariable` of each dimension.
    """

    def __init__(self, variables: Sequence[DesignVariable], seed: Any = None) -> None:
        self.variables = tuple(variables)
        super().__init__(
            low=np.array([v.low for v in self.variables], dtype=np.float64),
            high=np.array([v.high for v in self.variables], dtype=np.float64),
            dtype=np.float64,
            seed=seed,
        )

    def sample(self, mask: Any = None, probability: Any = None) -> np.ndarray:
        out = np.empty(len(self.variables), dtype=np.float64)
        for i, v in enumerate(self.variables):
            values = v.values
            if values is None:
                out[i] = self.np_random.uniform(v.low, v.high)
            else:
                out[i] = values[self.np_random.integers(len(values))]
        return out

    def contains(self, x: Any) -> bool:
        if not super().contains(x):
            return False
        vec = np.asarray(x, dtype=np.float64)
        return all(v.allows(float(vec[i])) for i, v in enumerate(self.variables))

    def round(self, x: Any) -> np.ndarray:
        """The nearest valid design to ``x`` (a ``[d]`` or ``[K, d]`` array)."""
        arr = np.array(x, dtype=np.float64)
        flat = arr.reshape(-1, len(self.variables))
        for i, v in enumerate(self.variables):
            values = v.values
            column = np.clip(flat[:, i], v.low, v.high)
            if values is not None:
                column = values[np.argmin(np.abs(column[:, None] - values[None, :]), axis=1)]
            flat[:, i] = column
        return flat.reshape(arr.shape)

    def __repr__(self) -> str:
        kinds = ", ".join(f"{v.name}: {v.kind}" for v in self.variables)
        return f"MixedBox({kinds})"


class MorphologyMixin:
    """Validation, storage and reset-time building of a scale-factor design vector."""

    morph_names: tuple[str, ...]
    morph_space: spaces.Box
    default_morph: np.ndarray
    clip_morph: bool
    _morph: np.ndarray  # the design the simulation is built for
    _pending_morph: np.ndarray | None  # set by set_morph, built at the next reset

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        # export_design must describe the design the user set: build it first, in every
        # env that follows the contract, without each env having to remember.
        export = cls.__dict__.get("export_design")
        if export is not None:
            cls.export_design = _builds_pending_morph_first(export)

    def _init_morphology(
        self,
        names: Sequence[str],
        morph: MorphLike | None = None,
        *,
        low: float = MORPH_LOW,
        high: float = MORPH_HIGH,
        clip_morph: bool = False,
        variables: Sequence[DesignVariable] | None = None,
    ) -> None:
        """Set up the design space; ``morph`` (default: all ones) is validated here.

        ``variables`` (one :class:`DesignVariable` per name) declares stepped and categorical
        variables; with any of them the space is a :class:`MixedBox` and the default design
        is the variables' defaults. All continuous (or ``None``): a ``Box(low, high)``.
        """
        self.morph_names = tuple(names)
        n = len(self.morph_names)
        if variables is not None and any(v.kind != "continuous" for v in variables):
            if tuple(v.name for v in variables) != self.morph_names:
                raise ValueError(
                    f"design variables {[v.name for v in variables]} do not match the names "
                    f"{list(self.morph_names)}"
                )
            self.morph_space = MixedBox(variables)
            self.default_morph = np.array([v.default for v in variables], dtype=np.float64)
        else:
            self.morph_space = spaces.Box(
                low=np.full(n, low, dtype=np.float64),
                high=np.full(n, high, dtype=np.float64),
                dtype=np.float64,
            )
            self.default_morph = np.ones(n, dtype=np.float64)
        self.clip_morph = bool(clip_morph)
        self._morph = self.default_morph.copy()
        self._pending_morph = None
        if morph is not None:
            self._morph = self.validate_morph(morph)

    # ------------------------------------------------------------------ public API
    @property
    def morph(self) -> np.ndarray:
        """The active design (a copy): the body being simulated, as the observation reports.

        Assigning calls :meth:`set_morph`: the value becomes active at the next reset, and
        until then is :attr:`pending_morph`.
        """
        return self._morph.copy()

    @morph.setter
    def morph(self, value: MorphLike) -> None:
        self.set_morph(value)

    @property
    def pending_morph(self) -> np.ndarray | None:
        """The design set but not built yet (a copy), built at the next reset; else ``None``."""
        pending = self._pending_morph
        return None if pending is None else pending.copy()

    def set_morph(self, value: MorphLike) -> None:
        """Validate ``value`` and make it the pending design; the robot is rebuilt for it at
        the next reset (the episode in progress, if any, ends on the active body). Setting
        the active design again cancels a pending one."""
        new = self.validate_morph(value)
        self._pending_morph = None if np.array_equal(new, self._morph) else new

    def morph_dict(self, morph: np.ndarray | None = None) -> dict[str, float]:
        """The design as ``{name: value}`` (the active one by default)."""
        vec = self.morph if morph is None else np.asarray(morph)
        return {name: float(v) for name, v in zip(self.morph_names, vec, strict=True)}

    def validate_morph(self, value: MorphLike) -> np.ndarray:
        """Return ``value`` as a float64 design vector, or raise ``ValueError``.

        See the module docstring for what a design may be. A dict is completed from the
        design last set (pending or active). Nothing in the env changes.
        """
        if isinstance(value, Mapping):
            unknown = [k for k in value if k not in self.morph_names]
            if unknown:
                raise ValueError(
                    f"unknown morphology parameter(s) {unknown}; allowed names are "
                    f"{list(self.morph_names)}, {self._ranges_text()}"
                )
            vec = self._latest_morph()
            for i, name in enumerate(self.morph_names):
                if name in value:
                    vec[i] = self._real(i, value[name])
        else:
            vec = np.array(
                [self._real(i, v) for i, v in enumerate(self._flat_items(value))],
                dtype=np.float64,
            )
        low, high = self.morph_space.low, self.morph_space.high
        for i, name in enumerate(self.morph_names):
            if not np.isfinite(vec[i]):
                raise ValueError(
                    f"morphology parameter {name!r} = {vec[i]} is not finite; "
                    f"allowed range is [{low[i]}, {high[i]}]"
                )
            if vec[i] < low[i] or vec[i] > high[i]:
                if not self.clip_morph:
                    raise ValueError(
                        f"morphology parameter {name!r} = {vec[i]} is outside the allowed "
                        f"range [{low[i]}, {high[i]}]{self._allowed_values_text(i)}"
                    )
                vec[i] = np.clip(vec[i], low[i], high[i])
        if isinstance(self.morph_space, MixedBox):
            vec = self._on_grid(vec)
        return vec

    def _allowed_values_text(self, i: int) -> str:
        """``"; allowed values are ..."`` for a stepped or categorical parameter, else ``""``."""
        if not isinstance(self.morph_space, MixedBox):
            return ""
        var = self.morph_space.variables[i]
        return "" if var.kind == "continuous" else f"; allowed values are {var.allowed_text()}"

    def _on_grid(self, vec: np.ndarray) -> np.ndarray:
        """``vec`` with each stepped or categorical value exactly on its grid, or ValueError
        (with ``clip_morph``, rounded to the nearest allowed value instead)."""
        for i, var in enumerate(self.morph_space.variables):
            if var.kind == "continuous":
                continue
            if not var.allows(float(vec[i])) and not self.clip_morph:
                what = "a catalogue choice" if var.kind == "categorical" else "on its grid"
                raise ValueError(
                    f"morphology parameter {var.name!r} = {vec[i]} is not {what}; allowed "
                    f"values are {var.allowed_text()}"
                )
            vec[i] = var.nearest(float(vec[i]))
        return vec

    def morph_problem(self, value: MorphLike) -> str | None:
        """Why ``value`` is not a valid design (the ``ValueError`` message), or ``None``.

        For callers that must not raise inside the env, such as SB3's ``SubprocVecEnv``
        workers, which die on an exception (see :func:`c2envs.vector.set_morphs`).
        """
        try:
            self.validate_morph(value)
        except ValueError as exc:
            return str(exc)
        return None

    # ------------------------------------------------------------------ for subclasses
    def _latest_morph(self) -> np.ndarray:
        """The design last set (a copy): pending if there is one, else active."""
        pending = self._pending_morph
        return (self._morph if pending is None else pending).copy()

    def _apply_morph(self) -> None:
        """Rebuild the simulated robot for ``self._morph``."""
        raise NotImplementedError

    def _morph_from_reset_options(self, options: dict[str, Any] | None) -> None:
        """Call first in ``reset``: set ``options["morph"]`` if given (validated before
        anything changes), then build the current design if it is not built yet."""
        check_reset_options(options)
        if options and options.get("morph") is not None:
            self.set_morph(options["morph"])
        self._build_pending_morph()

    def _build_pending_morph(self) -> None:
        """Rebuild the robot for the design set since the last build, if any."""
        new = self._pending_morph
        if new is None:
            return
        self._pending_morph = None
        old, self._morph = self._morph, new
        try:
            self._apply_morph()
        except Exception:
            self._morph = old
            self._apply_morph()
            raise

    # ------------------------------------------------------------------ pickling
    def __reduce_ex__(self, protocol: Any) -> Any:
        # Gymnasium's EzPickle pickles the constructor arguments and rebuilds the env from
        # them: rebuild it for the design last set (built or not). Other envs pickle their
        # __dict__, which holds the pending design too.
        reduced = super().__reduce_ex__(protocol)
        state = reduced[2] if isinstance(reduced, tuple) and len(reduced) > 2 else None
        args = ezpickle_state_args(state)
        if args is None or "morph" not in args[1]:
            return reduced
        state = with_ezpickle_kwargs(state, morph=self._latest_morph().tolist())
        return (*reduced[:2], state, *reduced[3:])

    # ------------------------------------------------------------------ parsing
    def _ranges_text(self) -> str:
        low, high = self.morph_space.low, self.morph_space.high
        if np.all(low == low[0]) and np.all(high == high[0]):
            return f"each in [{low[0]}, {high[0]}]"
        ranges = ", ".join(
            f"{n}: [{lo}, {hi}]" for n, lo, hi in zip(self.morph_names, low, high, strict=True)
        )
        return f"in the ranges {{{ranges}}}"

    def _flat_items(self, value: Any) -> list[Any]:
        """The elements of a flat design of the right length, or ``ValueError``."""
        n = len(self.morph_names)
        expected = (
            f"a design is a dict {{name: value}} or a flat sequence of {n} numbers "
            f"{list(self.morph_names)}, {self._ranges_text()}"
        )
        plain = _plain(value)
        if not _is_sequence(plain):
            raise ValueError(f"{expected}; got {type(value).__name__} {_short_repr(value)}")
        items = list(plain)
        if any(_is_sequence(_plain(v)) for v in items):  # 2-D or ragged: never flattened
            try:
                got = f"shape {np.shape(plain)}"
            except ValueError:
                got = "a ragged nested sequence"
            raise ValueError(f"{expected}; got {got}: {_short_repr(value)}")
        if len(items) != n:
            raise ValueError(f"{expected}; got length {len(items)}: {_short_repr(value)}")
        return items

    def _real(self, i: int, value: Any) -> float:
        """Element ``i`` as a float if it is a real number (not a bool), else ValueError."""
        plain = _plain(value)
        if isinstance(plain, numbers.Real) and not isinstance(plain, bool):
            try:
                return float(plain)
            except OverflowError:  # a huge int: refused as not finite
                return float("inf")
        shape = getattr(value, "shape", ())
        kind = type(value).__name__ + (f" of shape {tuple(shape)}" if len(shape) else "")
        raise ValueError(
            f"morphology parameter {self.morph_names[i]!r} = {_short_repr(value)} is not a "
            f"real number (got {kind}); allowed range is "
            f"[{self.morph_space.low[i]}, {self.morph_space.high[i]}]"
        )


def check_reset_options(options: Any) -> None:
    """Refuse reset ``options`` that are not a mapping (``None`` is none), in one line."""
    if options is not None and not isinstance(options, Mapping):
        raise TypeError(
            f"reset options = {_short_repr(options)} must be a dict such as "
            f"{{'morph': design}} or None, got {type(options).__name__}"
        )


def _plain(value: Any) -> Any:
    """Tensors and arrays as Python lists or scalars (``tolist``); anything else unchanged."""
    try:
        detach = getattr(value, "detach", None)
        if callable(detach) and callable(getattr(value, "tolist", None)):
            # A torch.Tensor, duck-typed: detached, so one that requires grad converts too.
            value = detach()
            cpu = getattr(value, "cpu", None)
            return (cpu() if callable(cpu) else value).tolist()
        if isinstance(value, (np.ndarray, np.generic)):
            return value.tolist()
        if hasattr(value, "__array__") and not isinstance(value, (str, bytes, Mapping)):
            return np.asarray(value).tolist()
    except (TypeError, ValueError, RuntimeError):  # refused later as not a number
        pass
    return value


def _is_sequence(value: Any) -> bool:
    return isinstance(value, Sequence) and not isinstance(value, (str, bytes, bytearray))


def _short_repr(value: Any, limit: int = 80) -> str:
    text = " ".join(repr(value).split())  # arrays and tensors print on several lines
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _builds_pending_morph_first(export: Callable[..., Any]) -> Callable[..., Any]:
    @functools.wraps(export)
    def export_design(self: MorphologyMixin, *args: Any, **kwargs: Any) -> Any:
        self._build_pending_morph()
        return export(self, *args, **kwargs)

    return export_design


class MorphWrapper(gymnasium.Wrapper, RecordConstructorArgs):
    """The design of the env beneath, on a wrapper; and a guard for ``reset(options)``.

    ``morph``, ``pending_morph`` and ``set_morph`` are those of ``env.unwrapped`` (see
    :class:`MorphologyMixin`); assigning ``morph`` here sets the env's design. So SB3's
    ``VecEnv.set_attr("morph", ...)``, which assigns on each sub-env's outermost wrapper,
    reaches the env when that wrapper is a ``MorphWrapper``: ``make_vec_env(env_id,
    wrapper_class=MorphWrapper)``.

    It also refuses ``reset(options={"morph": bad})`` before any wrapper beneath it resets:
    ``TimeLimit.reset`` zeroes the step counter before it calls the env, so a design the env
    refuses would still restart the count of the episode in progress. The registered ids put
    one outermost in ``gymnasium.make`` (``additional_wrappers``). Wrappers added around it
    later (SB3's ``Monitor``, ``RecordEpisodeStatistics``) reset their own statistics before
    it runs.
    """

    def __init__(self, env: gymnasium.Env) -> None:
        if not isinstance(env.unwrapped, MorphologyMixin):
            raise TypeError(
                "MorphWrapper wraps a c2envs env (its unwrapped env a MorphologyMixin), got "
                f"{type(env.unwrapped).__name__}"
            )
        RecordConstructorArgs.__init__(self)
        gymnasium.Wrapper.__init__(self, env)

    @property
    def morph(self) -> np.ndarray:
        """The env's active design (see :attr:`MorphologyMixin.morph`)."""
        return self.env.unwrapped.morph

    @morph.setter
    def morph(self, value: MorphLike) -> None:
        self.env.unwrapped.set_morph(value)

    @property
    def pending_morph(self) -> np.ndarray | None:
        """The env's design set but not built yet, or ``None``."""
        return self.env.unwrapped.pending_morph

    def set_morph(self, value: MorphLike) -> None:
        """The env's :meth:`MorphologyMixin.set_morph`."""
        self.env.unwrapped.set_morph(value)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        for outer in _wrappers_around(self):
            _refuse_design_on(outer)
        check_reset_options(options)
        if options and options.get("morph") is not None:
            self.env.unwrapped.validate_morph(options["morph"])
        return self.env.reset(seed=seed, options=options)


# Where SB3's VecEnv.set_attr("morph", m) lands. It assigns with a plain ``setattr`` on each
# sub-env's outermost wrapper (stable-baselines3 2.9: DummyVecEnv and the SubprocVecEnv worker),
# and a Gymnasium wrapper forwards no assignment (Gymnasium >= 1.0 has no ``__setattr__`` and no
# ``__getattr__`` on ``Wrapper``). On a MorphWrapper, ``morph`` is a property that sets the
# env's design; on any other wrapper (SB3's own ``Monitor``: ``make_vec_env`` without
# ``wrapper_class=MorphWrapper``) it becomes an attribute of that wrapper, which nothing reads,
# while SB3's ``get_attr("morph")`` returns it. c2envs patches no Gymnasium or SB3 class, so it
# cannot intercept the assignment: MorphWrapper.reset refuses the stray design instead, at the
# reset where it would have taken effect.
_DESIGN_ATTRS = ("morph", "pending_morph")


def _wrappers_around(wrapper: gymnasium.Wrapper) -> list[gymnasium.Wrapper]:
    """The wrappers around ``wrapper``, innermost first; call it from ``wrapper.reset``.

    A wrapper holds the env beneath it (``env``) and nothing links back to it, so the wrappers
    around it are known only to their own ``reset`` calls, which are on the call stack: each
    wrapper's ``reset`` calls the one beneath (``self.env.reset(...)``, directly or through
    ``super().reset``). So they are the ``self`` of the frames above, each the wrapper whose
    ``env`` is the one found before; the frames of a wrapper's own ``super().reset`` are
    skipped, and the first frame of anything else (the vector env, the caller's code) ends the
    list.
    """
    around: list[gymnasium.Wrapper] = []
    inner, frame = wrapper, inspect.currentframe()
    frame = frame.f_back if frame is not None else None  # wrapper.reset, then its callers
    while frame is not None:
        outer = frame.f_locals.get("self")
        if outer is not inner:
            if not isinstance(outer, gymnasium.Wrapper) or outer.env is not inner:
                break
            around.append(outer)
            inner = outer
        frame = frame.f_back
    return around


def _refuse_design_on(outer: gymnasium.Wrapper) -> None:
    """Raise if ``outer``, a wrapper around a MorphWrapper, holds a design of its own.

    The stray attribute is removed first, so the env stays usable with its design unchanged.
    """
    stray = [name for name in _DESIGN_ATTRS if name in vars(outer)]
    if not stray:
        return
    for name in stray:
        delattr(outer, name)
    raise ValueError(
        f"{stray[0]} was assigned on the wrapper {type(outer).__name__}, which does not "
        "pass it to the env (SB3's VecEnv.set_attr assigns on the outermost wrapper); "
        "the design is unchanged. Set it with make_vec_env(..., "
        "wrapper_class=c2envs.MorphWrapper), env_method('set_morph', m) or "
        "c2envs.set_morphs(vec_env, designs)"
    )


# The wrapper's name up to 0.2.0: env specs recorded then (Minari datasets, pickled specs)
# name this entry point.
MorphOptionsChecker = MorphWrapper
