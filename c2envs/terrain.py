"""The ground of the co-design envs: floor friction, slope and a rough heightfield terrain.

Every MuJoCo env of :mod:`c2envs` (``C2HalfCheetah``, ``C2Ant``, ...) and the PyBullet
``C2Quadruped`` take the same five keyword arguments (``C2Swimmer`` refuses them: it never
touches its floor). Their defaults leave the env exactly as
it was (the stock floor, level ground); each is checked at construction, before anything is
built, with a one-line ``ValueError`` naming the argument and its allowed range:

==================  ===========  ==============================================================
argument            default      allowed values
==================  ===========  ==============================================================
``floor_friction``  ``None``     ``None`` (the model's own floor) or a finite number in
                                 ``[0, 10]``: the floor's sliding friction coefficient
``slope``           ``0.0``      a finite number in ``[-45, 45]``, degrees; > 0 is uphill in
                                 the +x (forward) direction
``terrain``         ``"flat"``   ``"flat"`` or ``"rough"`` (a random heightfield on the floor)
``terrain_height``  env's own    a finite number in ``(0, 1]``, m: the highest bump of
                                 ``"rough"`` (MuJoCo envs 0.05, the quadruped 0.01)
``terrain_seed``    ``0``        an integer in ``[0, 2**32 - 1]``: which rough ground
==================  ===========  ==============================================================

**Friction.** MuJoCo combines two geoms' friction by their maximum, so the floor's
coefficient alone would not lower the friction of a robot whose geoms have more: the floor
(and the terrain) get ``priority = 1``, which makes MuJoCo use the floor's friction for every
contact with it (the torsional and rolling coefficients stay the floor's own). PyBullet
multiplies the two bodies' coefficients: the quadruped's contacts have ``floor_friction x
lateral_friction`` (stock floor 1.0, links 0.5).

**Slope.** The slope tilts gravity, not the floor: gravity turns by ``slope`` about the y axis
(``(-g sin a, 0, -g cos a)`` for the stock ``(0, 0, -g)``). Rotating gravity is the same
physics as rotating the ground, seen from the slope's frame, and that is the frame every
env measures in: the forward reward is the velocity along the slope, the heights of the
healthy ranges and of the quadruped's fall test are heights above the slope, the robot starts
on it as it does on level ground and a heightfield lies on it. A tilted floor plane would
instead move the ground away from the robot's start pose and from every height threshold.
Rendered frames show level ground; the robot leans and drifts as on a slope.

**Rough terrain.** A heightfield over a fixed rectangle of the floor (:data:`MUJOCO_GRID`,
:data:`QUADRUPED_GRID`; the stock floor goes on outside it): independent uniform heights in
``[0, terrain_height]`` at the grid points, linear between them, scaled so that the highest
point is exactly ``terrain_height`` and the lowest is 0 (the floor's level). The robot starts
``terrain_height`` higher than on flat ground, so its lowest point starts above every bump.

**Seeding.** The ground is drawn once, when the env is built, from ``terrain_seed`` alone
(:func:`rough_heights`, NumPy's ``default_rng``): the same ``terrain_seed`` gives the same
ground in every process, every reset (whatever the reset's seed) and every design. The ground
is part of the task, as the leaderboard treats it (the env arguments are in a run's config and
in its table's key): a run's seed varies the learning, not the ground. A ground drawn per reset
would be domain randomisation, another problem; build envs with several ``terrain_seed`` values
for that.
"""

from __future__ import annotations

import functools
import math
import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "GROUND_DEFAULTS",
    "MUJOCO_GRID",
    "MUJOCO_TERRAIN_HEIGHT",
    "QUADRUPED_TERRAIN_HEIGHT",
    "QUADRUPED_GRID",
    "TERRAINS",
    "Ground",
    "Grid",
    "check_ground",
    "rough_heights",
    "tilted_gravity",
]

TERRAINS = ("flat", "rough")
MAX_FRICTION = 10.0  # PyBullet clamps a combined friction at 10
MAX_SLOPE = 45.0  # degrees
MAX_TERRAIN_HEIGHT = 1.0  # m
MAX_SEED = 2**32 - 1
MUJOCO_TERRAIN_HEIGHT = 0.05  # m: the MuJoCo envs' default terrain_height
QUADRUPED_TERRAIN_HEIGHT = 0.01  # m: the quadruped's

GROUND_DEFAULTS: dict[str, Any] = {
    "floor_friction": None,
    "slope": 0.0,
    "terrain": "flat",
    "terrain_seed": 0,
}
"""The ground arguments' defaults (``terrain_height``'s is the env's own)."""


