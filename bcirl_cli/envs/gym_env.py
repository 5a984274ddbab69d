"""Any gymnasium environment with Box spaces behind the batched interface of the built-in tasks.

``gym:ID`` names ``gymnasium.make(ID)``; keyword arguments for it ride in the name as
``gym:ID[KEY=VALUE,...]`` (the CLI's ``--env-kwargs`` builds that form), so a registry entry or a
demo file says exactly which env it came from. A *distribution* of such an env is ``train`` (the
name's own kwargs) or another ``KEY=VALUE,...`` label whose kwargs replace those: transferring to
``g=15`` trains on ``gymnasium.make(ID, g=15)``.

The copies run in a gymnasium vector env (``--backend sync``, the default, or ``async``: one
subprocess per copy; bench/gym_vector.py measures which pays). The RL code sees what it sees on
the built-in tasks:

* actions in [-1, 1]^act_dim, mapped affinely onto the env's action box (so tanh means, the
  clip-aware BC loss and the demos' bound check mean the same thing on every env);
* flattened float32 observations;
* one fixed horizon (the env's ``max_episode_steps``): a copy that terminates earlier is held in
  its terminal state (absorbing, env reward 0) until every copy reaches the horizon;
* ``info["distance"]``: the episode's return so far under the env's own reward, so "distance"
  metrics of a gym env are episode returns (higher is better; no success criterion).
"""

from __future__ import annotations

import json
import math
import re
from typing import Any, ClassVar, Mapping, Sequence

import gymnasium as gym
import numpy as np
import torch
from gymnasium.vector.utils import batch_space

from bcirl_cli.envs.base import BatchedEnv, StepResult
from bcirl_cli.errors import BcirlError
from bcirl_cli.util import GYM_PREFIX, is_gym

PREFIX = GYM_PREFIX
_NAME = re.compile(r"^gym:([^\[\]]+)(?:\[(.*)\])?$")


is_gym_name = is_gym  # the name this module has always exported


# -- kwargs <-> labels ----------------------------------------------------------------------------
def parse_kwargs(items: Sequence[str], *, field: str = "env_kwargs") -> dict[str, Any]:
    """KEY=VALUE items -> kwargs; a value is JSON when it parses (numbers, true, lists), else a string."""
    out: dict[str, Any] = {}
    for item in items:
        for part in _split_items(item):
            key, sep, raw = part.partition("=")
            key = key.strip()
            if not sep or not key.isidentifier():
                raise BcirlError(f"{part!r}: expected KEY=VALUE with KEY a Python name, e.g. g=15", field=field)
            try:
                value = json.loads(raw)
            except json.JSONDecodeError:
                value = raw
            if isinstance(value, float) and not math.isfinite(value):
                raise BcirlError(f"{part!r}: {key} must be a finite number", field=field)
            out[key] = value
    return out


def _split_items(text: str) -> list[str]:
    """'a=1,b=[1,2]' -> ['a=1', 'b=[1,2]']: commas inside brackets or quotes do not split."""
    parts, depth, quote, cur = [], 0, False, ""
    for ch in text:
        if ch == '"':
            quote = not quote
        elif not quote and ch in "[{":
            depth += 1
        elif not quote and ch in "]}":
            depth -= 1
        if ch == "," and depth == 0 and not quote:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    if cur.strip():
        parts.append(cur)
    return [p.strip() for p in parts if p.strip()]


def kwargs_label(kwargs: Mapping[str, Any]) -> str:
    """Canonical text of kwargs (sorted keys), as used in env names and distribution labels."""
    return ",".join(
        f"{k}={v if isinstance(v, str) else json.dumps(v, sort_keys=True)}" for k, v in sorted(kwargs.items())
    )


def env_name(gym_id: str, kwargs: Mapping[str, Any] | None = None) -> str:
    label = kwargs_label(kwargs or {})
    return f"{PREFIX}{gym_id}" + (f"[{label}]" if label else "")


