"""Every method behind one table: its config class, its learn function and what it produces.

A learn function is called as ``learn(*, env, eval_env, demos, cfg, seed, progress=None,
checkpoint=None) -> MethodResult`` (see ``methods/base.py``); modules are imported on first use.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Callable, Literal

from bcirl_cli import config as C
from bcirl_cli.errors import BcirlError


@dataclass(frozen=True)
class MethodSpec:
    name: str
    label: str  # as the paper's tables write it
    config: type
    module: str
    function: str
    #: "reward": registered as r<N> (with the policy trained alongside, if any);
    #: "policy": registered as p<N> (pure imitation: no reward)
    produces: Literal["reward", "policy"]
    summary: str
    #: False when learning runs no agent, so a table's Train row is "NA" (exact MaxEnt)
    has_train_row: bool = True

    def learn(self) -> Callable[..., object]:
        return getattr(importlib.import_module(f"bcirl_cli.methods.{self.module}"), self.function)


METHODS: dict[str, MethodSpec] = {
    s.name: s
    for s in (
        MethodSpec("bcirl", "BC-IRL", C.BCIRLConfig, "bcirl", "learn_bcirl", "reward",
                   "BC loss of the PPO-updated policy, differentiated through the update"),
        MethodSpec("airl", "AIRL", C.AIRLConfig, "airl", "learn_airl", "reward",
                   "adversarial IRL; the state-only term g is registered"),
        MethodSpec("gail", "GAIL", C.GAILConfig, "gail", "learn_gail", "reward",
                   "adversarial imitation; the discriminator logit is a pseudo-reward"),
        MethodSpec("gcl", "GCL", C.GCLConfig, "gcl", "learn_gcl", "reward",
                   "guided cost learning, importance-sampled partition function"),
        MethodSpec("maxent", "MaxEnt", C.MaxEntConfig, "maxent", "learn_maxent", "reward",
                   "exact MaxEnt IRL, partition function on a state grid; no policy", has_train_row=False),
        MethodSpec("firl", "f-IRL", C.FIRLConfig, "firl", "learn_firl", "reward",
                   "f-IRL, Jensen-Shannon divergence of state marginals"),
        MethodSpec("bc", "BC", C.BCConfig, "bc", "learn_bc", "policy", "behaviour cloning; no reward"),
        MethodSpec("bcirl-mpc", "BC-IRL (MPC)", C.BCIRLMPCConfig, "bcirl_mpc", "learn_bcirl_mpc", "reward",
                   "BC-IRL with gradient-based MPC through the known dynamics as inner loop"),
    )
}


def method_spec(name: str) -> MethodSpec:
    try:
        return METHODS[name]
    except KeyError:
        raise BcirlError(f"--method: unknown method {name!r}; choose one of {', '.join(METHODS)}") from None
