"""What a learned reward sees: a named, fixed map from an env's observation to the reward net's input.

The default, ``obs``, is the observation itself. Fetch's observation holds the absolute end-effector
position and goal beside their offset; a reward fitted to the true -distance on train states from
[joints, ee, goal] ranks Hard states barely better than chance (rank correlation 0.10, against 0.68
for the offset alone; issue 14's diagnosis): absolute positions let it fit the training cube in
ways that do not carry to new goals. The Fetch maps drop them, in fixed units:

* ``fetch-relative``: [(q - HOME) / JOINT_RANGE, (goal - ee) / OFFSET_SCALE] (10-D), what
  habitat-lab's reach task observes (the joints and the goal relative to the end effector);
* ``fetch-offset``: (goal - ee) / OFFSET_SCALE alone (3-D).

TriFinger observes its 9 joint angles (~1-2 rad), and the task lies within ~0.4 rad of the
demonstrated start; on raw angles every fan-in tanh unit is nearly linear over that set, so the
reward starts as a tilted plane that PPO follows to the joint limits:

* ``trifinger-centred``: (q - S0_DEMO) / 0.1 rad (9-D).

The map is part of the reward (its name is stored in ``RewardSpec.inputs``), so a registered reward
evaluates the same function wherever it is loaded or transferred, and it is exported with it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import torch

from bcirl_cli.envs import fetch, trifinger

#: radians a joint can move in one Fetch episode at full speed: joint deviations become ~[-1, 1]
JOINT_RANGE = fetch.JOINT_STEP * fetch.FetchReachEnv.horizon
OFFSET_SCALE = fetch.OFFSET_SCALE  # metres per unit of the goal offset (the success radius)
TRIFINGER_CENTRE = torch.tensor(trifinger.S0_DEMO)  # the demonstrated start, rad
TRIFINGER_SCALE = torch.tensor(0.1)  # rad per unit: about a quarter of the task's reach in joint space


@dataclass(frozen=True)
class RewardInput:
    name: str
    in_dim: int  # the observation size the map takes
    out_dim: int  # the reward net's input size
    env: str | None  # the env whose observation layout it reads (None: any)
    fn: Callable[[torch.Tensor], torch.Tensor]
    summary: str

    def __call__(self, obs: torch.Tensor) -> torch.Tensor:
        if obs.shape[-1] != self.in_dim:
            raise ValueError(
                f"reward input {self.name!r} takes {self.in_dim}-D observations, got shape {tuple(obs.shape)}"
            )
        return self.fn(obs)


def _fetch_offset(obs: torch.Tensor) -> torch.Tensor:
    return obs[..., fetch.FetchReachEnv.OFFSET]  # (goal - ee) / OFFSET_SCALE, as the env observes it


def _fetch_relative(obs: torch.Tensor) -> torch.Tensor:
    q = (obs[..., fetch.FetchReachEnv.Q] - obs.new_tensor(fetch.HOME)) / JOINT_RANGE
    return torch.cat([q, _fetch_offset(obs)], dim=-1)


def _trifinger_centred(obs: torch.Tensor) -> torch.Tensor:
    return (obs - TRIFINGER_CENTRE) / TRIFINGER_SCALE


REWARD_INPUTS: dict[str, RewardInput] = {
    r.name: r
    for r in (
        RewardInput(
            "fetch-relative",
            fetch.FetchReachEnv.obs_dim,
            10,
            "fetch",
            _fetch_relative,
            "joints (rad from HOME, / 1.2) and goal - end effector (m / 0.1)",
        ),
        RewardInput(
            "fetch-offset", fetch.FetchReachEnv.obs_dim, 3, "fetch", _fetch_offset, "goal - end effector (m / 0.1)"
        ),
        RewardInput(
            "trifinger-centred",
            trifinger.TriFingerReachEnv.obs_dim,
            trifinger.TriFingerReachEnv.obs_dim,
            "trifinger",
            _trifinger_centred,
            "joint angles (rad from the demonstrated start, / 0.1)",
        ),
    )
}
NAMES = ("obs", *REWARD_INPUTS)


def reward_input(name: str) -> RewardInput | None:
    """The map called ``name`` (None for ``obs``, the identity); ValueError for an unknown name."""
    if name == "obs":
        return None
    try:
        return REWARD_INPUTS[name]
    except KeyError:
        raise ValueError(f"unknown reward input {name!r}; choose one of {', '.join(NAMES)}") from None


def check_reward_input(name: str, *, env_id: str, obs_dim: int) -> None:
    """ValueError unless the map ``name`` reads this env's observations."""
    r = reward_input(name)
    if r is not None and (r.env not in (None, env_id) or r.in_dim != obs_dim):
        raise ValueError(
            f"reward input {name!r} reads {r.env}'s {r.in_dim}-D observations, not {env_id}'s {obs_dim}-D ones"
        )
