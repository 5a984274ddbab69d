"""Every random stream of a run, derived from its one seed.

A run has one integer seed; each consumer takes its stream from :class:`Seeds` by name, never by
adding a number of its own. The offsets are part of every artefact's bytes: changing one changes
every seeded result (tests/test_golden.py records them), so they are fixed here once.
"""

from __future__ import annotations

from dataclasses import dataclass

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


@dataclass(frozen=True)
class Seeds:
    """The named streams of seed ``seed`` (see ``OFFSETS``)."""

    seed: int

    def of(self, stream: str) -> int:
        return self.seed + OFFSETS[stream]

    @property
    def policy_init(self) -> int:
        return self.of("policy_init")

    @property
    def train_env(self) -> int:
        return self.of("train_env")

    @property
    def curve_env(self) -> int:
        return self.of("curve_env")

    @property
    def final_env(self) -> int:
        return self.of("final_env")

    @property
    def demo_record(self) -> int:
        return self.of("demo_record")

    @property
    def curve_eval(self) -> int:
        return self.of("curve_eval")

    @property
    def final_eval(self) -> int:
        return self.of("final_eval")

    @property
    def transfer_eval(self) -> int:
        return self.of("transfer_eval")

    def generator(self) -> torch.Generator:
        """The run's own generator (stream ``updates``): everything the loop samples."""
        return torch.Generator().manual_seed(self.of("updates"))

    def seed_reward_init(self) -> None:
        """Seed the global torch RNG that ``nn.Module`` init draws from, for the reward nets."""
        torch.manual_seed(self.of("reward_init"))
