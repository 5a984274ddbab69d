"""What each paper table is made of: its rows, its columns and the paper's values beside them.

A row is a distribution: its cells come from a transfer run on that distribution, or, for a
``learning`` row (``Train``), from the reward-learning run itself (the policy trained alongside
the reward, on the train distribution). A column is a method seen one way: ``mode`` is the
transfer mode of its cells (``reward``: a new policy from scratch on the frozen reward;
``policy``: the reward-learning policy zero-shot; ``policy+reward``: that policy fine-tuned), and
``eval_backend`` the physics its final evaluation runs on. ``reproduce`` plans its runs from the
same definitions, so a table and the runs that fill it cannot drift apart.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from bcirl_cli.errors import BcirlError
from bcirl_cli.methods import METHODS


@dataclass(frozen=True)
class Row:
    label: str
    dist: str  # the distribution of the transfer (and of the learning run, for a learning row)
    learning: bool = False  # the cell is the reward-learning run's own metric (a Train row)
    #: ``--set`` overrides of the learning run this row's cells come from (a study's grid row)
    overrides: tuple[str, ...] = ()


@dataclass(frozen=True)
class Column:
    key: str  # unique in the table; the point-mass tables use the method's name
    method: str
    label: str
    mode: str = "reward"
    eval_backend: str = "torch"
    #: a learning row of this column is a transfer instead (e.g. trained on torch, evaluated on pybullet)
    train_by_transfer: bool = False
    #: ``--set`` overrides of the learning run this column's cells come from (a study's grid column)
    overrides: tuple[str, ...] = ()
    variant: str = ""  # the named variant of ``method`` this column is (``bcirl_cli/runs/variants.py``)


@dataclass(frozen=True)
class TableDef:
    name: str
    env: str
    title: str
    metric: str  # what the numbers are, for the caption
    learn_metric: str  # key of the reward-learning artefact's metrics
    transfer_metric: str  # key of a transfer artefact's metrics
    rows: tuple[Row, ...]
    #: fixed columns; None = one ``reward`` column per method (the point-mass tables)
    columns: tuple[Column, ...] | None = None
    default_methods: tuple[str, ...] = ()  # the methods of a per-method table when none are run
    #: (method, variant) pairs: a column each, after its method's, in a per-method table
    variant_columns: tuple[tuple[str, str], ...] = ()
    #: paper[(row label, column key)]; None = the paper says NA; a missing key: the paper gives none
    paper: dict[tuple[str, str], float | None] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    digits: int = 3  # decimals of the measured numbers
    paper_digits: int = 2  # decimals of the paper's

    def method_columns(self, methods: list[str]) -> list[Column]:
        if self.columns is not None:
            return [c for c in self.columns if c.method in methods]
        cols = []
        for m in methods:
            cols.append(Column(m, m, METHODS[m].label if m in METHODS else m))
            cols += [variant_column(self.env, m, v) for method, v in self.variant_columns if method == m]
        return cols

    @property
    def variants(self) -> bool:
        """Cells come from runs with settings changed from the preset (a study, not the main table)."""
        return any(r.overrides for r in self.rows) or any(c.overrides and not c.variant for c in self.columns or ())

    @property
    def methods(self) -> list[str]:
        """The methods of the fixed columns, in column order (empty for a per-method table)."""
        return list(dict.fromkeys(c.method for c in self.columns or ()))


def variant_config(env: str, method: str, row: Row, col: Column):
    """The preset of ``method`` on ``env`` with the row's and the column's overrides."""
    from bcirl_cli.config import with_overrides
    from bcirl_cli.presets import preset

    return with_overrides(preset(env, method), [*row.overrides, *col.overrides])


def variant_column(env: str, method: str, name: str, **column: Any) -> Column:
    """The column of a named variant on ``env``: its runs are those whose config is the variant's."""
    from bcirl_cli.runs.variants import variant

    v = variant(method, name)
    return Column(
        **{
            "key": f"{method}/{name}",
            "method": method,
            "label": v.label,
            "overrides": v.settings_on(env),
            "variant": name,
            **column,
        }
    )


#: the corrections beside the paper's baselines (docs/methods.md): AIRL's log pi, GCL's proposal
_PM_VARIANTS = (("bcirl", "population"), ("airl", "executed-logprob"), ("gcl", "mixture-proposal"))
PAPER_ORDER = ("bcirl", "airl", "gcl", "maxent", "firl")
_PM_ROWS = (Row("Train", "train", learning=True), Row("Eval (Train)", "train"), Row("Eval (Test)", "test"))


def _grid(rows: tuple[str, ...], cols: tuple[str, ...], values: dict[str, tuple[float | None, ...]]):
    return {(r, c): v for r in rows for c, v in zip(cols, values[r])}


