"""``bcirl rewards ...``: list, show, export, remove and verify registry artefacts.

``show`` and ``export`` also read the shipped registries (ids such as ``pointmass:r2``).
The registry root comes from the main app (``ctx.obj["registry"]``), else ``$BCIRL_HOME``, else
``./rewards``. With ``--json`` each command prints exactly one JSON object on stdout.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

import typer
from rich.console import Console
from rich.table import Table

from bcirl_cli.cli.metrics import say, value_text
from bcirl_cli.cli.plain import print_table
from bcirl_cli.cli.style import Command, Group

if TYPE_CHECKING:  # the registry (and torch behind it) loads when a command runs, not for --help
    from bcirl_cli.registry.artefacts import ArtefactMeta
    from bcirl_cli.registry.core import Registry

rewards_app = typer.Typer(
    cls=Group,
    name="rewards",
    help="Inspect and manage the artefact registry (rewards, transfer runs, policies).",
    no_args_is_help=True,
    add_completion=False,
)

JsonOpt = typer.Option(False, "--json", metavar="", help="Print one JSON object on stdout.")
out = Console(highlight=False)
err = Console(stderr=True, highlight=False, soft_wrap=True)  # a message stays one line


def _default_root() -> Path:
    from bcirl_cli.registry.core import default_root

    return default_root()


def _registry(ctx: typer.Context) -> Registry:
    from bcirl_cli.registry.core import Registry

    root = ctx.obj.get("registry") if isinstance(ctx.obj, dict) else None  # set by the main app
    return Registry(Path(root) if root is not None else _default_root(), create=False)


def _layered(ctx: typer.Context) -> Any:
    """The user's registry over the shipped ones, for the commands that only read (``show``,
    ``export``): a shipped id such as ``pointmass:r2`` works there as in ``transfer``."""
    from bcirl_cli.registry.shipped import open_layered

    root = ctx.obj.get("registry") if isinstance(ctx.obj, dict) else None
    return open_layered(Path(root) if root is not None else _default_root(), create=False)


def emit(data: dict[str, Any]) -> None:
    typer.echo(json.dumps(data, sort_keys=False))


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.4g}"


def _summary(m: ArtefactMeta) -> dict[str, Any]:
    return {
        "id": m.id,
        "kind": m.kind,
        "env": m.env,
        "method": m.method,
        "seed": m.seed,
        "parent": m.parent,
        "created_at": m.created_at,
        "config_hash": m.config_hash,
        "metrics": m.metrics,
    }


@rewards_app.command("list", cls=Command)
def list_cmd(
    ctx: typer.Context,
    kind: Optional[str] = typer.Option(None, "--kind", help="reward, transfer or policy"),
    env: Optional[str] = typer.Option(None, "--env", help="only this env"),
    method: Optional[str] = typer.Option(None, "--method", help="only this method"),
    as_json: bool = JsonOpt,
) -> None:
    """List artefacts, oldest first within each kind."""
    with _registry(ctx) as reg:
        metas, problems = reg.scan(kind, env, method)
        unindexed = reg.unindexed()
    for p in problems:
        err.print(f"warning: {p.message}", markup=False)
    if unindexed:
        err.print(
            f"warning: folder(s) {', '.join(unindexed)} have no index row (an interrupted run?); "
            "`bcirl rewards verify` says what they are and `verify --clean` adopts the complete ones",
            markup=False,
        )
    if as_json:
        emit(
            {
                "registry": str(reg.root),
                "artefacts": [_summary(m) for m in metas],
                "problems": [p.model_dump() for p in problems],
            }
        )
        return
    table = Table("id", "kind", "env", "method", "seed", "parent", "created (UTC)", "metrics", title=str(reg.root))
    for m in metas:
        metrics = ", ".join(f"{k}={_fmt(v)}" for k, v in list(m.metrics.items())[:4])
        table.add_row(
            m.id,
            m.kind,
            m.env,
            m.method,
            "-" if m.seed is None else str(m.seed),
            m.parent or "-",
            m.created_at[:16].replace("T", " "),
            metrics,
        )
    print_table(out, table)
    if not metas:
        err.print("no artefacts match")


@rewards_app.command("show", cls=Command)
def show_cmd(ctx: typer.Context, artefact_id: str = typer.Argument(..., metavar="ID"), as_json: bool = JsonOpt) -> None:
    """Show one artefact: provenance, lineage, metrics, files and children."""
    with _layered(ctx) as reg:
        meta, lineage, children = reg.get(artefact_id), reg.lineage(artefact_id), reg.children(artefact_id)
        folder = reg.folder(artefact_id)
    if as_json:
        emit({"artefact": meta.model_dump(mode="json"), "lineage": lineage, "children": children, "path": str(folder)})
        return
    head = Table.grid(padding=(0, 2))
    for k, v in [
        ("id", meta.id),
        ("kind", meta.kind),
        ("env", meta.env),
        ("method", meta.method),
        ("seed", meta.seed),
        ("created", meta.created_at),
        ("lineage", " <- ".join(lineage)),
        ("children", ", ".join(children) or "-"),
        ("demos", meta.demos and f"{meta.demos} (sha256 {(meta.demos_sha256 or '?')[:12]})"),
        ("version", f"bcirl {meta.package_version}, git {meta.git_revision or 'unknown'}"),
        ("config", meta.config_hash[:16]),
        ("path", str(folder)),
        ("curve", f"{len(meta.curve)} points"),
    ]:
        head.add_row(f"[bold]{k}[/bold]", "-" if v is None else str(v))
    print_table(out, head)
    if meta.metrics:
        mt = Table("metric", "value", title="metrics")
        for k, v in meta.metrics.items():
            mt.add_row(k, value_text(k, v))
        print_table(out, mt)
        episodes = meta.metrics.get("episodes") or meta.config.get("eval_episodes")
        say(out, meta.env, meta.metrics, dist=meta.info.get("dist", "train"), episodes=episodes and int(episodes))
    ft = Table("file", "sha256", title="files")
    for name, sha in sorted(meta.files.items()):
        ft.add_row(name, sha[:16])
    print_table(out, ft)


@rewards_app.command("export", cls=Command)
def export_cmd(
    ctx: typer.Context,
    artefact_id: str = typer.Argument(..., metavar="ID"),
    path: Path = typer.Argument(..., metavar="PATH", help="a folder, or a file ending in .pt2 (the reward alone)"),
    as_json: bool = JsonOpt,
) -> None:
    """Copy an artefact out of the registry (its folder, or just its reward.pt2)."""
    with _layered(ctx) as reg:
        written = reg.export(artefact_id, path)
    if as_json:
        emit({"id": artefact_id, "path": str(written)})
    else:
        err.print(f"exported {artefact_id} to {written}", markup=False)


@rewards_app.command("rm", cls=Command)
def rm_cmd(
    ctx: typer.Context,
    artefact_id: str = typer.Argument(..., metavar="ID"),
    force: bool = typer.Option(False, "--force", metavar="", help="remove it even if other artefacts derive from it"),
    as_json: bool = JsonOpt,
) -> None:
    """Remove an artefact (refused when it has children, unless --force)."""
    with _registry(ctx) as reg:
        orphans = reg.remove(artefact_id, force=force)
    if as_json:
        emit({"removed": artefact_id, "orphaned_children": orphans})
    else:
        err.print(
            f"removed {artefact_id}" + (f" (children left without parent: {', '.join(orphans)})" if orphans else ""),
            markup=False,
        )


@rewards_app.command("reindex", cls=Command)
def reindex_cmd(ctx: typer.Context, as_json: bool = JsonOpt) -> None:
    """Rebuild the index from the artefact folders' own meta.json files (hashes checked first).

    For a missing, empty or damaged registry.db. Exits 1 when a folder could not be indexed."""
    from bcirl_cli.registry.reindex import reindex

    root = ctx.obj.get("registry") if isinstance(ctx.obj, dict) else None
    result = reindex(Path(root) if root is not None else _default_root())
    if as_json:
        emit(
            {
                "indexed": result.indexed,
                "previous_index": None if result.previous is None else str(result.previous),
                "problems": [p.model_dump() for p in result.problems],
            }
        )
    else:
        for p in result.problems:
            err.print(str(p), markup=False)
        kept = f"; the previous index is kept as {result.previous}" if result.previous is not None else ""
        err.print(f"indexed {len(result.indexed)} artefacts{kept}", markup=False)
    if any(p.severity == "error" for p in result.problems):
        raise typer.Exit(1)


@rewards_app.command("verify", cls=Command)
def verify_cmd(
    ctx: typer.Context,
    clean: bool = typer.Option(
        False,
        "--clean",
        metavar="",
        help="adopt complete artefacts without an index row; delete abandoned temporary folders and incomplete ones",
    ),
    as_json: bool = JsonOpt,
) -> None:
    """Re-hash every file of every artefact and check the index against the folders.

    Exits 1 when an error is found (warnings alone exit 0)."""
    with _registry(ctx) as reg:
        problems = reg.verify(clean=clean)
        checked = reg.db["artefacts"].count
    errors = [p for p in problems if p.severity == "error"]
    if as_json:
        emit(
            {
                "registry": str(reg.root),
                "checked": checked,
                "ok": not errors,
                "problems": [p.model_dump() for p in problems],
            }
        )
    else:
        for p in problems:
            err.print(str(p), markup=False)
        err.print(f"{checked} artefacts checked: {len(errors)} errors, {len(problems) - len(errors)} warnings")
    if errors:
        raise typer.Exit(1)
