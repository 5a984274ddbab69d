"""2-D point-mass navigation to the origin, with and without the obstacle (paper Sec. 4 and appendix).

State = observation = position, clipped to [-1.5, 1.5]^2; action = velocity in [-1, 1]^2;
position += action * dt. Starts lie on the unit circle at fixed angles plus uniform angular noise.
"""

from __future__ import annotations

import math
from typing import ClassVar

import torch

from bcirl_cli.envs.base import BatchedEnv

ARENA = 1.5  # positions are clipped to [-ARENA, ARENA]^2

# Obstacle: a rectangle centred at (0.5, 0.5), 0.44 long x 0.1 thick, rotated -45 degrees, so that
# it lies across the straight path from the 45-degree start to the goal.
OBSTACLE_CENTRE = (0.5, 0.5)
OBSTACLE_SIZE = (0.44, 0.1)  # (length along the rotated x axis, thickness)
OBSTACLE_ANGLE = -math.pi / 4


class PointMassEnv(BatchedEnv):
    env_id = "pointmass"
    gym_id = "bcirl/PointMass-v0"
    obs_dim = 2
    obs_bound = ARENA
    act_dim = 2
    horizon = 5
    dt = 0.25
    distributions = ("train", "test")
    #: start angles (degrees) and uniform angular noise (rad) of each distribution
    start_angles: ClassVar[dict[str, tuple[float, ...]]] = {
        "train": (45.0, 135.0, 225.0, 315.0),
        "test": (0.0, 90.0, 180.0, 270.0),
    }
    start_noise: ClassVar[dict[str, float]] = {"train": 0.05, "test": 0.05}

    def sample_start(self, n: int) -> torch.Tensor:
        angles = torch.tensor(self.start_angles[self.dist]).deg2rad()
        if self.stratified:  # one start per angle in turn (used for the shipped demos)
            which = torch.arange(n) % len(angles)
        else:
            which = torch.randint(len(angles), (n,), generator=self.generator)
        noise = self.start_noise[self.dist]
        theta = angles[which] + (torch.rand(n, generator=self.generator) * 2 - 1) * noise
        return torch.stack([theta.cos(), theta.sin()], dim=1)

    def dynamics(self, state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return (state + action * self.dt).clamp(-ARENA, ARENA)

    def distance(self, obs: torch.Tensor) -> torch.Tensor:
        return obs.norm(dim=-1)


def inside_obstacle(pos: torch.Tensor) -> torch.Tensor:
    """Boolean (N,): whether each position lies inside (or on the edge of) the obstacle."""
    c, s = math.cos(OBSTACLE_ANGLE), math.sin(OBSTACLE_ANGLE)
    d = pos - pos.new_tensor(OBSTACLE_CENTRE)
    along = d[:, 0] * c + d[:, 1] * s  # coordinate along the rectangle's length
    across = -d[:, 0] * s + d[:, 1] * c  # coordinate along its thickness
    return (along.abs() <= OBSTACLE_SIZE[0] / 2) & (across.abs() <= OBSTACLE_SIZE[1] / 2)


class PointMassObstacleEnv(PointMassEnv):
    """Point mass with a wall across the straight path; a step that would end inside it is rejected."""

    env_id = "pointmass-obstacle"
    gym_id = "bcirl/PointMassObstacle-v0"
    horizon = 50
    dt = 0.05
    start_angles: ClassVar[dict[str, tuple[float, ...]]] = {"train": (45.0,), "test": (45.0,)}
    # the authors' release evaluates in the same region with wider noise (0.1 rad)
    start_noise: ClassVar[dict[str, float]] = {"train": 0.05, "test": 0.1}

    def dynamics(self, state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        proposed = super().dynamics(state, action)
        blocked = inside_obstacle(proposed)
        return torch.where(blocked[:, None], state, proposed)