_PM_METRIC = "final distance to the goal (Euclidean norm; lower is better)"
POINTMASS = TableDef(
    name="pointmass",
    env="pointmass",
    title="Point mass",
    metric=_PM_METRIC,
    learn_metric="train_distance",
    transfer_metric="distance",
    rows=_PM_ROWS,
    default_methods=PAPER_ORDER,
    variant_columns=_PM_VARIANTS,
    # Table 1 of the paper: final distance, mean over 3 seeds x 100 episodes (None = "NA")
    paper={
        **_grid(
            tuple(r.label for r in _PM_ROWS),
            PAPER_ORDER,
            {
                "Train": (0.03, 0.08, 0.00, None, 0.07),
                "Eval (Train)": (0.03, 0.08, 2.07, 0.30, 0.08),
                "Eval (Test)": (0.04, 0.53, 1.60, 0.36, 1.04),
            },
        ),
        # appendix, BC-IRL with a gradient-based MPC inner loop (no Train figure given)
        ("Eval (Train)", "bcirl-mpc"): 0.06,
        ("Eval (Test)", "bcirl-mpc"): 0.07,
    },
)
POINTMASS_OBSTACLE = TableDef(
    name="pointmass-obstacle",
    env="pointmass-obstacle",
    title="Point mass with obstacle",
    metric=_PM_METRIC,
    learn_metric="train_distance",
    transfer_metric="distance",
    rows=_PM_ROWS,
    default_methods=PAPER_ORDER,
    variant_columns=_PM_VARIANTS,
    paper=_grid(
        tuple(r.label for r in _PM_ROWS),
        PAPER_ORDER,
        {
            "Train": (0.08, 0.62, 1.30, None, 0.41),
            "Eval (Train)": (0.62, 1.42, 2.02, 1.07, 0.61),
            "Eval (Test)": (0.79, 1.42, 2.01, 0.83, 1.53),
        },
    ),
)

# -- Fetch reach (paper Table 2) ---------------------------------------------------------------------
_REACH_DISTS = (
    ("Start Easy", "easy"),
    ("Start Medium", "medium"),
    ("Start Hard", "hard"),
    ("Region Easy", "region-easy"),
    ("Region Medium", "region-medium"),
    ("Region Hard", "region-hard"),
)
_REACH_ROWS = (Row("Train", "train", learning=True), *(Row(label, d) for label, d in _REACH_DISTS))
_REACH_COLS = (
    Column("bcirl-reward", "bcirl", "BC-IRL (Reward)", mode="reward", train_by_transfer=True),
    # ours: BC-IRL through a population of inner learners (runs/variants.py), beside the paper's BC-IRL
    variant_column(
        "fetch",
        "bcirl",
        "population",
        key="bcirl-reward/population",
        label="BC-IRL population (Reward)",
        mode="reward",
        train_by_transfer=True,
    ),
    Column("airl-reward", "airl", "AIRL (Reward)", mode="reward", train_by_transfer=True),
    Column("bcirl-policy", "bcirl", "BC-IRL (Policy)", mode="policy"),
    variant_column(
        "fetch", "bcirl", "population", key="bcirl-policy/population", label="BC-IRL population (Policy)", mode="policy"
    ),
    Column("airl-policy", "airl", "AIRL (Policy)", mode="policy"),
    Column("bc-policy", "bc", "BC (Policy)", mode="policy"),
    Column("gail-policy", "gail", "GAIL (Policy)", mode="policy"),
    # ours: the BC-IRL (Reward) policies (trained on the torch model) run on pybullet's physics
    Column(
        "bcirl-reward-pybullet",
        "bcirl",
        "BC-IRL (Reward), pybullet",
        mode="reward",
        eval_backend="pybullet",
        train_by_transfer=True,
    ),
)
_PAPER_REACH_COLS = ("bcirl-reward", "airl-reward", "bcirl-policy", "airl-policy", "bc-policy", "gail-policy")
_REACH_PAPER = _grid(
    tuple(label for label, _ in _REACH_DISTS),
    _PAPER_REACH_COLS,
    {
        "Start Easy": (1.00, 0.96, 0.94, 0.89, 0.86, 0.88),
        "Start Medium": (1.00, 0.94, 0.70, 0.57, 0.56, 0.58),
        "Start Hard": (0.76, 0.34, 0.48, 0.38, 0.35, 0.37),
        "Region Easy": (1.00, 0.98, 0.87, 0.74, 0.73, 0.76),
        "Region Medium": (1.00, 0.88, 0.70, 0.58, 0.52, 0.54),
        "Region Hard": (0.78, 0.34, 0.49, 0.42, 0.39, 0.42),
    },
)
# the paper's training-distribution success (Sec. 5) is of the reward-learning policies
_REACH_PAPER.update({("Train", "bcirl-policy"): 1.00, ("Train", "airl-policy"): 0.96})
_SUCCESS = "success rate (end effector within 0.1 m of the goal at the last step; higher is better)"
REACH = TableDef(
    name="reach",
    env="fetch",
    title="Fetch reach",
    metric=_SUCCESS,
    learn_metric="train_success",
    transfer_metric="success_rate",
    rows=_REACH_ROWS,
    columns=_REACH_COLS,
    paper=_REACH_PAPER,
    notes=(
        "(Reward) columns: a new policy trained from scratch on the frozen reward on each row's distribution "
        "(Train too); (Policy) columns: the reward-learning policy zero-shot (Train: that policy on the "
        "train distribution)",
    ),
)
# appendix adapt table: the reward-learning policy fine-tuned with its frozen reward on each test distribution
REACH_ADAPT = TableDef(
    name="reach-adapt",
    env="fetch",
    title="Fetch reach, policy + reward fine-tuning",
    metric=_SUCCESS,
    learn_metric="train_success",
    transfer_metric="success_rate",
    rows=tuple(Row(label, d) for label, d in _REACH_DISTS),
    columns=(
        Column("bcirl-adapt", "bcirl", "BC-IRL (Policy+Reward)", mode="policy+reward"),
        Column("airl-adapt", "airl", "AIRL (Policy+Reward)", mode="policy+reward"),
    ),
)

