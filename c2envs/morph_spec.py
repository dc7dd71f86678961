"""Declarative design spaces for MuJoCo robots: which geoms and bodies each parameter scales.

A *morph spec* names, for each design parameter, the parts of an MJCF model it scales and how.
It is a mapping from entry names to tables, given as a Python dict or as TOML (a file or a
string)::

    [thigh]                      # one design parameter, a scale factor relative to the stock
    bounds = [0.5, 1.5]          # allowed factors (default [0.5, 1.5]); must contain 1
    capsules = ["thigh_geom"]    # capsules stretched along the limb, radius kept
    joints = ["leg_joint"]       # the bodies hanging from the thigh, moved with its far end

    [left_thigh]
    tie = "thigh"                # no parameter of its own: driven by "thigh"
    capsules = ["left_thigh_geom"]
    joints = ["left_leg_joint"]

Every entry that is not tied is a design parameter, in the order of the spec. What an entry
can scale, each by its factor ``f``:

==============  ==============================================================================
``capsules``    capsule or cylinder geoms: the segment between their end-cap centres
                (``fromto``, or ``pos`` and the half-length ``size[1]``) is scaled by ``f``
                about the pivot of the geom's body; the radius stays
``radii``       sphere, capsule or cylinder geoms: the radius ``size[0]`` times ``f``
``boxes``       ``{geom = ..., axis = "x" | "y" | "z"}``: a box's half-size along one of its
                own axes times ``f``, and its position along that axis scaled about the pivot
``geoms``       geoms moved (``pos``, or both ``fromto`` ends, scaled about the pivot of their
                body), size kept: a hand at the end of a forearm
``bodies``      bodies moved: the body's origin is scaled about the pivot of its parent body
``joints``      bodies moved by the joint they carry: the joint's anchor (where the body is
                attached) is scaled about the pivot of the parent body
==============  ==============================================================================

An entry may also drive motors: ``actuators = ["bthigh"]`` names actuators (or, for an
actuator without a name as in ``ant.xml``, the joint it drives) whose gear (the torque per
unit of control) is multiplied by ``f``.

**Stepped and categorical parameters.** ``step = 0.1`` makes a parameter *stepped*: its
factors are ``low, low + step, ..., high`` (a whole number of steps, 1 among them), like
limbs from a catalogue of parts. ``choices`` makes it *categorical*: a catalogue of motors,
each ``{name = ..., gear = g, mass = m}``, of which a design picks one by its index
(``0 .. K-1``, in the catalogue's order; ``default`` names the stock choice, default the
first)::

    [bthigh_motor]
    actuators = ["bthigh"]       # a categorical drives actuators only
    default = "stock"
    choices = [
        {name = "light", gear = 0.7, mass = 0.9},
        {name = "stock", gear = 1.0, mass = 1.0},
        {name = "strong", gear = 1.4, mass = 1.2},
    ]

A choice multiplies the gear of each of its actuators by ``gear`` and the mass (and inertia:
the density of its geoms, or their explicit mass) of the body that each actuator's joint
moves, where the motor sits, by ``mass``. The control range is kept, so the action space is
the same for every design; the motor's strength is its gear. Both factors are in
``(0, inf)``. See :class:`~c2envs.morphology.DesignVariable` for how the design vector and
the observation carry each kind (:attr:`MorphSpec.variables`).

The *pivot* of a body is the anchor of its first hinge or ball joint (the point the limb
turns about), or the body's origin if it has none; scaling about it keeps the limb on its
joint, and moving the child bodies with the scaled segment keeps them attached to its end.
A geom is named by its name or, if it has none, as ``{body = "torso", index = 0}`` (the
geom's index among the body's own geoms); a body that has no name is reached through a joint
it carries (``joints``).

:meth:`MorphSpec.from_dict`, :meth:`MorphSpec.from_toml` and :func:`load_morph_spec` check
the spec's form (known keys, bounds in ``(0, inf)`` containing 1, ties to parameters, no
part scaled twice); :meth:`MorphSpec.bind` checks it against a model (every geom, body and
joint exists, each geom has the right type) and returns the edits to apply per design. Every
error is a ``ValueError`` naming the entry.
"""

from __future__ import annotations

import math
import numbers
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from c2envs.morphology import DesignVariable

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

# A geom: its name, or (name of its body, index among the body's own geoms).
GeomRef = str | tuple[str, int]