def split_name(name: str) -> tuple[str, dict[str, Any]]:
    m = _NAME.match(name)
    if m is None:
        raise BcirlError(f"{name!r}: expected gym:ID or gym:ID[KEY=VALUE,...], e.g. gym:Pendulum-v1", field="env")
    return m.group(1).strip(), parse_kwargs([m.group(2)] if m.group(2) else [], field="env")


def with_kwargs(name: str, items: Sequence[str]) -> str:
    """The canonical env name for ``name`` plus ``--env-kwargs`` items (later keys win)."""
    gym_id, kwargs = split_name(name)
    return env_name(gym_id, {**kwargs, **parse_kwargs(items)})


def canonical_env(env: str, items: Sequence[str] = ()) -> str:
    """``env`` as it is registered: a gym name with ``items`` (KEY=VALUE) folded in; others unchanged."""
    if not is_gym_name(env):
        if items:
            raise BcirlError(f"applies to gym:ID envs only, not env {env!r}", field="env_kwargs")
        return env
    return with_kwargs(env, items)


def transfer_dist(dist: str | None, items: Sequence[str]) -> str:
    """The distribution a transfer names: ``dist``, or the label of the kwargs ``items`` (gym envs)."""
    if items:
        if dist is not None:
            raise BcirlError("give a distribution or env kwargs (a gym env's distribution), not both", field="dist")
        return kwargs_label(parse_kwargs(items))
    if dist is None:
        raise BcirlError("is required (or, for a gym:ID env, --env-kwargs KEY=VALUE)", field="dist")
    return dist


def dist_kwargs(base: Mapping[str, Any], dist: str) -> dict[str, Any]:
    """The gymnasium.make kwargs of distribution ``dist`` ('train' = the env's own)."""
    if dist == "train":
        return dict(base)
    return {**base, **parse_kwargs([dist], field="dist")}


# -- the class for one env name ---------------------------------------------------------------------
_CLASSES: dict[str, type["GymEnv"]] = {}


def _make_single(gym_id: str, kwargs: Mapping[str, Any], what: str, field: str = "env") -> gym.Env:
    """gymnasium.make, with every way it can refuse turned into one line."""
    try:
        return gym.make(gym_id, **kwargs)
    except gym.error.Error as e:  # NameNotFound, VersionNotFound, NamespaceNotFound, ...
        raise BcirlError(f"{what}: gymnasium cannot make {gym_id!r}: {_first_line(e)}", field=field) from None
    except TypeError as e:  # a keyword the env's constructor does not take
        raise BcirlError(
            f"{what}: {gym_id!r} rejects kwargs {kwargs_label(kwargs) or '(none)'}: {_first_line(e)}", field=field
        ) from None
    except Exception as e:  # noqa: BLE001 - an env package's own error (a bad value, a missing dependency)
        raise BcirlError(
            f"{what}: gymnasium.make({gym_id!r}) failed: {type(e).__name__}: {_first_line(e)}", field=field
        ) from None


def _first_line(e: BaseException) -> str:
    text = str(e).strip() or type(e).__name__
    return text.splitlines()[0]


def _box_dims(env: gym.Env, what: str, field: str = "env") -> tuple[int, int, np.ndarray, np.ndarray, int]:
    obs_space, act_space = env.observation_space, env.action_space
    if not isinstance(obs_space, gym.spaces.Box):
        raise BcirlError(
            f"{what}: observation space is {type(obs_space).__name__}; only Box observations are supported", field=field
        )
    if not isinstance(act_space, gym.spaces.Box):
        raise BcirlError(
            f"{what}: action space is {type(act_space).__name__}; only continuous (Box) actions are "
            "supported (BC-IRL differentiates the policy's Gaussian mean)",
            field=field,
        )
    low, high = act_space.low.astype(np.float64).ravel(), act_space.high.astype(np.float64).ravel()
    if not (np.isfinite(low).all() and np.isfinite(high).all()) or (high <= low).any():
        raise BcirlError(
            f"{what}: action box must be bounded and non-empty in every dimension "
            f"(low {low.tolist()}, high {high.tolist()})",
            field=field,
        )
    horizon = env.spec.max_episode_steps if env.spec is not None else None
    if not horizon:
        raise BcirlError(f"{what}: the env has no time limit; give one as the kwarg max_episode_steps=N", field=field)
    return int(np.prod(obs_space.shape)), int(np.prod(act_space.shape)), low, high, int(horizon)


