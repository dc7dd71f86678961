"""Shared machinery of the MuJoCo co-design environments (``C2HalfCheetah``, ``C2Ant``, ...).

:class:`MujocoMorphologyMixin` turns a Gymnasium v5 MuJoCo env into a morphology-conditioned
one whose design space is a :class:`~c2envs.morph_spec.MorphSpec` (the class attribute
``morph_spec``). It goes *before* the v5 class in the bases, so that the v5 env keeps its
observation, reward, termination and constructor arguments while the mixin

* compiles the simulation from the stock XML edited in memory with :class:`mujoco.MjSpec`
  (one compile per design change, always starting from the pristine spec, so scale factors
  never compound); the default design compiles to the stock model bit for bit,
* sets the masses by ``mass_model``: ``"density"`` keeps the stock density (a longer limb is
  heavier; the stock XML's ``settotalmass`` scale, if any, applies to the stock geometry
  only), ``"fixed_total"`` scales every body's mass and inertia by one factor so that each
  design weighs what the stock robot weighs (MuJoCo's ``settotalmass``, as the official C2
  code kept for HalfCheetah),
* places the robot so that its lowest point starts as high above the floor as the stock
  robot's does, and moves the healthy height range of the v5 env with it,
* appends the design vector to the observation, with ``observation_structure`` listing
  exactly the parts of the observation,
* ends the episode as truncated with ``info["physics_error"]`` when MuJoCo reports a
  numerical failure during a step or the observation or reward is not finite or absurd
  (:func:`c2envs.physics.step_problem`: an ``inf``, NaN or huge action), instead of letting
  NaNs or a silent auto-reset through,
* renders ``rgb_array`` / ``depth_array`` frames with a camera that tracks the robot,
  re-points the renderer at each new model and exports the current robot as MJCF.

:func:`morph_env_class` builds such an env class from any v5 class and a spec;
:mod:`c2envs.morph_env` wraps it for users.
"""

from __future__ import annotations

import functools
import os
import sys
from dataclasses import dataclass
from typing import Any, ClassVar

import mujoco
import numpy as np
from gymnasium import utils
from gymnasium.spaces import Box
from numpy.typing import NDArray

from c2envs._gymnasium import (
    ezpickle_args,
    mujoco_hooks,
    set_v5_healthy_z_range,
    v5_healthy_z_range,
)
from c2envs.arguments import check_v5_arguments
from c2envs.morph_spec import Bound, MorphSpec
from c2envs.morphology import MorphLike, MorphologyMixin
from c2envs.physics import ABSURD, step_problem
from c2envs.rendering import check_render_mode, has_display
from c2envs.terrain import MUJOCO_GRID, MUJOCO_TERRAIN_HEIGHT, apply_to_spec, check_ground

MASS_MODELS = ("density", "fixed_total")
_ABSURD_SQUARED = ABSURD * ABSURD

_FREE = mujoco.mjtJoint.mjJNT_FREE
_SLIDE = mujoco.mjtJoint.mjJNT_SLIDE
_HINGE_OR_SLIDE = (mujoco.mjtJoint.mjJNT_HINGE, _SLIDE)
_SPHERE_OR_CAPSULE = (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_CAPSULE)
_PLANE_OR_HFIELD = (mujoco.mjtGeom.mjGEOM_PLANE, mujoco.mjtGeom.mjGEOM_HFIELD)


@dataclass(frozen=True)
class _StockModel:
    """What every design of one XML file is compared against."""

    spec: mujoco.MjSpec  # pristine; only ever copied, never edited or compiled
    settotalmass: float  # the XML's compiler/settotalmass, <= 0 when absent
    raw_mass: float  # total mass of the stock geometry at the XML densities
    total_mass: float  # total mass of the stock compiled model (settotalmass applied)
    clearance: float  # height of the stock robot's lowest point in the rest pose
    height_joints: tuple[int, ...]  # root slide joints along z that read the world height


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
    settotalmass = spec.compiler.settotalmass
    roots = _root_bodies(model)
    return _StockModel(
        spec=spec,
        settotalmass=settotalmass,
        raw_mass=float(model.body_mass.sum()),
        # mj_setTotalmass scales by target / mj_getTotalmass(model): with the stock model's
        # own total the factor is exactly 1 and the default design stays the stock model.
        total_mass=settotalmass if settotalmass > 0 else mujoco.mj_getTotalmass(model),
        clearance=_rest_clearance(model, mujoco.MjData(model)),
        # A slide joint whose reference is non-zero (Hopper's and Walker2d's rootz, ref =
        # the torso's height) reads the world height; one with ref 0 (HalfCheetah's rootz)
        # reads the displacement from the initial pose.
        height_joints=tuple(
            int(j)
            for j in np.flatnonzero(
                (model.jnt_type == _SLIDE)
                & np.isin(model.jnt_bodyid, roots)
                & np.all(model.jnt_axis == (0.0, 0.0, 1.0), axis=1)
                & (model.qpos0[model.jnt_qposadr] != 0.0)
            )
        ),
    )