DEFAULT_BOUNDS = (0.5, 1.5)
_OPERATIONS = ("capsules", "radii", "boxes", "geoms", "bodies", "joints", "actuators")
_KEYS = ("bounds", "tie", "step", "choices", "default", *_OPERATIONS)
_CHOICE_KEYS = ("name", "gear", "mass")
_AXES = {"x": 0, "y": 1, "z": 2}

_G = mujoco.mjtGeom
_CAPSULE_TYPES = (_G.mjGEOM_CAPSULE, _G.mjGEOM_CYLINDER)
_RADIUS_TYPES = (_G.mjGEOM_SPHERE, _G.mjGEOM_CAPSULE, _G.mjGEOM_CYLINDER)
_PIVOT_JOINTS = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_BALL))


class MorphSpecError(ValueError):
    """A morph spec that cannot be used; the message names the entry."""


@dataclass(frozen=True)
class Choice:
    """One entry of a categorical parameter's catalogue: what it multiplies."""

    name: str
    gear: float = 1.0  # factor on the gear of the entry's actuators
    mass: float = 1.0  # factor on the mass of the bodies those actuators' joints move


@dataclass(frozen=True)
class MorphEntry:
    """One entry of a morph spec: a design parameter, or a group of parts tied to one."""

    name: str
    bounds: tuple[float, float] = DEFAULT_BOUNDS
    tie: str | None = None
    capsules: tuple[GeomRef, ...] = ()
    radii: tuple[GeomRef, ...] = ()
    boxes: tuple[tuple[GeomRef, int], ...] = ()
    geoms: tuple[GeomRef, ...] = ()
    bodies: tuple[str, ...] = ()
    joints: tuple[str, ...] = ()
    actuators: tuple[str, ...] = ()
    step: float | None = None
    choices: tuple[Choice, ...] = ()
    default: int = 0  # a categorical's stock choice

    @property
    def kind(self) -> str:
        """``continuous``, ``stepped`` or ``categorical``."""
        return "categorical" if self.choices else "stepped" if self.step else "continuous"