def gym_env_class(name: str) -> type["GymEnv"]:
    """The BatchedEnv class of ``gym:ID[kwargs]``: made once per name, after probing one copy."""
    cls = _CLASSES.get(name)
    if cls is not None:
        return cls
    gym_id, kwargs = split_name(name)
    canonical = env_name(gym_id, kwargs)
    what = name
    probe = _make_single(gym_id, kwargs, what)
    try:
        obs_dim, act_dim, low, high, horizon = _box_dims(probe, what)
    finally:
        probe.close()
    attrs = dict(
        env_id=canonical,
        gym_id=canonical,
        make_id=gym_id,
        base_kwargs=kwargs,
        obs_dim=obs_dim,
        act_dim=act_dim,
        horizon=horizon,
        action_low=low,
        action_high=high,
    )
    cls = type(f"GymEnv[{canonical}]", (GymEnv,), attrs)
    _CLASSES[name] = _CLASSES[canonical] = cls
    return cls


class GymEnv(BatchedEnv):
    """N copies of one gymnasium env in a vector env; see the module docstring."""

    make_id: ClassVar[str]
    base_kwargs: ClassVar[dict[str, Any]]
    action_low: ClassVar[np.ndarray]
    action_high: ClassVar[np.ndarray]
    distributions = ("train",)  # plus any KEY=VALUE,... label (check_dist)
    backends = ("torch", "sync", "async")  # torch = sync: the tensors meet numpy at the boundary
    metric_name = "episode return"
    success_threshold = -math.inf  # no success criterion: success_rate is 0
    #: the env's own reward needs the step (state and action), not only the state reached
    own_reward = True
    #: episodes may end before the horizon (termination), so demo lengths vary
    variable_length = True

    def __init__(self, *, num_envs: int, dist: str = "train", seed: int | None = None, backend: str = "torch") -> None:
        self.check_backend(backend)
        if num_envs < 1:
            raise BcirlError(f"num_envs must be at least 1, got {num_envs}")
        self.kwargs = self.check_dist(dist)
        self.num_envs, self.dist, self.backend = num_envs, dist, backend
        self.generator = torch.Generator().manual_seed(0 if seed is None else seed)
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, (self.obs_dim,), np.float32)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, (self.act_dim,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        make_id, kwargs = self.make_id, dict(self.kwargs)
        fns = [lambda: gym.make(make_id, **kwargs) for _ in range(num_envs)]
        vec = gym.vector.AsyncVectorEnv if backend == "async" else gym.vector.SyncVectorEnv
        self.envs = vec(fns, autoreset_mode=gym.vector.AutoresetMode.NEXT_STEP)
        self.t = 0
        self.state: torch.Tensor | None = None  # the current observations
        self._needs_reset = True
        self.alive = torch.ones(num_envs, dtype=torch.bool)
        self.returns = torch.zeros(num_envs)
        self.ended_at = torch.full((num_envs,), self.horizon)  # step count at which each copy ended
        self.terminated = torch.zeros(num_envs, dtype=torch.bool)  # ended by the env (not the time limit)

    @classmethod
    def check_dist(cls, dist: str) -> dict[str, Any]:
        """The kwargs of ``dist``, after making one copy with them (a rejected kwarg fails here)."""
        kwargs = dist_kwargs(cls.base_kwargs, dist)
        if dist != "train":
            probe = _make_single(cls.make_id, kwargs, f"{dist} of {cls.env_id}", field="dist")
            try:
                dims = _box_dims(probe, f"{dist} of {cls.env_id}", field="dist")
            finally:
                probe.close()
            if dims[:2] != (cls.obs_dim, cls.act_dim) or dims[4] != cls.horizon:
                raise BcirlError(
                    f"{dist}: {cls.make_id} with these kwargs has obs/action size {dims[0]}/{dims[1]} "
                    f"and horizon {dims[4]}; the env has {cls.obs_dim}/{cls.act_dim} and {cls.horizon}",
                    field="dist",
                )
        return kwargs

    # -- action scaling (also used by demo import/export) ------------------------------------------
    @classmethod
    def to_env_action(cls, a: np.ndarray) -> np.ndarray:
        """[-1, 1] -> the env's box: centre + a * half-width, in float64 (exact for a box like [-2, 2])."""
        half, mid = 0.5 * (cls.action_high - cls.action_low), 0.5 * (cls.action_high + cls.action_low)
        return np.asarray(a, dtype=np.float64) * half + mid

    @classmethod
    def from_env_action(cls, a: np.ndarray) -> np.ndarray:
        """The env's box -> [-1, 1] (inverse of :meth:`to_env_action`), in float64."""
        half, mid = 0.5 * (cls.action_high - cls.action_low), 0.5 * (cls.action_high + cls.action_low)
        return (np.asarray(a, dtype=np.float64) - mid) / half

    def _obs(self, obs: Any) -> torch.Tensor:
        return torch.as_tensor(np.asarray(obs, dtype=np.float32).reshape(self.num_envs, self.obs_dim))

    # -- the batched interface -----------------------------------------------------------------------
    def reset_torch(self, seed: int | None = None) -> torch.Tensor:
        if seed is not None:
            self.generator.manual_seed(seed)
        # each reset seeds the copies from the env's generator, so a seed fixes every episode
        env_seed = int(torch.randint(2**31 - 1, (1,), generator=self.generator))
        obs, _ = self.envs.reset(seed=env_seed)
        self.state = self._obs(obs)
        self.t = 0
        self._needs_reset = False
        self.alive = torch.ones(self.num_envs, dtype=torch.bool)
        self.returns = torch.zeros(self.num_envs)
        self.ended_at = torch.full((self.num_envs,), self.horizon)
        self.terminated = torch.zeros(self.num_envs, dtype=torch.bool)
        return self.state

    def step_torch(self, action: torch.Tensor) -> StepResult:
        if self.state is None or self._needs_reset:
            raise RuntimeError("step_torch called before reset_torch (or after the episode ended)")
        if action.shape != (self.num_envs, self.act_dim):
            raise ValueError(f"action shape {tuple(action.shape)} != {(self.num_envs, self.act_dim)}")
        native = self.to_env_action(action.detach().clamp(-1.0, 1.0).double().numpy())
        space = self.envs.single_action_space
        obs, rew, term, _trunc, _ = self.envs.step(
            native.astype(space.dtype).reshape((self.num_envs, *(space.shape or ())))
        )
        alive = self.alive
        reward = torch.as_tensor(np.asarray(rew, dtype=np.float32)) * alive
        self.state = torch.where(alive[:, None], self._obs(obs), self.state)  # ended copies stay put
        self.returns = self.returns + reward
        self.t += 1
        ended = alive & torch.as_tensor(np.asarray(term, dtype=bool))
        self.ended_at = torch.where(ended, torch.full_like(self.ended_at, self.t), self.ended_at)
        self.alive = alive & ~ended
        self.terminated = self.terminated | ended
        done = self.t >= self.horizon
        self._needs_reset = done
        return StepResult(
            obs=self.state, reward=reward, done=done, info={"distance": self.returns.clone(), "alive": alive.clone()}
        )

    def task_reward(self, next_obs: torch.Tensor, kind: str = "dense") -> torch.Tensor:
        raise BcirlError(
            f"env {self.env_id!r}: its own reward is the env's step reward (it reads the action "
            f"too); use gt-dense through the env itself, gt-sparse is not defined here"
        )

    def distance(self, obs: torch.Tensor) -> torch.Tensor:
        raise BcirlError(f"env {self.env_id!r} has no distance: its metric is the episode return")

    def close_extras(self, **kwargs) -> None:
        envs = getattr(self, "envs", None)
        if envs is not None:
            envs.close()
            del self.envs


__all__ = [
    "GymEnv",
    "env_name",
    "gym_env_class",
    "is_gym_name",
    "kwargs_label",
    "parse_kwargs",
    "split_name",
    "with_kwargs",
]
