"""Named variants of a method: a variant is the method's preset with a few settings changed.

``--method airl`` stays one method; ``--variant executed-logprob`` names the preset with
``logprob=executed``. A variant's config is exactly ``preset + settings`` (the same config, and
so the same bytes, as ``--set`` with those settings), so a run is of a variant because of its
config, however it was started: ``identify`` finds the name from the config alone, the pipeline
records it in the artefact's lineage (``info.variant``) and ``report`` labels columns with it.

The presets are the methods as the paper ran them; the variants here are the corrections we
found (docs/methods.md, docs/pointmass.md), each a column of its own in the point-mass tables.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

from bcirl_cli.config import OBSERVING_KEYS
from bcirl_cli.errors import BcirlError


@dataclass(frozen=True)
class Variant:
    method: str
    name: str
    label: str  # the table column's header
    settings: tuple[str, ...]  # ``--set`` KEY=VALUE items applied to the method's preset
    why: str  # one line: what it changes and why it is worth a column
    #: more ``--set`` items on one env (its own presets of the variant; docs: each task's deviations)
    per_env: Mapping[str, tuple[str, ...]] = field(default_factory=dict)

    def settings_on(self, env: str) -> tuple[str, ...]:
        """The variant's settings on ``env``: a gym env takes the settings without the per-task ones."""
        return (*self.settings, *self.per_env.get(env, ()))


VARIANTS: dict[tuple[str, str], Variant] = {
    (v.method, v.name): v
    for v in (
        Variant(
            "airl",
            "executed-logprob",
            "AIRL (executed-action log pi)",
            ("logprob=executed",),
            "log pi in the discriminator logit is the likelihood of the action the env executed (clipped), "
            "so the policy's -log pi bonus cannot pay for a wider std that the clip makes invisible",
        ),
        Variant(
            "airl",
            "raw-logprob",
            "AIRL (raw Gaussian log pi)",
            ("logprob=raw",),
            "log pi of the sampled action before the clip: the standard implementation, the point-mass "
            "preset (the paper's AIRL)",
        ),
        Variant(
            "airl",
            "no-logprob",
            "AIRL (logit f alone)",
            ("logprob=none",),
            "no log pi in the logit (the Fetch preset: with it, demo actions at the bound saturate every logit)",
        ),
        Variant(
            "gcl",
            "mixture-proposal",
            "GCL (mixture proposal)",
            ("proposal=mixture",),
            "importance weights from 1/2 pi + 1/2 q_demo (Finn et al.), so the demos' weights cannot take over "
            "Z_hat once the policy narrows",
        ),
        Variant(
            "gcl",
            "policy-proposal",
            "GCL (policy-only weights)",
            ("proposal=policy",),
            "importance weights from the current policy alone: the point-mass preset (the paper's GCL)",
        ),
        # a member's lifetime per task: about the reward probe's budget (presets.PROBES), what a new
        # policy gets to learn the task in; on Fetch the one of 30 / 60 / 120 whose final probes were
        # nearest the goals on seeds 0-2 (docs/reach.md)
        Variant(
            "bcirl",
            "population",
            "BC-IRL (population)",
            ("population=4",),
            "the BC loss after the update of each of 4 inner policies that share the reward, three of them "
            "restarting from fresh inits in turn, so the reward must train new policies, not steer one",
            per_env={
                "pointmass": ("population_lifetime=390",),
                "pointmass-obstacle": ("population_lifetime=156",),
                "fetch": ("population_lifetime=60",),
                "trifinger": ("population_lifetime=2500",),
                "gym:Pendulum-v1": ("population_lifetime=25",),
            },
        ),
    )
}


def variant(method: str, name: str) -> Variant:
    """The variant ``name`` of ``method``; one line naming the choices when there is none."""
    try:
        return VARIANTS[(method, name)]
    except KeyError:
        have = ", ".join(v.name for (m, _), v in VARIANTS.items() if m == method) or "none"
        raise BcirlError(f"method {method!r} has no variant {name!r} (it has: {have})", field="variant") from None


def variant_config(env: str, method: str, name: str) -> Any:
    """The preset of ``method`` on ``env`` with the variant's settings."""
    from bcirl_cli.config import with_overrides
    from bcirl_cli.presets import preset

    return with_overrides(preset(env, method), variant(method, name).settings_on(env))


#: budget settings: a run of a variant at another budget (``--steps``) is still that variant; and
#: the settings that only observe a run (the reward probe) never make one
BUDGET_KEYS = frozenset({"total_steps", "iterations"})
IGNORED_KEYS = BUDGET_KEYS | frozenset(OBSERVING_KEYS)


def _changes(env: str, method: str, config: Any) -> dict[str, Any] | None:
    from bcirl_cli.presets import preset
    from bcirl_cli.util import config_changes

    try:
        base = preset(env, method).model_dump(mode="json")
    except BcirlError:
        return None
    data = config if isinstance(config, dict) else config.model_dump(mode="json")
    return {k: v for k, v in config_changes(base, data).items() if k not in IGNORED_KEYS}


def identify(env: str, method: str, config: Any) -> str | None:
    """The name of the variant ``config`` (a model or its JSON dump) is: the one whose settings
    are exactly where it differs from the preset, its budget aside. None for the preset itself
    or any other config. A variant equal to the preset on ``env`` (``raw-logprob`` on point mass)
    is the preset, not a variant."""
    have = _changes(env, method, config)
    if not have:
        return None
    for m, name in VARIANTS:
        if m == method and _changes(env, method, variant_config(env, method, name)) == have:
            return name
    return None


def describe(env: str, method: str, name: str) -> str:
    """``executed-logprob: logprob=executed (preset: logprob=raw)`` for a report's notes."""
    from bcirl_cli.presets import preset
    from bcirl_cli.util import config_changes

    base = preset(env, method)
    changes = config_changes(base.model_dump(mode="json"), variant_config(env, method, name).model_dump(mode="json"))
    now = ", ".join(f"{k}={v}" for k, v in changes.items()) or "same as the preset here"
    was = ", ".join(f"{k}={_setting(base, k)}" for k in changes)  # a setting left out of the dump at its default
    return f"{name}: {now}" + (f" (preset: {was})" if was else "")


def _setting(cfg: Any, dotted: str) -> Any:
    """The value of a (dotted) setting of a config model, e.g. ``ppo.lr``."""
    for part in dotted.split("."):
        cfg = getattr(cfg, part)
    return cfg