@dataclass(frozen=True)
class MorphSpec:
    """A design space: an ordered tuple of entries (hashable, so it can key caches)."""

    entries: tuple[MorphEntry, ...]

    def __post_init__(self) -> None:
        _check_form(self.entries)

    # ------------------------------------------------------------------ reading
    @classmethod
    def from_dict(cls, spec: Mapping[str, Mapping[str, Any]]) -> MorphSpec:
        """Build a spec from ``{entry name: {key: value}}`` (see the module docstring)."""
        if not isinstance(spec, Mapping) or not spec:
            raise MorphSpecError("a morph spec is a non-empty mapping {entry name: table}")
        return cls(tuple(_parse_entry(name, table) for name, table in spec.items()))

    @classmethod
    def from_toml(cls, source: str | os.PathLike[str]) -> MorphSpec:
        """Build a spec from a TOML file path or a TOML string."""
        text = _read_text(source)
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise MorphSpecError(f"morph spec is not valid TOML: {e}") from None
        return cls.from_dict(data)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """The spec as a plain dict that :meth:`from_dict` reads back (TOML/JSON friendly)."""
        out: dict[str, dict[str, Any]] = {}
        for e in self.entries:
            table: dict[str, Any] = {}
            if e.tie is not None:
                table["tie"] = e.tie
            elif e.choices:
                table["default"] = e.choices[e.default].name
                table["choices"] = [
                    {"name": c.name, "gear": c.gear, "mass": c.mass} for c in e.choices
                ]
            elif e.bounds != DEFAULT_BOUNDS:
                table["bounds"] = list(e.bounds)
            if e.step is not None:
                table["step"] = e.step
            for key in ("capsules", "radii", "geoms"):
                if getattr(e, key):
                    table[key] = [_geom_ref_out(r) for r in getattr(e, key)]
            if e.boxes:
                table["boxes"] = [
                    {**_geom_ref_table(r), "axis": "xyz"[axis]} for r, axis in e.boxes
                ]
            for key in ("bodies", "joints", "actuators"):
                if getattr(e, key):
                    table[key] = list(getattr(e, key))
            out[e.name] = table
        return out

    # ------------------------------------------------------------------ parameters
    @property
    def names(self) -> tuple[str, ...]:
        """The design parameters (entries that are not tied), in spec order."""
        return tuple(e.name for e in self.entries if e.tie is None)

    @property
    def variables(self) -> tuple[DesignVariable, ...]:
        """The design parameters as :class:`~c2envs.morphology.DesignVariable` (kind, range,
        allowed values, default), in spec order."""
        out = []
        for e in self.entries:
            if e.tie is not None:
                continue
            if e.choices:
                out.append(
                    DesignVariable(
                        e.name,
                        "categorical",
                        choices=tuple(c.name for c in e.choices),
                        default=float(e.default),
                    )
                )
            else:
                kind = "stepped" if e.step is not None else "continuous"
                out.append(DesignVariable(e.name, kind, e.bounds[0], e.bounds[1], e.step))
        return tuple(out)

    @property
    def is_mixed(self) -> bool:
        """Whether any parameter is stepped or categorical."""
        return any(e.kind != "continuous" for e in self.entries if e.tie is None)

    @property
    def low(self) -> NDArray[np.float64]:
        return np.array([v.low for v in self.variables])

    @property
    def high(self) -> NDArray[np.float64]:
        return np.array([v.high for v in self.variables])

    def entry(self, name: str) -> MorphEntry:
        """The entry called ``name``."""
        return next(e for e in self.entries if e.name == name)

    def parameter_index(self, entry: MorphEntry) -> int:
        """Index in the design vector of the factor that drives ``entry``."""
        return self.names.index(entry.tie or entry.name)

    # ------------------------------------------------------------------ model
    def bind(self, spec: mujoco.MjSpec, model: mujoco.MjModel, source: str = "the model") -> Bound:
        """Check the spec against a model and precompute its edits.

        Args:
            spec: the pristine ``MjSpec`` the designs are edited from.
            model: ``spec`` compiled (geom types, joint anchors and body frames are read here).
            source: how error messages name the model (e.g. its file name).

        Raises:
            MorphSpecError: an unknown geom, body or joint, or a geom of the wrong type.
        """
        edits: list[_Edit] = []
        for entry in self.entries:
            driver = self.entry(entry.tie) if entry.tie is not None else entry
            edits += _bind_entry(entry, self.parameter_index(entry), spec, model, source, driver)
        _check_no_overlap(edits, model)
        return Bound(self, tuple(edits))


def load_morph_spec(source: MorphSpec | Mapping[str, Any] | str | os.PathLike[str]) -> MorphSpec:
    """A :class:`MorphSpec` from a spec, a dict, a TOML file path or a TOML string."""
    if isinstance(source, MorphSpec):
        return source
    if isinstance(source, Mapping):
        return MorphSpec.from_dict(source)
    if isinstance(source, str | os.PathLike):
        return MorphSpec.from_toml(source)
    raise MorphSpecError(
        f"a morph spec is a MorphSpec, a dict or a TOML path/string, not {type(source).__name__}"
    )


# ---------------------------------------------------------------------------- form checks
def _read_text(source: str | os.PathLike[str]) -> str:
    if isinstance(source, os.PathLike) or (
        "\n" not in source and "=" not in source and source.endswith(".toml")
    ):
        with open(source, encoding="utf-8") as f:
            return f.read()
    return source