@dataclass(frozen=True)
class Grid:
    """Where a heightfield lies: grid points every ``cell`` m over ``x_range`` x ``y_range``."""

    cell: float
    x_range: tuple[float, float]
    y_range: tuple[float, float]

    @property
    def ncol(self) -> int:
        """Grid points along x."""
        return int(round((self.x_range[1] - self.x_range[0]) / self.cell)) + 1

    @property
    def nrow(self) -> int:
        """Grid points along y."""
        return int(round((self.y_range[1] - self.y_range[0]) / self.cell)) + 1

    @property
    def centre(self) -> tuple[float, float]:
        return (sum(self.x_range) / 2, sum(self.y_range) / 2)

    @property
    def half_size(self) -> tuple[float, float]:
        return ((self.x_range[1] - self.x_range[0]) / 2, (self.y_range[1] - self.y_range[0]) / 2)


MUJOCO_GRID = Grid(cell=0.2, x_range=(-10.0, 190.0), y_range=(-10.0, 10.0))
"""The MuJoCo envs' rough terrain: 200 m ahead of the start (a fast tenth-profile HalfCheetah
covers 100-150 m in an episode) by 20 m, a point every 0.2 m (1001 x 101 points)."""

QUADRUPED_GRID = Grid(cell=0.05, x_range=(-1.0, 7.0), y_range=(-1.0, 1.0))
"""The quadruped's rough terrain (a 0.2 m robot, well under 0.5 m/s): 8 m by 2 m, a point every
5 cm (161 x 41 points; PyBullet builds it in about 0.1 s at each design change)."""


@dataclass(frozen=True)
class Ground:
    """Checked ground arguments (:func:`check_ground`)."""

    floor_friction: float | None
    slope: float
    terrain: str
    terrain_height: float
    terrain_seed: int

    @property
    def rough(self) -> bool:
        return self.terrain == "rough"

    @property
    def start_height(self) -> float:
        """How much higher than on flat ground the robot starts: the highest bump."""
        return self.terrain_height if self.rough else 0.0

    def arguments(self, default_height: float) -> dict[str, Any]:
        """The arguments that differ from their defaults (what pickling must pass on)."""
        values = {
            "floor_friction": self.floor_friction,
            "slope": self.slope,
            "terrain": self.terrain,
            "terrain_seed": self.terrain_seed,
        }
        changed = {k: v for k, v in values.items() if v != GROUND_DEFAULTS[k]}
        if self.terrain_height != default_height:
            changed["terrain_height"] = self.terrain_height
        return changed

    def heights(self, grid: Grid) -> NDArray[np.float64]:
        """The terrain's heights on ``grid`` in m, shape ``(nrow, ncol)`` (row 0 at the lowest
        y, column 0 at the lowest x); all zeros for flat ground."""
        if not self.rough:
            return np.zeros((grid.nrow, grid.ncol))
        return rough_heights(self.terrain_seed, grid.nrow, grid.ncol) * self.terrain_height


