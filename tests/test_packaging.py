"""Installed, not cloned: the wheel carries every subpackage and the shipped data, and the tool
built from it works from an empty folder in a venv of its own (the slow test, which CI runs)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from bcirl_cli.util import SHIPPED_DATA

tomllib = pytest.importorskip("tomllib", reason="Python 3.11 reads pyproject.toml")  # 3.10: no tomllib
ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = ROOT / "pyproject.toml"
SETUPTOOLS = tomllib.loads(PYPROJECT.read_text())["tool"]["setuptools"] if PYPROJECT.is_file() else {}
needs_source = pytest.mark.skipif(
    not (ROOT / "bcirl_cli").is_dir() or not SETUPTOOLS,
    reason="reads the source tree (pyproject.toml, bcirl_cli/), which is not here",
)


@needs_source
def test_the_package_list_is_whole_and_the_data_maps_to_the_repository_folders() -> None:
    on_disk = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "bcirl_cli").rglob("__init__.py")}
    data = {f"bcirl_cli.data.{name}": folder for name, folder in SHIPPED_DATA.items()}
    assert set(SETUPTOOLS["packages"]) == on_disk | set(data)
    assert SETUPTOOLS["package-dir"] == data
    for package, folder in data.items():
        assert (ROOT / folder).is_dir() and SETUPTOOLS["package-data"][package]


def test_the_readme_stays_short_and_keeps_its_two_set_up_commands() -> None:
    readme = (ROOT / "README.md").read_text()
    assert len(readme.encode()) < 15_000
    setup = readme.split("## Set up", 1)[1].split("\n## ", 1)[0]
    assert re.findall(r"```bash\n(.*?)\n```", setup, re.S) == [
        "python3 -m venv .venv && . .venv/bin/activate && pip install torch==2.13.0 && pip install -e '.[test]' "
        "&& bcirl learn-reward --env pointmass",
        ". .venv/bin/activate && python -m pytest",
    ]


def _sources(dest: Path) -> Path:
    """The files a clone would have (tracked, and new ones not ignored): no build/ left behind."""
    listed = (
        subprocess.run(
            ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
            cwd=ROOT,
            capture_output=True,
            check=True,
        )
        .stdout.decode()
        .split("\0")
    )
    for name in filter(None, listed):
        if (ROOT / name).is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, dest / name)
    return dest


def _run(*cmd: str | Path, cwd: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    res = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, f"{cmd}: {res.stdout[-2000:]}\n{res.stderr[-4000:]}"
    return res


@pytest.mark.slow
@needs_source
def test_the_wheel_works_from_an_empty_folder(tmp_path: Path) -> None:
    """~1.5 min: build the wheel, install it (and torch's CPU build) into a fresh venv, then run the
    main commands from an empty folder, with no source tree on the path."""
    if not (ROOT / ".git").exists() or shutil.which("git") is None:
        pytest.skip("needs a git checkout (its files are what the wheel is built from)")
    src = _sources(tmp_path / "src")
    _run(sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", tmp_path / "dist", ".", cwd=src)
    (wheel,) = (tmp_path / "dist").glob("bcirl-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "bcirl_cli/data/demos/pointmass.h5" in names and "bcirl_cli/data/study/reach/registry.db" in names
    assert not any(n.startswith(("tests/", "demos/", "rewards/")) for n in names)

    venv = tmp_path / "venv"
    _run(sys.executable, "-m", "venv", venv, cwd=tmp_path)
    pip = [venv / "bin" / "python", "-m", "pip", "install", "-q"]
    _run(*pip, "torch==2.13.0", cwd=tmp_path)  # pinned: the CPU build (an unpinned torch pulls CUDA)
    _run(*pip, wheel, cwd=tmp_path)

    work = tmp_path / "work"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "BCIRL_HOME", "BCIRL_SHIPPED")}
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    site = Path(
        _run(
            venv / "bin" / "python", "-c", "import bcirl_cli; print(bcirl_cli.__file__)", cwd=work, env=env
        ).stdout.strip()
    ).parent
    assert site.is_relative_to(venv) and not site.is_relative_to(ROOT)
    bcirl = venv / "bin" / "bcirl"

    assert "learn-reward" in _run(bcirl, "--help", cwd=work, env=env).stdout
    res = _run(bcirl, "learn-reward", "--env", "pointmass", "--steps", "2560", "--json", cwd=work, env=env)
    assert f"demos: the shipped pointmass.h5 ({site / 'data' / 'demos' / 'pointmass.h5'})" in res.stderr
    assert json.loads(res.stdout)["id"] == "r1" and (work / "rewards" / "r1" / "reward.pt2").is_file()

    shown = _run(bcirl, "report", "--table", "reach", cwd=work, env=env).stdout  # the rich table
    assert "Fetch reach: success rate" in shown and "n=3" in shown
    table = json.loads(_run(bcirl, "report", "--table", "reach", "--format", "json", cwd=work, env=env).stdout)
    ids = [i for cell in table["cells"] for i in cell["ids"]]
    assert len(ids) >= 3 and all(i.startswith("reach:") for i in ids)  # the shipped runs, read from the package

    res = _run(
        bcirl, "transfer", "--reward", "reach:r1", "--dist", "hard", "--steps", "8200", "--json", cwd=work, env=env
    )
    moved = json.loads(res.stdout)
    assert moved["id"] == "t1" and moved["parent"] == "reach:r1" and moved["metrics"]["env_steps"] == 8200
    assert sorted(p.name for p in work.iterdir()) == ["rewards"]  # nothing else written here