def _parse_entry(name: Any, table: Any) -> MorphEntry:
    if not isinstance(name, str) or not name:
        raise MorphSpecError(f"morph spec entry names are non-empty strings, not {name!r}")
    where = f"morph spec entry {name!r}"
    if not isinstance(table, Mapping):
        raise MorphSpecError(f"{where}: expected a table of {list(_KEYS)}, got {table!r}")
    unknown = [k for k in table if k not in _KEYS]
    if unknown:
        raise MorphSpecError(f"{where}: unknown key(s) {unknown}; allowed keys are {list(_KEYS)}")
    tie = table.get("tie")
    if tie is not None and not isinstance(tie, str):
        raise MorphSpecError(f"{where}: 'tie' must name a parameter, got {tie!r}")
    if tie is not None and "bounds" in table:
        raise MorphSpecError(f"{where}: a tied entry takes the bounds of {tie!r}; drop 'bounds'")
    for key in ("step", "choices", "default"):
        if tie is not None and key in table:
            raise MorphSpecError(f"{where}: a tied entry takes the {key!r} of {tie!r}; drop it")
    choices, default = _parse_choices(where, table)
    if choices:
        other = [k for k in table if k in (*_OPERATIONS, "bounds", "step") and k != "actuators"]
        if other:
            raise MorphSpecError(
                f"{where}: a categorical entry ('choices') drives 'actuators' only; drop {other}"
            )
    bounds = _parse_bounds(where, table.get("bounds", DEFAULT_BOUNDS))
    step = _parse_step(where, table.get("step"), bounds)
    return MorphEntry(
        name=name,
        bounds=bounds,
        tie=tie,
        capsules=tuple(_parse_geom(where, "capsules", r) for r in _items(where, table, "capsules")),
        radii=tuple(_parse_geom(where, "radii", r) for r in _items(where, table, "radii")),
        boxes=tuple(_parse_box(where, r) for r in _items(where, table, "boxes")),
        geoms=tuple(_parse_geom(where, "geoms", r) for r in _items(where, table, "geoms")),
        bodies=tuple(_parse_name(where, "bodies", r) for r in _items(where, table, "bodies")),
        joints=tuple(_parse_name(where, "joints", r) for r in _items(where, table, "joints")),
        actuators=tuple(
            _parse_name(where, "actuators", r) for r in _items(where, table, "actuators")
        ),
        step=step,
        choices=choices,
        default=default,
    )


def _parse_step(where: str, value: Any, bounds: tuple[float, float]) -> float | None:
    if value is None:
        return None
    if not isinstance(value, numbers.Real) or isinstance(value, bool) or not 0 < value < math.inf:
        raise MorphSpecError(f"{where}: 'step' must be a number in (0, inf), got {value!r}")
    step = float(value)
    low, high = bounds
    for label, span in (("the range", high - low), ("1 - low", 1.0 - low)):
        n = span / step
        if abs(n - round(n)) > 1e-6:
            raise MorphSpecError(
                f"{where}: {label} of bounds {[low, high]} is not a whole number of steps of "
                f"{step} (the grid low, low + step, ..., high must reach high and contain 1)"
            )
    return step


def _parse_choices(where: str, table: Mapping[str, Any]) -> tuple[tuple[Choice, ...], int]:
    if "choices" not in table:
        if "default" in table:
            raise MorphSpecError(f"{where}: 'default' names a choice; give 'choices' too")
        return (), 0
    items = _items(where, table, "choices")
    if not items:
        raise MorphSpecError(f"{where}: 'choices' lists at least one choice")
    choices = []
    for i, item in enumerate(items):
        form = "{name = NAME, gear = G, mass = M}"
        if not isinstance(item, Mapping):
            raise MorphSpecError(f"{where}: choice {i} must be a table {form}, got {item!r}")
        unknown = [k for k in item if k not in _CHOICE_KEYS]
        if unknown:
            raise MorphSpecError(
                f"{where}: choice {i}: unknown key(s) {unknown}; allowed keys are "
                f"{list(_CHOICE_KEYS)}"
            )
        name = item.get("name", str(i))
        if not isinstance(name, str) or not name:
            raise MorphSpecError(f"{where}: choice {i}: 'name' must be a string, got {name!r}")
        factors = {}
        for key in ("gear", "mass"):
            value = item.get(key, 1.0)
            ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
            if not ok or not 0 < value < math.inf:
                raise MorphSpecError(
                    f"{where}: choice {name!r}: {key!r} = {value!r} must be a factor in (0, inf)"
                )
            factors[key] = float(value)
        choices.append(Choice(name, **factors))
    names = [c.name for c in choices]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise MorphSpecError(f"{where}: choices {duplicates} appear more than once")
    default = table.get("default", names[0])
    if default not in names:
        raise MorphSpecError(f"{where}: default {default!r} is not one of the choices {names}")
    return tuple(choices), names.index(default)


def _items(where: str, table: Mapping[str, Any], key: str) -> Sequence[Any]:
    value = table.get(key, ())
    if isinstance(value, str | bytes) or not isinstance(value, Sequence):
        raise MorphSpecError(f"{where}: {key!r} must be a list, got {value!r}")
    return value


