"""``C2Ant-v0``: Gymnasium's Ant-v5 with scalable thighs and shins."""

from __future__ import annotations

from gymnasium.envs.mujoco.ant_v5 import AntEnv

from c2envs.morph_spec import MorphSpec
from c2envs.mujoco_base import MujocoMorphologyMixin

# The four legs of ant.xml in XML order, named as in Ant-v5's documentation, with each leg's
# (thigh capsule, shin capsule, ankle joint). The ankle bodies have no names in ant.xml: the
# thigh moves the body that carries the ankle joint.
_LEGS = {
    "front_left": ("left_leg_geom", "left_ankle_geom", "ankle_1"),
    "front_right": ("right_leg_geom", "right_ankle_geom", "ankle_2"),
    "back_left": ("back_leg_geom", "third_ankle_geom", "ankle_3"),
    "back_right": ("rightback_leg_geom", "fourth_ankle_geom", "ankle_4"),
}
SPEC = MorphSpec.from_dict(
    {
        name: table
        for leg, (thigh, shin, ankle) in _LEGS.items()
        for name, table in (
            (f"{leg}_thigh", {"capsules": [thigh], "joints": [ankle]}),
            (f"{leg}_shin", {"capsules": [shin]}),
        )
    }
)


class C2AntEnv(MujocoMorphologyMixin, AntEnv):
    r"""
    ## Description
    Gymnasium's [Ant-v5](https://gymnasium.farama.org/environments/mujoco/ant/) whose eight
    leg segments (the thigh and the shin of each leg) can be lengthened or shortened: the Ant
    co-design benchmark of the C2 paper (appendix "Simulation Environment Details").
    Dynamics, action, reward, termination and physical observation are those of Ant-v5; at
    the default design (all ones) the compiled model is the stock one bit for bit, so
    trajectories from the same state and actions are identical to
    ``gymnasium.make("Ant-v5")``'s.

    The design vector is appended to the observation, so one policy can serve many designs.

    ## Design Parameters
    A design is a vector of 8 scale factors relative to the stock robot, each in
    $[0.5, 1.5]$ (``env.unwrapped.morph_space``), default all ones
    (``env.unwrapped.default_morph``). A factor $f$ multiplies its capsule's ``fromto``
    (length and position along the leg) and, for a thigh, the position of the ankle body
    attached at its end, so the leg stays attached; radii (0.08 m) and the fixed hip segment
    between torso and hip joint (`aux_i_geom`) stay (``c2envs.ant.SPEC``, a
    ``c2envs.MorphSpec``). With ``mass_model="density"`` (default) mass follows the geometry
    at the stock density (``density="5"``): a longer segment is heavier. With
    ``mass_model="fixed_total"`` every design keeps the stock total mass: all body masses
    and inertias are scaled by one factor.

    Each leg is the XML body chain `<leg body>` -> `aux_i` (hip joint, thigh capsule) ->
    unnamed ankle body (ankle joint, shin capsule); legs are in ant.xml order and named as in
    Ant-v5's documentation.

    | Num | Name                | Segment (geom in XML)              | Leg body         | Min | Max | Default | Stock length (m) |
    |-----|---------------------|------------------------------------|------------------|-----|-----|---------|------------------|
    | 0   | `front_left_thigh`  | thigh, hip_1 to ankle_1 (`left_leg_geom`)        | `front_left_leg`  | 0.5 | 1.5 | 1 | 0.283 |
    | 1   | `front_left_shin`   | shin, ankle_1 to foot (`left_ankle_geom`)        | `front_left_leg`  | 0.5 | 1.5 | 1 | 0.566 |
    | 2   | `front_right_thigh` | thigh, hip_2 to ankle_2 (`right_leg_geom`)       | `front_right_leg` | 0.5 | 1.5 | 1 | 0.283 |
    | 3   | `front_right_shin`  | shin, ankle_2 to foot (`right_ankle_geom`)       | `front_right_leg` | 0.5 | 1.5 | 1 | 0.566 |
    | 4   | `back_left_thigh`   | thigh, hip_3 to ankle_3 (`back_leg_geom`)        | `back_leg`        | 0.5 | 1.5 | 1 | 0.283 |
    | 5   | `back_left_shin`    | shin, ankle_3 to foot (`third_ankle_geom`)       | `back_leg`        | 0.5 | 1.5 | 1 | 0.566 |
    | 6   | `back_right_thigh`  | thigh, hip_4 to ankle_4 (`rightback_leg_geom`)   | `right_back_leg`  | 0.5 | 1.5 | 1 | 0.283 |
    | 7   | `back_right_shin`   | shin, ankle_4 to foot (`fourth_ankle_geom`)      | `right_back_leg`  | 0.5 | 1.5 | 1 | 0.566 |

    Lengths are between the centres of the capsule's end caps (the ``fromto`` length).

    The design is set with ``gymnasium.make("C2Ant-v0", morph=[...])``,
    ``env.reset(options={"morph": m})`` or ``env.unwrapped.set_morph(m)`` (``pending_morph``
    until the next reset builds it); it persists across resets, and a bad one raises
    ``ValueError`` (:mod:`c2envs.morphology` has the contract, :func:`c2envs.set_morphs` one
    design per sub-env of a vector env).

    ## Action Space
    As Ant-v5: a `Box(-1, 1, (8,), float32)` of torques (gear 150) on the hinges, in the
    XML's actuator order.

    | Num | Action                                      | Control Min | Control Max | Joint (XML) | Type (Unit)  |
    |-----|---------------------------------------------|-------------|-------------|-------------|--------------|
    | 0   | Torque between torso and back right thigh   | -1          | 1           | `hip_4`     | torque (N m) |
    | 1   | Torque between back right thigh and shin    | -1          | 1           | `ankle_4`   | torque (N m) |
    | 2   | Torque between torso and front left thigh   | -1          | 1           | `hip_1`     | torque (N m) |
    | 3   | Torque between front left thigh and shin    | -1          | 1           | `ankle_1`   | torque (N m) |
    | 4   | Torque between torso and front right thigh  | -1          | 1           | `hip_2`     | torque (N m) |
    | 5   | Torque between front right thigh and shin   | -1          | 1           | `ankle_2`   | torque (N m) |
    | 6   | Torque between torso and back left thigh    | -1          | 1           | `hip_3`     | torque (N m) |
    | 7   | Torque between back left thigh and shin     | -1          | 1           | `ankle_3`   | torque (N m) |

    ## Observation Space
    The Ant-v5 observation followed by the design vector; by default a
    `Box(-Inf, Inf, (113,), float64)` whose last 8 entries are bounded by ``morph_space``.
    ``env.unwrapped.observation_structure`` gives the lengths of the parts in order
    (``{"qpos": 13, "qvel": 14, "cfrc_ext": 78, "morph": 8}``; they sum to the observation
    size, and parts left out by the arguments below are not listed).

    | Num     | Observation                                                     | Min  | Max | Type (Unit)              |
    |---------|-----------------------------------------------------------------|------|-----|--------------------------|
    | 0       | z-coordinate of the torso                                       | -Inf | Inf | position (m)             |
    | 1-4     | orientation of the torso (quaternion w, x, y, z)                | -Inf | Inf | (1)                      |
    | 5-12    | hip and ankle angles of legs 1 to 4 (`hip_1`, `ankle_1`, ...)   | -Inf | Inf | angle (rad)              |
    | 13-15   | linear velocity of the torso                                    | -Inf | Inf | velocity (m/s)           |
    | 16-18   | angular velocity of the torso                                   | -Inf | Inf | angular velocity (rad/s) |
    | 19-26   | hip and ankle angular velocities of legs 1 to 4                 | -Inf | Inf | angular velocity (rad/s) |
    | 27-104  | `cfrc_ext` of the 13 bodies (force and torque, 6 each)          | -Inf | Inf | N, N m                   |
    | 105-112 | design: `front_left_thigh` ... `back_right_shin` factors        | 0.5  | 1.5 | scale factor (1)         |

    ``exclude_current_positions_from_observation=False`` prepends the torso's x and y, and
    ``include_cfrc_ext_in_observation=False`` drops the 78 contact-force entries, as in
    Ant-v5.

    **Difference from the paper.** The paper's Ant state has 41 numbers: ``qpos`` (15,
    including the torso's x and y), ``qvel`` (14), the torso's rotation matrix (9) and its
    position (3), without contact forces. This env keeps Ant-v5's observation (105 numbers
    by default: no x, y, rotation matrix or repeated position, but 78 contact forces) and
    appends the 8 design factors, which the paper concatenates to the state inside the
    agent. ``include_cfrc_ext_in_observation=False`` and
    ``exclude_current_positions_from_observation=False`` give the paper's first 29 numbers.

    ## Rewards
    As Ant-v5: ***reward*** *=* *healthy_reward + forward_reward - ctrl_cost - contact_cost*
    (weights 1, 1, 0.5 and 5e-4). The paper's
    $r_t = (x_{t+1} - x_t) / \alpha_1 - \alpha_2 \|a_t\|^2 + \alpha_3$ is this reward with
    $\alpha_1 = dt = 0.05$, $\alpha_2 = 0.5$, $\alpha_3 = 1$ and ``contact_cost_weight=0``.

    ## Starting State
    As Ant-v5 (uniform noise of ``reset_noise_scale`` on ``qpos``, Gaussian on ``qvel``)
    around the design's initial pose. The torso starts at the height that puts the robot's
    lowest point, in the pose the joint limits give it right after a reset (ankles at their
    nearest limit, 30 degrees down), as high above the floor as the stock robot's (0.387 m
    at the stock torso height 0.75 m): long shins never start inside the floor and all
    designs drop onto their feet from the same height. For the default design the torso
    height is exactly 0.75 m.

    ## Episode End
    ### Termination
    As Ant-v5, with the healthy range adapted to the design: the Ant is unhealthy when its
    state is not finite or the torso's z is outside ``env.unwrapped.healthy_z_range``. The
    ``healthy_z_range`` argument is the range for the stock design, $(z_{min}, z_{max})$
    (default $(0.2, 1.0)$); a design uses $(z_{min}, z_{max} + \Delta z)$, where
    $\Delta z$ is its initial torso height minus the stock 0.75 m. The upper bound flags a
    torso far above standing height, and a design stands higher by about $\Delta z$ (with zero
    action the stock Ant settles at 0.38 m, all-1.5 at 0.52 m, $\Delta z = 0.14$ m); the
    lower bound lies below the radius of the torso sphere (0.25 m), which no design changes.
    The default design keeps exactly $(0.2, 1.0)$.

    ### Truncation
    After 1000 steps (``max_episode_steps``), or at once when MuJoCo reports a numerical
    failure (NaN/Inf/huge ``qpos``, ``qvel``, ``qacc`` or ``ctrl``, or any other MuJoCo
    warning) during the step, or the observation or reward is not finite or beyond 1e10 (an
    ``inf``, NaN or huge action; :func:`c2envs.physics.step_problem`): then
    ``info["physics_error"]`` describes it (the other ``info`` entries are not meaningful),
    the observation is the last valid one, the reward is 0 and ``terminated`` is False.

    ## Rendering
    ``rgb_array`` and ``depth_array`` frames come from a tracking camera: MuJoCo's
    ``mjCAMERA_TRACKING`` on the torso's subtree (the whole robot), at the distance,
    azimuth and elevation of ``default_camera_config``, so the robot stays in frame over
    long episodes at any design. ``camera_id`` or ``camera_name`` pick another camera, and a
    ``default_camera_config`` with ``"type": mujoco.mjtCamera.mjCAMERA_FREE`` gives
    Gymnasium's fixed free camera. The camera does not change the model or the physics.

    ## Arguments
    | Parameter         | Type                    | Default      | Description                                                                  |
    |-------------------|-------------------------|--------------|------------------------------------------------------------------------------|
    | `morph`           | **array-like \| dict**  | `None`       | Initial design (all ones if `None`), see Design Parameters                   |
    | `clip_morph`      | **bool**                | `False`      | Clip out-of-range design values instead of raising `ValueError`              |
    | `mass_model`      | **str**                 | `"density"`  | `"density"`: mass follows geometry; `"fixed_total"`: stock total mass for every design |
    | `floor_friction` | **float \| None**        | `None`      | The floor's sliding friction, in [0, 10] (`None`: the XML's); it decides every contact with the floor (`c2envs.terrain`) |
    | `slope`          | **float**                  | `0.0`       | Ground slope, degrees in [-45, 45], > 0 uphill in +x: gravity is tilted, so heights, rewards and the start pose are those of the slope's frame |
    | `terrain`        | **str**                    | `"flat"`    | `"flat"` or `"rough"`: a seeded random heightfield on the floor (200 m x 20 m from x = -10 m, a point every 0.2 m) |
    | `terrain_height` | **float**                  | `0.05`      | Highest bump of `"rough"`, m, in (0, 1]; the robot starts that much higher |
    | `terrain_seed`   | **int**                    | `0`         | Which rough ground, in [0, 2**32 - 1]: drawn once when the env is built, the same at every reset and design |
    | `healthy_z_range` | **tuple**               | `(0.2, 1.0)` | Healthy torso height range of the stock design, adapted per design (see Termination) |
    | `xml_file`, `frame_skip`, `default_camera_config`, `forward_reward_weight`, `ctrl_cost_weight`, `contact_cost_weight`, `healthy_reward`, `main_body`, `terminate_when_unhealthy`, `contact_force_range`, `reset_noise_scale`, `exclude_current_positions_from_observation`, `include_cfrc_ext_in_observation`, `render_mode`, `width`, `height`, ... | | | Passed to Ant-v5 unchanged, with its defaults. A custom `xml_file` must have the stock leg structure. |

    ## Other Methods
    ``env.unwrapped.export_design(path)`` writes the current robot as MJCF and returns its
    segment lengths and masses.

    ## Version History
    * v0: Initial version, based on Ant-v5.
    """

    morph_spec = SPEC
    # The lower bound lies below the torso sphere's radius (0.25 m), a property of the torso
    # that no design changes; the upper one (a torso far above its standing height: jumping
    # or flipping) moves with the design's standing height.
    healthy_z_follows = (False, True)
