"""Every method behind one table, each entry holding its own facts.

An entry says which config the method takes, its learn function (imported here, so a reader and
a tool can follow the pipeline to the algorithm), what it registers, whether it trains a policy,
which envs it can run on and how its budget turns into iterations. The pipeline asks the entry;
it never asks for a method by name.

A learn function is called as ``learn(*, env, eval_env, demos, cfg, seeds, progress=None,
checkpoint=None) -> MethodResult`` (see ``methods/base.py``); ``learn_seeds``, where an entry has
one, trains a list of seeds side by side.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Literal, Mapping

from bcirl_cli import config as C
from bcirl_cli.errors import BcirlError
from bcirl_cli.methods.base import Demos, Method, MethodResult
from bcirl_cli.methods.airl import learn_airl
from bcirl_cli.methods.bc import learn_bc
from bcirl_cli.methods.bcirl import learn_bcirl, learn_bcirl_seeds
from bcirl_cli.methods.bcirl_mpc import SUPPORTED as MPC_ENVS
from bcirl_cli.methods.bcirl_mpc import learn_bcirl_mpc
from bcirl_cli.methods.firl import learn_firl
from bcirl_cli.methods.gail import learn_gail
from bcirl_cli.methods.gcl import learn_gcl
from bcirl_cli.methods.maxent import grid_unsupported, learn_maxent
from bcirl_cli.rl.loop import iterations_for


def _any_env(env_id: str, obs_dim: int) -> str | None:
    return None


def _mpc_envs(env_id: str, obs_dim: int) -> str | None:
    if env_id in MPC_ENVS:
        return None
    return (f"bcirl-mpc plans through the env's known differentiable dynamics, which env {env_id!r} does not "
            f"offer; it runs on {', '.join(MPC_ENVS)}")


@dataclass(frozen=True)
class MethodSpec:
    name: str
    label: str  # as the paper's tables write it
    config: type[C._Config]
    learn: Method
    #: "reward": registered as r<N> (with the policy trained alongside, if any);
    #: "policy": registered as p<N> (pure imitation: no reward)
    produces: Literal["reward", "policy"]
    summary: str
    #: env steps of one outer iteration; None for methods whose budget is gradient iterations
    per_iteration: Callable[[Any], int] | None = None
    #: a policy is trained with ``cfg.ppo`` and registered beside the reward; a transfer of the
    #: reward trains its new policy with the same settings (paper appendix)
    trains_policy: bool = True
    #: False when learning runs no agent, so a table's Train row is "NA" (exact MaxEnt)
    has_train_row: bool = True
    #: why the method cannot run on (env, obs_dim), or None when it can
    unsupported: Callable[[str, int], str | None] = _any_env
    #: recorded in every artefact's info
    info: Mapping[str, Any] = field(default_factory=dict)
    #: trains several seeds side by side as one batched computation (``rl.stack``), called as
    #: ``learn_seeds(*, envs, eval_envs, demos, cfg, seeds, progress=None) -> list[MethodResult]``;
    #: None: several seeds run one after another
    learn_seeds: Callable[..., list[MethodResult]] | None = None
    #: whether ``learn_seeds`` can stack seeds of ``cfg`` (a population, or a reward probe, runs alone)
    stackable: Callable[[Any], bool] = lambda cfg: True

    def stacks(self, cfg: Any) -> bool:
        """Several seeds of ``cfg`` train side by side as one computation (else one after another)."""
        return self.learn_seeds is not None and self.stackable(cfg)

    @property
    def budget_field(self) -> str:
        """The config field that holds the budget: env steps, or gradient iterations."""
        return "total_steps" if self.per_iteration is not None else "iterations"

    def steps_per_iteration(self, cfg: Any) -> int:
        return 0 if self.per_iteration is None else self.per_iteration(cfg)

    def iterations(self, cfg: Any) -> int:
        """Outer iterations a run of ``cfg`` takes."""
        if self.per_iteration is None:
            return cfg.iterations
        return iterations_for(cfg.total_steps, self.per_iteration(cfg))

    def check_env(self, env_id: str, obs_dim: int) -> None:
        reason = self.unsupported(env_id, obs_dim)
        if reason is not None:
            raise BcirlError(reason, field="method")


def _ppo_batch(cfg: Any) -> int:
    return cfg.ppo.batch_size


METHODS: dict[str, MethodSpec] = {
    s.name: s
    for s in (
        MethodSpec("bcirl", "BC-IRL", C.BCIRLConfig, learn_bcirl, "reward",
                   "BC loss of the PPO-updated policy, differentiated through the update",
                   per_iteration=lambda cfg: cfg.ppo.batch_size * cfg.inner_updates, learn_seeds=learn_bcirl_seeds,
                   stackable=lambda cfg: cfg.population == 1 and cfg.probe_every is None),
        MethodSpec("airl", "AIRL", C.AIRLConfig, learn_airl, "reward",
                   "adversarial IRL; the state-only term g is registered", per_iteration=_ppo_batch),
        MethodSpec("gail", "GAIL", C.GAILConfig, learn_gail, "reward",
                   "adversarial imitation; the discriminator logit is a pseudo-reward", per_iteration=_ppo_batch,
                   info={"pseudo_reward": True}),  # GAIL is judged by its policy
        MethodSpec("gcl", "GCL", C.GCLConfig, learn_gcl, "reward",
                   "guided cost learning, importance-sampled partition function", per_iteration=_ppo_batch),
        MethodSpec("maxent", "MaxEnt", C.MaxEntConfig, learn_maxent, "reward",
                   "exact MaxEnt IRL, partition function on a state grid; no policy",
                   trains_policy=False, has_train_row=False, unsupported=grid_unsupported),
        MethodSpec("firl", "f-IRL", C.FIRLConfig, learn_firl, "reward",
                   "f-IRL, Jensen-Shannon divergence of state marginals", per_iteration=_ppo_batch),
        MethodSpec("bc", "BC", C.BCConfig, learn_bc, "policy", "behaviour cloning; no reward"),
        MethodSpec("bcirl-mpc", "BC-IRL (MPC)", C.BCIRLMPCConfig, learn_bcirl_mpc, "reward",
                   "BC-IRL with gradient-based MPC through the known dynamics as inner loop",
                   trains_policy=False, unsupported=_mpc_envs),
    )
}


def method_spec(name: str) -> MethodSpec:
    try:
        return METHODS[name]
    except KeyError:
        raise BcirlError(f"unknown method {name!r}; choose one of {', '.join(METHODS)}", field="method") from None


__all__ = ["METHODS", "Demos", "MethodResult", "MethodSpec", "method_spec"]