def _parse_bounds(where: str, value: Any) -> tuple[float, float]:
    ok = (
        isinstance(value, Sequence)
        and not isinstance(value, str)
        and len(value) == 2
        and all(isinstance(v, numbers.Real) and not isinstance(v, bool) for v in value)
    )
    if not ok:
        raise MorphSpecError(f"{where}: 'bounds' must be [low, high], got {value!r}")
    low, high = float(value[0]), float(value[1])
    if not (0.0 < low <= 1.0 <= high < math.inf):
        raise MorphSpecError(
            f"{where}: bounds {[low, high]} must lie in (0, inf) and contain 1 (the stock "
            "design): 0 < low <= 1 <= high < inf"
        )
    return low, high


def _parse_name(where: str, key: str, value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise MorphSpecError(f"{where}: {key!r} lists names, got {value!r}")
    return value


def _parse_geom(where: str, key: str, value: Any) -> GeomRef:
    if isinstance(value, str) and value:
        return value
    if isinstance(value, Mapping):
        extra = [k for k in value if k not in ("geom", "body", "index")]
        if not extra:
            return _geom_from_table(where, key, value)
    raise MorphSpecError(
        f"{where}: {key!r} lists geom names or {{body = NAME, index = I}} tables, got {value!r}"
    )


def _geom_from_table(where: str, key: str, value: Mapping[str, Any]) -> GeomRef:
    if "geom" in value and "body" not in value and "index" not in value:
        return _parse_name(where, key, value["geom"])
    index = value.get("index", 0)
    is_index = isinstance(index, int) and not isinstance(index, bool) and index >= 0
    if "body" in value and "geom" not in value and is_index:
        return (_parse_name(where, key, value["body"]), int(index))
    raise MorphSpecError(
        f"{where}: {key!r}: a geom is {{geom = NAME}} or {{body = NAME, index = I >= 0}}, "
        f"got {dict(value)!r}"
    )


def _parse_box(where: str, value: Any) -> tuple[GeomRef, int]:
    if not isinstance(value, Mapping) or value.get("axis") not in _AXES:
        raise MorphSpecError(
            f'{where}: \'boxes\' lists {{geom = NAME, axis = "x" | "y" | "z"}} tables '
            f"(or {{body = NAME, index = I, axis = ...}}), got {value!r}"
        )
    ref = {k: v for k, v in value.items() if k != "axis"}
    return _parse_geom(where, "boxes", ref), _AXES[value["axis"]]


def _check_form(entries: tuple[MorphEntry, ...]) -> None:
    names = [e.name for e in entries]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise MorphSpecError(f"morph spec entries {duplicates} appear more than once")
    parameters = [e.name for e in entries if e.tie is None]
    if not parameters:
        raise MorphSpecError("a morph spec needs at least one entry that is not tied")
    for e in entries:
        where = f"morph spec entry {e.name!r}"
        if e.tie is not None and e.tie not in parameters:
            tied = e.tie in names
            raise MorphSpecError(
                f"{where}: tie to {'the tied entry' if tied else 'unknown parameter'} "
                f"{e.tie!r}; ties name one of the parameters {parameters}"
            )
        if not any(getattr(e, key) for key in _OPERATIONS):
            raise MorphSpecError(f"{where}: scales nothing; give one of {list(_OPERATIONS)}")
        driver = next((d for d in entries if d.name == e.tie), None)
        if driver is not None and driver.choices:
            other = [k for k in _OPERATIONS if getattr(e, k) and k != "actuators"]
            if other:
                raise MorphSpecError(
                    f"{where}: tied to the categorical {e.tie!r}, it drives 'actuators' only; "
                    f"drop {other}"
                )


def _geom_ref_table(ref: GeomRef) -> dict[str, Any]:
    return {"geom": ref} if isinstance(ref, str) else {"body": ref[0], "index": ref[1]}


def _geom_ref_out(ref: GeomRef) -> str | dict[str, Any]:
    return ref if isinstance(ref, str) else _geom_ref_table(ref)


# ---------------------------------------------------------------------------- binding
@dataclass(frozen=True)
class _Edit:
    """One change to one element of a copied MjSpec, driven by design parameter ``param``."""

    entry: str
    param: int
    kind: str  # "capsule", "radius", "box", "geom", "body"
    locate: tuple[str, Any]  # ("geom", name) | ("body_geom", (body, index)) | ("body", name)
    #                          | ("joint_body", joint name)
    pivot: NDArray[np.float64]  # scaling centre in the frame of the element's parent body
    offset: NDArray[np.float64]  # body: joint anchor minus body origin, in the parent frame
    axis: int = -1  # box: which half-size
    direction: NDArray[np.float64] | None = None  # box: that axis in the body frame
    compiled_id: int = -1  # geom, body or actuator id in the compiled model
    factors: tuple[float, ...] | None = None  # categorical: the factor of each choice


@dataclass(frozen=True)
class Bound:
    """A :class:`MorphSpec` checked against one model: the edits that build each design."""

    spec: MorphSpec
    edits: tuple[_Edit, ...]

    def apply(self, mjspec: mujoco.MjSpec, factors: NDArray[np.float64]) -> None:
        """Edit ``mjspec`` (a fresh copy of the pristine spec) in place for design ``factors``."""
        for edit in self.edits:
            f = float(factors[edit.param])
            if edit.factors is not None:  # a categorical: its value is the choice's index
                f = edit.factors[int(round(f))]
            if f == 1.0:
                # The stock value, untouched: the default design compiles to the stock model
                # bit for bit (p + (x - p) * 1 need not round back to x).
                continue
            _APPLY[edit.kind](edit, _locate(mjspec, edit.locate), f)

    def capsule_geoms(self) -> dict[str, int]:
        """Compiled id of the first capsule of each parameter's own entry (if it has one)."""
        out: dict[str, int] = {}
        for edit in self.edits:
            if edit.kind == "capsule" and edit.entry in self.spec.names:
                out.setdefault(edit.entry, edit.compiled_id)
        return out


_EDIT_KIND = {"capsules": "capsule", "radii": "radius", "boxes": "box", "geoms": "geom"}
_JOINT_TRANSMISSION = int(mujoco.mjtTrn.mjTRN_JOINT)


def _actuator_edits(
    where: str,
    entry: MorphEntry,
    param: int,
    spec: mujoco.MjSpec,
    model: mujoco.MjModel,
    source: str,
    driver: MorphEntry,
) -> list[_Edit]:
    """Gear edits of the entry's actuators and, for a categorical, mass edits of the bodies
    their joints move."""
    zero = np.zeros(3)
    gears = tuple(c.gear for c in driver.choices) if driver.choices else None
    masses = tuple(c.mass for c in driver.choices) if driver.choices else None
    edits = []
    for name in entry.actuators:
        actuator = _find_actuator(name, model)
        if actuator < 0:
            raise MorphSpecError(
                f"{where}: no actuator named {name!r} or driving a joint {name!r} in {source}"
            )
        locate = ("actuator", actuator)
        edits.append(
            _Edit(entry.name, param, "gear", locate, zero, zero, -1, None, actuator, gears)
        )
        if masses is None:
            continue
        if int(model.actuator_trntype[actuator]) != _JOINT_TRANSMISSION:
            raise MorphSpecError(
                f"{where}: actuator {name!r} does not drive a joint; a motor's mass goes to the "
                "body its joint moves"
            )
        joint = int(model.actuator_trnid[actuator, 0])
        joint_name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
        body = int(model.jnt_bodyid[joint])
        edits.append(
            _Edit(
                entry.name,
                param,
                "mass",
                ("joint_body", joint_name),
                zero,
                zero,
                -1,
                None,
                body,
                masses,
            )
        )
    return edits


def _find_actuator(name: str, model: mujoco.MjModel) -> int:
    """The actuator called ``name``, else the one whose joint is called ``name``, else -1."""
    actuator = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
    if actuator >= 0:
        return actuator
    joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    driving = np.flatnonzero(
        (model.actuator_trntype == _JOINT_TRANSMISSION) & (model.actuator_trnid[:, 0] == joint)
    )
    return int(driving[0]) if joint >= 0 and len(driving) == 1 else -1


def _bind_entry(
    entry: MorphEntry,
    param: int,
    spec: mujoco.MjSpec,
    model: mujoco.MjModel,
    source: str,
    driver: MorphEntry | None = None,
) -> list[_Edit]:
    where = f"morph spec entry {entry.name!r}"
    zero = np.zeros(3)
    driver = entry if driver is None else driver

    def geom_edit(key: str, ref: GeomRef, allowed: tuple[Any, ...] | None, axis: int = -1) -> _Edit:
        geom, locate = _find_geom(where, ref, spec, model, source)
        gtype = mujoco.mjtGeom(model.geom_type[geom])
        if allowed is not None and gtype not in allowed:
            takes = " or ".join(_type_name(t) for t in allowed)
            raise MorphSpecError(
                f"{where}: geom {_geom_label(ref)!r} is a {_type_name(gtype)}, but {key!r} "
                f"takes {takes} geoms"
            )
        direction = None
        if key == "boxes":
            if not np.isnan(_locate(spec, locate).fromto[0]):
                raise MorphSpecError(
                    f"{where}: box {_geom_label(ref)!r} is given by 'fromto'; give it 'pos' "
                    "and 'size'"
                )
            rot = np.empty(9)
            mujoco.mju_quat2Mat(rot, model.geom_quat[geom])
            direction = rot.reshape(3, 3)[:, axis].copy()
        body = int(model.geom_bodyid[geom])
        return _Edit(
            entry.name,
            param,
            _EDIT_KIND[key],
            locate,
            pivot=_pivot(model, body),
            offset=zero,
            axis=axis,
            direction=direction,
            compiled_id=geom,
        )

    edits = [geom_edit("capsules", ref, _CAPSULE_TYPES) for ref in entry.capsules]
    edits += [geom_edit("radii", ref, _RADIUS_TYPES) for ref in entry.radii]
    edits += [geom_edit("boxes", ref, (_G.mjGEOM_BOX,), axis) for ref, axis in entry.boxes]
    edits += [geom_edit("geoms", ref, None) for ref in entry.geoms]
    for name in entry.bodies:
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        if body < 0 or spec.body(name) is None:
            raise MorphSpecError(f"{where}: unknown body {name!r} in {source}")
        edits.append(_body_edit(where, entry, param, ("body", name), body, zero, model))
    edits += _actuator_edits(where, entry, param, spec, model, source, driver)
    for name in entry.joints:
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if joint < 0 or spec.joint(name) is None:
            raise MorphSpecError(f"{where}: unknown joint {name!r} in {source}")
        body = int(model.jnt_bodyid[joint])
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, model.body_quat[body])
        offset = rot.reshape(3, 3) @ model.jnt_pos[joint]
        edits.append(_body_edit(where, entry, param, ("joint_body", name), body, offset, model))
    return edits


