"""Checkpoint and resume of a training loop, at outer-iteration boundaries, without any IO.

Every loop (the methods' and ``train_ppo``) does the same two things::

    parts = dict(agent=agent, reward=reward, reward_opt=opt, generator=gen, env=env, curve=curve)
    start, steps = resume(checkpoint, parts, steps=0)        # before the first iteration
    for it in range(start, iterations):
        ...
        save(checkpoint, parts, it + 1, iterations, steps=steps)  # after each iteration

``checkpoint`` is a :class:`Checkpoint` built by the pipeline (None: no checkpoints). A snapshot
holds the full training state: every part's tensors (parameters, optimiser moments, generator
states, the env's start-state generator), the global torch RNG, the curve and the counters, so a
resumed run computes exactly what the uninterrupted run would have (same bytes on CPU). The
pipeline persists snapshots (``Checkpoint.sink``) and hands the last one back (``Checkpoint.state``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable

import torch

from bcirl_cli.envs.base import BatchedEnv
from bcirl_cli.rl.optim import AdamState
from bcirl_cli.rl.stack import EnvStack, GeneratorStack

FORMAT = 1

Snapshot = dict[str, Any]  # plain tensors, numbers, lists and dicts: torch.load(weights_only=True) reads it


@dataclass
class Checkpoint:
    """Where a loop's snapshots go and which one it starts from.

    ``every``: iterations between snapshots (none is taken after the last iteration: the result is
    registered then); ``seconds``: also at the end of the first iteration this long after the last
    snapshot (or the loop's start), so a kill loses about that much work at most; ``sink(snapshot)``
    persists one; ``state``: a snapshot to resume from. A snapshot only reads the state, so when
    they are taken never changes what the loop computes."""

    every: int
    sink: Callable[[Snapshot], None] | None = None
    state: Snapshot | None = None
    resumed_from: int | None = None  # set by ``resume``: the iteration the loop continued from
    seconds: float | None = None
    clock: float | None = None  # time.monotonic() of the last snapshot, or of the loop's start


def _adam(s: AdamState) -> dict[str, Any]:
    step = s.step.clone() if isinstance(s.step, torch.Tensor) else s.step
    return {"step": step, "m": s.m.detach().clone(), "v": s.v.detach().clone()}


def _adam_state(state: dict[str, Any]) -> AdamState:
    step = state["step"]  # a count, or a population's counts per member
    return AdamState(step.clone() if isinstance(step, torch.Tensor) else int(step), state["m"], state["v"])


def _capture(obj: Any) -> Any:
    """The state of one part, as plain tensors and containers."""
    from bcirl_cli.rl.agent import Agent  # train.py's train_ppo uses this module

    if isinstance(obj, Agent):
        return {
            "actor_params": obj.actor_params.detach().clone(),
            "critic_params": obj.critic_params.detach().clone(),
            "actor_opt": _adam(obj.actor_opt),
            "critic_opt": _adam(obj.critic_opt),
        }
    if isinstance(obj, torch.nn.Module):
        return {k: v.detach().clone() for k, v in obj.state_dict().items()}
    if isinstance(obj, torch.optim.Optimizer):
        return obj.state_dict()
    if isinstance(obj, torch.Generator):
        return obj.get_state()
    if isinstance(obj, BatchedEnv):
        return {
            "generator": obj.generator.get_state(),
            "t": obj.t,
            "needs_reset": obj._needs_reset,
            "state": None if obj.state is None else obj.state.detach().clone(),
        }
    if isinstance(obj, EnvStack):  # a population's members' envs
        return [_capture(e) for e in obj.envs]
    if isinstance(obj, GeneratorStack):
        return [g.get_state() for g in obj.generators]
    if isinstance(obj, list):
        return [dict(x) if isinstance(x, dict) else x for x in obj]
    # an objective (irl_loop): its networks, optimisers and generators, by attribute
    return {
        k: _capture(v)
        for k, v in sorted(vars(obj).items())
        if isinstance(v, (torch.nn.Module, torch.optim.Optimizer, torch.Generator))
    }


def _restore(obj: Any, state: Any) -> None:
    """Load ``state`` into ``obj`` in place (tensors keep their identity: optimisers hold them)."""
    from bcirl_cli.rl.agent import Agent

    if isinstance(obj, Agent):
        with torch.no_grad():
            obj.actor_params.copy_(state["actor_params"])
            obj.critic_params.copy_(state["critic_params"])
        obj.actor_opt = _adam_state(state["actor_opt"])
        obj.critic_opt = _adam_state(state["critic_opt"])
    elif isinstance(obj, torch.nn.Module):
        obj.load_state_dict(state, strict=True)
    elif isinstance(obj, torch.optim.Optimizer):
        obj.load_state_dict(state)
    elif isinstance(obj, torch.Generator):
        obj.set_state(state)
    elif isinstance(obj, (EnvStack, GeneratorStack)):
        for part, s in zip(obj.envs if isinstance(obj, EnvStack) else obj.generators, state, strict=True):
            _restore(part, s)
    elif isinstance(obj, BatchedEnv):
        obj.generator.set_state(state["generator"])
        obj.t, obj._needs_reset, obj.state = int(state["t"]), bool(state["needs_reset"]), state["state"]
    elif isinstance(obj, list):
        obj[:] = state
    else:
        for k, v in state.items():
            _restore(getattr(obj, k), v)


def snapshot(parts: dict[str, Any], iteration: int, counters: dict[str, Any]) -> Snapshot:
    return {
        "format": FORMAT,
        "iteration": iteration,
        "counters": dict(counters),
        "torch_rng": torch.get_rng_state(),
        "parts": {name: _capture(obj) for name, obj in parts.items()},
    }


def resume(checkpoint: Checkpoint | None, parts: dict[str, Any], **counters: Any) -> tuple[Any, ...]:
    """Load the checkpoint's snapshot (if any) into ``parts``; returns (first iteration, *counters)."""
    if checkpoint is not None:
        checkpoint.clock = time.monotonic()  # the time between snapshots counts from here
    if checkpoint is None or checkpoint.state is None:
        return (0, *counters.values())
    state = checkpoint.state
    if state.get("format") != FORMAT or set(state["parts"]) != set(parts) or set(state["counters"]) != set(counters):
        raise ValueError("the checkpoint does not hold this loop's state (another method or version)")
    for name, obj in parts.items():
        _restore(obj, state["parts"][name])
    torch.set_rng_state(state["torch_rng"])
    checkpoint.resumed_from = int(state["iteration"])
    return (checkpoint.resumed_from, *(state["counters"][k] for k in counters))


def save(checkpoint: Checkpoint | None, parts: dict[str, Any], iteration: int, total: int, **counters: Any) -> None:
    """Hand a snapshot to the sink every ``checkpoint.every`` iterations and once ``seconds`` have
    passed since the last (never after the last iteration)."""
    if checkpoint is None or checkpoint.sink is None or iteration >= total:
        return
    seconds, clock = checkpoint.seconds, checkpoint.clock
    late = seconds is not None and clock is not None and time.monotonic() - clock >= seconds
    if iteration % checkpoint.every and not late:
        return
    checkpoint.sink(snapshot(parts, iteration, counters))
    checkpoint.clock = time.monotonic()
