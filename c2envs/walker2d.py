"""``C2Walker2d-v0``: Gymnasium's Walker2d-v5 with scalable thighs, legs and feet."""

from __future__ import annotations

from gymnasium.envs.mujoco.walker2d_v5 import Walker2dEnv

from c2envs.morph_spec import MorphSpec
from c2envs.mujoco_base import MujocoMorphologyMixin

# Each segment of each leg (right, then left, as walker2d_v5.xml names them): its capsule
# and the joint of the body hanging from its end.
SPEC = MorphSpec.from_dict(
    {
        f"{part}{side}": table
        for side in ("", "_left")
        for part, table in (
            ("thigh", {"capsules": [f"thigh{side}_geom"], "joints": [f"leg{side}_joint"]}),
            ("leg", {"capsules": [f"leg{side}_geom"], "joints": [f"foot{side}_joint"]}),
            ("foot", {"capsules": [f"foot{side}_geom"]}),
        )
    }
)


class C2Walker2dEnv(MujocoMorphologyMixin, Walker2dEnv):
    r"""
    ## Description
    Gymnasium's [Walker2d-v5](https://gymnasium.farama.org/environments/mujoco/walker2d/)
    whose two legs' thighs, legs and feet can each be lengthened or shortened. Dynamics,
    action, reward and physical observation are those of Walker2d-v5; at the default design
    (all ones) the compiled model is the stock one bit for bit, so trajectories from the
    same state and actions are identical to ``gymnasium.make("Walker2d-v5")``'s.

    ## Design Parameters
    A design is a vector of 6 scale factors relative to the stock robot, each in
    $[0.5, 1.5]$, default all ones; the two legs are designed apart. A factor $f$ scales
    its capsule (half-length and position) about the joint at the segment's top and moves
    the joint of the next segment with the capsule's far end, so the leg stays attached;
    radii stay. The feet are scaled about the ankle. The spec is ``c2envs.walker2d.SPEC``.

    | Num | Name         | Capsule (XML)     | Pivot (joint)       | Moves joint       | Min | Max | Default | Stock length (m) |
    |-----|--------------|-------------------|---------------------|-------------------|-----|-----|---------|------------------|
    | 0   | `thigh`      | `thigh_geom`      | `thigh_joint`       | `leg_joint`       | 0.5 | 1.5 | 1       | 0.45             |
    | 1   | `leg`        | `leg_geom`        | `leg_joint`         | `foot_joint`      | 0.5 | 1.5 | 1       | 0.50             |
    | 2   | `foot`       | `foot_geom`       | `foot_joint`        | -                 | 0.5 | 1.5 | 1       | 0.20             |
    | 3   | `thigh_left` | `thigh_left_geom` | `thigh_left_joint`  | `leg_left_joint`  | 0.5 | 1.5 | 1       | 0.45             |
    | 4   | `leg_left`   | `leg_left_geom`   | `leg_left_joint`    | `foot_left_joint` | 0.5 | 1.5 | 1       | 0.50             |
    | 5   | `foot_left`  | `foot_left_geom`  | `foot_left_joint`   | -                 | 0.5 | 1.5 | 1       | 0.20             |

    With ``mass_model="density"`` (default) mass follows the geometry at the stock density
    (``density="1000"``); with ``"fixed_total"`` every design keeps the stock total mass.
    Designs are set and validated as in every c2envs env (``morph=...``,
    ``reset(options={"morph": m})``).

    ## Action Space
    As Walker2d-v5: a `Box(-1, 1, (6,), float32)` of torques (gear 100) on the right then
    the left thigh, leg and foot joints.

    ## Observation Space
    The Walker2d-v5 observation (17 numbers by default) followed by the 6 design factors:
    a `Box(-Inf, Inf, (23,), float64)`; ``env.unwrapped.observation_structure`` is
    ``{"qpos": 8, "qvel": 9, "morph": 6}``. `rootz` is the torso's height above the floor
    for every design.

    ## Rewards
    As Walker2d-v5: *healthy_reward + forward_reward - ctrl_cost*.

    ## Starting State
    As Walker2d-v5 around the design's initial pose: the torso starts at the height that
    puts the robot's lowest point as high above the floor as the stock robot's. For the
    default design the torso height is exactly 1.25 m.

    ## Episode End
    ### Termination
    As Walker2d-v5, with the height range adapted to the design: ``healthy_z_range``
    (default $(0.8, 2.0)$) is the torso height range of the stock design; a design uses
    $(z_{min} + \Delta z, z_{max} + \Delta z)$ (``env.unwrapped.healthy_z_range``), where
    $\Delta z$ is its initial torso height minus the stock 1.25 m. With legs of different
    lengths $\Delta z$ follows the longer one (the lowest point of the robot). The angle
    range does not depend on the design.

    ### Truncation
    After 1000 steps, or at once when MuJoCo reports a numerical failure, or the observation or
    reward is not finite or beyond 1e10 (an ``inf``, NaN or huge action):
    ``info["physics_error"]`` describes it, the observation is the last valid one, the reward 0
    and ``terminated`` False.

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
    | `healthy_z_range` | **tuple**              | `(0.8, 2.0)` | Healthy torso height range of the stock design, adapted per design |
    | `xml_file`, `frame_skip`, `default_camera_config`, `forward_reward_weight`, `ctrl_cost_weight`, `healthy_reward`, `terminate_when_unhealthy`, `healthy_angle_range`, `reset_noise_scale`, `exclude_current_positions_from_observation`, `render_mode`, `width`, `height`, ... | | | Passed to Walker2d-v5 unchanged, with its defaults. A custom `xml_file` must have the stock names. |

    ## Version History
    * v0: Initial version, based on Walker2d-v5.
    """

    morph_spec = SPEC
