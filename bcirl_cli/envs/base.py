"""Batched torch environments behind gymnasium's VectorEnv API.

Every task here has a fixed horizon and all N copies start together, so one ``step_torch`` call
moves every env with a handful of tensor ops and every episode ends on the same step. The RL code
uses the torch methods (``reset_torch`` / ``step_torch``); other libraries use gymnasium's numpy
``reset`` / ``step``, which auto-reset on the step after an episode ends.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import torch
from gymnasium.vector.utils import batch_space

from bcirl_cli.errors import BcirlError


@dataclass(frozen=True)
class StepResult:
    """What one batched step returns; tensors have a leading batch dimension N."""

    obs: torch.Tensor  # (N, obs_dim) observation after the step
    reward: torch.Tensor  # (N,) hand-engineered dense reward of the new state
    done: bool  # every env ends together (fixed horizon)
    info: dict[str, torch.Tensor]  # always has "distance" (N,): the task metric so far


class BatchedEnv(gym.vector.VectorEnv):
    """Base class: subclasses define the dynamics, distributions and task metric."""

    env_id: ClassVar[str]
    gym_id: ClassVar[str]
    obs_dim: ClassVar[int]
    act_dim: ClassVar[int]
    horizon: ClassVar[int]
    distributions: ClassVar[tuple[str, ...]]
    backends: ClassVar[tuple[str, ...]] = ("torch",)
    #: name of the metric in tables ("final distance" or "success rate")
    metric_name: ClassVar[str] = "final distance"
    #: no observation's entry lies beyond +-obs_bound (None: no such bound); demo files past it are damage
    obs_bound: ClassVar[float | None] = None
    #: distance under which an episode counts as a success (for the sparse reward)
    success_threshold: ClassVar[float] = 0.05
    #: envs whose start distribution has several modes (pointmass's angles) use them in turn
    #: when True, instead of at random; the shipped demos are recorded this way
    stratified: bool = False
    #: the env's own reward reads the step (state and action), not only the state reached, so it
    #: has no sparse form and ``task_reward`` does not apply (a gym env's)
    own_reward: ClassVar[bool] = False
    #: episodes may end before the horizon (termination), so demo lengths vary; ``ended_at`` and
    #: ``terminated`` then say where each copy's did
    variable_length: ClassVar[bool] = False
    ended_at: torch.Tensor  # (N,) steps at which each copy's episode ended; only where variable_length
    terminated: torch.Tensor  # (N,) bool: ended by the env, not its time limit; only where variable_length
    metadata: dict[str, Any] = {"autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP}

    def __init__(self, *, num_envs: int, dist: str = "train", seed: int | None = None, backend: str = "torch") -> None:
        if dist not in self.distributions:
            raise BcirlError(
                f"unknown distribution {dist!r} for env {self.env_id!r}; choose one of {', '.join(self.distributions)}",
                field="dist",
            )
        self.check_backend(backend)
        if num_envs < 1:
            raise BcirlError(f"num_envs must be at least 1, got {num_envs}")
        self.num_envs = num_envs
        self.dist = dist
        self.backend = backend
        self.generator = torch.Generator().manual_seed(0 if seed is None else seed)
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, (self.obs_dim,), np.float32)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, (self.act_dim,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.t = 0
        self.state: torch.Tensor | None = None
        self._needs_reset = True

    # -- to implement -----------------------------------------------------------------------
    def sample_start(self, n: int) -> torch.Tensor:
        """Draw n start states (and goals, where the task has them) from ``self.dist``."""
        raise NotImplementedError

    def dynamics(self, state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Next state for actions already clipped to [-1, 1]."""
        raise NotImplementedError

    def observe(self, state: torch.Tensor) -> torch.Tensor:
        return state

    def distance(self, obs: torch.Tensor) -> torch.Tensor:
        """Task metric of an observation batch: distance to the goal, (N,)."""
        raise NotImplementedError

    # -- shared -----------------------------------------------------------------------------
    @classmethod
    def check_backend(cls, backend: str, field: str = "backend") -> None:
        """The one check of a backend's name: planning calls it before any env is made."""
        if backend not in cls.backends:
            raise BcirlError(
                f"env {cls.env_id!r} has no backend {backend!r}; choose one of {', '.join(cls.backends)}", field=field
            )

    def sibling(self, *, num_envs: int | None = None, seed: int | None = None) -> "BatchedEnv":
        """A new env of this task, distribution and backend with its own copies and start stream
        (a population's members, a reward probe's envs)."""
        return type(self)(
            num_envs=self.num_envs if num_envs is None else num_envs, dist=self.dist, seed=seed, backend=self.backend
        )

    def task_reward(self, next_obs: torch.Tensor, kind: str = "dense") -> torch.Tensor:
        """Hand-engineered reward of the state reached: dense = -distance, sparse = success."""
        d = self.distance(next_obs)
        if kind == "dense":
            return -d
        if kind == "sparse":
            return (d < self.success_threshold).to(next_obs.dtype)
        raise BcirlError(f"unknown hand-engineered reward {kind!r}; choose gt-dense or gt-sparse")

    def reset_torch(self, seed: int | None = None) -> torch.Tensor:
        if seed is not None:
            self.generator.manual_seed(seed)
        self.state = self.sample_start(self.num_envs)
        self.t = 0
        self._needs_reset = False
        return self.observe(self.state)

    def step_torch(self, action: torch.Tensor) -> StepResult:
        self.state = self.dynamics(self._check_step(action), action.clamp(-1.0, 1.0))
        obs = self.observe(self.state)
        dist = self.distance(obs)
        return StepResult(obs=obs, reward=-dist, done=self._advance(), info={"distance": dist})

    @property
    def rowwise(self) -> bool:
        """Whether ``dynamics``, ``observe`` and ``distance`` act row by row in torch alone, so that
        several envs of this class can be stepped as one call on their stacked states with the
        same bits per row (``step_stacked``); a simulator backend steps its own copies."""
        return self.backend == "torch" and type(self).step_torch is BatchedEnv.step_torch

    @staticmethod
    def step_stacked(envs: "list[BatchedEnv]", action: torch.Tensor) -> StepResult:
        """``step_torch`` of every env in ``envs`` (all ``rowwise``, of one class) with actions
        (S, N, act_dim), as one call: results are (S, N, ...)."""
        first = envs[0]
        states = [env._check_step(a) for env, a in zip(envs, action)]
        state = first.dynamics(torch.cat(states), action.reshape(-1, first.act_dim).clamp(-1.0, 1.0))
        obs = first.observe(state)
        dist = first.distance(obs)
        done = False
        for env, rows in zip(envs, state.split(first.num_envs)):
            env.state = rows
            done = env._advance()
        lead = (len(envs), first.num_envs)
        return StepResult(
            obs=obs.view(*lead, -1), reward=-dist.view(lead), done=done, info={"distance": dist.view(lead)}
        )

    def _check_step(self, action: torch.Tensor) -> torch.Tensor:
        """The state an action of this shape steps from (an error before a reset)."""
        if self.state is None or self._needs_reset:
            raise RuntimeError("step_torch called before reset_torch (or after the episode ended)")
        if action.shape != (self.num_envs, self.act_dim):
            raise ValueError(f"action shape {tuple(action.shape)} != {(self.num_envs, self.act_dim)}")
        return self.state

    def _advance(self) -> bool:
        self.t += 1
        done = self.t >= self.horizon
        self._needs_reset = done
        return done

    def close_extras(self, **kwargs) -> None:
        """Release simulator handles: the pybullet backend's clients and render scene, if any."""
        for name in ("bullet", "_viewer"):
            scene = getattr(self, name, None)
            if scene is not None:
                scene.close()
                setattr(self, name, None)

    # -- gymnasium numpy API -----------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs = self.reset_torch(seed)
        return obs.numpy().astype(np.float32), {}

    def step(self, actions):
        if self._needs_reset:  # NEXT_STEP autoreset: this step only resets
            obs = self.reset_torch()
            zeros = np.zeros(self.num_envs, dtype=bool)
            return obs.numpy().astype(np.float32), np.zeros(self.num_envs), zeros, zeros, {}
        a = torch.as_tensor(np.asarray(actions), dtype=torch.float32).reshape(self.num_envs, self.act_dim)
        res = self.step_torch(a)
        terminated = np.full(self.num_envs, res.done)
        truncated = np.zeros(self.num_envs, dtype=bool)
        info = {k: v.numpy() for k, v in res.info.items()}
        return res.obs.numpy().astype(np.float32), res.reward.numpy(), terminated, truncated, info


class SingleEnv(gym.Env):
    """A one-copy gymnasium.Env over a BatchedEnv, for libraries that want ``gymnasium.make``."""

    def __init__(self, batched: BatchedEnv) -> None:
        self.batched = batched
        self.observation_space = batched.single_observation_space
        self.action_space = batched.single_action_space
        self.spec_horizon = batched.horizon

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        obs = self.batched.reset_torch(seed)
        return obs[0].numpy().astype(np.float32), {}

    def step(self, action):
        a = torch.as_tensor(np.asarray(action), dtype=torch.float32).reshape(1, -1)
        res = self.batched.step_torch(a)
        info = {k: float(v[0]) for k, v in res.info.items()}
        return res.obs[0].numpy().astype(np.float32), float(res.reward[0]), res.done, False, info

    def render(self):
        render = getattr(self.batched, "render_rgb", None)
        return None if render is None else render()

    def close(self) -> None:
        self.batched.close()
