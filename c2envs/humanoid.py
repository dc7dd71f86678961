"""``C2Humanoid-v0``: Gymnasium's Humanoid-v5 with scalable arms and legs (left = right)."""

from __future__ import annotations

from gymnasium.envs.mujoco.humanoid_v5 import HumanoidEnv

from c2envs.morph_spec import MorphSpec
from c2envs.mujoco_base import MujocoMorphologyMixin


def _limbs(side: str) -> dict[str, dict[str, list[str]]]:
    return {
        "upper_arm": {"capsules": [f"{side}_uarm1"], "joints": [f"{side}_elbow"]},
        "lower_arm": {"capsules": [f"{side}_larm"], "geoms": [f"{side}_hand"]},
        "thigh": {"capsules": [f"{side}_thigh1"], "joints": [f"{side}_knee"]},
        # The foot is a sphere in a body of its own below the shin: move both with the shin.
        "shin": {
            "capsules": [f"{side}_shin1"],
            "bodies": [f"{side}_foot"],
            "geoms": [f"{side}_foot"],
        },
    }


# The right limbs are the design parameters; each left limb is tied to its right twin. A copy
# of this spec without the "tie" keys designs the two sides apart.
SPEC = MorphSpec.from_dict(
    {
        **_limbs("right"),
        **{f"left_{name}": {**table, "tie": name} for name, table in _limbs("left").items()},
    }
)


class C2HumanoidEnv(MujocoMorphologyMixin, HumanoidEnv):
    r"""
    ## Description
    Gymnasium's [Humanoid-v5](https://gymnasium.farama.org/environments/mujoco/humanoid/)
    whose upper and lower arms, thighs and shins can be lengthened or shortened, the same on
    both sides. Dynamics, action, reward and physical observation are those of Humanoid-v5;
    at the default design (all ones) the compiled model is the stock one bit for bit, so
    trajectories from the same state and actions are identical to
    ``gymnasium.make("Humanoid-v5")``'s.

    ## Design Parameters
    A design is a vector of 4 scale factors relative to the stock robot, each in
    $[0.5, 1.5]$, default all ones. Left and right are tied: each parameter scales the
    segment on both sides, so the humanoid stays symmetric (a humanoid that must balance on
    two legs of different lengths is another task, and the search space stays at 4
    dimensions). A factor $f$ scales the segment's capsule (both ``fromto`` ends) about its
    joint (shoulder, elbow, hip, knee) and moves what hangs from its end: the elbow, the
    hand, the knee, the foot. Radii stay. The spec is ``c2envs.humanoid.SPEC``; a copy of it
    without the ``tie`` keys designs the two sides apart (8 parameters).

    | Num | Name        | Capsules (XML)                 | Also moved                              | Min | Max | Default | Stock length (m) |
    |-----|-------------|--------------------------------|-----------------------------------------|-----|-----|---------|------------------|
    | 0   | `upper_arm` | `right_uarm1`, `left_uarm1`    | elbow bodies (`*_lower_arm`)            | 0.5 | 1.5 | 1       | 0.277            |
    | 1   | `lower_arm` | `right_larm`, `left_larm`      | hand spheres (`*_hand`)                 | 0.5 | 1.5 | 1       | 0.277            |
    | 2   | `thigh`     | `right_thigh1`, `left_thigh1`  | knee bodies (`*_shin`)                  | 0.5 | 1.5 | 1       | 0.340            |
    | 3   | `shin`      | `right_shin1`, `left_shin1`    | foot bodies and spheres (`*_foot`)      | 0.5 | 1.5 | 1       | 0.300            |

    With ``mass_model="density"`` (default) mass follows the geometry at the stock density;
    with ``"fixed_total"`` every design keeps the stock total mass. The ``cinert`` part of
    the observation follows the design's masses and inertias.

    ## Action Space
    As Humanoid-v5: a `Box(-0.4, 0.4, (17,), float32)` of torques on the abdomen, hip,
    knee, shoulder and elbow hinges.

    ## Observation Space
    The Humanoid-v5 observation (348 numbers by default: ``qpos`` 22, ``qvel`` 23,
    ``cinert`` 130, ``cvel`` 78, ``qfrc_actuator`` 17, ``cfrc_ext`` 78) followed by the 4
    design factors: a `Box(-Inf, Inf, (352,), float64)`.
    ``env.unwrapped.observation_structure`` lists exactly these parts in order (parts left
    out by the ``include_*_in_observation`` arguments are not listed).

    ## Rewards
    As Humanoid-v5: *healthy_reward + forward_reward - ctrl_cost - contact_cost*, the
    forward velocity being that of the centre of mass.

    ## Starting State
    As Humanoid-v5 around the design's initial pose: the torso starts at the height that
    puts the robot's lowest point (the feet, knees at their nearest limit) as high above
    the floor as the stock robot's. For the default design the torso height is exactly
    1.4 m.

    ## Episode End
    ### Termination
    As Humanoid-v5, with the height range adapted to the design: ``healthy_z_range``
    (default $(1.0, 2.0)$) is the torso height range of the stock design; a design uses
    $(z_{min} + \Delta z, z_{max} + \Delta z)$ (``env.unwrapped.healthy_z_range``), where
    $\Delta z$ is its initial torso height minus the stock 1.4 m: short legs are not
    "fallen" while standing, long legs are while kneeling.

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
    | `healthy_z_range` | **tuple**              | `(1.0, 2.0)` | Healthy torso height range of the stock design, adapted per design |
    | `xml_file`, `frame_skip`, `default_camera_config`, `forward_reward_weight`, `ctrl_cost_weight`, `contact_cost_weight`, `contact_cost_range`, `healthy_reward`, `terminate_when_unhealthy`, `reset_noise_scale`, `exclude_current_positions_from_observation`, `include_cinert_in_observation`, `include_cvel_in_observation`, `include_qfrc_actuator_in_observation`, `include_cfrc_ext_in_observation`, `render_mode`, `width`, `height`, ... | | | Passed to Humanoid-v5 unchanged, with its defaults. A custom `xml_file` must have the stock names. |

    ## Version History
    * v0: Initial version, based on Humanoid-v5.
    """

    morph_spec = SPEC
