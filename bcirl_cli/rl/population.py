"""A population of learners that share one reward: members side by side (``rl.stack``), restarted
from fresh inits on a staggered schedule so that at any time it spans young and old learners.

Member 0 is the run's own learner (its seed's streams, never restarted: the policy registered with
the reward). Members 1..K-1 take their own streams (``Seeds.member``) and restart every
``lifetime`` outer iterations, member k first at iteration ``(k - 1) * lifetime // (K - 1)``, so
their ages spread evenly over a lifetime; a decaying policy lr decays over each member's own life.
A population of one is the learner itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from bcirl_cli.config import PPOConfig
from bcirl_cli.rl.agent import Agent
from bcirl_cli.rl.optim import AdamState
from bcirl_cli.rl.ppo import learning_rate
from bcirl_cli.rl.seeds import Seeds


@dataclass(frozen=True)
class Restarts:
    size: int  # K, members of the population
    lifetime: int | None  # outer iterations between a member's restarts; None: never

    def offset(self, k: int) -> int:
        """The iteration of member k's first restart (k >= 1); 0 means its first is at ``lifetime``."""
        assert self.lifetime is not None and 1 <= k < self.size
        return (k - 1) * self.lifetime // (self.size - 1)

    def life(self, k: int, it: int) -> tuple[int, int]:
        """(age, length) of member k's current life at iteration ``it``: iterations since its last
        start and how long that life lasts (member 0, and every member without restarts: the run)."""
        if self.lifetime is None or k == 0:
            return it, 0
        off = self.offset(k)
        if it < off:  # its first life ends early, at its first restart: the ages spread from the start
            return it, off
        since = (it - off) % self.lifetime
        return since, self.lifetime

    def learning_rates(
        self, base: float, *, decay: bool, it: int, update: int, updates_per_iteration: int, total_updates: int
    ) -> float | torch.Tensor:
        """The policy lr of every member at inner update ``update`` of iteration ``it``: member 0's
        on the run's schedule, each restarting member's on its own life's (decaying to 0 at its end,
        as a transfer's does over its budget), so that a member born late still learns."""
        run = learning_rate(base, decay=decay, update=it * updates_per_iteration + update, total_updates=total_updates)
        if self.lifetime is None or self.size == 1 or not decay:
            return run
        rates = [run]
        for k in range(1, self.size):
            age, length = self.life(k, it)
            rates.append(
                learning_rate(
                    base,
                    decay=True,
                    update=age * updates_per_iteration + update,
                    total_updates=length * updates_per_iteration,
                )
            )
        return torch.tensor(rates, dtype=torch.float64)

    def due(self, it: int) -> list[tuple[int, int]]:
        """(member, generation) of every member that restarts at the start of iteration ``it``;
        generation g is the member's g-th fresh policy (its first, at iteration 0, is 0)."""
        if self.lifetime is None or it == 0:
            return []
        out = []
        for k in range(1, self.size):
            off = self.offset(k)
            if it >= off and (it - off) % self.lifetime == 0:
                out.append((k, (it - off) // self.lifetime + (1 if off else 0)))
        return out


def members(seeds: Seeds, size: int) -> list[Seeds]:
    return [seeds.member(k) for k in range(size)]


def fresh_agent(*, obs_dim: int, act_dim: int, cfg: PPOConfig, seeds: Seeds, generation: int) -> Agent:
    """A member's ``generation``-th fresh policy; the global RNG its init reseeds is put back."""
    with torch.random.fork_rng(devices=[]):
        return Agent.create(obs_dim=obs_dim, act_dim=act_dim, cfg=cfg, seed=seeds.restart_init(generation))


def restart(agent: Agent, k: int, fresh: Agent) -> None:
    """Member ``k`` of the stacked ``agent`` becomes ``fresh``: its weights, zero Adam moments and
    step counts (per member, ``AdamState.step`` a tensor)."""

    def put(rows: torch.Tensor, row: torch.Tensor) -> torch.Tensor:
        out = rows.detach().clone()
        out[k] = row.detach()
        return out

    def zero(state: AdamState) -> AdamState:
        step = state.step
        if isinstance(step, torch.Tensor):  # an int: every member's moments restart together (inner_adam=fresh)
            step = step.clone()
            step[k] = 0
        return AdamState(step, put(state.m, torch.zeros_like(state.m[k])), put(state.v, torch.zeros_like(state.v[k])))

    agent.actor_params = put(agent.actor_params, fresh.actor_params).requires_grad_(True)
    agent.critic_params = put(agent.critic_params, fresh.critic_params).requires_grad_(True)
    agent.actor_opt, agent.critic_opt = zero(agent.actor_opt), zero(agent.critic_opt)


def counted_per_member(agent: Agent) -> None:
    """Give a stacked agent's Adam states one step count per member (they restart apart)."""
    size = agent.actor_params.shape[0]
    for name in ("actor_opt", "critic_opt"):
        s: AdamState = getattr(agent, name)
        setattr(agent, name, AdamState(torch.full((size,), float(s.step), dtype=torch.float64), s.m, s.v))
