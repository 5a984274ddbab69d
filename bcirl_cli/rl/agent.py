"""The policy: actor and critic modules with their flat parameters and Adam states (``Agent``),
and the Gaussian policy's log-likelihoods (raw, and of the executed, clipped action).

Kept apart from the PPO update (``rl/ppo.py``) because every method, the policy store and the
evaluation read an agent without training it.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass

import torch

from bcirl_cli.config import PPOConfig
from bcirl_cli.rl.nets import Actor, Critic, Functional, Params
from bcirl_cli.rl.optim import AdamState

LOG_SQRT_2PI = 0.5 * math.log(2 * math.pi)


@dataclass
class Agent:
    """Actor and critic modules (the architecture) with their current parameters and optimisers."""

    actor: Functional  # Actor used as f(params, obs) -> (mean, log_std)
    critic: Functional  # Critic used as f(params, obs) -> value
    actor_params: Params
    critic_params: Params
    actor_opt: AdamState
    critic_opt: AdamState

    @staticmethod
    def create(*, obs_dim: int, act_dim: int, cfg: PPOConfig, seed: int) -> "Agent":
        torch.manual_seed(seed)
        actor = Functional(
            Actor(
                obs_dim=obs_dim,
                act_dim=act_dim,
                hidden=cfg.hidden,
                init_log_std=cfg.init_log_std,
                squash_mean=cfg.squash_mean,
            )
        )
        critic = Functional(Critic(obs_dim=obs_dim, hidden=cfg.hidden, out_gain=cfg.critic_init_gain))
        ap, cp = actor.init_params(), critic.init_params()
        return Agent(actor, critic, ap, cp, AdamState.zeros_like(ap), AdamState.zeros_like(cp))

    @staticmethod
    def stack(agents: "list[Agent]") -> "Agent":
        """Several seeds' agents as one, with a leading seed axis (a stack of one is that agent)."""
        if len(agents) == 1:
            return agents[0]
        cat = lambda xs: torch.stack([x.detach() for x in xs]).requires_grad_(True)  # noqa: E731
        opt = lambda xs: AdamState(xs[0].step, torch.stack([x.m for x in xs]), torch.stack([x.v for x in xs]))  # noqa: E731
        first = agents[0]
        return Agent(
            first.actor,
            first.critic,
            cat([a.actor_params for a in agents]),
            cat([a.critic_params for a in agents]),
            opt([a.actor_opt for a in agents]),
            opt([a.critic_opt for a in agents]),
        )

    def member(self, i: int) -> "Agent":
        """Seed ``i`` of a stacked agent, as its own agent."""
        one = lambda x: x[i].detach().clone().requires_grad_(True)  # noqa: E731
        opt = lambda s: AdamState(s.step, s.m[i].detach().clone(), s.v[i].detach().clone())  # noqa: E731
        return Agent(
            self.actor,
            self.critic,
            one(self.actor_params),
            one(self.critic_params),
            opt(self.actor_opt),
            opt(self.critic_opt),
        )

    def detach_(self) -> None:
        """Cut the graph to earlier updates (BC-IRL warm-starts the next iteration from here)."""
        self.actor_params = self.actor_params.detach().requires_grad_(True)
        self.actor_opt = self.actor_opt.detach()

    def act(self, obs: torch.Tensor, *, deterministic: bool = True, generator=None) -> torch.Tensor:
        with torch.no_grad():
            mean, log_std = self.actor(self.actor_params, obs)
            if deterministic:
                return mean.clamp(-1.0, 1.0)
            noise = torch.randn(mean.shape, generator=generator)
            return mean + log_std.exp() * noise

    def state_dict(self) -> dict[str, dict[str, torch.Tensor]]:
        return {"actor": self.actor.state_dict(self.actor_params), "critic": self.critic.state_dict(self.critic_params)}

    def load_state(self, state: dict[str, dict[str, torch.Tensor]]) -> None:
        """Parameters from ``state_dict()``'s form (KeyError/RuntimeError if the architecture differs)."""
        self.actor_params = self.actor.layout.flatten(state["actor"]).requires_grad_(True)
        self.critic_params = self.critic.layout.flatten(state["critic"]).requires_grad_(True)

    def to_bytes(self) -> bytes:
        """``state_dict()`` as a torch.save payload (the ``policy.pt`` of an artefact)."""
        buf = io.BytesIO()
        torch.save(self.state_dict(), buf)
        return buf.getvalue()


def gaussian_logprob(mean: torch.Tensor, log_std: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
    z = (action - mean) / log_std.exp()
    return (-0.5 * z * z - log_std - LOG_SQRT_2PI).sum(-1)


def executed_logprob(mean: torch.Tensor, log_std: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
    """Log-likelihood of the action the env executes, clip(a, -1, 1), under the Gaussian policy.

    Every command past a bound executes as the bound, so a component at +-1 has probability mass
    P(a >= 1) (resp. P(a <= -1)); inside the box it is the Gaussian density. This is the density
    of the trajectory itself (a state sequence), and the one that matters for demos: their actions
    are executed ones, often at the bound, and a policy whose mean PPO pushed past the bound in
    the demo's direction reproduces them exactly, while its raw density at +-1 would call them
    nearly impossible (GCL's Z_hat, AIRL's logit). And as an entropy bonus, E[-log p] of it stays
    bounded as the std grows (the mass piles onto the two bounds), where the raw density's grows
    like log std.
    """
    a = action.clamp(-1.0, 1.0)
    std = log_std.exp()
    inside = -0.5 * ((a - mean) / std) ** 2 - log_std - 0.5 * math.log(2 * math.pi)
    high = torch.special.log_ndtr((mean - 1.0) / std)
    low = torch.special.log_ndtr((-1.0 - mean) / std)
    return torch.where(a >= 1.0, high, torch.where(a <= -1.0, low, inside)).sum(-1)