def _check_no_overlap(edits: list[_Edit], model: mujoco.MjModel) -> None:
    """Refuse two edits of the same value (the result would depend on their order)."""
    # A capsule's and a moved geom's position are one value; a body moved by name and one
    # moved through its joint are one body.
    owners: dict[tuple[str, int, int], _Edit] = {}
    for edit in edits:
        value = {"capsule": "geom", "geom": "geom"}.get(edit.kind, edit.kind)
        key = (value, edit.compiled_id, edit.axis)
        if key in owners:
            first = owners[key]
            obj = {
                "body": mujoco.mjtObj.mjOBJ_BODY,
                "mass": mujoco.mjtObj.mjOBJ_BODY,
                "gear": mujoco.mjtObj.mjOBJ_ACTUATOR,
            }.get(value, mujoco.mjtObj.mjOBJ_GEOM)
            label = mujoco.mj_id2name(model, obj, edit.compiled_id) or f"#{edit.compiled_id}"
            what = {
                "geom": "position of geom",
                "radius": "radius of geom",
                "box": "box size of geom",
                "body": "position of body",
                "gear": "gear of actuator",
                "mass": "mass of body",
            }[value]
            raise MorphSpecError(
                f"morph spec entry {edit.entry!r}: the {what} {label!r} is already scaled by "
                f"entry {first.entry!r}"
            )
        owners[key] = edit