# -- TriFinger reach (paper Trifinger tables) --------------------------------------------------------
_TRI_ROWS = (
    Row("Train", "train", learning=True),
    Row("delta 0.01", "easy"),
    Row("delta 0.03", "medium"),
    Row("delta 0.05", "hard"),
)
_TRI_COLS = (
    Column("bcirl", "bcirl", "BC-IRL"),
    variant_column("trifinger", "bcirl", "population"),
    Column("airl", "airl", "AIRL"),
)
TRIFINGER = TableDef(
    name="trifinger",
    env="trifinger",
    title="TriFinger reach",
    metric="mean final fingertip distance to the goal, metres (lower is better)",
    learn_metric="train_distance",
    transfer_metric="distance",
    rows=_TRI_ROWS,
    columns=_TRI_COLS,
    paper=_grid(
        tuple(r.label for r in _TRI_ROWS),
        ("bcirl", "airl"),
        {
            "Train": (0.002, 0.007),
            "delta 0.01": (0.0065, 0.012),
            "delta 0.03": (0.0061, 0.012),
            "delta 0.05": (0.0061, 0.0117),
        },
    ),
    digits=4,
    paper_digits=4,
    notes=(
        "Train: the reward-learning policy; delta rows: a new policy trained on the frozen reward from "
        "starts s0 ~ N(s0_demo, delta)",
    ),
)

# appendix: BC-IRL's train success over policy lr x reward lr (every other setting the preset's)
_LRS = ("1e-4", "1e-3", "1e-2", "1e-1")
REACH_LR = TableDef(
    name="reach-lr",
    env="fetch",
    title="Fetch reach, BC-IRL over policy lr (rows) x reward lr (columns)",
    metric=_SUCCESS,
    learn_metric="train_success",
    transfer_metric="success_rate",
    rows=tuple(Row(f"policy lr {x}", "train", learning=True, overrides=(f"ppo.lr={x}",)) for x in _LRS),
    columns=tuple(Column(f"reward-lr-{x}", "bcirl", f"reward lr {x}", overrides=(f"reward_lr={x}",)) for x in _LRS),
    notes=(
        "each cell: the reward-learning policy's train success with that policy lr and reward lr, every "
        "other setting the BC-IRL preset's; one seed per cell is enough for this study (n per cell shown)",
    ),
)

# appendix: BC-IRL learning from the first N episodes of the demo file (the paper's rows are these
# columns); 100 = the whole shipped file, i.e. the preset runs of the reach table
_NUM_DEMOS = (100, 50, 25, 5)
REACH_DEMOS = TableDef(
    name="reach-demos",
    env="fetch",
    title="Fetch reach, BC-IRL with fewer demos",
    metric=_SUCCESS,
    learn_metric="train_success",
    transfer_metric="success_rate",
    rows=(Row("Train", "train", learning=True), Row("Start Hard", "hard")),
    columns=tuple(
        Column(f"demos-{n}", "bcirl", f"{n} demos", mode="reward", overrides=() if n == 100 else (f"num_demos={n}",))
        for n in _NUM_DEMOS
    ),
    # the paper's demo table, BC-IRL (Train) and (g_max = 0.55) columns
    paper=_grid(
        ("Train", "Start Hard"),
        tuple(f"demos-{n}" for n in _NUM_DEMOS),
        {"Train": (1.00, 0.96, 0.99, 0.99), "Start Hard": (0.76, 0.70, 0.56, 0.69)},
    ),
    notes=(
        "each column: BC-IRL at its preset learning from the first N episodes of the demo file "
        "(`num_demos`; 100 = all of it); Train: the reward-learning policy; Start Hard: a new policy trained "
        "from scratch on the frozen reward",
    ),
)

TABLE_DEFS: dict[str, TableDef] = {
    t.name: t for t in (POINTMASS, POINTMASS_OBSTACLE, REACH, REACH_ADAPT, REACH_LR, REACH_DEMOS, TRIFINGER)
}


def table_def(table: str) -> TableDef:
    try:
        return TABLE_DEFS[table]
    except KeyError:
        raise BcirlError(f"unknown table {table!r}; choose one of {', '.join(TABLE_DEFS)}", field="table") from None
