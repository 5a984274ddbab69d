"""Every method behind one table, each entry holding its own facts.

An entry says which config the method takes, its learn function, what it registers, whether it
trains a policy, which envs it can run on and whether it takes ``--inner-updates``; its budget is
its config's (``budget_per_iteration``, ``outer_iterations``: declared once, on the config). The
pipeline asks the entry; it never asks for a method by name.

The table imports no algorithm: an entry names its functions as ``module:function`` (a reader and
a tool follow them like an import), loaded when a run first asks, so that the CLI can list the
methods in its help without importing torch.

A learn function is called as ``learn(*, env, eval_env, demos, cfg, seeds, progress=None,
checkpoint=None, probe=None) -> MethodResult`` (see ``methods/base.py``); ``learn_seeds``, where an
entry has one, trains a list of seeds side by side.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Literal, Mapping

from bcirl_cli import config as C
from bcirl_cli.errors import BcirlError

if TYPE_CHECKING:
    from bcirl_cli.methods.base import Method, MethodResult


def _load(ref: str) -> Any:
    """``package.module:name`` -> the object (imported on first use)."""
    module, _, name = ref.partition(":")
    return getattr(importlib.import_module(module), name)


def _any_env(env_id: str, obs_dim: int) -> str | None:
    return None


#: envs whose ``dynamics`` bcirl-mpc's planner can differentiate (the point-mass tasks' torch model)
MPC_ENVS = ("pointmass", "pointmass-obstacle")


def _mpc_envs(env_id: str, obs_dim: int) -> str | None:
    if env_id in MPC_ENVS:
        return None
    return (
        f"bcirl-mpc plans through the env's known differentiable dynamics, which env {env_id!r} does not "
        f"offer; it runs on {', '.join(MPC_ENVS)}"
    )


def _maxent_grid(env_id: str, obs_dim: int) -> str | None:
    return _load("bcirl_cli.methods.maxent:grid_unsupported")(env_id, obs_dim)


@dataclass(frozen=True)
class MethodSpec:
    name: str
    label: str  # as the paper's tables write it
    config: type[C._Config]
    learn_ref: str  # ``module:function`` of its learn function (``learn``)
    #: "reward": registered as r<N> (with the policy trained alongside, if any);
    #: "policy": registered as p<N> (pure imitation: no reward)
    produces: Literal["reward", "policy"]
    summary: str
    #: a policy is trained with ``cfg.ppo`` and registered beside the reward; a transfer of the
    #: reward trains its new policy with the same settings (paper appendix)
    trains_policy: bool = True
    #: False when learning runs no agent, so a table's Train row is "NA" (exact MaxEnt)
    has_train_row: bool = True
    #: why the method cannot run on (env, obs_dim), or None when it can
    unsupported: Callable[[str, int], str | None] = _any_env
    #: takes ``--inner-updates`` (K differentiable PPO updates per reward step)
    inner_updates: bool = False
    #: recorded in every artefact's info
    info: Mapping[str, Any] = field(default_factory=dict)
    #: ``module:function`` that trains several seeds side by side as one batched computation
    #: (``rl.stack``), called as ``learn_seeds(*, envs, eval_envs, demos, cfg, seeds, progress=None)
    #: -> list[MethodResult]``; None: several seeds run one after another
    learn_seeds_ref: str | None = None
    #: whether ``learn_seeds`` can stack seeds of ``cfg`` (a population is a stack of its own: runs alone)
    stackable: Callable[[Any], bool] = lambda cfg: True

    @property
    def learn(self) -> Method:
        return _load(self.learn_ref)

    @property
    def learn_seeds(self) -> Callable[..., list[MethodResult]] | None:
        return None if self.learn_seeds_ref is None else _load(self.learn_seeds_ref)

    def stacks(self, cfg: Any) -> bool:
        """Several seeds of ``cfg`` train side by side as one computation (else one after another)."""
        return self.learn_seeds_ref is not None and self.stackable(cfg)

    @property
    def steps_budget(self) -> bool:
        """Whether the budget is env steps (``total_steps``), not gradient iterations (``iterations``)."""
        return "total_steps" in self.config.model_fields

    @property
    def budget_field(self) -> str:
        """The config field that holds the budget: env steps, or gradient iterations."""
        return "total_steps" if self.steps_budget else "iterations"

    def steps_per_iteration(self, cfg: Any) -> int:
        """Env steps of the budget one outer iteration uses (0: the method takes no env steps)."""
        return cfg.budget_per_iteration if self.steps_budget else 0

    def env_steps_per_iteration(self, cfg: Any) -> int:
        """Env steps one outer iteration takes (a population: every learner's)."""
        return cfg.env_steps_per_iteration if self.steps_budget else 0

    def iterations(self, cfg: Any) -> int:
        """Outer iterations a run of ``cfg`` takes."""
        return cfg.outer_iterations if self.steps_budget else cfg.iterations

    def check_env(self, env_id: str, obs_dim: int) -> None:
        reason = self.unsupported(env_id, obs_dim)
        if reason is not None:
            raise BcirlError(reason, field="method")


_M = "bcirl_cli.methods."
METHODS: dict[str, MethodSpec] = {
    s.name: s
    for s in (
        MethodSpec(
            "bcirl",
            "BC-IRL",
            C.BCIRLConfig,
            _M + "bcirl:learn_bcirl",
            "reward",
            "BC loss of the PPO-updated policy, differentiated through the update",
            inner_updates=True,
            learn_seeds_ref=_M + "bcirl:learn_bcirl_seeds",
            stackable=lambda cfg: cfg.population == 1,
        ),
        MethodSpec(
            "airl",
            "AIRL",
            C.AIRLConfig,
            _M + "airl:learn_airl",
            "reward",
            "adversarial IRL; the state-only term g is registered",
        ),
        MethodSpec(
            "gail",
            "GAIL",
            C.GAILConfig,
            _M + "gail:learn_gail",
            "reward",
            "adversarial imitation; the discriminator logit is a pseudo-reward",
            info={"pseudo_reward": True},
        ),  # GAIL is judged by its policy
        MethodSpec(
            "gcl",
            "GCL",
            C.GCLConfig,
            _M + "gcl:learn_gcl",
            "reward",
            "guided cost learning, importance-sampled partition function",
        ),
        MethodSpec(
            "maxent",
            "MaxEnt",
            C.MaxEntConfig,
            _M + "maxent:learn_maxent",
            "reward",
            "exact MaxEnt IRL, partition function on a state grid; no policy",
            trains_policy=False,
            has_train_row=False,
            unsupported=_maxent_grid,
        ),
        MethodSpec(
            "firl",
            "f-IRL",
            C.FIRLConfig,
            _M + "firl:learn_firl",
            "reward",
            "f-IRL, Jensen-Shannon divergence of state marginals",
        ),
        MethodSpec("bc", "BC", C.BCConfig, _M + "bc:learn_bc", "policy", "behaviour cloning; no reward"),
        MethodSpec(
            "bcirl-mpc",
            "BC-IRL (MPC)",
            C.BCIRLMPCConfig,
            _M + "bcirl_mpc:learn_bcirl_mpc",
            "reward",
            "BC-IRL with gradient-based MPC through the known dynamics as inner loop",
            trains_policy=False,
            unsupported=_mpc_envs,
        ),
    )
}


def method_spec(name: str) -> MethodSpec:
    try:
        return METHODS[name]
    except KeyError:
        raise BcirlError(f"unknown method {name!r}; choose one of {', '.join(METHODS)}", field="method") from None


def method_choices(produces: str | None = None) -> str:
    """``bcirl | airl | ...``: the methods (that produce ``produces``), for help texts."""
    return " | ".join(n for n, s in METHODS.items() if produces is None or s.produces == produces)


__all__ = ["METHODS", "MethodSpec", "method_choices", "method_spec"]
