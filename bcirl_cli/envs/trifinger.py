"""TriFinger reach (paper Sec. 5): each of three 3-joint fingers moves its tip to its own 3-D goal.

Robot: the vendored TriFinger Pro URDF (``assets/trifinger/trifingerpro.urdf``, BSD-3, meshes
replaced by primitives), fixed base at the origin; fingers 0, 120 and 240 degrees around the
vertical axis hang from the holder at z = 0.29 m. Joint limits per finger (rad): low
[-0.33, 0, -2.7], high [1, 1.57, 0] (the URDF's soft limits).

State = observation (9-D): the joint angles, finger by finger (upper, middle, lower joint).
Action (9-D, clipped to [-1, 1]): joint *position* control. The position target of joint i is
moved to q_i + a_i * ``TARGET_STEP`` (0.15 rad) and clamped to the limits; the torch model tracks
the target exactly within a step, the pybullet backend runs POSITION_CONTROL motors toward it for
``DT`` = 0.1 s of physics with gravity. Horizon T = 5.

Task: one fixed goal per fingertip (``GOALS``, 9-D), the fingertip positions of the fixed joint
configuration ``GOAL_Q``; the demonstrated start ``S0_DEMO`` is (0, 0.9, -1.7) for every finger,
a relaxed pose with the tips about 0.21 m below the holder. The fingers travel different distances
(0.075 m, 0.059 m and 0.122 m from S0_DEMO). Metric ``distance`` = mean over the three fingers of
||tip - goal|| (m), at the end of the episode ("final distance").
Hand-engineered dense reward = -distance of the state reached; the expert PPO
(``PRESETS["trifinger"]["expert"]``) learns on it, and ``demos/trifinger.h5`` holds its one train
episode (final distance about 0.001 m).

Distributions: ``train`` starts exactly at S0_DEMO; ``easy``/``medium``/``hard`` draw
s0 ~ N(S0_DEMO, delta^2 I) with delta = 0.01 / 0.03 / 0.05 rad (standard deviation), clamped to
the joint limits (never active at these widths).
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np
import torch

from bcirl_cli.envs.base import BatchedEnv
from bcirl_cli.envs.kinematics import Chain, asset_path, parse_chain

if TYPE_CHECKING:  # pybullet loads only when a scene is made
    from bcirl_cli.envs.bullet import BulletRobots

URDF = asset_path("trifinger", "trifingerpro.urdf")
FINGERS = (0, 120, 240)
JOINTS = tuple(
    f"finger_{part}_joint_{a}" for a in FINGERS for part in ("base_to_upper", "upper_to_middle", "middle_to_lower")
)
TIPS = tuple(f"finger_tip_link_{a}" for a in FINGERS)
LOWER = (-0.33, 0.0, -2.7)
UPPER = (1.0, 1.57, 0.0)
S0_DEMO = (0.0, 0.9, -1.7) * 3
#: goal joint configuration per finger; its fingertip positions are the goals
GOAL_Q = (0.25, 0.75, -1.45, -0.15, 1.05, -2.0, 0.4, 0.6, -1.3)
START_STD: dict[str, float] = {"train": 0.0, "easy": 0.01, "medium": 0.03, "hard": 0.05}
TARGET_STEP = 0.15  # rad: largest change of a joint's position target per step
DT = 0.1  # s per env step (pybullet backend)


@lru_cache(maxsize=1)
def finger_chains() -> tuple[Chain, Chain, Chain]:
    first, second, third = (parse_chain(URDF, "base_link", tip) for tip in TIPS)
    chains = (first, second, third)
    for f, chain in enumerate(chains):
        assert tuple(chain.joint_names) == JOINTS[3 * f : 3 * f + 3], chain.joint_names
        assert torch.allclose(chain.lower, torch.tensor(LOWER)) and torch.allclose(chain.upper, torch.tensor(UPPER))
    return chains


def fingertips(q: torch.Tensor) -> torch.Tensor:
    """Fingertip positions (N, 3, 3) of joint angles q (N, 9)."""
    return torch.stack([c.forward(q[:, 3 * f : 3 * f + 3]) for f, c in enumerate(finger_chains())], dim=1)


GOALS = tuple(fingertips(torch.tensor([GOAL_Q], dtype=torch.float64))[0].flatten().tolist())


def bullet_spec():
    from bcirl_cli.envs.bullet import Camera, RobotSpec

    return RobotSpec(
        urdf=URDF,
        joints=JOINTS,
        tips=TIPS,
        control="position",
        dt=DT,
        forces=(10.0,) * 9,
        position_gain=0.5,
        velocity_gain=1.0,
        camera=Camera(target=(0.0, 0.0, 0.12), distance=0.7, yaw=60.0, pitch=-30.0),
    )


class TriFingerReachEnv(BatchedEnv):
    env_id = "trifinger"
    gym_id = "bcirl/TriFingerReach-v0"
    obs_dim = 9
    act_dim = 9
    horizon = 5
    distributions = ("train", "easy", "medium", "hard")
    backends = ("torch", "pybullet")
    metric_name = "final distance"
    success_threshold = 0.01

    def __init__(self, *, num_envs: int, dist: str = "train", seed: int | None = None, backend: str = "torch"):
        super().__init__(num_envs=num_envs, dist=dist, seed=seed, backend=backend)
        self.chains = finger_chains()
        self.goal = torch.tensor(GOALS, dtype=torch.float32)  # (9,) tip goals, finger by finger
        self.s0 = torch.tensor(S0_DEMO, dtype=torch.float32)
        self.lower = torch.tensor(LOWER * 3)
        self.upper = torch.tensor(UPPER * 3)
        self.bullet = None
        self._viewer: BulletRobots | None = None
        if backend == "pybullet":
            from bcirl_cli.envs.bullet import BulletRobots

            self.bullet = BulletRobots(bullet_spec(), num_envs)

    def clamp(self, q: torch.Tensor) -> torch.Tensor:
        return torch.maximum(torch.minimum(q, self.upper), self.lower)

    def sample_start(self, n: int) -> torch.Tensor:
        std = START_STD[self.dist]
        q = self.clamp(self.s0 + std * torch.randn(n, 9, generator=self.generator))
        if self.bullet is not None:
            self.bullet.reset(q.double().numpy())
            q = torch.as_tensor(self.bullet.joint_positions(), dtype=torch.float32)
        return q

    def dynamics(self, state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        target = self.clamp(state + action * TARGET_STEP)
        if self.bullet is None:
            return target
        self.bullet.step(target.double().numpy())
        return torch.as_tensor(self.bullet.joint_positions(), dtype=torch.float32)

    def fingertips(self, obs: torch.Tensor) -> torch.Tensor:
        """(N, 3, 3) fingertip positions of an observation batch (torch model)."""
        return fingertips(obs[:, :9])

    def distance(self, obs: torch.Tensor) -> torch.Tensor:
        """Mean fingertip distance (...) of observations (..., 9): a rollout's (T, N, 9) too."""
        flat = obs.reshape(-1, obs.shape[-1])
        err = self.fingertips(flat) - self.goal.view(3, 3).to(obs.dtype)
        return err.norm(dim=-1).mean(dim=-1).reshape(obs.shape[:-1])

    def render_rgb(self) -> np.ndarray:
        """RGB frame (H, W, 3) uint8 of env copy 0, the three tip goals as red spheres."""
        if self.state is None:
            self.reset_torch()
        assert self.state is not None
        scene = self.bullet
        if scene is None:
            if self._viewer is None:
                from bcirl_cli.envs.bullet import BulletRobots

                self._viewer = BulletRobots(bullet_spec(), 1)
            scene = self._viewer
            scene.reset(self.state[:1].double().numpy())
        scene.set_markers(np.asarray(GOALS).reshape(3, 3), radius=0.012)
        return scene.render()
