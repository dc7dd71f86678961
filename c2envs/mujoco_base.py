"""Shared machinery of the MuJoCo co-design environments (``C2HalfCheetah``, ``C2Ant``).

:class:`MujocoMorphologyMixin` turns a Gymnasium v5 MuJoCo env into a morphology-conditioned
one. It goes *before* the v5 class in the bases, so that the v5 env keeps its observation,
reward, termination and constructor arguments while the mixin

* compiles the simulation from the stock XML edited in memory with :class:`mujoco.MjSpec`
  (one compile per design change, always starting from the pristine spec, so scale factors
  never compound),
* keeps the stock mass density (a longer limb is heavier; ``settotalmass`` of the stock XML
  does not renormalise edited designs, and the default design keeps the stock masses bit for
  bit),
* places the robot so that its lowest point starts as high above the floor as the stock
  robot's does,
* appends the design vector to the observation,
* ends the episode as truncated with ``info["physics_error"]`` when MuJoCo reports a
  numerical failure during a step, instead of letting NaNs or a silent auto-reset through,
* re-points the renderer at the new model and exports the current robot as MJCF.

A concrete env lists its limb segments in :meth:`MujocoMorphologyMixin._segments`; each
segment is a capsule geom plus the body attached at its far end (if any). A factor ``f``
scales the capsule's length and its position along the limb (``fromto``, or ``pos`` and the
half-length ``size[1]``) and the child body's position, all about the segment's own body
origin, so the limb stays attached and the joint axes are unchanged. Radii stay.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from gymnasium import utils
from gymnasium.spaces import Box
from numpy.typing import NDArray

from c2envs.morphology import MorphologyMixin

_FREE = mujoco.mjtJoint.mjJNT_FREE
_HINGE_OR_SLIDE = (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)
_SPHERE_OR_CAPSULE = (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_CAPSULE)

# A segment as found in one spec: the capsule to stretch and the body hanging from its end.
SpecSegment = tuple[mujoco.MjsGeom, mujoco.MjsBody | None]


@dataclass(frozen=True)
class _StockModel:
    """What every design of one XML file is compared against."""

    spec: mujoco.MjSpec  # pristine; only ever copied, never edited or compiled
    settotalmass: float  # the XML's compiler/settotalmass, <= 0 when absent
    raw_mass: float  # total mass of the stock geometry at the XML densities
    clearance: float  # height of the stock robot's lowest point in the rest pose


def _without_settotalmass(spec: mujoco.MjSpec) -> mujoco.MjSpec:
    """A copy of ``spec`` whose masses follow the XML densities (no renormalisation)."""
    spec = spec.copy()
    spec.compiler.settotalmass = -1
    return spec


@functools.cache
def _stock_model(fullpath: str) -> _StockModel:
    # Parsing is done once per process and XML file; every design starts from a copy.
    spec = mujoco.MjSpec.from_file(fullpath)
    model = _without_settotalmass(spec).compile()
    return _StockModel(
        spec=spec,
        settotalmass=spec.compiler.settotalmass,
        raw_mass=float(model.body_mass.sum()),
        clearance=_rest_clearance(model, mujoco.MjData(model)),
    )


def _rest_clearance(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    """Height above z = 0 of the robot's lowest point in its rest pose.

    The rest pose is ``qpos0`` with every limited hinge or slide moved into its range: that is
    where the joint limits take the robot right after a reset (Ant's ankles rest outside
    their range in ``qpos0``).
    """
    qpos = model.qpos0.copy()
    for j in np.flatnonzero(model.jnt_limited & np.isin(model.jnt_type, _HINGE_OR_SLIDE)):
        adr = model.jnt_qposadr[j]
        qpos[adr] = np.clip(qpos[adr], *model.jnt_range[j])
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    robot = model.geom_bodyid > 0
    if not np.isin(model.geom_type[robot], _SPHERE_OR_CAPSULE).all():
        raise ValueError("only sphere and capsule robot geoms are supported")
    # Lowest point of a capsule: centre - |z-component of its axis| * half-length - radius
    # (a sphere has half-length 0).
    axis_z = data.geom_xmat[robot, 8]
    size = model.geom_size[robot]
    bottom = data.geom_xpos[robot, 2] - np.abs(axis_z) * size[:, 1] - size[:, 0]
    return float(bottom.min())


class MujocoMorphologyMixin(MorphologyMixin):
    """Design handling for a Gymnasium v5 MuJoCo env; list it before the v5 class.

    Subclasses call :meth:`_init_morphology` before the v5 ``__init__`` (which compiles the
    design through :meth:`_initialize_simulation`) and :meth:`_finish_morphology` after it,
    and implement :meth:`_segments`.
    """

    # Provided by gymnasium.envs.mujoco.MujocoEnv further down the MRO.
    model: mujoco.MjModel
    data: mujoco.MjData
    fullpath: str
    width: int
    height: int

    observation_structure: dict[str, int]

    # ------------------------------------------------------------------ subclass hooks
    def _segments(self, spec: mujoco.MjSpec) -> list[SpecSegment]:
        """The limb segments of ``spec`` in ``morph_names`` order."""
        raise NotImplementedError

    def _design_built(self) -> None:
        """Update design-dependent constants after a (re)build (``self._lift`` is set)."""

    # ------------------------------------------------------------------ construction
    def _finish_morphology(self, **ezpickle_kwargs: Any) -> None:
        """Append the design to the v5 observation space and record the constructor args."""
        physical = self.observation_space
        self.observation_space = Box(
            low=np.concatenate((physical.low, self.morph_space.low)),
            high=np.concatenate((physical.high, self.morph_space.high)),
            dtype=np.float64,
        )
        self.observation_structure = {**self.observation_structure, "morph": len(self._morph)}
        # What a failing step returns if it comes before the first reset.
        self._last_obs = np.zeros(self.observation_space.shape)
        self._design_built()
        utils.EzPickle.__init__(self, **ezpickle_kwargs)

    def __getstate__(self) -> dict[str, Any]:
        # EzPickle rebuilds the env from its constructor arguments: make pickling and
        # deepcopy carry the current design rather than the one given at construction.
        state = super().__getstate__()
        state["_ezpickle_kwargs"] = {**state["_ezpickle_kwargs"], "morph": self._morph.tolist()}
        return state

    # ------------------------------------------------------------------ simulation
    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """Compile ``self._morph`` (called by ``MujocoEnv.__init__`` and on design changes)."""
        stock = _stock_model(self.fullpath)
        spec = _without_settotalmass(stock.spec)
        for (geom, child), factor in zip(self._segments(spec), self._morph, strict=True):
            if np.isnan(geom.fromto[0]):
                geom.pos = geom.pos * factor
                size = geom.size.copy()
                size[1] *= factor
                geom.size = size
            else:
                geom.fromto = geom.fromto * factor
            if child is not None:
                child.pos = child.pos * factor
        model = spec.compile()
        data = mujoco.MjData(model)

        # Stock density: the stock XML's settotalmass scale, applied to this design's raw
        # mass. For the default design the target is exactly settotalmass, and
        # mj_setTotalmass + mj_setConst reproduce the stock compiled model bit for bit.
        if stock.settotalmass > 0:
            mujoco.mj_setTotalmass(
                model, stock.settotalmass * (model.body_mass.sum() / stock.raw_mass)
            )
        # Start with the lowest point as high above the floor as the stock robot's.
        lift = stock.clearance - _rest_clearance(model, data)
        roots = np.flatnonzero(model.body_parentid == 0)[1:]
        model.body_pos[roots, 2] += lift
        free = np.flatnonzero((model.jnt_type == _FREE) & np.isin(model.jnt_bodyid, roots))
        model.qpos0[model.jnt_qposadr[free] + 2] += lift
        for body in spec.worldbody.bodies:
            body.pos = body.pos + np.array([0.0, 0.0, lift])
        mujoco.mj_setConst(model, data)
        mujoco.mj_resetData(model, data)

        # MujocoEnv's own rule: grow the offscreen buffer to the requested frame size.
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)

        self._design_spec = spec
        self._lift = float(lift)
        # A view into mjData: per-step failure detection without any allocation.
        self._warning_counts = data.warning.number
        return model, data

    def _apply_morph(self) -> None:
        """Rebuild model and data for the new design and re-point everything that holds them."""
        self.model, self.data = self._initialize_simulation()
        self.init_qpos = self.data.qpos.ravel().copy()
        self.init_qvel = self.data.qvel.ravel().copy()
        self._design_built()
        # Re-point the renderer and the viewers it has opened. Their MjvScene and MjrContext
        # depend only on the model's structure and assets (textures, materials), which every
        # design of the XML shares, so they are kept: re-uploading them costs ~50 ms.
        renderer = self.mujoco_renderer
        renderer.model, renderer.data = self.model, self.data
        for viewer in renderer._viewers.values():
            viewer.model, viewer.data = self.model, self.data

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float64], dict[str, Any]]:
        """Reset; ``options={"morph": m}`` switches to design ``m`` first (it then persists)."""
        self._morph_from_reset_options(options)
        obs, info = super().reset(seed=seed, options=options)
        self._last_obs = obs
        return obs, info

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float64], float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = super().step(action)
        if np.count_nonzero(self._warning_counts):
            # MuJoCo has met NaN/Inf/huge values and (for bad qpos/qvel/qacc) silently reset
            # the state to qpos0: the post-step state and reward are meaningless. Report the
            # failure, repeat the last valid observation and give no reward.
            info["physics_error"] = self._physics_error()
            return self._last_obs.copy(), 0.0, False, True, info
        self._last_obs = obs
        return obs, reward, terminated, truncated, info

    def _get_obs(self) -> NDArray[np.float64]:
        return np.concatenate((super()._get_obs(), self._morph))

    def _physics_error(self) -> str:
        warnings = self.data.warning
        reports = [
            f"{mujoco.mjtWarning(i).name} (x{warnings.number[i]}, index {warnings.lastinfo[i]})"
            for i in np.flatnonzero(warnings.number)
        ]
        return f"MuJoCo warning at t={self.data.time:.4f}: " + ", ".join(reports)

    # ------------------------------------------------------------------ export
    def export_design(self, path: str | os.PathLike[str]) -> dict[str, Any]:
        """Write the current robot as a standalone MJCF file and describe it.

        The file compiles (``mujoco.MjModel.from_xml_path``) to the same geometry and body
        masses as the env's model: values are written at full precision, and the stock
        ``settotalmass`` scaling is baked into explicit geom densities.

        Returns:
            ``{"morph": {name: factor}, "segment_length_m": {name: capsule length between
            its end-cap centres}, "segment_mass_kg": {name: mass of the body carrying the
            segment}, "body_mass_kg": {body: mass}, "total_mass_kg": float, "path": str}``.
            Bodies without a name in the XML are labelled by the segment they carry.
        """
        stock = _stock_model(self.fullpath)
        spec = self._design_spec.copy()
        if stock.settotalmass > 0:
            density_scale = stock.settotalmass / stock.raw_mass
            for geom in spec.geoms:
                geom.density *= density_scale
        # Write authored values (fromto, axisangle) at full precision, not the rounded
        # compiled ones.
        spec.compiler.savecompiled = False
        spec.compiler.savecanonical = False
        path = os.fspath(path)
        with open(path, "w", encoding="utf-8") as f:
            f.write(spec.to_xml())

        geom_ids, body_ids = self._segment_ids()
        segments = list(zip(self.morph_names, geom_ids, body_ids, strict=True))
        labels = {body: name for name, _, body in segments}
        masses = self.model.body_mass
        return {
            "morph": self.morph_dict(),
            "segment_length_m": {
                name: float(2.0 * self.model.geom_size[geom, 1]) for name, geom, _ in segments
            },
            "segment_mass_kg": {name: float(masses[body]) for name, _, body in segments},
            "body_mass_kg": {
                self.model.body(b).name or labels[b]: float(masses[b])
                for b in range(1, self.model.nbody)
            },
            "total_mass_kg": float(masses.sum()),
            "path": path,
        }

    def _segment_ids(self) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Compiled ids of each segment's capsule geom and of the body that carries it."""
        geoms = np.array([geom.id for geom, _ in self._segments(self._design_spec)])
        return geoms, self.model.geom_bodyid[geoms]
