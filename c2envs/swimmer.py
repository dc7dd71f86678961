"""``C2Swimmer-v0``: Gymnasium's Swimmer-v5 with scalable segment lengths."""

from __future__ import annotations

from gymnasium.envs.mujoco.swimmer_v5 import SwimmerEnv

from c2envs.morph_spec import MorphSpec
from c2envs.mujoco_base import MujocoMorphologyMixin

# swimmer.xml's capsules have no names: each is the only geom of its body.
SPEC = MorphSpec.from_dict(
    {
        "torso": {"capsules": [{"body": "torso"}], "bodies": ["mid"]},
        "mid": {"capsules": [{"body": "mid"}], "bodies": ["back"]},
        "back": {"capsules": [{"body": "back"}]},
    }
)


class C2SwimmerEnv(MujocoMorphologyMixin, SwimmerEnv):
    r"""
    ## Description
    Gymnasium's [Swimmer-v5](https://gymnasium.farama.org/environments/mujoco/swimmer/)
    whose three segments can be lengthened or shortened. Dynamics, action, reward and
    physical observation are those of Swimmer-v5; at the default design (all ones) the
    compiled model is the stock one bit for bit, so trajectories from the same state and
    actions are identical to ``gymnasium.make("Swimmer-v5")``'s.

    ## Design Parameters
    A design is a vector of 3 scale factors relative to the stock robot, each in
    $[0.5, 1.5]$, default all ones. A factor $f$ scales its segment's capsule (both
    ``fromto`` ends) about its body's joint and moves the next body with the capsule's end,
    so the chain stays connected; radii (0.1 m) stay. The spec is ``c2envs.swimmer.SPEC``.

    | Num | Name    | Segment (body's capsule) | Moves body | Min | Max | Default | Stock length (m) |
    |-----|---------|--------------------------|------------|-----|-----|---------|------------------|
    | 0   | `torso` | front segment (`torso`)  | `mid`      | 0.5 | 1.5 | 1       | 1.0              |
    | 1   | `mid`   | middle segment (`mid`)   | `back`     | 0.5 | 1.5 | 1       | 1.0              |
    | 2   | `back`  | back segment (`back`)    | -          | 0.5 | 1.5 | 1       | 1.0              |

    The front segment spans $[0.5 f, 1.5 f]$ along the torso's $x$ axis, from where `mid`
    attaches to the tip. With ``mass_model="density"`` (default) mass follows the geometry
    (``density="1000"``); with ``"fixed_total"`` every design keeps the stock total mass.
    The swimmer lies in the plane of its joints, so no design changes its height.

    ## Action Space
    As Swimmer-v5: a `Box(-1, 1, (2,), float32)` of torques on `motor1_rot`, `motor2_rot`.

    ## Observation Space
    The Swimmer-v5 observation (8 numbers by default) followed by the 3 design factors:
    a `Box(-Inf, Inf, (11,), float64)`; ``env.unwrapped.observation_structure`` is
    ``{"qpos": 3, "qvel": 5, "morph": 3}``.

    ## Rewards
    As Swimmer-v5: *forward_reward - ctrl_cost*.

    ## Starting State
    As Swimmer-v5, around the design's initial pose.

    ## Episode End
    ### Termination
    The swimmer never terminates.

    ### Truncation
    After 1000 steps, or at once when MuJoCo reports a numerical failure, or the observation or
    reward is not finite or beyond 1e10 (an ``inf``, NaN or huge action):
    ``info["physics_error"]`` describes it, the observation is the last valid one and the reward
    0.

    ## Rendering
    ``rgb_array`` and ``depth_array`` frames come from a tracking camera (MuJoCo's
    ``mjCAMERA_TRACKING`` on the torso's subtree) at the distance, azimuth and elevation of
    ``default_camera_config``; ``camera_id`` / ``camera_name`` pick another camera.

    ## Arguments
    | Parameter    | Type                   | Default     | Description                                                     |
    |--------------|------------------------|-------------|-----------------------------------------------------------------|
    | `morph`      | **array-like \| dict** | `None`      | Initial design (all ones if `None`)                             |
    | `clip_morph` | **bool**               | `False`     | Clip out-of-range design values instead of raising `ValueError` |
    | `mass_model` | **str**                | `"density"` | `"density"` or `"fixed_total"` (see Design Parameters)          |
    | `xml_file`, `frame_skip`, `default_camera_config`, `forward_reward_weight`, `ctrl_cost_weight`, `reset_noise_scale`, `exclude_current_positions_from_observation`, `render_mode`, `width`, `height`, ... | | | Passed to Swimmer-v5 unchanged, with its defaults. A custom `xml_file` must have the stock body structure. |

    The ground arguments of the other envs (``floor_friction``, ``slope``, ``terrain``,
    ``terrain_height``, ``terrain_seed``: ``c2envs.terrain``) are refused with a
    ``ValueError``: the Swimmer moves in a viscous fluid and never touches its floor.

    ## Version History
    * v0: Initial version, based on Swimmer-v5.
    """

    morph_spec = SPEC
    has_ground = False