@functools.cache
def _bound_spec(fullpath: str, morph_spec: MorphSpec) -> Bound:
    stock = _stock_model(fullpath)
    model = _without_settotalmass(stock.spec).compile()
    return morph_spec.bind(stock.spec, model, source=os.path.basename(fullpath))


def _root_bodies(model: mujoco.MjModel) -> NDArray[np.int64]:
    return np.flatnonzero(model.body_parentid == 0)[1:]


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
    robot = (model.geom_bodyid > 0) & ~np.isin(model.geom_type, _PLANE_OR_HFIELD)
    round_ = robot & np.isin(model.geom_type, _SPHERE_OR_CAPSULE)
    # Spheres and capsules exactly: centre - |z-component of the axis| * half-length - radius
    # (a sphere has half-length 0).
    axis_z = data.geom_xmat[round_, 8]
    size = model.geom_size[round_]
    bottoms = [data.geom_xpos[round_, 2] - np.abs(axis_z) * size[:, 1] - size[:, 0]]
    # Any other geom by its bounding box (exact for boxes): the lowest of its corners.
    other = robot & ~round_
    if other.any():
        row_z = data.geom_xmat[other].reshape(-1, 3, 3)[:, 2, :]
        centre, half = model.geom_aabb[other, :3], model.geom_aabb[other, 3:]
        bottoms.append(
            data.geom_xpos[other, 2]
            + np.einsum("ij,ij->i", row_z, centre)
            - np.einsum("ij,ij->i", np.abs(row_z), half)
        )
    return float(np.concatenate(bottoms).min())


