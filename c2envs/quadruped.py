"""C2Quadruped-v0: the C2 paper's four-legged robot in PyBullet, driven by a CPG."""

from __future__ import annotations

import contextlib
import ctypes
import os
import shutil
import sys
import tempfile
import weakref
from collections.abc import Iterator, Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces, utils

from c2envs._gymnasium import ezpickle_state_args
from c2envs.arguments import check_frame_skip, check_numbers, check_positive_finite, check_scale
from c2envs.cpg import CPG
from c2envs.morphology import MorphLike, MorphologyMixin
from c2envs.physics import step_problem
from c2envs.quadruped_urdf import (
    FIXED_BODY_MASS,
    JOINT_RANGE,
    LEG_NAMES,
    MORPH_NAMES,
    NOMINAL_DIMENSIONS,
    PLA_DENSITY,
    PLA_INFILL,
    SERVO_SPEED,
    SERVO_TORQUE,
    QuadrupedDimensions,
    build_urdf,
    quadruped_dimensions,
)
from c2envs.terrain import (
    QUADRUPED_GRID,
    QUADRUPED_TERRAIN_HEIGHT,
    add_bullet_terrain,
    check_ground,
    tilted_gravity,
)


@contextlib.contextmanager
def _quiet_stdio() -> Iterator[None]:
    """Silence fds 1 and 2: pybullet prints its build line to stderr at import and
    ``argv[0]=`` to stdout (C stdio, flushed here before the fds come back) at connect."""
    for stream in (sys.stdout, sys.stderr):
        if stream is not None:
            stream.flush()
    try:
        saved = (os.dup(1), os.dup(2))
    except OSError:  # fd 1 or 2 closed: nothing to silence
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        with contextlib.suppress(OSError, AttributeError, TypeError):  # no libc lookup
            ctypes.CDLL(None).fflush(None)
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


with _quiet_stdio():
    import pybullet as p
import pybullet_data  # noqa: E402  (after the quiet pybullet import)
from pybullet_utils import bullet_client  # noqa: E402


def _release(client: bullet_client.BulletClient, tmpdir: str) -> None:
    """Disconnect an env's PyBullet client and remove its URDF folder.

    Left to itself, a client still connected at interpreter exit disconnects in its
    ``__del__`` after pybullet's module is torn down, which prints a ``TypeError``.
    """
    with contextlib.suppress(p.error):  # the physics server may be gone already
        client.disconnect()
    shutil.rmtree(tmpdir, ignore_errors=True)


# Phase offsets in action units (offset = pi * action), legs LF, RF, LH, RH.
GAITS: dict[str, np.ndarray] = {
    # four-beat lateral sequence LF, RH, RF, LH at quarter periods
    "walk": np.array([0.0, 1.0, -0.5, 0.5]),
    # diagonal pairs (LF, RH) and (RF, LH) in phase, the pairs in anti-phase
    "trot": np.array([0.0, 1.0, 1.0, 0.0]),
    # lateral pairs (LF, LH) and (RF, RH) in phase, the pairs in anti-phase
    "pace": np.array([0.0, 1.0, 0.0, 1.0]),
    # front pair against rear pair
    "bound": np.array([0.0, 0.0, 1.0, 1.0]),
}
for _gait in GAITS.values():
    _gait.setflags(write=False)


# The state the env computes (the paper's 40 numbers, then the design); the observation
# options leave out or add to it (``observation_structure``).
FULL_STRUCTURE: dict[str, int] = {
    "body_pos": 3,
    "body_rpy": 3,
    "body_linvel": 3,
    "body_angvel": 3,
    "joint_pos": 4,
    "joint_vel": 4,
    "joint_pos_history": 8,
    "joint_vel_history": 8,
    "prev_action": 4,
    "morph": len(MORPH_NAMES),
}
_OFFSETS = dict(
    zip(FULL_STRUCTURE, np.cumsum([0, *FULL_STRUCTURE.values()]).tolist(), strict=False)
)
_VELOCITY_SLICES = tuple(
    slice(_OFFSETS[name], _OFFSETS[name] + FULL_STRUCTURE[name])
    for name in ("joint_vel", "joint_vel_history")
)


