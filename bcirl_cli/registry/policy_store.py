"""The policies artefacts hold: rebuilt from a registry entry's ``policy.pt`` and its PPO settings."""

from __future__ import annotations

import torch

from bcirl_cli.config import PPOConfig
from bcirl_cli.envs import env_class
from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.core import Registry
from bcirl_cli.rl.agent import Agent

POLICY_FILE = "policy.pt"


def agent_from_state(
    state: dict[str, dict[str, torch.Tensor]], obs_dim: int, act_dim: int, ppo: PPOConfig, seed: int, where: str
) -> Agent:
    agent = Agent.create(obs_dim=obs_dim, act_dim=act_dim, cfg=ppo, seed=seed)
    try:
        agent.load_state(state)
    except (KeyError, RuntimeError, TypeError) as e:
        raise BcirlError(f"{where}: {POLICY_FILE} does not fit the policy architecture: {e}") from None
    return agent


def load_policy(registry: Registry, artefact_id: str) -> Agent:
    """The policy stored with a reward artefact (trained during reward learning) or a transfer run.

    A zero-shot (``policy`` mode) transfer stores no policy of its own: its parent's is returned.
    The architecture comes from the config (``ppo``) of a reward or policy, and from
    ``info["agent_ppo"]`` of a transfer.
    """
    meta = registry.get(artefact_id)
    if meta.kind == "transfer" and POLICY_FILE not in meta.files and meta.parent and meta.info.get("mode") == "policy":
        return load_policy(registry, meta.parent)
    if POLICY_FILE not in meta.files:
        raise BcirlError(
            f"artefact {artefact_id} has no policy ({POLICY_FILE}); "
            f"it was registered without the policy trained with it"
        )
    ppo_raw = meta.config.get("ppo") if meta.kind in ("reward", "policy") else meta.info.get("agent_ppo")
    if ppo_raw is None:
        raise BcirlError(f"artefact {artefact_id}: no PPO config to rebuild its policy from")
    ppo = PPOConfig.model_validate(ppo_raw)
    cls = env_class(meta.env)
    path = registry.file(meta, POLICY_FILE)
    try:
        state = torch.load(path, weights_only=True)
    except Exception as e:  # noqa: BLE001 - any unreadable pickle
        raise BcirlError(f"artefact {artefact_id}: {POLICY_FILE} cannot be loaded: {e}") from None
    return agent_from_state(state, cls.obs_dim, cls.act_dim, ppo, meta.seed or 0, f"artefact {artefact_id}")
