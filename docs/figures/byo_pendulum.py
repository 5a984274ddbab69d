"""docs/figures/byo-pendulum.png: the worked example of docs/byo-env.md, from a registry.

    python docs/figures/byo_pendulum.py --registry R --learn r2=BC-IRL "r3=BC-IRL (4 envs)" r1=AIRL \
        --transfer t2=BC-IRL t1=AIRL --expert DEMOS.h5 --expert-g15 DEMOS_G15.h5

Left: the reward-learning policy's mean return (20 deterministic episodes, g = 10) against env
steps. Right: a new policy trained on each frozen reward under g = 15. Dashed: the experts' demo
returns (PPO on the env's own reward, at g = 10 and at g = 15).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from bcirl_cli.demos.hdf5 import read_demos  # noqa: E402
from bcirl_cli.registry.core import Registry  # noqa: E402


COLORS = {"BC-IRL": "tab:blue", "AIRL": "tab:orange"}


def pairs(items: list[str]) -> list[tuple[str, str]]:
    return [tuple(x.split("=", 1)) for x in items]  # type: ignore[misc]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--registry", type=Path, required=True)
    ap.add_argument("--learn", nargs="+", default=[])
    ap.add_argument("--transfer", nargs="+", default=[])
    ap.add_argument("--expert", type=Path)
    ap.add_argument("--expert-g15", type=Path)
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("byo-pendulum.png"))
    args = ap.parse_args()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    with Registry(args.registry, create=False) as reg:
        for ax, items, title in ((axes[0], args.learn, "reward learning (g = 10): its policy"),
                                 (axes[1], args.transfer, "new policy on the frozen reward, g = 15")):
            for aid, label in pairs(items):
                meta = reg.get(aid)
                xs = [c["step"] / 1000 for c in meta.curve]
                color = COLORS.get(label.split(" ")[0], None)
                style = "--" if "(" in label else "-"  # a variant of a method: dashed, its colour
                ax.plot(xs, [c["distance"] for c in meta.curve], marker=".", color=color, ls=style,
                        label=f"{label} ({aid})")
            ax.set_title(title, fontsize=10)
            ax.set_xlabel("env steps (thousands)")
            ax.grid(alpha=0.3)
    for ax, path, what in ((axes[0], args.expert, "expert demos, g = 10"), (axes[1], args.expert_g15,
                                                                             "expert trained at g = 15")):
        if path is not None:
            ax.axhline(read_demos(path).attrs.expert_metric, color="k", ls=":", lw=1.2, label=what)
    axes[0].set_ylabel("mean episode return (Pendulum's own reward)")
    for ax in axes:
        ax.legend(fontsize=8, loc="lower right")
    fig.suptitle("gym:Pendulum-v1, seed 0, 10 demos")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(args.out)


if __name__ == "__main__":
    main()
