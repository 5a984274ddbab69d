"""Every random stream of a run, derived from its one seed.

A run has one integer seed; each consumer takes its stream from :class:`Seeds` by name, never by
adding a number of its own. The offsets are part of every artefact's bytes: changing one changes
every seeded result (tests/test_golden.py records them), so they are fixed here once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

#: stream -> offset from the run's seed
OFFSETS: dict[str, int] = {
    "policy_init": 0,  # the actor's and critic's initial weights (global torch RNG)
    "updates": 0,  # the run's generator: rollout noise, minibatch order, demo batches
    "train_env": 0,  # start states of the training envs
    "reward_init": 1,  # the reward's (and discriminator's) initial weights (global torch RNG)
    "curve_env": 1,  # the env the learning curve is evaluated on
    "final_env": 2,  # a transfer's final evaluation env (its own episodes count)
    "demo_record": 7,  # the expert's recorded demo episodes
    "curve_eval": 10_000,  # starts of every curve evaluation
    "final_eval": 20_000,  # starts of a learning run's final evaluation
    "transfer_eval": 30_000,  # starts of a transfer's final evaluation
}


#: a population's member k takes the streams of seed + k * MEMBER_STRIDE, and its g-th restart the
#: initial weights of policy_init + g * GENERATION_STRIDE (both far past every offset above)
MEMBER_STRIDE = 1_000_000
GENERATION_STRIDE = 1_000
SEED_SPACE = 2**63  # seeds are SQLite INTEGERs


@dataclass(frozen=True)
class Seeds:
    """The named streams of seed ``seed``: each field is ``seed + OFFSETS[field]``."""

    seed: int
    policy_init: int = field(init=False)
    updates: int = field(init=False)
    train_env: int = field(init=False)
    reward_init: int = field(init=False)
    curve_env: int = field(init=False)
    final_env: int = field(init=False)
    demo_record: int = field(init=False)
    curve_eval: int = field(init=False)
    final_eval: int = field(init=False)
    transfer_eval: int = field(init=False)

    def __post_init__(self) -> None:
        for stream, offset in OFFSETS.items():
            object.__setattr__(self, stream, self.seed + offset)

    def of(self, stream: str) -> int:
        return getattr(self, stream)

    def generator(self) -> torch.Generator:
        """The run's own generator (stream ``updates``): everything the loop samples."""
        return torch.Generator().manual_seed(self.updates)

    def member(self, k: int) -> "Seeds":
        """The streams of member ``k`` of a population of learners (``methods/bcirl.py``); member 0
        is the run itself."""
        return self if k == 0 else Seeds((self.seed + k * MEMBER_STRIDE) % SEED_SPACE)

    def restart_init(self, generation: int) -> int:
        """The initial weights of this learner's ``generation``-th fresh policy (0: its first)."""
        return (self.policy_init + generation * GENERATION_STRIDE) % SEED_SPACE

    def seed_reward_init(self) -> None:
        """Seed the global torch RNG that ``nn.Module`` init draws from, for the reward nets."""
        torch.manual_seed(self.reward_init)
