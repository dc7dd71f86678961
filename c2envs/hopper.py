"""``C2Hopper-v0``: Gymnasium's Hopper-v5 with scalable thigh, leg and foot."""

from __future__ import annotations

from gymnasium.envs.mujoco.hopper_v5 import HopperEnv

from c2envs.morph_spec import MorphSpec
from c2envs.mujoco_base import MujocoMorphologyMixin

# Each segment: its capsule in hopper.xml and the joint of the body hanging from its end.
SPEC = MorphSpec.from_dict(
    {
        "thigh": {"capsules": ["thigh_geom"], "joints": ["leg_joint"]},
        "leg": {"capsules": ["leg_geom"], "joints": ["foot_joint"]},
        "foot": {"capsules": ["foot_geom"]},
    }
)


class C2HopperEnv(MujocoMorphologyMixin, HopperEnv):
    r"""
    ## Description
    Gymnasium's [Hopper-v5](https://gymnasium.farama.org/environments/mujoco/hopper/) whose
    thigh, leg and foot can be lengthened or shortened, the classic test bed of limb-length
    co-design. Dynamics, action, reward and physical observation are those of Hopper-v5; at
    the default design (all ones) the compiled model is the stock one bit for bit, so
    trajectories from the same state and actions are identical to
    ``gymnasium.make("Hopper-v5")``'s.

    ## Design Parameters
    A design is a vector of 3 scale factors relative to the stock robot, each in
    $[0.5, 1.5]$ (``env.unwrapped.morph_space``), default all ones. A factor $f$ scales its
    capsule (half-length and position) about the joint at the segment's top (hip, knee,
    ankle) and moves the joint of the next segment with the capsule's far end, so the leg
    stays attached and the joint axes are unchanged; radii stay. The foot capsule is
    scaled about the ankle: heel and toe both grow. The spec is ``c2envs.hopper.SPEC``.

    | Num | Name    | Capsule (XML)  | Pivot (joint)  | Moves joint  | Min | Max | Default | Stock length (m) |
    |-----|---------|----------------|----------------|--------------|-----|-----|---------|------------------|
    | 0   | `thigh` | `thigh_geom`   | `thigh_joint`  | `leg_joint`  | 0.5 | 1.5 | 1       | 0.45             |
    | 1   | `leg`   | `leg_geom`     | `leg_joint`    | `foot_joint` | 0.5 | 1.5 | 1       | 0.50             |
    | 2   | `foot`  | `foot_geom`    | `foot_joint`   | -            | 0.5 | 1.5 | 1       | 0.39             |

    Lengths are between the centres of the capsule's end caps. With
    ``mass_model="density"`` (default) mass follows the geometry at the stock density; with
    ``"fixed_total"`` every design keeps the stock total mass (all masses and inertias
    scaled by one factor).

    The design is set with ``gymnasium.make("C2Hopper-v0", morph=[...])``, with
    ``env.reset(options={"morph": m})`` (an array-like or a partial dict) or
    ``env.unwrapped.morph = m``; it persists across resets. Invalid designs raise
    ``ValueError`` naming the parameter and the allowed range.

    ## Action Space
    As Hopper-v5: a `Box(-1, 1, (3,), float32)` of torques on `thigh_joint`, `leg_joint`,
    `foot_joint` (gear 200).

    ## Observation Space
    The Hopper-v5 observation (11 numbers by default: `rootz`, `rooty`, the three joint
    angles, then the six velocities) followed by the 3 design factors: a
    `Box(-Inf, Inf, (14,), float64)` whose last 3 entries are bounded by ``morph_space``.
    ``env.unwrapped.observation_structure`` is ``{"qpos": 5, "qvel": 6, "morph": 3}``.
    `rootz` is the torso's height above the floor, as in Hopper-v5, for every design.

    ## Rewards
    As Hopper-v5: *healthy_reward + forward_reward - ctrl_cost*.

    ## Starting State
    As Hopper-v5 (uniform noise of ``reset_noise_scale`` on ``qpos`` and ``qvel``) around
    the design's initial pose: the torso starts at the height that puts the robot's lowest
    point as high above the floor as the stock robot's, so long legs never start inside the
    floor. For the default design the torso height is exactly 1.25 m.

    ## Episode End
    ### Termination
    As Hopper-v5, with the height range adapted to the design. ``healthy_z_range`` (default
    $(0.7, +\infty)$) is the torso height range of the stock design; a design uses
    $(z_{min} + \Delta z, z_{max} + \Delta z)$ (``env.unwrapped.healthy_z_range``), where
    $\Delta z$ is its initial torso height minus the stock 1.25 m: a hopper is unhealthy
    when its torso sinks 0.55 m below its own standing height, whatever its legs. The angle
    and state ranges do not depend on the design.

    ### Truncation
    After 1000 steps (``max_episode_steps``), or at once when MuJoCo reports a numerical failure
    during the step, or the observation or reward is not finite or beyond 1e10 (an ``inf``, NaN
    or huge action): then ``info["physics_error"]`` describes it, the observation is the last
    valid one, the reward is 0 and ``terminated`` is False.

    ## Rendering
    ``rgb_array`` and ``depth_array`` frames come from a tracking camera (MuJoCo's
    ``mjCAMERA_TRACKING`` on the torso's subtree) at the distance, azimuth and elevation of
    ``default_camera_config``; ``camera_id`` / ``camera_name`` pick another camera.

    ## Arguments
    | Parameter         | Type                   | Default      | Description                                                     |
    |-------------------|------------------------|--------------|-----------------------------------------------------------------|
    | `morph`           | **array-like \| dict** | `None`       | Initial design (all ones if `None`)                             |
    | `clip_morph`      | **bool**               | `False`      | Clip out-of-range design values instead of raising `ValueError` |
    | `mass_model`      | **str**                | `"density"`  | `"density"` or `"fixed_total"` (see Design Parameters)          |
    | `floor_friction` | **float \| None**        | `None`      | The floor's sliding friction, in [0, 10] (`None`: the XML's); it decides every contact with the floor (`c2envs.terrain`) |
    | `slope`          | **float**                  | `0.0`       | Ground slope, degrees in [-45, 45], > 0 uphill in +x: gravity is tilted, so heights, rewards and the start pose are those of the slope's frame |
    | `terrain`        | **str**                    | `"flat"`    | `"flat"` or `"rough"`: a seeded random heightfield on the floor (200 m x 20 m from x = -10 m, a point every 0.2 m) |
    | `terrain_height` | **float**                  | `0.05`      | Highest bump of `"rough"`, m, in (0, 1]; the robot starts that much higher |
    | `terrain_seed`   | **int**                    | `0`         | Which rough ground, in [0, 2**32 - 1]: drawn once when the env is built, the same at every reset and design |
    | `healthy_z_range` | **tuple**              | `(0.7, inf)` | Healthy torso height range of the stock design, adapted per design |
    | `xml_file`, `frame_skip`, `default_camera_config`, `forward_reward_weight`, `ctrl_cost_weight`, `healthy_reward`, `terminate_when_unhealthy`, `healthy_state_range`, `healthy_angle_range`, `reset_noise_scale`, `exclude_current_positions_from_observation`, `render_mode`, `width`, `height`, ... | | | Passed to Hopper-v5 unchanged, with its defaults. A custom `xml_file` must have the stock names. |

    ## Version History
    * v0: Initial version, based on Hopper-v5.
    """

    morph_spec = SPEC
