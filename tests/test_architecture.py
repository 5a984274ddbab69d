"""The package's shape, checked from its source: no import circles, no module reaching into
another's private names, a few modules at the top, and short files (the docs say why where not)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import bcirl_cli

#: the package as installed (a clone's folder, or site-packages in the image), so the checks
#: always have files to read
PKG = Path(bcirl_cli.__file__).resolve().parent
ROOT = PKG.parent


def _module(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module(p): p for p in sorted(PKG.rglob("*.py"))}


def _imports(path: Path) -> list[tuple[str, list[str]]]:
    """(module, names) of every ``import`` and ``from ... import`` in the file, at any depth."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.module, [a.name for a in node.names]))
        elif isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
    return out


def _targets(module: str, names: list[str]) -> set[str]:
    """The package's modules an import statement loads: the module, or its submodules by name."""
    found = {f"{module}.{n}" for n in names if f"{module}.{n}" in MODULES}
    return found or ({module} if module in MODULES else set())


GRAPH = {m: {t for mod, names in _imports(p) for t in _targets(mod, names)} - {m} for m, p in MODULES.items()}


def test_the_checks_read_the_whole_package() -> None:
    for m in ("bcirl_cli.cli.app", "bcirl_cli.registry", "bcirl_cli.runs.learn", "bcirl_cli.methods.bcirl"):
        assert m in MODULES, m
    assert len(MODULES) > 60


def test_no_module_imports_one_that_imports_it_back() -> None:
    def package_of(m: str) -> str:
        return m.rpartition(".")[0]

    pairs = sorted(
        {
            tuple(sorted((a, b)))
            for a, deps in GRAPH.items()
            for b in deps
            if a in GRAPH.get(b, ()) and package_of(b) != a and package_of(a) != b
        }
    )
    assert not pairs, f"import circles: {pairs}"


def test_no_import_circle_of_any_length() -> None:
    """A package's __init__ may name its own submodules (it is their table of contents)."""
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for d in sorted(GRAPH[m]):
            if d.startswith(m + "."):  # a package importing its own submodule
                continue
            if state.get(d) == 1:
                cycles.append(path[path.index(d) :] + [d] if d in path else [m, d])
            elif d not in state:
                visit(d, path + [d])
        state[m] = 2

    for m in sorted(GRAPH):
        if m not in state:
            visit(m, [m])
    assert not cycles, f"import cycles: {cycles[:5]}"


def test_no_module_imports_private_names_of_another() -> None:
    bad = [
        (m, mod, n)
        for m, p in MODULES.items()
        for mod, names in _imports(p)
        if mod.startswith("bcirl_cli") and mod != m
        for n in names
        if n.startswith("_") and not n.startswith("__")
    ]
    allowed = {("bcirl_cli.config", "_Config")}  # the configs' base class: the presets build on it
    bad = [b for b in bad if (b[1], b[2]) not in allowed]
    assert not bad, f"private names imported: {bad}"


def test_at_most_ten_modules_at_the_top_of_the_package() -> None:
    top = sorted(p.name for p in PKG.glob("*.py"))
    assert len(top) <= 10, top


#: files allowed past 400 lines, each with its reason in docs/architecture.md
LONG_FILES: set[str] = set()


@pytest.mark.parametrize("path", sorted(PKG.rglob("*.py")), ids=lambda p: str(p.relative_to(ROOT)))
def test_files_are_short(path: Path) -> None:
    rel = str(path.relative_to(ROOT))
    n = len(path.read_text().splitlines())
    assert n <= 400 or rel in LONG_FILES, f"{rel} has {n} lines"
