"""The paper's claims (``bcirl_cli/claims.json``), each checked on the registry's runs.

A claim says one column of a table beats another on one row. It is checked against the other
column and against every named variant of that column's method the table has, one line each:
the two means over seeds, the seeds of each, and a 95% Welch (unequal-variance t) interval for
the difference in the claim's direction (``than - better`` for a distance, ``better - than``
for a success rate, so a positive difference is the claim's way round). Verdicts:

* ``holds``: the whole interval is above zero;
* ``does not hold``: it is not (it contains zero, or lies below it: the ``detail`` says which);
* ``not enough runs``: either side has fewer than 2 seeds (no interval).
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import asdict, dataclass
from importlib import resources
from typing import Any

from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.core import Registry
from bcirl_cli.report.tables import PaperTable, build_table, table_def

HOLDS, FAILS, TOO_FEW = "holds", "does not hold", "not enough runs"
LEVEL = 0.95


def load_claims() -> list[dict[str, Any]]:
    data = json.loads(resources.files("bcirl_cli").joinpath("claims.json").read_text())
    if data.get("format") != "bcirl-claims":
        raise BcirlError("bcirl_cli/claims.json: not a bcirl-claims file")
    return list(data["claims"])


# -- Student's t, for the interval (no scipy): CDF by the regularised incomplete beta function ---
def _betacf(a: float, b: float, x: float) -> float:
    """Continued fraction of the incomplete beta function (modified Lentz)."""
    tiny, c, d = 1e-300, 1.0, 1.0 - (a + b) * x / (a + 1.0)
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 300):
        for num in (
            m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m)),
            -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1)),
        ):
            d = 1.0 + num * d
            d = 1.0 / (d if abs(d) > tiny else tiny)
            c = 1.0 + num / c
            c = c if abs(c) > tiny else tiny
            h *= d * c
        if abs(d * c - 1.0) < 1e-15:
            break
    return h


def _betainc(a: float, b: float, x: float) -> float:
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    front = math.exp(math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x))
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _betacf(a, b, x) / a
    return 1.0 - front * _betacf(b, a, 1.0 - x) / b


def t_cdf(t: float, df: float) -> float:
    tail = 0.5 * _betainc(df / 2.0, 0.5, df / (df + t * t))
    return 1.0 - tail if t >= 0 else tail


def t_quantile(p: float, df: float) -> float:
    """The p-quantile of Student's t with ``df`` degrees of freedom (bisection on the CDF)."""
    if math.isinf(df):
        df = 1e12
    lo, hi = -1e3, 1e3
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if t_cdf(mid, df) < p:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def welch_interval(a: list[float], b: list[float], level: float = LEVEL) -> tuple[float, float, float]:
    """(mean(a) - mean(b), low, high): the Welch interval with Welch-Satterthwaite degrees of freedom."""
    na, nb = len(a), len(b)
    ma, mb = sum(a) / na, sum(b) / nb
    va = sum((x - ma) ** 2 for x in a) / (na - 1)
    vb = sum((x - mb) ** 2 for x in b) / (nb - 1)
    sa, sb = va / na, vb / nb
    diff, se = ma - mb, math.sqrt(sa + sb)
    if se == 0.0:
        return diff, diff, diff
    df = (sa + sb) ** 2 / ((sa * sa / (na - 1) if sa else 0.0) + (sb * sb / (nb - 1) if sb else 0.0))
    half = t_quantile(0.5 + level / 2.0, df) * se
    return diff, diff - half, diff + half


@dataclass
class Verdict:
    claim: str  # the claim's id
    text: str
    table: str
    row: str
    better: str  # column keys
    than: str
    better_label: str
    than_label: str
    verdict: str
    better_mean: float | None
    than_mean: float | None
    better_seeds: int
    than_seeds: int
    diff: float | None  # in the claim's direction: > 0 is the claim's way round
    low: float | None
    high: float | None
    paper_better: float | None
    paper_than: float | None
    source: str
    detail: str
    interval: str = "Welch t, 95%"  # how low/high were computed
    digits: int = 3  # of the measured numbers (the table's)
    paper_digits: int = 2


def _higher_is_better(t: PaperTable) -> bool:
    return "higher is better" in t.metric


