"""``reward.pt2``: a reward as a ``torch.export`` program that runs with plain torch, without this
package, on what an RL library hands it.

``torch.export.load(path).module()(obs)`` takes float32 or float64 observations, a batch
``(N, obs_dim)`` (or any leading shape) or one ``(obs_dim,)``, and returns float32 rewards of the
leading shape (``(N,)``, or a 0-d tensor for one observation): the package's own reward
(``RewardNet``) on the same states converted to float32, bit for bit. Observations of another
size raise a RuntimeError that names the size it takes.

An exported program has one input rank and its shape guards index the dimensions it was traced
with, so a ``(N, obs_dim)`` program fails on ``(obs_dim,)`` before it runs. Here the program's
input dimensions are all dynamic and the network reads the observations through ops whose sizes
are only known at run time (``masked_select``/``masked_scatter``): no guard looks at a dimension,
and the size check is an assertion inside the graph with its own message.
"""

from __future__ import annotations

import io
from pathlib import Path

import torch
from torch import nn


class PortableReward(nn.Module):
    """A frozen reward net behind the input handling above (what ``export_reward`` traces)."""

    def __init__(self, net: nn.Module, obs_dim: int) -> None:
        super().__init__()
        self.net, self.obs_dim = net, obs_dim
        self.message = (
            f"reward.pt2 takes observations of {obs_dim} features: a batch (N, {obs_dim}) or one "
            f"({obs_dim},), float32 or float64"
        )

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = torch.ops.aten._to_copy.default(obs, dtype=torch.float32)  # `.to` would assert float32 input
        flat = x.reshape(-1)
        first = x.select(-1, 0)  # one per observation: the output's shape
        count = torch.ones_like(flat, dtype=torch.int64).sum()
        rows = torch.ones_like(first, dtype=torch.int64).sum()
        torch._assert_async(count == rows * self.obs_dim, self.message)
        states = flat.masked_select(torch.ones_like(flat, dtype=torch.bool)).view(-1, self.obs_dim)
        return first.masked_scatter(torch.ones_like(first, dtype=torch.bool), self.net(states))


def export_reward(net: nn.Module, *, obs_dim: int, path: Path) -> None:
    """Trace ``net`` (a float32 module from ``(N, obs_dim)`` to ``(N,)``) and save it at ``path``."""
    from torch.export import Dim

    module = PortableReward(net, obs_dim).requires_grad_(False).eval()
    # No guard reads the example's shape; its dimensions are >= 2 and differ (3 is odd), so that
    # the tracer neither specialises one to 0/1 nor takes the two to be equal.
    example = torch.zeros(3, 2 * obs_dim)
    with torch.no_grad():
        program = torch.export.export(module, (example,), dynamic_shapes={"obs": {0: Dim.DYNAMIC, 1: Dim.DYNAMIC}})
    buf = io.BytesIO()  # written by Python: a full disk is an OSError, not a C++ abort inside the writer
    torch.export.save(program, buf)
    path.write_bytes(buf.getvalue())
