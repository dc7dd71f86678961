"""``MJCFEnv``: a forward-locomotion env for any MuJoCo model, the base of a user's own robot."""

from __future__ import annotations

import os
from typing import Any

import mujoco
import numpy as np
from gymnasium import utils
from gymnasium.envs.mujoco import MujocoEnv
from gymnasium.spaces import Box
from numpy.typing import NDArray

from c2envs._gymnasium import mujoco_hooks
from c2envs.arguments import check_v5_arguments

_FREE = mujoco.mjtJoint.mjJNT_FREE
_SLIDE = mujoco.mjtJoint.mjJNT_SLIDE


@mujoco_hooks
class MJCFEnv(MujocoEnv, utils.EzPickle):
    r"""
    ## Description
    A locomotion task for the robot of any MJCF file, written like Gymnasium's v5 MuJoCo
    envs: run forward (along $+x$) as fast as possible at a small control cost, optionally
    with a healthy height range that ends the episode. ``c2envs.make_morph_env(path, spec)``
    adds a design space to it.

    The *robot* is the first body attached to the world that has joints (its *root*),
    with everything below it.

    ## Action Space
    A `Box` over the model's actuators, bounded by their ``ctrlrange`` (give every actuator
    a ``ctrlrange``).

    ## Observation Space
    | Part   | Observation                                                                 |
    |--------|-----------------------------------------------------------------------------|
    | `qpos` | ``data.qpos`` without the root's world $x$ and $y$ (of a free joint, or of slide joints along $x$ / $y$), unless ``exclude_current_positions_from_observation=False`` |
    | `qvel` | ``data.qvel``                                                               |

    ``env.unwrapped.observation_structure`` gives the lengths of the parts in order.

    ## Rewards
    ***reward*** *=* *healthy_reward + forward_reward - ctrl_cost*, with *forward_reward*
    $= w_{forward} \cdot v_x$ ($v_x$: the $x$-velocity of the robot's centre of mass over
    the step), *ctrl_cost* $= w_{control} \|a\|_2^2$ and *healthy_reward* the constant
    ``healthy_reward`` while the robot is healthy. `info` holds the terms.

    ## Starting State
    ``qpos0`` plus uniform noise in $[-s, s]$ and zero velocity plus Gaussian noise of
    standard deviation $s$ (``reset_noise_scale``), as HalfCheetah-v5.

    ## Episode End
    ### Termination
    With ``healthy_z_range`` given and ``terminate_when_unhealthy`` (default), when the state
    is not finite or the root body's height leaves the range; never otherwise.

    ### Truncation
    Set by the registration (``max_episode_steps``).

    ## Arguments
    | Parameter                                    | Type      | Default | Description                                               |
    |----------------------------------------------|-----------|---------|-----------------------------------------------------------|
    | `xml_file`                                   | **str**   |         | Path to the MJCF file (relative to the working directory) |
    | `frame_skip`                                 | **int**   | `5`     | MuJoCo steps per env step (an integer >= 1)               |
    | `default_camera_config`                      | **dict**  | `None`  | Attributes of the rendering camera (`None`: a side view at 4x the robot's radius) |
    | `forward_reward_weight`                      | **float** | `1`     | $w_{forward}$                                             |
    | `ctrl_cost_weight`                           | **float** | `0.1`   | $w_{control}$                                             |
    | `healthy_reward`                             | **float** | `0`     | Reward per healthy step                                   |
    | `healthy_z_range`                            | **tuple** | `None`  | Healthy height range of the root body (`None`: no limit)  |
    | `terminate_when_unhealthy`                   | **bool**  | `True`  | End the episode when unhealthy                            |
    | `reset_noise_scale`                          | **float** | `0.1`   | $s$ of Starting State (finite, >= 0)                      |
    | `exclude_current_positions_from_observation` | **bool**  | `True`  | Leave the root's $x$, $y$ out of the observation          |
    """

    metadata = {"render_modes": ["human", "rgb_array", "depth_array", "rgbd_tuple"]}

    def __init__(
        self,
        xml_file: str | os.PathLike[str],
        frame_skip: int = 5,
        default_camera_config: dict[str, Any] | None = None,
        forward_reward_weight: float = 1.0,
        ctrl_cost_weight: float = 0.1,
        healthy_reward: float = 0.0,
        healthy_z_range: tuple[float, float] | None = None,
        terminate_when_unhealthy: bool = True,
        reset_noise_scale: float = 0.1,
        exclude_current_positions_from_observation: bool = True,
        **kwargs: Any,
    ) -> None:
        check_v5_arguments(
            {
                **kwargs,
                "frame_skip": frame_skip,
                "forward_reward_weight": forward_reward_weight,
                "ctrl_cost_weight": ctrl_cost_weight,
                "healthy_reward": healthy_reward,
                "reset_noise_scale": reset_noise_scale,
            }
        )
        utils.EzPickle.__init__(
            self,
            xml_file,
            frame_skip,
            default_camera_config,
            forward_reward_weight,
            ctrl_cost_weight,
            healthy_reward,
            healthy_z_range,
            terminate_when_unhealthy,
            reset_noise_scale,
            exclude_current_positions_from_observation,
            **kwargs,
        )
        self._forward_reward_weight = forward_reward_weight
        self._ctrl_cost_weight = ctrl_cost_weight
        self._healthy_reward = healthy_reward
        self._terminate_when_unhealthy = terminate_when_unhealthy and healthy_z_range is not None
        self._healthy_z_range = (-np.inf, np.inf) if healthy_z_range is None else healthy_z_range
        self._reset_noise_scale = reset_noise_scale
        # MujocoEnv resolves a relative path inside Gymnasium's assets: make it the user's.
        MujocoEnv.__init__(
            self,
            os.path.abspath(os.fspath(xml_file)),
            frame_skip,
            observation_space=None,
            default_camera_config=default_camera_config,
            **kwargs,
        )
        self.metadata = {**self.metadata, "render_fps": int(np.round(1.0 / self.dt))}

        model = self.model
        moving = np.flatnonzero((model.body_parentid == 0) & (model.body_jntnum > 0))
        if moving.size == 0:
            raise ValueError(f"{xml_file}: no body attached to the world has a joint")
        self._root = int(moving[0])
        skipped = []
        if exclude_current_positions_from_observation:
            for j in range(
                model.body_jntadr[self._root],
                model.body_jntadr[self._root] + model.body_jntnum[self._root],
            ):
                adr = model.jnt_qposadr[j]
                if model.jnt_type[j] == _FREE:
                    skipped += [adr, adr + 1]
                elif model.jnt_type[j] == _SLIDE and abs(model.jnt_axis[j, 2]) == 0.0:
                    skipped.append(adr)  # a slide in the horizontal plane
        self._qpos_obs = np.setdiff1d(np.arange(model.nq), skipped)
        if default_camera_config is None:
            self.mujoco_renderer.default_cam_config = self._framing_camera()
        self.observation_structure = {"qpos": self._qpos_obs.size, "qvel": model.nv}
        n_obs = self._qpos_obs.size + model.nv
        self.observation_space = Box(-np.inf, np.inf, shape=(n_obs,), dtype=np.float64)

    def _framing_camera(self) -> dict[str, float]:
        """A side view of the whole robot (MuJoCo's own extent also spans the floor)."""
        data = mujoco.MjData(self.model)
        mujoco.mj_kinematics(self.model, data)
        robot = self.model.body_rootid[self.model.geom_bodyid] == self._root
        reach = np.linalg.norm(data.geom_xpos[robot] - data.xpos[self._root], axis=1)
        radius = float(np.max(reach + self.model.geom_rbound[robot]))
        return {"distance": 4.0 * radius, "elevation": -20.0, "azimuth": 90.0}

    @property
    def is_healthy(self) -> bool:
        low, high = self._healthy_z_range
        return bool(
            np.isfinite(self.state_vector()).all() and low <= self.data.xpos[self._root, 2] <= high
        )

    def control_cost(self, action: NDArray[np.float32]) -> float:
        return self._ctrl_cost_weight * float(np.sum(np.square(action)))

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float64], float, bool, bool, dict[str, Any]]:
        x_before = self.data.subtree_com[self._root, 0]
        self.do_simulation(action, self.frame_skip)
        x_after = self.data.subtree_com[self._root, 0]
        x_velocity = (x_after - x_before) / self.dt

        healthy = self.is_healthy
        forward_reward = self._forward_reward_weight * x_velocity
        healthy_reward = self._healthy_reward * healthy
        ctrl_cost = self.control_cost(action)
        reward = forward_reward + healthy_reward - ctrl_cost
        terminated = self._terminate_when_unhealthy and not healthy
        info = {
            "x_position": x_after,
            "x_velocity": x_velocity,
            "reward_forward": forward_reward,
            "reward_ctrl": -ctrl_cost,
            "reward_survive": healthy_reward,
        }
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), reward, terminated, False, info

    def _get_obs(self) -> NDArray[np.float64]:
        return np.concatenate((self.data.qpos[self._qpos_obs], self.data.qvel))

    def reset_model(self) -> NDArray[np.float64]:
        s = self._reset_noise_scale
        qpos = self.init_qpos + self.np_random.uniform(-s, s, size=self.model.nq)
        qvel = self.init_qvel + s * self.np_random.standard_normal(self.model.nv)
        self.set_state(qpos, qvel)
        return self._get_obs()

    def _reset_info(self) -> dict[str, float]:
        return {"x_position": self.data.subtree_com[self._root, 0]}