def check_claim(claim: dict[str, Any], table: PaperTable) -> list[Verdict]:
    """One verdict per comparison: ``better`` and each variant column of it in ``table`` (a key
    ``better/NAME``), against ``than`` and each variant column of it."""
    keys = table.methods
    if claim["better"] not in keys or claim["than"] not in keys:
        raise BcirlError(f"claims.json: claim {claim['id']!r} names a column {table.table!r} does not have")
    sign = 1.0 if _higher_is_better(table) else -1.0
    out = []
    with_variants = lambda key: [key, *(k for k in keys if k.startswith(key + "/"))]  # noqa: E731
    for better, other in ((b, o) for b in with_variants(claim["better"]) for o in with_variants(claim["than"])):
        a, b = table.cell(claim["row"], better), table.cell(claim["row"], other)
        diff = low = high = None
        if a.n < 2 or b.n < 2:
            verdict, detail = TOO_FEW, f"needs 2 seeds on each side (has {a.n} and {b.n})"
        else:
            d, lo, hi = welch_interval(a.values, b.values)
            diff, low, high = (d, lo, hi) if sign > 0 else (-d, -hi, -lo)
            if low > 0:
                verdict, detail = HOLDS, "the 95% interval is above zero"
            elif high < 0:
                verdict, detail = FAILS, "the opposite holds: the 95% interval is below zero"
            else:
                verdict, detail = FAILS, "the 95% interval contains zero"
        paper = claim.get("paper", {})
        out.append(
            Verdict(
                claim=claim["id"],
                text=claim["text"],
                table=table.table,
                row=claim["row"],
                better=better,
                than=other,
                better_label=table.label(better),
                than_label=table.label(other),
                verdict=verdict,
                better_mean=a.mean,
                than_mean=b.mean,
                better_seeds=a.n,
                than_seeds=b.n,
                diff=diff,
                low=low,
                high=high,
                paper_better=paper.get("better") if better == claim["better"] else None,
                paper_than=paper.get("than") if (better, other) == (claim["better"], claim["than"]) else None,
                source=paper.get("source", ""),
                detail=detail,
                digits=table.digits,
                paper_digits=table.paper_digits,
            )
        )
    return out


def check_claims(registry: Registry, *, table: str | None = None) -> list[Verdict]:
    """Every claim (of ``table``, if given) checked on the registry's runs."""
    claims = load_claims()
    if table is not None:
        claims = [c for c in claims if c["table"] == table]
        if not claims:
            raise BcirlError(
                f"no claims about table {table!r} (claims are about: "
                f"{', '.join(sorted({c['table'] for c in load_claims()}))})",
                field="table",
            )
    tables: dict[str, PaperTable] = {}
    out: list[Verdict] = []
    for c in claims:
        if c["table"] not in tables:
            tdef = table_def(c["table"])
            # a per-method table: every method the claims name has its column, with or without runs
            named = [m for cl in claims if cl["table"] == c["table"] for m in (cl["better"], cl["than"])]
            methods = None if tdef.columns is not None else list(dict.fromkeys([*tdef.default_methods, *named]))
            tables[c["table"]] = build_table(registry, c["table"], methods=methods)
        out += check_claim(c, tables[c["table"]])
    return out


# -- rendering: one line per claim and per variant, the same numbers in every format --------------
_NOTE = (
    "95% interval: Welch's t interval (unequal variances, Welch-Satterthwaite df) for the difference of the "
    "means over seeds, signed so that > 0 is the claim's way round; holds = the interval is above zero"
)
_HEAD = ["claim", "row", "comparison", "verdict", "means (seeds)", "difference [95% interval]", "paper"]


def _f(x: float | None, digits: int = 3) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def _cells(v: Verdict) -> list[str]:
    d, p = v.digits, v.paper_digits
    paper = f"{_f(v.paper_better, p)} vs {_f(v.paper_than, p)}" if v.paper_than is not None else "not given"
    interval = "-" if v.diff is None else f"{_f(v.diff, d)} [{_f(v.low, d)}, {_f(v.high, d)}]"
    return [
        v.claim,
        v.row,
        f"{v.better_label} vs {v.than_label}",
        v.verdict,
        f"{_f(v.better_mean, d)} ({v.better_seeds}) vs {_f(v.than_mean, d)} ({v.than_seeds})",
        interval,
        f"{paper} ({v.source})" if v.source else paper,
    ]


def render_claims(verdicts: list[Verdict], fmt: str = "markdown") -> str:
    if fmt == "json":
        return json.dumps({"interval": _NOTE, "verdicts": [asdict(v) for v in verdicts]}, indent=2) + "\n"
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        fields = list(Verdict.__dataclass_fields__)
        w.writerow(fields)
        for v in verdicts:
            w.writerow(["" if x is None else repr(x) if isinstance(x, float) else x for x in asdict(v).values()])
        return buf.getvalue()
    rows = [_cells(v) for v in verdicts]
    if fmt == "markdown":
        lines = ["| " + " | ".join(_HEAD) + " |", "|" + "---|" * len(_HEAD)]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        return "\n".join(lines + ["", f"- {_NOTE}"]) + "\n"
    if fmt == "latex":
        esc = lambda s: s.replace("_", "\\_").replace("%", "\\%").replace("&", "\\&")
        lines = ["\\begin{tabular}{" + "l" * len(_HEAD) + "}", "\\toprule", " & ".join(_HEAD) + " \\\\", "\\midrule"]
        lines += [" & ".join(esc(c) for c in r) + " \\\\" for r in rows]
        return "\n".join(lines + ["\\bottomrule", "\\end{tabular}", f"% {_NOTE}"]) + "\n"
    if fmt == "rich":
        from rich.console import Console
        from rich.table import Table

        t = Table(title="The paper's claims, checked on this registry's runs", caption=_NOTE, show_lines=True)
        for h in _HEAD:
            t.add_column(h)
        for r in rows:
            t.add_row(*r)
        buf = io.StringIO()
        console = Console(file=buf, width=200, color_system=None, highlight=False)
        console.print(t)
        return buf.getvalue()
    raise BcirlError(f"unknown format {fmt!r}; choose one of rich, markdown, latex, csv, json", field="format")
