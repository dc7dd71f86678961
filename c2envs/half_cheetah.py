"""``C2HalfCheetah-v0``: Gymnasium's HalfCheetah-v5 with scalable leg segments."""

from __future__ import annotations

import numpy as np
from gymnasium.envs.mujoco.half_cheetah_v5 import HalfCheetahEnv
from numpy.typing import NDArray

from c2envs._gymnasium import mujoco_hooks, v5_excludes_root_position
from c2envs.morph_spec import MorphSpec
from c2envs.mujoco_base import MujocoMorphologyMixin

# Each leg segment: its capsule in half_cheetah.xml and the body attached at its far end.
SPEC = MorphSpec.from_dict(
    {
        "back_thigh": {"capsules": ["bthigh"], "bodies": ["bshin"]},
        "back_shin": {"capsules": ["bshin"], "bodies": ["bfoot"]},
        "back_foot": {"capsules": ["bfoot"]},
        "front_thigh": {"capsules": ["fthigh"], "bodies": ["fshin"]},
        "front_shin": {"capsules": ["fshin"], "bodies": ["ffoot"]},
        "front_foot": {"capsules": ["ffoot"]},
    }
)


@mujoco_hooks
class C2HalfCheetahEnv(MujocoMorphologyMixin, HalfCheetahEnv):
    r"""
    ## Description
    Gymnasium's [HalfCheetah-v5](https://gymnasium.farama.org/environments/mujoco/half_cheetah/)
    whose six leg segments can be lengthened or shortened: the co-design benchmark of the
    C2 paper (appendix "Simulation Environment Details"). Dynamics, action, reward and
    physical observation are those of HalfCheetah-v5; at the default design (all ones) the
    compiled model is the stock one bit for bit, so trajectories from the same state and
    actions are identical to ``gymnasium.make("HalfCheetah-v5")``'s.

    The design vector is appended to the observation, so one policy can serve many designs.

    ## Design Parameters
    A design is a vector of 6 scale factors relative to the stock robot, each in
    $[0.5, 1.5]$ (``env.unwrapped.morph_space``), default all ones
    (``env.unwrapped.default_morph``). A factor $f$ multiplies its capsule's half-length
    (``size[1]``), its position (``pos``) and the position of the body attached at its end,
    so the limb stays attached; radii (0.046 m) stay (``c2envs.half_cheetah.SPEC``, a
    ``c2envs.MorphSpec``). With ``mass_model="density"`` (default) mass follows the geometry
    at the stock density (a longer segment is heavier): the stock XML's
    ``settotalmass="14"`` applies to the stock geometry only and does not renormalise other
    designs. With ``mass_model="fixed_total"`` every design weighs 14 kg, as in the official
    C2 code (which kept ``settotalmass="14"``): all body masses and inertias are scaled by
    one factor, so a longer limb costs no mass.

    | Num | Name          | Segment scaled (geom in XML)   | Child body moved | Min | Max | Default | Stock length (m) |
    |-----|---------------|--------------------------------|------------------|-----|-----|---------|------------------|
    | 0   | `back_thigh`  | back thigh (`bthigh`)          | `bshin`          | 0.5 | 1.5 | 1       | 0.290            |
    | 1   | `back_shin`   | back shin (`bshin`)            | `bfoot`          | 0.5 | 1.5 | 1       | 0.300            |
    | 2   | `back_foot`   | back foot (`bfoot`)            | -                | 0.5 | 1.5 | 1       | 0.188            |
    | 3   | `front_thigh` | front thigh (`fthigh`)         | `fshin`          | 0.5 | 1.5 | 1       | 0.266            |
    | 4   | `front_shin`  | front shin (`fshin`)           | `ffoot`          | 0.5 | 1.5 | 1       | 0.212            |
    | 5   | `front_foot`  | front foot (`ffoot`)           | -                | 0.5 | 1.5 | 1       | 0.140            |

    Lengths are between the centres of the capsule's end caps (twice the half-length).

    The design is set with ``gymnasium.make("C2HalfCheetah-v0", morph=[...])``,
    ``env.reset(options={"morph": m})`` or ``env.unwrapped.set_morph(m)`` (``pending_morph``
    until the next reset builds it); it persists across resets, and a bad one raises
    ``ValueError`` (:mod:`c2envs.morphology` has the contract, :func:`c2envs.set_morphs` one
    design per sub-env of a vector env).

    ## Action Space
    As HalfCheetah-v5: a `Box(-1, 1, (6,), float32)` of torques on the leg hinges.

    | Num | Action                          | Control Min | Control Max | Joint (XML) | Gear | Type (Unit)  |
    |-----|---------------------------------|-------------|-------------|-------------|------|--------------|
    | 0   | Torque on the back thigh rotor  | -1          | 1           | `bthigh`    | 120  | torque (N m) |
    | 1   | Torque on the back shin rotor   | -1          | 1           | `bshin`     | 90   | torque (N m) |
    | 2   | Torque on the back foot rotor   | -1          | 1           | `bfoot`     | 60   | torque (N m) |
    | 3   | Torque on the front thigh rotor | -1          | 1           | `fthigh`    | 120  | torque (N m) |
    | 4   | Torque on the front shin rotor  | -1          | 1           | `fshin`     | 60   | torque (N m) |
    | 5   | Torque on the front foot rotor  | -1          | 1           | `ffoot`     | 30   | torque (N m) |

    ## Observation Space
    The HalfCheetah-v5 observation followed by the design vector; by default a
    `Box(-Inf, Inf, (23,), float64)` whose last 6 entries are bounded by ``morph_space``.
    ``env.unwrapped.observation_structure`` gives the lengths of the parts in order
    (``{"qpos": 8, "qvel": 9, "morph": 6}``; they sum to the observation size).

    | Num   | Observation                                        | Min  | Max | Type (Unit)              |
    |-------|----------------------------------------------------|------|-----|--------------------------|
    | 0     | z-coordinate of the torso (`rootz`)                | -Inf | Inf | position (m)             |
    | 1     | angle of the torso (`rooty`)                       | -Inf | Inf | angle (rad)              |
    | 2-7   | angles of `bthigh`, `bshin`, `bfoot`, `fthigh`, `fshin`, `ffoot` | -Inf | Inf | angle (rad) |
    | 8     | x-velocity of the torso (`rootx`)                  | -Inf | Inf | velocity (m/s)           |
    | 9     | z-velocity of the torso (`rootz`)                  | -Inf | Inf | velocity (m/s)           |
    | 10    | angular velocity of the torso (`rooty`)            | -Inf | Inf | angular velocity (rad/s) |
    | 11-16 | angular velocities of the six leg joints           | -Inf | Inf | angular velocity (rad/s) |
    | 17-22 | design: `back_thigh` ... `front_foot` factors      | 0.5  | 1.5 | scale factor (1)         |

    With ``exclude_current_positions_from_observation=False`` the x-coordinate is
    prepended (24 entries). `rootz` is measured from the torso's initial height, which
    depends on the design (see Starting State).

    **Difference from the paper.** The paper's HalfCheetah state has 18 numbers: the
    x-velocity, ``qpos[1:]`` (8) and ``qvel`` (9), in the layout of the official C2 code,
    where the leading x-velocity repeats ``qvel[0]``. This env keeps HalfCheetah-v5's 17
    numbers (no duplicate) and appends the 6 design factors, which the paper concatenates to
    the state inside the agent.

    ## Rewards
    As HalfCheetah-v5: ***reward*** *=* *forward_reward - ctrl_cost*, with
    *forward_reward* $= w_{forward} \cdot dx/dt$ and *ctrl_cost* $= w_{control} \|a\|_2^2$
    ($w_{forward} = 1$, $w_{control} = 0.1$, $dt = 0.05$). This is the paper's
    $r_t = (x_{t+1} - x_t) / \alpha_1 - \alpha_2 \|a_t\|^2$ with $\alpha_1 = dt$ and
    $\alpha_2 = 0.1$. `info` holds the reward terms.

    ## Starting State
    As HalfCheetah-v5 (uniform noise of ``reset_noise_scale`` on ``qpos``, Gaussian on
    ``qvel``) around the design's initial pose: the torso starts at the height that puts
    the robot's lowest point as high above the floor as the stock robot's (0.076 m at the
    stock torso height 0.7 m), so long legs never start inside the floor and short legs
    do not fall from higher up. For the default design the torso height is exactly 0.7 m.

    ## Episode End
    ### Termination
    The HalfCheetah never terminates.

    ### Truncation
    After 1000 steps (``max_episode_steps``), or at once when MuJoCo reports a numerical
    failure (NaN/Inf/huge ``qpos``, ``qvel``, ``qacc`` or ``ctrl``, or any other MuJoCo
    warning) during the step, or the observation or reward is not finite or beyond 1e10 (an
    ``inf``, NaN or huge action; :func:`c2envs.physics.step_problem`): then
    ``info["physics_error"]`` describes it (the other ``info`` entries are not meaningful),
    the observation is the last valid one and the reward is 0.

    ## Rendering
    ``rgb_array`` and ``depth_array`` frames come from a tracking camera: MuJoCo's
    ``mjCAMERA_TRACKING`` on the torso's subtree (the whole robot), at the distance,
    azimuth and elevation of ``default_camera_config``, so the robot stays in frame over
    long episodes at any design. ``camera_id`` or ``camera_name`` pick another camera, and a
    ``default_camera_config`` with ``"type": mujoco.mjtCamera.mjCAMERA_FREE`` gives
    Gymnasium's fixed free camera. The camera does not change the model or the physics.

    ## Arguments
    | Parameter        | Type                       | Default | Description                                                         |
    |------------------|----------------------------|---------|---------------------------------------------------------------------|
    | `morph`          | **array-like \| dict**     | `None`  | Initial design (all ones if `None`), see Design Parameters          |
    | `clip_morph`     | **bool**                   | `False` | Clip out-of-range design values instead of raising `ValueError`     |
    | `mass_model`     | **str**                    | `"density"` | `"density"`: mass follows geometry; `"fixed_total"`: 14 kg for every design (see Design Parameters) |
    | `floor_friction` | **float \| None**        | `None`      | The floor's sliding friction, in [0, 10] (`None`: the XML's); it decides every contact with the floor (`c2envs.terrain`) |
    | `slope`          | **float**                  | `0.0`       | Ground slope, degrees in [-45, 45], > 0 uphill in +x: gravity is tilted, so heights, rewards and the start pose are those of the slope's frame |
    | `terrain`        | **str**                    | `"flat"`    | `"flat"` or `"rough"`: a seeded random heightfield on the floor (200 m x 20 m from x = -10 m, a point every 0.2 m) |
    | `terrain_height` | **float**                  | `0.05`      | Highest bump of `"rough"`, m, in (0, 1]; the robot starts that much higher |
    | `terrain_seed`   | **int**                    | `0`         | Which rough ground, in [0, 2**32 - 1]: drawn once when the env is built, the same at every reset and design |
    | `xml_file`, `frame_skip`, `default_camera_config`, `forward_reward_weight`, `ctrl_cost_weight`, `reset_noise_scale`, `exclude_current_positions_from_observation`, `render_mode`, `width`, `height`, ... | | | Passed to HalfCheetah-v5 unchanged, with its defaults. A custom `xml_file` must have the stock body and geom names. |

    ## Other Methods
    ``env.unwrapped.export_design(path)`` writes the current robot as MJCF and returns its
    segment lengths and masses.

    ## Version History
    * v0: Initial version, based on HalfCheetah-v5.
    """

    morph_spec = SPEC

    def _whole_observation(self) -> NDArray[np.float64]:
        # HalfCheetah-v5's observation (qpos without rootx, qvel) and the design, in one
        # concatenation instead of two (the same values: a step costs less).
        qpos = self.data.qpos
        if v5_excludes_root_position(self):
            qpos = qpos[1:]
        return np.concatenate((qpos, self.data.qvel, self._morph))