@mujoco_hooks
class MujocoMorphologyMixin(MorphologyMixin):
    """Design handling for a Gymnasium v5 MuJoCo env; list it before the v5 class.

    A subclass sets ``morph_spec``; its constructor takes ``morph``, ``clip_morph``,
    ``mass_model`` and the ground arguments (``floor_friction``, ``slope``, ``terrain``,
    ``terrain_height``, ``terrain_seed``: :mod:`c2envs.terrain`) and passes every other
    argument to the v5 constructor.
    """

    morph_spec: ClassVar[MorphSpec]
    # Which bounds of the v5 env's ``healthy_z_range`` (a height of the stock robot's
    # torso) move with the design's initial height.
    healthy_z_follows: ClassVar[tuple[bool, bool]] = (True, True)
    # False for a robot that never touches its floor (the Swimmer): the ground arguments of
    # c2envs.terrain are refused rather than silently doing nothing.
    has_ground: ClassVar[bool] = True

    # Provided by gymnasium.envs.mujoco.MujocoEnv further down the MRO.
    model: mujoco.MjModel
    data: mujoco.MjData
    fullpath: str
    width: int
    height: int

    observation_structure: dict[str, int]

    def __init__(
        self,
        morph: MorphLike | None = None,
        *,
        clip_morph: bool = False,
        mass_model: str = "density",
        floor_friction: float | None = None,
        slope: float = 0.0,
        terrain: str = "flat",
        terrain_height: float = MUJOCO_TERRAIN_HEIGHT,
        terrain_seed: int = 0,
        **kwargs: Any,
    ) -> None:
        spec = self.morph_spec
        self._init_morphology(
            spec.names,
            morph,
            low=spec.low,
            high=spec.high,
            clip_morph=clip_morph,
            variables=spec.variables,
        )
        if mass_model not in MASS_MODELS:
            raise ValueError(f"mass_model={mass_model!r}; allowed values are {list(MASS_MODELS)}")
        self.mass_model = mass_model
        # The ground is drawn once, here, from terrain_seed alone (c2envs.terrain).
        self.ground = check_ground(floor_friction, slope, terrain, terrain_height, terrain_seed)
        asked = self.ground.arguments(default_height=MUJOCO_TERRAIN_HEIGHT)
        if asked and not self.has_ground:
            raise ValueError(
                f"{type(self).__name__} never touches its floor: the ground arguments "
                f"{sorted(asked)} do not apply to it"
            )
        self._ground_heights = self.ground.heights(MUJOCO_GRID)
        check_render_mode(kwargs.get("render_mode"))  # GLFW would abort the process
        check_v5_arguments(kwargs)  # a frame skip of 0, a NaN noise scale: before any build
        super().__init__(**kwargs)  # the v5 env; compiles the design (_compile_model)
        self._finish_morphology(
            kwargs,
            morph=morph,
            clip_morph=clip_morph,
            mass_model=mass_model,
            **asked,
        )

    # ------------------------------------------------------------------ construction
    def _finish_morphology(self, v5_kwargs: dict[str, Any], **own_kwargs: Any) -> None:
        physical = self.observation_space
        self.observation_space = Box(
            low=np.concatenate((physical.low, self.morph_space.low)),
            high=np.concatenate((physical.high, self.morph_space.high)),
            dtype=np.float64,
        )
        # Exactly the parts of the observation, in order: v5's "skipped_qpos" (qpos entries
        # left out) and its empty parts are not in it. A base that states no structure
        # (Reacher, Pusher, InvertedDoublePendulum) has one part, its whole observation.
        stated = getattr(self, "observation_structure", None)
        if not isinstance(stated, dict):
            stated = {"observation": int(np.prod(physical.shape))}
        self.observation_structure = {
            **{part: size for part, size in stated.items() if part != "skipped_qpos" and size > 0},
            "morph": len(self._morph),
        }
        # What a failing step returns if it comes before the first reset.
        self._last_valid_obs = np.zeros(self.observation_space.shape)
        self._stock_healthy_z_range = None
        if (stock_range := v5_healthy_z_range(self)) is not None:  # set by the v5 constructor
            low, high = stock_range
            self._stock_healthy_z_range = (float(low), float(high))
        if not has_display(os.environ, sys.platform):
            # What this process can render: no window without a display (check_render_mode).
            modes = [mode for mode in self.metadata["render_modes"] if mode != "human"]
            self.metadata = {**self.metadata, "render_modes": modes}
        self._track_robot(v5_kwargs)
        self._design_built()
        utils.EzPickle.__init__(self, **own_kwargs, **v5_kwargs)

    def _track_robot(self, v5_kwargs: dict[str, Any]) -> None:
        """Make the renderer's default camera a tracking camera on the robot's root body.

        Gymnasium renders offscreen frames with a free camera fixed in the world; it is left
        behind once the robot has run a few metres. MuJoCo's tracking camera keeps the
        distance, azimuth and elevation of ``default_camera_config`` and moves its look-at
        point with the robot's centre of mass (the root body's subtree). The model is not
        touched.
        """
        if "camera_id" in v5_kwargs or "camera_name" in v5_kwargs:
            return  # the user chose a camera
        renderer = self.mujoco_renderer
        config = dict(renderer.default_cam_config or {})
        if "default_camera_config" not in v5_kwargs:
            # v5's own defaults name a body for a tracking mode they never switch on.
            config.pop("trackbodyid", None)
        config.setdefault("type", mujoco.mjtCamera.mjCAMERA_TRACKING)
        config.setdefault("trackbodyid", int(_root_bodies(self.model)[0]))
        renderer.default_cam_config = config
        # camera_id None: the offscreen viewer keeps the configured camera instead of forcing
        # its free camera (camera_id -1) at every frame.
        renderer.camera_id = None

    @property
    def healthy_z_range(self) -> tuple[float, float]:
        """The torso height range of a healthy robot for the current design."""
        if self._stock_healthy_z_range is None:
            raise AttributeError(f"{type(self).__name__} has no healthy height range")
        return v5_healthy_z_range(self)

    def _design_built(self) -> None:
        """Update design-dependent constants after a (re)build (``self._lift`` is set)."""
        if self._stock_healthy_z_range is not None:
            # The v5 range is a height of the stock robot: standing (or falling) heights move
            # with the design's initial height. Gymnasium's v5 envs read it in is_healthy;
            # tests check that a design's range is the one that terminates.
            (low, high), (follow_low, follow_high) = (
                self._stock_healthy_z_range,
                self.healthy_z_follows,
            )
            set_v5_healthy_z_range(
                self,
                (
                    low + self._lift if follow_low else low,
                    high + self._lift if follow_high else high,
                ),
            )

    # ------------------------------------------------------------------ simulation
    def _compile_model(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """Compile ``self._morph`` (called by ``MujocoEnv.__init__`` and on design changes)."""
        stock = _stock_model(self.fullpath)
        bound = _bound_spec(self.fullpath, self.morph_spec)
        spec = _without_settotalmass(stock.spec)
        bound.apply(spec, self._morph)
        apply_to_spec(spec, self.ground, self._ground_heights, MUJOCO_GRID)
        model = spec.compile()
        data = mujoco.MjData(model)

        raw_mass = float(model.body_mass.sum())
        if self.mass_model == "fixed_total":
            target = stock.total_mass
        elif stock.settotalmass > 0:
            # Stock density: the stock XML's settotalmass scale, applied to this design's raw
            # mass. For the default design the target is exactly settotalmass, and
            # mj_setTotalmass + mj_setConst reproduce the stock compiled model bit for bit.
            target = stock.settotalmass * (raw_mass / stock.raw_mass)
        else:
            target = None
        if target is not None:
            mujoco.mj_setTotalmass(model, target)
        self._mass_scale = 1.0 if target is None else target / raw_mass

        # Start with the lowest point as high above the floor (and its highest bump) as the
        # stock robot's above the stock floor.
        lift = stock.clearance - _rest_clearance(model, data) + self.ground.start_height
        roots = _root_bodies(model)
        model.body_pos[roots, 2] += lift
        free = np.flatnonzero((model.jnt_type == _FREE) & np.isin(model.jnt_bodyid, roots))
        model.qpos0[model.jnt_qposadr[free] + 2] += lift
        # Height-reading slide joints keep reading the world height.
        model.qpos0[model.jnt_qposadr[list(stock.height_joints)]] += lift
        for body in spec.worldbody.bodies:
            body.pos = body.pos + np.array([0.0, 0.0, lift])
        if stock.height_joints:
            spec_joints = spec.joints  # in compiled order
            for joint in stock.height_joints:
                spec_joints[joint].ref += lift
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
        self.model, self.data = self._compile_model()
        self.init_qpos = self.data.qpos.ravel().copy()
        self.init_qvel = self.data.qvel.ravel().copy()
        self._design_built()
        # Re-point the renderer and its viewer (the one of this env's render_mode, the only
        # one env.render() opens). The viewer's MjvScene and MjrContext depend only on the
        # model's structure and assets (textures, materials), which every design of the XML
        # shares, so they are kept: re-uploading them costs ~50 ms.
        renderer = self.mujoco_renderer
        renderer.model, renderer.data = self.model, self.data
        if renderer.viewer is not None:
            renderer.viewer.model, renderer.viewer.data = self.model, self.data

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float64], dict[str, Any]]:
        """Reset; ``options={"morph": m}`` switches to design ``m`` first (it then persists)."""
        self._morph_from_reset_options(options)
        obs, info = super().reset(seed=seed, options=options)
        self._last_valid_obs = obs
        return obs, info

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float64], float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = super().step(action)
        # The hot path: step_problem's own first test inlined (one dot product of the flat
        # float64 observation _get_obs concatenates, which fails on NaN, inf and huge values)
        # and no MuJoCo warning (count_nonzero: faster than .any() on this strided view).
        if (
            abs(reward) <= ABSURD
            and float(obs @ obs) <= _ABSURD_SQUARED
            and not np.count_nonzero(self._warning_counts)
        ):
            self._last_valid_obs = obs
            return obs, reward, terminated, truncated, info
        # An inf or huge action is clipped to the control range by MuJoCo without a warning,
        # but makes the control cost, hence the reward, non-finite or absurd (step_problem).
        problem = step_problem(obs, reward)
        if np.count_nonzero(self._warning_counts) or problem is not None:
            # MuJoCo has met NaN/Inf/huge values and (for bad qpos/qvel/qacc) silently reset
            # the state to qpos0, or the step is meaningless: report the failure, repeat the
            # last valid observation and give no reward.
            info["physics_error"] = self._physics_error(action, problem)
            return self._last_valid_obs.copy(), 0.0, False, True, info
        self._last_valid_obs = obs
        return obs, reward, terminated, truncated, info

    def _extend_observation(self, obs: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.concatenate((obs, self._morph))

    def render(self) -> Any:
        viewer = self.mujoco_renderer.viewer
        if viewer is not None:
            # Gymnasium makes a viewer's OpenGL context current only when it is created; a
            # viewer of another env freed since (closed, or garbage-collected) has released
            # it, and the frame would come out black.
            viewer.make_context_current()
        return super().render()

    def close(self) -> None:
        viewer = self.mujoco_renderer.viewer
        if viewer is not None:
            # Free the viewer's OpenGL objects in its own context: freed later, by garbage
            # collection, they would be deleted in whatever context is current then, which
            # may be another env's (whose frames then come out black).
            viewer.make_context_current()
            viewer.con.free()
        super().close()

    def _physics_error(self, action: NDArray[np.float32], problem: str | None) -> str:
        warnings = self.data.warning
        reports = [
            f"MuJoCo warning {mujoco.mjtWarning(i).name} (x{warnings.number[i]}, index "
            f"{warnings.lastinfo[i]})"
            for i in np.flatnonzero(warnings.number)
        ]
        action = np.asarray(action)
        if not np.isfinite(action).all():
            reports.append(f"non-finite action {action.tolist()}")
        if problem is not None:
            reports.append(problem)
        return f"t={self.data.time:.4f}: " + ", ".join(reports)

    # ------------------------------------------------------------------ export
    def export_design(self, path: str | os.PathLike[str]) -> dict[str, Any]:
        """Write the current robot as a standalone MJCF file and describe it.

        The file compiles (``mujoco.MjModel.from_xml_path``) to the same geometry and body
        masses as the env's model: values are written at full precision, and any mass
        scaling (the stock ``settotalmass``, ``mass_model="fixed_total"``) is baked into
        explicit densities and masses.

        Returns:
            ``{"morph": {name: factor}, "segment_length_m": {name: length between the end-cap
            centres of the parameter's first capsule}, "segment_mass_kg": {name: mass of the
            body carrying that capsule}, "body_mass_kg": {body: mass}, "total_mass_kg":
            float, "path": str}``. Parameters that scale no capsule are left out of the
            segment entries; bodies without a name in the XML are labelled by the segment
            they carry, or by their id.
        """
        spec = self._design_spec.copy()
        if self._mass_scale != 1.0:
            for geom in spec.geoms:
                geom.density *= self._mass_scale
                if np.isfinite(geom.mass):
                    geom.mass *= self._mass_scale
            for body in spec.bodies:
                if body.explicitinertial:
                    body.mass *= self._mass_scale
                    body.inertia = body.inertia * self._mass_scale
                    body.fullinertia = body.fullinertia * self._mass_scale
        # Write authored values (fromto, axisangle) at full precision, not the rounded
        # compiled ones.
        spec.compiler.savecompiled = False
        spec.compiler.savecanonical = False
        path = os.fspath(path)
        with open(path, "w", encoding="utf-8") as f:
            f.write(spec.to_xml())

        model, masses = self.model, self.model.body_mass
        capsules = self.segment_geoms()
        carriers = {name: int(model.geom_bodyid[g]) for name, g in capsules.items()}
        labels = {body: name for name, body in carriers.items()}
        return {
            "morph": self.morph_dict(),
            "segment_length_m": {
                name: float(2.0 * model.geom_size[g, 1]) for name, g in capsules.items()
            },
            "segment_mass_kg": {name: float(masses[b]) for name, b in carriers.items()},
            "body_mass_kg": {
                model.body(b).name or labels.get(b, f"body_{b}"): float(masses[b])
                for b in range(1, model.nbody)
            },
            "total_mass_kg": float(masses.sum()),
            "path": path,
        }

    def segment_geoms(self) -> dict[str, int]:
        """Compiled geom id of each design parameter's first capsule (if it scales one)."""
        return _bound_spec(self.fullpath, self.morph_spec).capsule_geoms()


def _reduce_morph_env(env: MujocoMorphologyMixin) -> tuple[Any, tuple[Any, ...]]:
    # A class made by morph_env_class cannot be found by name when unpickling: rebuild it
    # from its base and spec, with the env's constructor arguments and current design (the
    # one set, built or not).
    base = type(env).__bases__[1]
    kwargs = {**ezpickle_args(env)[1], "morph": env._latest_morph().tolist()}
    return _make_from_class, (base, env.morph_spec, kwargs)


def _make_from_class(
    base: type, morph_spec: MorphSpec, kwargs: dict[str, Any]
) -> MujocoMorphologyMixin:
    return morph_env_class(base, morph_spec)(**kwargs)


@functools.cache
def morph_env_class(base: type, morph_spec: MorphSpec) -> type[MujocoMorphologyMixin]:
    """The env class ``(MujocoMorphologyMixin, base)`` with design space ``morph_spec``.

    One class per (base, spec), so instances of the same robot share a type.
    """
    name = "C2" + base.__name__
    doc = (
        f"{base.__name__} with the design parameters {list(morph_spec.names)} (made by "
        "c2envs.make_morph_env; see c2envs.morph_spec for what each one scales)."
    )
    return type(
        name,
        (MujocoMorphologyMixin, base),
        {
            "morph_spec": morph_spec,
            "__module__": __name__,
            "__qualname__": name,
            "__doc__": doc,
            "__reduce__": _reduce_morph_env,
        },
    )