class C2QuadrupedEnv(MorphologyMixin, gym.Env, utils.EzPickle):
    r"""
    ## Description
    The four-legged robot of the C2 paper (appendix "Physical Experiment Details"): a 3D-printed
    PLA box body and four cylindrical legs, each on one MG90S hip servo turning about the
    body's lateral (y) axis. A central pattern generator (:class:`c2envs.cpg.CPG`, Eqs. 17-21
    of the paper) runs inside the env at the physics rate and commands the servo positions;
    the agent chooses the four CPG phase offsets, i.e. the gait. The goal is to move forward
    (+x) as fast as possible. The URDF is generated with yourdfpy for each design and loaded
    into a private PyBullet client (``DIRECT`` mode, so several envs can share a process).

    Legs are ordered as in the paper: left front (LF), right front (RF), left rear (LH),
    right rear (RH). :data:`GAITS` holds actions for the walk, trot, pace and bound gaits.
    The phase offsets steer: they set forward speed and yaw rate.

    Measurements and experiments on this env, with the commands that reproduce them (servo
    tracking, steering, why long rear legs walked backwards, friction and tipping, the design
    grid, what TD3 and the co-design loop learn and which settings help) are in
    ``benchmarks/results/quadruped_fidelity/README.md``.

    ## Default robot (design all ones)
    | Part | Size (m) | Mass (kg) |
    |------|----------|-----------|
    | body box (L x W x H) | 0.16 x 0.08 x 0.03 | 0.0952 PLA + 0.1066 fixed = 0.2018 |
    | each leg (length, radius) | 0.08, 0.008 | 0.0040 |
    | whole robot | standing height 0.08 | 0.2178 |

    PLA (1240 kg/m^3) at an effective fill of 20 % (``infill``), i.e. 248 kg/m^3: a 2 mm-walled
    hollow box of the default body size weighs about the same as the 20 %-filled solid. The
    fixed mass lumped into the body is four MG90S servos (4 x 13.4 g), an Arduino Nano
    (ATmega328, 7 g), two 14500 cells (2 x 20 g) and two SX1308 boost converters (2 x 3 g):
    0.1066 kg. The body inertia is that of a uniform solid box of the whole body mass; legs use
    the solid-cylinder formula. Hip axes sit at mid-height of the body, at
    ``x = +-(L/2 - r)``, ``y = +-(W/2 + r)``; the joint axis is -y on all four legs, so a
    positive hip angle swings the foot forwards on every leg, and the CPG's offset X has the
    same sign on every leg.

    Servo model: PyBullet ``POSITION_CONTROL`` with ``force`` = stall torque 0.22 N m
    (MG90S: 2.0-2.8 kg cm), ``maxVelocity`` = 10.5 rad/s (0.1 s / 60 deg) and a proportional
    gain of ``servo_position_gain`` (200 1/s: desired joint speed per rad of error), hip range
    +-90 deg. The CPG's commanded peak speed ``2 pi f R`` = 25 rad/s exceeds the servo's
    10.5 rad/s, so the legs do not reach the commanded amplitude R = 0.4 rad: they swing by
    about the slew-rate bound ``speed / (4 f)`` = 0.26 rad. With ``servo_speed=100`` the full
    0.4 rad is reached.

    ## Hip neutral
    A leg is a rigid pendulum without a knee, so the direction of travel follows the sign of
    the legs' mean angle from the world vertical, which the hip zero and the body's pitch set
    (the findings: with the paper's zero, designs with longer rear legs walked backwards).
    ``hip_neutral="level"`` (default) gives the hip zero of a robot assembled upright: the CPG
    swings every hip about a neutral angle equal to the design's rest pitch ``asin((l_rear -
    l_front) / s)`` (``s`` the hip spacing), so the legs stand vertical and X = 0.04 rad means
    0.04 rad ahead of the vertical on every design. The default design (pitch 0) is unchanged.
    The neutral is clipped to ``+-(joint_range - |X| - R)`` (1.13 rad) so that the swing stays
    inside the joint range. ``hip_neutral=0.0`` is the paper's CPG as written; any other
    angle (rad) is a fixed neutral for every design.

    ## Rates
    Physics at 500 Hz (``physics_dt`` = 2 ms) with the CPG integrated at the same rate;
    control at 100 Hz (``frame_skip`` = 5, ``dt`` = 10 ms), so an action holds for 5 physics
    steps, a 10 Hz CPG period spans 10 control steps and a 1000-step episode lasts 10 s.

    ## Action Space
    ``Box(-1, 1, (4,), float32)``: normalised CPG phase offsets; ``varphi_i = pi * a_i`` (rad),
    and the pairwise biases of Eq. 21 are ``varphi_ij = varphi_j - varphi_i``. Values outside
    [-1, 1] are clipped; -1 and 1 give the same gait. The CPG uses the paper's linear
    coupling, which locks to any commanded offsets from any state (see :mod:`c2envs.cpg`);
    with it an action that jumps across +-1 (``varphi`` to about ``varphi - 2 pi``: the same
    gait) makes that oscillator slip a full cycle, briefly at up to 7x its normal speed.
    ``unwrap_offsets=True`` takes each new offset as the representative (modulo 2 pi) nearest
    the current one instead, so that crossing +-1 changes the gait smoothly (constant actions
    are not affected). It is off by default (short TD3 runs did worse with it, see the
    findings).
    ``zero_action_gait`` names the gait of :data:`GAITS` that the zero action holds,
    ``varphi_i = pi (a_i + g_i)``: a policy then learns a correction to that gait, as residual
    CPG controllers do. It moves where in the box each gait lies, and with it what the action
    cost ``||a||^2`` prefers (gaits near ``g``); the reachable gaits are the same. The default,
    ``None``, is the paper's ``varphi_i = pi a_i``, whose zero action moves all four legs in
    phase. ``gait_action(gait)`` gives the action that holds a gait in either parametrisation.

    | Num | Action | Leg |
    |-----|--------|-----|
    | 0 | phase offset / pi | left front |
    | 1 | phase offset / pi | right front |
    | 2 | phase offset / pi | left rear |
    | 3 | phase offset / pi | right rear |

    ## Observation Space
    46 numbers (float64): the paper's 40-number state, then the design. Names and lengths are
    in ``observation_structure``.

    | Slice | Name | Observation | Unit |
    |-------|------|-------------|------|
    | 0:3 | body_pos | body position x, y, z (world) | m |
    | 3:6 | body_rpy | body roll, pitch, yaw | rad |
    | 6:9 | body_linvel | body linear velocity (world frame) | m/s |
    | 9:12 | body_angvel | body angular velocity (world frame) | rad/s |
    | 12:16 | joint_pos | hip angles LF, RF, LH, RH | rad |
    | 16:20 | joint_vel | hip angular velocities | rad/s |
    | 20:28 | joint_pos_history | hip angles 1 and 2 control steps ago | rad |
    | 28:36 | joint_vel_history | hip velocities 1 and 2 control steps ago | rad/s |
    | 36:40 | prev_action | the action just applied (clipped) | - |
    | 40:46 | morph | the design (scale factors) | - |

    At reset the histories repeat the initial joint state and ``prev_action`` is zero.

    Three options change what the agent sees, never the simulation or the reward (all off by
    default, which is the paper's state; their effect on TD3 is in the findings):

    - ``normalize_joint_velocities=True`` divides ``joint_vel`` and ``joint_vel_history`` by
      the servo speed of the body built (``servo_speed``, or the chosen servo's where a design
      chooses it, e.g. ``C2QuadrupedMixed-v0``), which bounds them, so they lie in about [-1, 1] (unscaled they are square
      waves of +-10.5 rad/s that dominate a new network's first layer).
    - ``exclude_current_positions_from_observation=True`` leaves out the body's world x and y
      (44 numbers; ``observation_structure`` starts with ``body_z``), as Gymnasium's MuJoCo
      envs do by default: the reward does not depend on them.
    - ``include_cpg_state_in_observation=True`` adds the CPG's hidden state before the design
      (58 numbers): ``cpg_phase``, cos and sin of the four oscillator phases, and
      ``cpg_lock_error``, each oscillator's distance (rad, unwrapped, about the mean) from its
      commanded place, which the linear coupling closes; 2 pi there is a slip under way.

    ## Rewards
    ``r_t = (x_{t+1} - x_t) / alpha_1 - alpha_2 ||a_t||^2 + alpha_3`` (paper), with ``x`` the
    body's x position and ``a_t`` the clipped action. The defaults put a good walk at the
    paper's scale (its table: 5000-8600 per 1000-step episode for trained quadrupeds):
    ``alpha_1`` = 1 ms, a tenth of ``dt``, so the first term is 10 x the forward velocity in
    m/s; ``alpha_2`` = 0.1, the same weight relative to it as 0.01 against the velocity:
    phase offsets cost no energy, so the term (at most 0.4 per step) only prefers small
    offsets among equivalent ones (shifting all four by the same angle gives the same gait);
    ``alpha_3`` = 1 per step, a bonus for staying up worth 0.1 m/s of forward speed, so that
    an early end forfeits something even for a design that barely moves. On the default
    design a walk at 0.7 m/s then earns about 8000 per episode, the classic walk about 4000
    and trotting in place about 850. The physical scale, reward = forward velocity in m/s
    minus a small action cost, is ``alpha_1 = dt``, ``alpha_2 = 0.01``, ``alpha_3 = 0`` (the
    defaults before issue 12). ``info`` carries ``reward_forward``, ``reward_ctrl``,
    ``reward_constant``, ``x_position``, ``y_position`` and ``x_velocity``.

    ## Starting State
    The rest posture: body at the origin, pitched by the design's rest pitch ``pitch_0``
    (``rest_pitch``: all four feet level with every hip at the neutral angle
    ``hip_neutral_angle``; 0 when front and rear legs are equal), its lowest point (body
    corner or foot rim) ``spawn_clearance`` above the floor, so no design starts inside it;
    hip angles the neutral angle plus, like the velocities, noise uniform in
    +-``reset_noise_scale`` (drawn from ``self.np_random``). The CPG starts at phase 0,
    amplitude 0 and offset 0, so the first commands are the neutral angle and the amplitude
    ramps up within about 0.2 s.

    ## Episode End
    Terminated when the body flips, ``|roll| > max_tilt`` or ``|pitch - pitch_0| > max_tilt``
    (default 1.0 rad, ``pitch_0`` the rest pitch), or falls, body centre ``z < H/2 +
    fall_height_fraction * min(l_front, l_rear)`` (default fraction 0.5: 0.055 m for the
    default robot, standing at 0.08 m).
    Truncated after 1000 steps (registration), or at once with ``info["physics_error"]`` when
    the simulation state, the observation or the reward is non-finite or absurd
    (:func:`c2envs.physics.step_problem`; the last valid observation is returned; the next
    reset rebuilds the simulation).

    ## Design Parameters
    Scale factors in [0.5, 1.5] of the nominal dimensions (``nominal_dimensions``); left and
    right legs stay equal; the body height (0.03 m) is not scaled.

    | Num | Name | Meaning | Bounds | Default (m) |
    |-----|------|---------|--------|-------------|
    | 0 | body_length | body box length (x) | [0.5, 1.5] | 0.16 |
    | 1 | body_width | body box width (y) | [0.5, 1.5] | 0.08 |
    | 2 | front_leg_length | front leg cylinder length | [0.5, 1.5] | 0.08 |
    | 3 | front_leg_radius | front leg cylinder radius | [0.5, 1.5] | 0.008 |
    | 4 | rear_leg_length | rear leg cylinder length | [0.5, 1.5] | 0.08 |
    | 5 | rear_leg_radius | rear leg cylinder radius | [0.5, 1.5] | 0.008 |

    ``export_design(path)`` writes the current URDF (the file the env loads) and returns
    ``{"morph": {name: factor}, "dimensions_m": {...}, "link_mass_kg": {link: mass},
    "fixed_mass_kg": float, "total_mass_kg": float, "path": str}``.

    ## Arguments
    | Argument | Default | Meaning |
    |----------|---------|---------|
    | morph | ones | initial design (array-like or partial dict) |
    | clip_morph | False | clip out-of-range designs instead of raising |
    | render_mode | None | None or "rgb_array" (PyBullet tiny renderer, headless) |
    | physics_dt | 0.002 | physics (and CPG) step, s (finite, > 0) |
    | frame_skip | 5 | physics steps per action (an integer >= 1) |
    | nominal_dimensions | see table | sizes at scale 1 plus body_height, m |
    | material_density | 1240.0 | PLA density, kg/m^3 |
    | infill | 0.2 | effective fill fraction of the printed parts |
    | fixed_body_mass | 0.1066 | servos and electronics lumped into the body, kg |
    | servo_torque | 0.22 | servo stall torque, N m |
    | servo_speed | 10.5 | servo speed limit, rad/s |
    | servo_position_gain | 200.0 | desired joint speed per rad of position error, 1/s |
    | joint_range | pi/2 | symmetric hip limit, rad |
    | lateral_friction | 0.5 | friction coefficient of the robot's links (floor: 1.0) |
    | cpg_frequency | 10.0 | CPG frequency f, Hz |
    | cpg_amplitude | 0.4 | CPG amplitude R, rad |
    | cpg_offset | 0.04 | CPG offset X, rad |
    | cpg_a_r | 20.0 | amplitude gain a_r, 1/s |
    | cpg_a_x | 20.0 | offset gain a_x, 1/s |
    | cpg_coupling | 20.0 | coupling weight mu between distinct oscillators, 1/s |
    | hip_neutral | "level" | hip angle the CPG swings about: "level" (legs vertical at the
    design's rest pitch) or a fixed angle in rad (0.0: the paper's Eq. 20 as written) |
    | unwrap_offsets | False | pass each offset modulo 2 pi nearest the current one instead
    of ``varphi = pi a`` (with which crossing +-1 slips a cycle) |
    | zero_action_gait | None | name of the gait (:data:`GAITS`) the zero action holds,
    ``varphi = pi (a + GAITS[name])``; None: the paper's ``varphi = pi a`` |
    | exclude_current_positions_from_observation | False | leave the body's x, y out of the
    observation (44 numbers) |
    | normalize_joint_velocities | False | hip velocities (and history) divided by
    ``servo_speed`` in the observation |
    | include_cpg_state_in_observation | False | add the CPG phases (cos, sin) and lock
    errors before the design (12 more numbers) |
    | alpha_1 | 0.001 | divisor of the forward progress, s |
    | alpha_2 | 0.1 | weight of the action cost |
    | alpha_3 | 1.0 | constant reward per step |
    | max_tilt | 1.0 | flip threshold on roll and pitch deviation, rad |
    | fall_height_fraction | 0.5 | fall threshold, fraction of the shorter leg above H/2 |
    | spawn_clearance | 0.01 | initial gap under the robot's lowest point, m |
    | reset_noise_scale | 0.05 | initial hip angle (rad) and velocity (rad/s) noise (finite, >= 0) |
    | width, height | 320, 240 | rendered frame size, pixels |
    | camera_distance, camera_yaw, camera_pitch | 0.6, 50.0, -25.0 | tracking camera (m, deg) |
    | floor_friction | None | the floor's lateral friction in [0, 10] (None: plane.urdf's
    1.0); PyBullet multiplies it by ``lateral_friction`` (:mod:`c2envs.terrain`) |
    | slope | 0.0 | ground slope, degrees in [-45, 45], > 0 uphill in +x (gravity is tilted) |
    | terrain | "flat" | "flat" or "rough": a seeded random heightfield on the floor (8 m x 2 m
    from x = -1 m, a point every 5 cm) |
    | terrain_height | 0.01 | highest bump of "rough", m, in (0, 1]; the robot spawns that
    much higher |
    | terrain_seed | 0 | which rough ground, in [0, 2**32 - 1]: drawn once when the env is
    built, the same at every reset and design |
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}
    design_file_suffix = ".urdf"  # what export_design writes

    def __init__(
        self,
        morph: MorphLike | None = None,
        *,
        clip_morph: bool = False,
        render_mode: str | None = None,
        physics_dt: float = 0.002,
        frame_skip: int = 5,
        nominal_dimensions: Mapping[str, float] = NOMINAL_DIMENSIONS,
        material_density: float = PLA_DENSITY,
        infill: float = PLA_INFILL,
        fixed_body_mass: float = FIXED_BODY_MASS,
        servo_torque: float = SERVO_TORQUE,
        servo_speed: float = SERVO_SPEED,
        servo_position_gain: float = 200.0,
        joint_range: float = JOINT_RANGE,
        lateral_friction: float = 0.5,
        cpg_frequency: float = 10.0,
        cpg_amplitude: float = 0.4,
        cpg_offset: float = 0.04,
        cpg_a_r: float = 20.0,
        cpg_a_x: float = 20.0,
        cpg_coupling: float = 20.0,
        hip_neutral: float | str = "level",
        unwrap_offsets: bool = False,
        zero_action_gait: str | None = None,
        exclude_current_positions_from_observation: bool = False,
        normalize_joint_velocities: bool = False,
        include_cpg_state_in_observation: bool = False,
        alpha_1: float = 0.001,
        alpha_2: float = 0.1,
        alpha_3: float = 1.0,
        max_tilt: float = 1.0,
        fall_height_fraction: float = 0.5,
        spawn_clearance: float = 0.01,
        reset_noise_scale: float = 0.05,
        width: int = 320,
        height: int = 240,
        camera_distance: float = 0.6,
        camera_yaw: float = 50.0,
        camera_pitch: float = -25.0,
        floor_friction: float | None = None,
        slope: float = 0.0,
        terrain: str = "flat",
        terrain_height: float = QUADRUPED_TERRAIN_HEIGHT,
        terrain_seed: int = 0,
    ) -> None:
        # Pickling and deepcopy rebuild the env from these (see __getstate__).
        arguments = {k: v for k, v in locals().items() if k != "self"}
        utils.EzPickle.__init__(self, **arguments)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        # Before anything is built: a frame skip of 0 divides by zero, -1 never advances.
        check_frame_skip(frame_skip)
        check_positive_finite(physics_dt, "physics_dt")
        check_scale(reset_noise_scale)
        # The ground is drawn once, here, from terrain_seed alone (c2envs.terrain).
        self.ground = check_ground(floor_friction, slope, terrain, terrain_height, terrain_seed)
        check_numbers(arguments, finite=False)
        self._ground_heights = self.ground.heights(QUADRUPED_GRID)
        missing = {*MORPH_NAMES, "body_height"} - set(nominal_dimensions)
        if missing:
            raise ValueError(f"nominal_dimensions lacks {sorted(missing)}")
        self._init_morphology(MORPH_NAMES, morph, clip_morph=clip_morph)
        self.render_mode = render_mode
        self.physics_dt = float(physics_dt)
        self.frame_skip = int(frame_skip)
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.dt))}
        self._nominal = dict(nominal_dimensions)
        self._mass_model = {
            "material_density": material_density,
            "infill": infill,
            "fixed_body_mass": fixed_body_mass,
            "servo_torque": servo_torque,
            "servo_speed": servo_speed,
            "joint_range": joint_range,
        }
        # PyBullet's motor asks for joint speed kp * error / dt, so kp = gain * dt.
        self._servo_kp = servo_position_gain * self.physics_dt
        self._lateral_friction = lateral_friction
        self.hip_neutral = self._check_hip_neutral(hip_neutral, joint_range)
        self.unwrap_offsets = bool(unwrap_offsets)
        self.zero_action_gait = zero_action_gait
        # The gait the zero action holds (phase offsets / pi): varphi = pi (a + origin).
        self._action_origin = self._check_zero_action_gait(zero_action_gait)
        self.exclude_current_positions_from_observation = bool(
            exclude_current_positions_from_observation
        )
        self.normalize_joint_velocities = bool(normalize_joint_velocities)
        self.include_cpg_state_in_observation = bool(include_cpg_state_in_observation)
        self._servo_speed = float(servo_speed)  # the built body's (a design may choose its servo)
        # "level" tilts the legs by at most what leaves the CPG's swing inside the joint range.
        self._max_level_pitch = max(0.0, joint_range - abs(cpg_offset) - abs(cpg_amplitude))
        self._cpg = CPG(
            num_oscillators=4,
            frequency=cpg_frequency,
            amplitude=cpg_amplitude,
            offset=cpg_offset,
            a_r=cpg_a_r,
            a_x=cpg_a_x,
            coupling=cpg_coupling,
        )
        self.alpha_1 = float(alpha_1)
        self.alpha_2 = float(alpha_2)
        self.alpha_3 = float(alpha_3)
        self.max_tilt = float(max_tilt)
        self.fall_height_fraction = float(fall_height_fraction)
        self.spawn_clearance = float(spawn_clearance)
        self.reset_noise_scale = float(reset_noise_scale)
        self.width, self.height = int(width), int(height)
        self._camera = (float(camera_distance), float(camera_yaw), float(camera_pitch))

        self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        head, tail = dict(list(FULL_STRUCTURE.items())[:-1]), {"morph": FULL_STRUCTURE["morph"]}
        if self.exclude_current_positions_from_observation:
            head = {"body_z": 1, **{k: v for k, v in head.items() if k != "body_pos"}}
        if self.include_cpg_state_in_observation:
            head = {**head, "cpg_phase": 8, "cpg_lock_error": 4}
        self.observation_structure: dict[str, int] = {**head, **tail}
        n_phys = sum(self.observation_structure.values()) - len(MORPH_NAMES)
        self.observation_space = spaces.Box(
            low=np.concatenate([np.full(n_phys, -np.inf), self.morph_space.low]),
            high=np.concatenate([np.full(n_phys, np.inf), self.morph_space.high]),
            dtype=np.float64,
        )

        self._tmpdir = tempfile.mkdtemp(prefix="c2quadruped_")
        self._urdf_path = os.path.join(self._tmpdir, "quadruped.urdf")
        with _quiet_stdio():
            self._bullet = bullet_client.BulletClient(connection_mode=p.DIRECT)
        # Runs once: at close(), when the env is collected, or at interpreter exit.
        self._finalizer = weakref.finalize(self, _release, self._bullet, self._tmpdir)
        self._build_simulation()

        self._prev_action = np.zeros(4)
        self._joint_pos_hist = np.zeros((2, 4))
        self._joint_vel_hist = np.zeros((2, 4))
        # The full state, whatever the observation leaves out (step reads x and q).
        self._last_valid_obs = np.zeros(sum(FULL_STRUCTURE.values()))

    @staticmethod
    def _check_hip_neutral(value: float | str, joint_range: float) -> float | str:
        if isinstance(value, str) and value == "level":
            return value
        try:
            angle = float(value)
        except (TypeError, ValueError):
            angle = np.nan
        if not (np.isfinite(angle) and abs(angle) < joint_range):
            raise ValueError(
                f"hip_neutral must be 'level' or an angle in (-{joint_range:.3f}, "
                f"{joint_range:.3f}) rad (joint_range), got {value!r}"
            )
        return angle

    @staticmethod
    def _check_zero_action_gait(value: str | None) -> np.ndarray:
        if value is None:
            return np.zeros(4)
        if not isinstance(value, str) or value not in GAITS:
            raise ValueError(
                f"zero_action_gait must be None or one of {sorted(GAITS)}, got {value!r}"
            )
        return GAITS[value].astype(np.float64)

    def gait_action(self, gait: str | np.ndarray) -> np.ndarray:
        """The action (float32, in (-1, 1]) that holds ``gait`` in this env's parametrisation.

        Args:
            gait: a name of :data:`GAITS`, or four phase offsets in action units (offset / pi)
                as in :data:`GAITS`.
        """
        if isinstance(gait, str):
            if gait not in GAITS:
                raise ValueError(f"gait must be one of {sorted(GAITS)} or 4 offsets, got {gait!r}")
            gait = GAITS[gait]
        offsets = np.asarray(gait, dtype=np.float64)
        if offsets.shape != (4,) or not np.all(np.isfinite(offsets)):
            raise ValueError(f"gait must be 4 finite phase offsets / pi, got {gait!r}")
        # Offsets that differ by 2 (i.e. 2 pi) are one gait: take the representative in (-1, 1],
        # so that GAITS' own entries (walk has a 1) come back unchanged in the default env.
        action = 1.0 - np.mod(1.0 - (offsets - self._action_origin), 2.0)
        return action.astype(self.action_space.dtype)

    def __setstate__(self, state: dict[str, Any]) -> None:
        # EzPickle's own __setstate__ builds a temporary env and takes over its attributes;
        # that env's finalizer would then disconnect the client and remove the folder the
        # copy inherited. Building the copy in place gives it its own.
        args, kwargs = ezpickle_state_args(state)
        self.__init__(*args, **kwargs)

    # ------------------------------------------------------------------ properties
    @property
    def dt(self) -> float:
        """Control period, s."""
        return self.physics_dt * self.frame_skip

    @property
    def dimensions(self) -> QuadrupedDimensions:
        """Physical dimensions and masses of the current design."""
        return quadruped_dimensions(self._morph, self._nominal, **self._mass_model)

    @property
    def rest_pitch(self) -> float:
        """Body pitch (rad, positive nose down) of the current design's rest posture."""
        return self._rest_pitch

    @property
    def hip_neutral_angle(self) -> float:
        """Hip angle (rad) about which the CPG swings the legs for the current design."""
        return self._neutral

    @property
    def cpg(self) -> CPG:
        """The env's CPG (its state is reset with the env)."""
        return self._cpg

    # ------------------------------------------------------------------ simulation
    def _apply_morph(self) -> None:
        self._build_simulation()

    def _build_simulation(self) -> None:
        """(Re)create floor and robot for ``self._morph``; save the spawn state."""
        dims = self.dimensions
        with open(self._urdf_path, "wb") as f:
            f.write(build_urdf(dims).write_xml_string())
        bc = self._bullet
        bc.resetSimulation()
        bc.setGravity(*tilted_gravity((0.0, 0.0, -9.81), self.ground.slope))
        bc.setPhysicsEngineParameter(fixedTimeStep=self.physics_dt, numSubSteps=0)
        # The floor may come from PyBullet's file cache (its mesh is the slow part of a
        # rebuild); the robot must not, since every design reuses the same URDF path.
        bc.setPhysicsEngineParameter(enableFileCaching=1)
        self._floor = bc.loadURDF(os.path.join(pybullet_data.getDataPath(), "plane.urdf"))
        bc.setPhysicsEngineParameter(enableFileCaching=0)
        floor = [self._floor]
        if self.ground.rough:
            floor.append(add_bullet_terrain(bc, self._ground_heights, QUADRUPED_GRID))
        if self.ground.floor_friction is not None or self.ground.rough:
            # plane.urdf's own lateral friction is 1.0; a new body's would be Bullet's 0.5.
            friction = 1.0 if self.ground.floor_friction is None else self.ground.floor_friction
            for body in floor:
                bc.changeDynamics(body, -1, lateralFriction=friction)
        # Rest posture: hips at the neutral angle, body pitched so that all feet are level.
        if self.hip_neutral == "level":
            self._rest_pitch = dims.level_pitch(self._max_level_pitch)
            self._neutral = self._rest_pitch
        else:
            self._neutral = float(self.hip_neutral)
            self._rest_pitch = dims.rest_pitch(self._neutral)
        self._cpg.neutral = self._neutral
        # Spawn in the rest posture with the lowest point just above the floor.
        self._spawn_z = (
            dims.lowest_point(self._rest_pitch, self._neutral)
            + self.spawn_clearance
            + self.ground.start_height  # above the highest bump
        )
        self._robot = bc.loadURDF(
            self._urdf_path,
            basePosition=[0.0, 0.0, self._spawn_z],
            baseOrientation=bc.getQuaternionFromEuler([0.0, self._rest_pitch, 0.0]),
            flags=p.URDF_USE_INERTIA_FROM_FILE | p.URDF_USE_IMPLICIT_CYLINDER,
        )
        for link in range(-1, 4):
            bc.changeDynamics(self._robot, link, lateralFriction=self._lateral_friction)
        self._fall_z = dims.body_height / 2 + self.fall_height_fraction * min(
            dims.front_leg_length, dims.rear_leg_length
        )
        self._state_id = bc.saveState()
        self._sim_broken = False
        # Bound once: BulletClient builds a new partial on every attribute access.
        self._step_simulation = bc.stepSimulation
        self._motor = bc.setJointMotorControl2
        self._motor_args = {
            "controlMode": p.POSITION_CONTROL,
            "force": dims.servo_torque,
            "maxVelocity": dims.servo_speed,
            "positionGain": self._servo_kp,
            "velocityGain": 1.0,
        }
        self._servo_speed = dims.servo_speed

    def _read_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Body pose, body velocity, joint positions and joint velocities."""
        bc = self._bullet
        pos, quat = bc.getBasePositionAndOrientation(self._robot)
        linvel, angvel = bc.getBaseVelocity(self._robot)
        joints = bc.getJointStates(self._robot, range(4))
        pose = np.array([*pos, *bc.getEulerFromQuaternion(quat)])
        vel = np.array([*linvel, *angvel])
        q = np.array([j[0] for j in joints])
        qd = np.array([j[1] for j in joints])
        return pose, vel, q, qd

    def _get_obs(
        self, pose: np.ndarray, vel: np.ndarray, q: np.ndarray, qd: np.ndarray
    ) -> np.ndarray:
        return np.concatenate(
            [
                pose,
                vel,
                q,
                qd,
                self._joint_pos_hist.ravel(),
                self._joint_vel_hist.ravel(),
                self._prev_action,
                self._morph,
            ]
        )

    def _observe(self, full: np.ndarray) -> np.ndarray:
        """The observation (a copy) from the full state (:data:`FULL_STRUCTURE`)."""
        obs = full.copy()
        if self.normalize_joint_velocities:
            for velocities in _VELOCITY_SLICES:
                obs[velocities] /= self._servo_speed
        if self.include_cpg_state_in_observation:
            cpg = self._cpg
            # How far each oscillator is from its commanded place (rad, unwrapped: the linear
            # coupling closes it, so 2 pi here is a pending slip), about the common mean.
            psi = cpg.phase - cpg.varphi
            obs = np.concatenate(
                [obs[:-6], np.cos(cpg.phase), np.sin(cpg.phase), psi - psi.mean(), obs[-6:]]
            )
        if self.exclude_current_positions_from_observation:
            obs = obs[2:]
        return obs

    # ------------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        self._morph_from_reset_options(options)
        super().reset(seed=seed)
        if self._sim_broken:
            self._build_simulation()
        bc = self._bullet
        bc.restoreState(self._state_id)
        s = self.reset_noise_scale
        q0 = self._neutral + self.np_random.uniform(-s, s, size=4)
        qd0 = self.np_random.uniform(-s, s, size=4)
        for j in range(4):
            bc.resetJointState(self._robot, j, q0[j], qd0[j])
        self._cpg.reset()
        self._prev_action = np.zeros(4)
        pose, vel, q, qd = self._read_state()
        self._joint_pos_hist = np.stack([q, q])
        self._joint_vel_hist = np.stack([qd, qd])
        self._last_valid_obs = self._get_obs(pose, vel, q, qd)
        return self._observe(self._last_valid_obs), {"x_position": pose[0], "y_position": pose[1]}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64).reshape(4)
        if not np.all(np.isfinite(a)):
            return self._physics_error("non-finite action")
        a = np.clip(a, -1.0, 1.0)
        x_before = self._last_valid_obs[0]
        q_prev, qd_prev = self._last_valid_obs[12:16], self._last_valid_obs[16:20]
        # Offsets varphi and varphi + 2 pi are one gait, but the CPG's linear coupling makes an
        # oscillator slip a full cycle to go from one to the other; the representative nearest
        # the current command avoids that.
        varphi = np.pi * (a + self._action_origin)
        if self.unwrap_offsets:
            varphi -= 2.0 * np.pi * np.round((varphi - self._cpg.varphi) / (2.0 * np.pi))
        self._cpg.set_phase_offsets(varphi)
        try:
            for _ in range(self.frame_skip):
                theta = self._cpg.step(self.physics_dt)
                for j in range(4):
                    self._motor(self._robot, j, targetPosition=theta[j], **self._motor_args)
                self._step_simulation()
            pose, vel, q, qd = self._read_state()
        except p.error as exc:  # e.g. the physics server went away
            return self._physics_error(f"pybullet error: {exc}")
        if not all(np.isfinite(arr).all() for arr in (pose, vel, q, qd)):
            return self._physics_error("non-finite simulation state")

        self._joint_pos_hist = np.stack([q_prev, self._joint_pos_hist[0]])
        self._joint_vel_hist = np.stack([qd_prev, self._joint_vel_hist[0]])
        self._prev_action = a
        obs = self._get_obs(pose, vel, q, qd)

        forward = (pose[0] - x_before) / self.alpha_1
        ctrl = -self.alpha_2 * float(a @ a)
        reward = forward + ctrl + self.alpha_3
        roll, pitch = pose[3], pose[4]
        terminated = bool(
            abs(roll) > self.max_tilt
            or abs(pitch - self._rest_pitch) > self.max_tilt
            or pose[2] < self._fall_z
        )
        info = {
            "x_position": pose[0],
            "y_position": pose[1],
            "x_velocity": (pose[0] - x_before) / self.dt,
            "reward_forward": forward,
            "reward_ctrl": ctrl,
            "reward_constant": self.alpha_3,
        }
        problem = step_problem(obs, reward)
        if problem is not None:  # the rule of every c2envs env
            return self._physics_error(problem)
        self._last_valid_obs = obs
        return self._observe(obs), float(reward), terminated, False, info

    def _physics_error(self, message: str) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self._sim_broken = True
        return self._observe(self._last_valid_obs), 0.0, False, True, {"physics_error": message}

    def contact_forces(self) -> np.ndarray:
        """Force of the floor on each part (world frame, N) at the last physics step, normal
        plus friction summed over contact points: shape ``(5, 3)``, rows body, LF, RF, LH,
        RH. Zero rows are parts in the air."""
        forces = np.zeros((5, 3))
        for c in self._bullet.getContactPoints(self._robot, self._floor):
            # c[7]: normal on the floor pointing at the robot; the friction directions are
            # those of the force on the floor, hence the minus signs.
            forces[c[3] + 1] += (
                c[9] * np.asarray(c[7]) - c[10] * np.asarray(c[11]) - c[12] * np.asarray(c[13])
            )
        return forces

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        bc = self._bullet
        target, _ = bc.getBasePositionAndOrientation(self._robot)
        distance, yaw, pitch = self._camera
        view = bc.computeViewMatrixFromYawPitchRoll(target, distance, yaw, pitch, 0.0, 2)
        proj = bc.computeProjectionMatrixFOV(60.0, self.width / self.height, 0.01, 20.0)
        _, _, rgba, _, _ = bc.getCameraImage(
            self.width, self.height, view, proj, renderer=p.ER_TINY_RENDERER
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(self.height, self.width, 4)[..., :3]

    def close(self) -> None:
        self._finalizer()  # a no-op once it has run

    # ------------------------------------------------------------------ design export
    def export_design(self, path: str | os.PathLike[str]) -> dict[str, Any]:
        """Write the current robot's URDF to ``path``; return design, sizes (m), masses (kg)."""
        dims = self.dimensions
        path = os.fspath(path)
        with open(path, "wb") as f:
            f.write(build_urdf(dims).write_xml_string())
        return {
            "morph": self.morph_dict(),
            "dimensions_m": {
                name: getattr(dims, name)
                for name in (*MORPH_NAMES[:2], "body_height", *MORPH_NAMES[2:])
            },
            "link_mass_kg": {
                "body": dims.body_mass,
                **{f"{leg}_leg": dims.leg(leg)[2] for leg in LEG_NAMES},
            },
            "fixed_mass_kg": self._mass_model["fixed_body_mass"],
            "total_mass_kg": dims.total_mass,
            "path": path,
        }