def _type_name(gtype: Any) -> str:
    return mujoco.mjtGeom(gtype).name.removeprefix("mjGEOM_").lower()


def _body_edit(
    where: str,
    entry: MorphEntry,
    param: int,
    locate: tuple[str, Any],
    body: int,
    offset: NDArray[np.float64],
    model: mujoco.MjModel,
) -> _Edit:
    parent = int(model.body_parentid[body])
    if body == 0 or parent == 0:
        label = locate[1] if locate[0] == "body" else f"of joint {locate[1]}"
        raise MorphSpecError(
            f"{where}: body {label!r} is {'the world' if body == 0 else 'a root body'}; only "
            "bodies inside the robot can be moved"
        )
    return _Edit(
        entry.name,
        param,
        "body",
        locate,
        pivot=_pivot(model, parent),
        offset=offset,
        compiled_id=body,
    )


def _find_geom(
    where: str, ref: GeomRef, spec: mujoco.MjSpec, model: mujoco.MjModel, source: str
) -> tuple[int, tuple[str, Any]]:
    if isinstance(ref, str):
        geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, ref)
        if geom < 0 or spec.geom(ref) is None:
            raise MorphSpecError(f"{where}: unknown geom {ref!r} in {source}")
        return geom, ("geom", ref)
    body_name, index = ref
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name)
    if body < 0 or spec.body(body_name) is None:
        raise MorphSpecError(f"{where}: unknown body {body_name!r} in {source}")
    if index >= model.body_geomnum[body]:
        raise MorphSpecError(
            f"{where}: body {body_name!r} has {model.body_geomnum[body]} geom(s), no index {index}"
        )
    return int(model.body_geomadr[body] + index), ("body_geom", ref)