def _is_real(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _finite_real(value: Any) -> bool:
    try:
        return _is_real(value) and math.isfinite(value)
    except OverflowError:
        return False


def check_ground(
    floor_friction: Any = None,
    slope: Any = 0.0,
    terrain: Any = "flat",
    terrain_height: Any = MUJOCO_TERRAIN_HEIGHT,
    terrain_seed: Any = 0,
) -> Ground:
    """The ground arguments checked (the module's table), else a one-line ``ValueError``."""
    if floor_friction is not None and not (
        _finite_real(floor_friction) and 0.0 <= floor_friction <= MAX_FRICTION
    ):
        raise ValueError(
            f"floor_friction = {floor_friction!r} must be None or a finite number in "
            f"[0, {MAX_FRICTION:g}]"
        )
    if not (_finite_real(slope) and -MAX_SLOPE <= slope <= MAX_SLOPE):
        raise ValueError(
            f"slope = {slope!r} must be a finite number in [-{MAX_SLOPE:g}, {MAX_SLOPE:g}] "
            "(degrees, > 0 uphill in +x)"
        )
    if not isinstance(terrain, str) or terrain not in TERRAINS:
        raise ValueError(f"terrain = {terrain!r}; allowed values are {list(TERRAINS)}")
    if not (_finite_real(terrain_height) and 0.0 < terrain_height <= MAX_TERRAIN_HEIGHT):
        raise ValueError(
            f"terrain_height = {terrain_height!r} must be a finite number in "
            f"(0, {MAX_TERRAIN_HEIGHT:g}] (m)"
        )
    if (
        not isinstance(terrain_seed, numbers.Integral)
        or isinstance(terrain_seed, bool)
        or not 0 <= terrain_seed <= MAX_SEED
    ):
        raise ValueError(f"terrain_seed = {terrain_seed!r} must be an integer in [0, 2**32 - 1]")
    return Ground(
        floor_friction=None if floor_friction is None else float(floor_friction),
        slope=float(slope),
        terrain=terrain,
        terrain_height=float(terrain_height),
        terrain_seed=int(terrain_seed),
    )


@functools.lru_cache(maxsize=8)
def _rough(seed: int, nrow: int, ncol: int) -> NDArray[np.float64]:
    heights = np.random.default_rng(seed).random((nrow, ncol))
    heights = (heights - heights.min()) / (heights.max() - heights.min())
    heights.flags.writeable = False
    return heights


def rough_heights(seed: int, nrow: int, ncol: int) -> NDArray[np.float64]:
    """Independent uniform heights on an ``nrow`` x ``ncol`` grid, scaled to exactly
    ``[0, 1]``; a function of ``seed`` and the shape only (a read-only array)."""
    return _rough(int(seed), int(nrow), int(ncol))


def tilted_gravity(gravity: Any, slope: float) -> NDArray[np.float64]:
    """``gravity`` turned by ``slope`` degrees about the y axis: on a slope rising in +x by
    ``slope``, the gravity the slope's frame sees (``(0, 0, -g)`` -> ``(-g sin, 0, -g cos)``)."""
    a = math.radians(slope)
    c, s = math.cos(a), math.sin(a)
    gx, gy, gz = (float(v) for v in gravity)
    return np.array([c * gx + s * gz, gy, -s * gx + c * gz])


# ---------------------------------------------------------------------- MuJoCo
HFIELD_NAME = "c2_terrain"
HFIELD_BASE = 0.1  # m: depth of the heightfield's solid base under its lowest point
TERRAIN_RGBA = (0.62, 0.58, 0.5, 1.0)  # sand


def floor_geoms(spec: Any) -> list[Any]:
    """The floor: the world body's plane geoms of an :class:`mujoco.MjSpec`."""
    import mujoco

    return [g for g in spec.worldbody.geoms if g.type == mujoco.mjtGeom.mjGEOM_PLANE]


def apply_to_spec(spec: Any, ground: Ground, heights: NDArray[np.float64], grid: Grid) -> None:
    """Edit ``spec`` (before it compiles) to stand on ``ground``: gravity tilted by the slope,
    the floor's friction, and the heightfield ``heights`` (m, on ``grid``) laid on the floor.

    Nothing is changed for the default ground. ``ValueError`` if friction or terrain is asked
    of a model without a floor plane in its world body.
    """
    import mujoco

    if ground.slope != 0.0:
        spec.option.gravity = tilted_gravity(spec.option.gravity, ground.slope)
    if ground.floor_friction is None and not ground.rough:
        return
    floors = floor_geoms(spec)
    if not floors:
        raise ValueError(
            "floor_friction and terrain need a floor (a plane geom in the world body); "
            "this model has none"
        )
    floor = floors[0]
    if ground.floor_friction is not None:
        for geom in floors:
            geom.friction = [ground.floor_friction, *list(geom.friction)[1:]]
            geom.priority = max(geom.priority, 1)  # the floor's friction decides (see above)
    if ground.rough:
        (cx, cy), (hx, hy) = grid.centre, grid.half_size
        spec.add_hfield(
            name=HFIELD_NAME,
            nrow=grid.nrow,
            ncol=grid.ncol,
            size=[hx, hy, ground.terrain_height, HFIELD_BASE],
            userdata=(heights / ground.terrain_height).ravel().tolist(),
        )
        spec.worldbody.add_geom(
            name=HFIELD_NAME,
            type=mujoco.mjtGeom.mjGEOM_HFIELD,
            hfieldname=HFIELD_NAME,
            pos=[floor.pos[0] + cx, floor.pos[1] + cy, floor.pos[2]],
            # Plain colour: the floor's checker texture stretches into stripes on a heightfield.
            rgba=TERRAIN_RGBA,
            friction=floor.friction,
            priority=floor.priority,
            condim=floor.condim,
            contype=floor.contype,
            conaffinity=floor.conaffinity,
            solref=floor.solref,
            solimp=floor.solimp,
        )


# ---------------------------------------------------------------------- PyBullet
def add_bullet_terrain(bc: Any, heights: NDArray[np.float64], grid: Grid) -> int:
    """Add the heightfield ``heights`` (m, on ``grid``) to the PyBullet client ``bc`` on the
    floor's level (z = 0 at height 0); returns its body id."""
    import pybullet as p

    top = float(heights.max())
    shape = bc.createCollisionShape(
        p.GEOM_HEIGHTFIELD,
        meshScale=[grid.cell, grid.cell, 1.0],
        heightfieldData=heights.ravel().tolist(),
        numHeightfieldRows=grid.ncol,  # PyBullet's rows run along x
        numHeightfieldColumns=grid.nrow,
    )
    # PyBullet centres a heightfield on the middle of its height range.
    cx, cy = grid.centre
    return bc.createMultiBody(0, shape, basePosition=[cx, cy, top / 2])
