"""Fetch reach (paper Sec. 5): move the end effector of Fetch's 7-joint arm to a 3-D goal.

Robot: the vendored ``assets/fetch/fetch_arm.urdf`` (kinematics of fetch_ros' fetch_description),
base fixed at the origin, torso lift locked at ``TORSO_HEIGHT``. All positions are in the base
frame (x forward, y left, z up), in metres.

State (13-D): the 7 arm joint angles (shoulder pan, shoulder lift, upper-arm roll, elbow flex,
forearm roll, wrist flex, wrist roll; rad), the end-effector position (3) and the goal (3). The end
effector is ``ee_link``, 0.08 m ahead of ``gripper_link`` (between the finger pads). Observation
(16-D): the state and the goal relative to the end effector, (goal - ee) / ``OFFSET_SCALE`` (3),
as habitat-lab's reach task observes it. Without the offset a 1 x 128 tanh policy has to subtract
two absolute points to act: PPO with AIRL's policy settings (lr 1e-4 decaying, initial log-std -1)
on the dense reward reached 31-52% train success in 1M steps; with it, 100% from 205k on (seed 0).

Action (7-D, clipped to [-1, 1]): desired joint velocities as a fraction of ``MAX_JOINT_SPEED``.
One step lasts ``DT`` seconds, so the torch model moves joint i by a_i * MAX_JOINT_SPEED * DT
(= ``JOINT_STEP`` rad), then clamps to the URDF position limits (the three roll joints, continuous
on the real robot, are clamped to +-pi). The pybullet backend commands the velocity
(q_target - q) / DT to velocity motors for DT seconds of simulated physics. Horizon 20 steps.

Metric: ``distance`` = ||ee - goal||; an episode succeeds if the final distance is under 0.1 m.
Hand-engineered rewards (``BatchedEnv.task_reward``): dense = -distance of the state reached,
sparse = success. The expert PPO (``PRESETS["fetch"]["expert"]``) learns on the plain dense reward;
no extra shaping is needed: 100% deterministic train success within 1M steps (by ~200k) on every
seed tried. ``demos/fetch.h5`` holds 100 train episodes of that expert (seed 0), all successful.

Distributions (goals uniform in axis-aligned cubes sharing the corner ``GOAL_CORNER``; starts =
``HOME`` + uniform joint noise of half-width ``START_NOISE[dist]``, clamped to the limits):
  train            goals in the 0.2 m cube [c, c + 0.2]^3            start noise +-0.05 rad
  easy/medium/hard goals in [c, c + g_max]^3, g_max = 0.25/0.4/0.55  start noise +-0.1/0.15/0.2
  region-*         as easy/medium/hard, but goals inside the training cube are resampled

Calibrated constants. TORSO_HEIGHT = 0.15 m puts the shoulder-lift axis at z = 0.94 m. The goal
corner c = (0.45, -0.25, 0.6) puts the training cube in front of and below the shoulder, slightly to
the robot's right; the Hard cube then spans x 0.45..1.0, y -0.25..0.3, z 0.6..1.15, all reachable.
HOME puts the end effector 0.08 m above the middle of the training cube's top face (so a policy
that does nothing succeeds on ~2% of training goals). JOINT_STEP = 0.06 rad per step
(MAX_JOINT_SPEED 0.6 rad/s for DT = 0.1 s, under every arm joint's URDF velocity limit of
1.26-2.27 rad/s): the scripted damped-least-squares expert (``experts.fetch_expert``) then
succeeds on 100% of 4096 torch-backend episodes of every distribution (bench/envs.py); it drops
to 95% on Hard at 0.035 rad and 77% at 0.025 rad, so 0.06 leaves slack for learned policies.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import TYPE_CHECKING, ClassVar

import numpy as np
import torch

from bcirl_cli.envs.base import BatchedEnv
from bcirl_cli.envs.kinematics import Chain, asset_path, parse_chain

if TYPE_CHECKING:  # pybullet loads only when a scene is made
    from bcirl_cli.envs.bullet import BulletRobots

URDF = asset_path("fetch", "fetch_arm.urdf")
ARM_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "upperarm_roll_joint",
    "elbow_flex_joint",
    "forearm_roll_joint",
    "wrist_flex_joint",
    "wrist_roll_joint",
)
EE_LINK = "ee_link"
TORSO_HEIGHT = 0.15  # m, torso_lift_joint (range 0 .. 0.386)
#: home arm pose (rad): upper arm raised, elbow and wrist bent, gripper pointing down, end
#: effector at (0.55, -0.15, 0.88), 0.08 m above the middle of the training cube's top face
HOME = (-0.28, -1.0, 0.0, 0.93, 0.0, 1.87, 0.0)
GOAL_CORNER = (0.45, -0.25, 0.6)  # m, the corner shared by every goal cube
TRAIN_SIDE = 0.2  # m, side of the training goal cube
G_MAX: dict[str, float] = {"train": TRAIN_SIDE, "easy": 0.25, "medium": 0.4, "hard": 0.55}
START_NOISE: dict[str, float] = {"train": 0.05, "easy": 0.1, "medium": 0.15, "hard": 0.2}
DT = 0.1  # s per env step
MAX_JOINT_SPEED = 0.6  # rad/s at |action| = 1 (URDF limits: 1.26 .. 2.27 rad/s)
JOINT_STEP = MAX_JOINT_SPEED * DT  # rad per step at |action| = 1
ROLL_LIMIT = math.pi  # soft limit for the continuous roll joints
#: metres per unit of the observed goal offset: the success radius, so |offset| < 1 is a success
OFFSET_SCALE = 0.1


@lru_cache(maxsize=1)
def fetch_chain() -> Chain:
    """The torch kinematic model: base_link -> ee_link with the torso locked."""
    chain = parse_chain(URDF, "base_link", EE_LINK, locked={"torso_lift_joint": TORSO_HEIGHT})
    assert tuple(chain.joint_names) == ARM_JOINTS, chain.joint_names
    chain.lower = chain.lower.clamp(min=-ROLL_LIMIT)
    chain.upper = chain.upper.clamp(max=ROLL_LIMIT)
    return chain


def bullet_spec():
    from bcirl_cli.envs.bullet import Camera, RobotSpec

    chain = fetch_chain()
    return RobotSpec(
        urdf=URDF,
        joints=ARM_JOINTS,
        tips=(EE_LINK,),
        control="velocity",
        dt=DT,
        # motors strong enough to track the commanded velocity under gravity (the URDF effort
        # limits, 7-132 N m, are not enforced: the task is about where the arm goes, not torque)
        forces=tuple(max(500.0, float(e)) for e in chain.effort),
        locked={"torso_lift_joint": TORSO_HEIGHT},
        camera=Camera(target=(0.4, 0.0, 0.75), distance=2.0, yaw=0.0, pitch=-20.0),  # side view
    )


class FetchReachEnv(BatchedEnv):
    env_id = "fetch"
    gym_id = "bcirl/FetchReach-v0"
    obs_dim = 16
    act_dim = 7
    horizon = 20
    distributions = ("train", "easy", "medium", "hard", "region-easy", "region-medium", "region-hard")
    backends = ("torch", "pybullet")
    metric_name = "success rate"
    success_threshold = 0.1
    #: slices of the state and observation vectors (the offset: observation only)
    Q, EE, GOAL, OFFSET = slice(0, 7), slice(7, 10), slice(10, 13), slice(13, 16)
    level_of: ClassVar[dict[str, str]] = {d: d.removeprefix("region-") for d in distributions}

    def __init__(self, *, num_envs: int, dist: str = "train", seed: int | None = None, backend: str = "torch"):
        super().__init__(num_envs=num_envs, dist=dist, seed=seed, backend=backend)
        self.chain = fetch_chain()
        self.level = self.level_of[dist]
        self.exclude_train = dist.startswith("region-")
        self.bullet = None
        self._viewer: BulletRobots | None = None  # a one-copy pybullet scene for render_rgb on the torch backend
        if backend == "pybullet":
            from bcirl_cli.envs.bullet import BulletRobots

            self.bullet = BulletRobots(bullet_spec(), num_envs)

    # -- distributions ----------------------------------------------------------------------
    def goal_box(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(low, high) corners of this distribution's goal cube."""
        lo = torch.tensor(GOAL_CORNER)
        return lo, lo + G_MAX[self.level]

    @staticmethod
    def in_train_cube(goal: torch.Tensor) -> torch.Tensor:
        lo = goal.new_tensor(GOAL_CORNER)
        return ((goal >= lo) & (goal <= lo + TRAIN_SIDE)).all(dim=-1)

    def sample_goals(self, n: int) -> torch.Tensor:
        lo, hi = self.goal_box()
        goal = lo + (hi - lo) * torch.rand(n, 3, generator=self.generator)
        while self.exclude_train:  # rejection sampling: resample the goals inside the training cube
            bad = self.in_train_cube(goal)
            if not bad.any():
                break
            k = int(bad.sum())
            goal[bad] = lo + (hi - lo) * torch.rand(k, 3, generator=self.generator)
        return goal

    def sample_start(self, n: int) -> torch.Tensor:
        noise = START_NOISE[self.level]
        q = torch.tensor(HOME) + (torch.rand(n, 7, generator=self.generator) * 2 - 1) * noise
        q = self.chain.clamp(q)
        goal = self.sample_goals(n)
        if self.bullet is not None:
            self.bullet.reset(q.double().numpy())
            q, ee = self._read_bullet()
        else:
            ee = self.chain.forward(q)
        return torch.cat([q, ee, goal], dim=1)

    # -- dynamics ---------------------------------------------------------------------------
    def dynamics(self, state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        q, goal = state[:, self.Q], state[:, self.GOAL]
        target = self.chain.clamp(q + action * JOINT_STEP)
        if self.bullet is not None:
            self.bullet.step(((target - q) / DT).double().numpy())
            q, ee = self._read_bullet()
        else:
            q, ee = target, self.chain.forward(target)
        return torch.cat([q, ee, goal], dim=1)

    def _read_bullet(self) -> tuple[torch.Tensor, torch.Tensor]:
        assert self.bullet is not None
        q = torch.as_tensor(self.bullet.joint_positions(), dtype=torch.float32)
        ee = torch.as_tensor(self.bullet.tip_positions()[:, 0], dtype=torch.float32)
        return q, ee

    def observe(self, state: torch.Tensor) -> torch.Tensor:
        """[state, (goal - ee) / OFFSET_SCALE]."""
        if state.shape[-1] != 13:
            raise ValueError(f"Fetch state must be 13-D [q, ee, goal], got shape {tuple(state.shape)}")
        offset = (state[..., self.GOAL] - state[..., self.EE]) / OFFSET_SCALE
        return torch.cat([state, offset], dim=-1)

    def distance(self, obs: torch.Tensor) -> torch.Tensor:
        """||ee - goal|| of states or observations (both start with [q, ee, goal])."""
        return (obs[:, self.EE] - obs[:, self.GOAL]).norm(dim=-1)

    # -- rendering --------------------------------------------------------------------------
    def render_rgb(self) -> np.ndarray:
        """RGB frame (H, W, 3) uint8 of env copy 0 with its goal as a red sphere."""
        if self.state is None:
            self.reset_torch()
        assert self.state is not None
        s = self.state[0].double().numpy()
        scene = self.bullet
        if scene is None:  # torch backend: pose a one-copy pybullet scene like the state
            if self._viewer is None:
                from bcirl_cli.envs.bullet import BulletRobots

                self._viewer = BulletRobots(bullet_spec(), 1)
            scene = self._viewer
            scene.reset(s[None, self.Q])
        scene.set_markers(s[None, self.GOAL], radius=0.03)
        return scene.render()