def _pivot(model: mujoco.MjModel, body: int) -> NDArray[np.float64]:
    """Anchor of the body's first hinge or ball joint in its frame, else its origin."""
    start, count = model.body_jntadr[body], model.body_jntnum[body]
    for j in range(start, start + count):
        if int(model.jnt_type[j]) in _PIVOT_JOINTS:
            return model.jnt_pos[j].copy()
    return np.zeros(3)


def _geom_label(ref: GeomRef) -> str:
    return ref if isinstance(ref, str) else f"{ref[0]}[{ref[1]}]"


# ---------------------------------------------------------------------------- editing
def _locate(spec: mujoco.MjSpec, locate: tuple[str, Any]) -> Any:
    kind, key = locate
    if kind == "geom":
        return spec.geom(key)
    if kind == "body_geom":
        return spec.body(key[0]).geoms[key[1]]
    if kind == "body":
        return spec.body(key)
    if kind == "actuator":
        return spec.actuators[key]  # by index: ant.xml's actuators have no names
    return spec.joint(key).parent  # "joint_body"


def _scale_about(p: NDArray[np.float64], x: NDArray[np.float64], f: float) -> NDArray[np.float64]:
    return p + (x - p) * f


def _apply_capsule(edit: _Edit, geom: mujoco.MjsGeom, f: float) -> None:
    if np.isnan(geom.fromto[0]):
        geom.pos = _scale_about(edit.pivot, geom.pos, f)
        size = geom.size.copy()
        size[1] *= f
        geom.size = size
    else:
        _apply_geom(edit, geom, f)


def _apply_geom(edit: _Edit, geom: mujoco.MjsGeom, f: float) -> None:
    if np.isnan(geom.fromto[0]):
        geom.pos = _scale_about(edit.pivot, geom.pos, f)
    else:
        ends = geom.fromto.reshape(2, 3)
        geom.fromto = _scale_about(edit.pivot, ends, f).ravel()


def _apply_radius(edit: _Edit, geom: mujoco.MjsGeom, f: float) -> None:
    size = geom.size.copy()
    size[0] *= f
    geom.size = size


def _apply_box(edit: _Edit, geom: mujoco.MjsGeom, f: float) -> None:
    direction = edit.direction
    along = float((geom.pos - edit.pivot) @ direction)
    geom.pos = geom.pos + (f - 1.0) * along * direction
    size = geom.size.copy()
    size[edit.axis] *= f
    geom.size = size


def _apply_body(edit: _Edit, body: mujoco.MjsBody, f: float) -> None:
    # The attachment point (origin + joint offset) is scaled about the parent's pivot.
    body.pos = _scale_about(edit.pivot, body.pos + edit.offset, f) - edit.offset


def _apply_gear(edit: _Edit, actuator: mujoco.MjsActuator, f: float) -> None:
    gear = actuator.gear.copy()
    gear[0] *= f
    actuator.gear = gear


def _apply_mass(edit: _Edit, body: mujoco.MjsBody, f: float) -> None:
    # The body's geoms give its mass and inertia: scaling their density (or their explicit
    # mass) scales both by f and keeps the centre of mass.
    for geom in body.geoms:
        if np.isnan(geom.mass):
            geom.density = geom.density * f
        else:
            geom.mass = geom.mass * f


_APPLY = {
    "gear": _apply_gear,
    "mass": _apply_mass,
    "capsule": _apply_capsule,
    "radius": _apply_radius,
    "box": _apply_box,
    "geom": _apply_geom,
    "body": _apply_body,
}
