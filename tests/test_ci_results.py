""".ci/results.py, the check behind `.ci/docker.sh`'s tests phase: the image's pytest results
against the host's (real JUnit XML from pytest runs of a small suite that skips more "in the
image"), the named known skips, and the docs block written from a run's log."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / ".ci" / "results.py"
_spec = importlib.util.spec_from_file_location("ci_results", SCRIPT)
results = sys.modules["ci_results"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)  # type: ignore[union-attr]

SUITE = {  # where WHERE=image, a module, one parameter set and one test skip, as in the image
    "tests/test_extra.py": """
        import os, pytest
        if os.environ.get("WHERE") == "image":
            pytest.importorskip("no_such_extra_xyz", reason="the extra is not installed")
        def test_uses_the_extra(): pass
    """,
    "tests/sub/test_core.py": """
        import os, pytest
        IMAGE = os.environ.get("WHERE") == "image"
        @pytest.mark.parametrize("layer", ["a", "b"])
        def test_layers(layer):
            if IMAGE and layer == "b":
                pytest.skip("no layer b here")
        def test_needs_root():
            if IMAGE:
                pytest.skip("not root")
        def test_always_skips():
            pytest.skip("skips on both")
        class TestGroup:
            def test_member(self): pass
    """,
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """JUnit XML of the suite on the 'host' and in the 'image' (two real pytest runs)."""
    base = tmp_path_factory.mktemp("suite")
    for name, text in SUITE.items():
        (base / name).parent.mkdir(parents=True, exist_ok=True)
        (base / name).write_text(textwrap.dedent(text))
    out = {}
    for where in ("host", "image"):
        out[where] = base / f"{where}.xml"
        env = {**os.environ, "WHERE": where, "PYTEST_ADDOPTS": ""}
        subprocess.run(
            [
                sys.executable,
                "-m",
                "pytest",
                "-q",
                "-p",
                "no:cacheprovider",
                "-c",
                os.devnull,
                "--rootdir",
                str(base),
                f"--junitxml={out[where]}",
                "tests",
            ],
            cwd=base,
            env=env,
            capture_output=True,
            check=True,
            timeout=120,
        )
    return out


def _known(tmp_path: Path, *lines: str) -> list:
    path = tmp_path / "known.txt"
    path.write_text("# a comment\n\n" + "\n".join(lines) + "\n")
    return results.read_known(path)


def test_junit_ids_and_outcomes(runs: dict[str, Path]) -> None:
    host, image = results.read_junit(runs["host"]), results.read_junit(runs["image"])
    assert host == {
        "tests.test_extra.test_uses_the_extra": "passed",
        "tests.sub.test_core.test_layers[a]": "passed",
        "tests.sub.test_core.test_layers[b]": "passed",
        "tests.sub.test_core.test_needs_root": "passed",
        "tests.sub.test_core.test_always_skips": "skipped",
        "tests.sub.test_core.TestGroup.test_member": "passed",
    }
    assert image["tests.test_extra"] == "skipped" and "tests.test_extra.test_uses_the_extra" not in image
    assert results.counts(host) == "5 passed, 1 skipped, 0 failed"
    assert results.counts(image) == "2 passed, 4 skipped, 0 failed"


def test_a_skip_the_host_does_not_have_fails_unless_it_is_named(runs: dict[str, Path], tmp_path: Path) -> None:
    host, image = results.read_junit(runs["host"]), results.read_junit(runs["image"])
    problems, _ = results.compare(host, image, [])
    assert problems == [
        "passed on the host, skipped in the image: tests.sub.test_core.test_layers[b]",
        "passed on the host, skipped in the image: tests.sub.test_core.test_needs_root",
        "passed on the host, not run in the image: tests.test_extra.test_uses_the_extra",
    ]
    known = _known(
        tmp_path,
        "tests/test_extra.py -- no extra",
        "tests/sub/test_core.py::test_layers -- no layer b",
        "tests/sub/test_core.py::test_needs_root -- not root",
        "tests/sub/test_core.py::test_gone -- old",
    )
    problems, notes = results.compare(host, image, known)
    assert problems == []
    assert notes == [
        "known: tests/test_extra.py (1 test(s)): no extra",
        "known: tests/sub/test_core.py::test_layers (1 test(s)): no layer b",
        "known: tests/sub/test_core.py::test_needs_root (1 test(s)): not root",
        "known skip that matched nothing (remove it?): tests/sub/test_core.py::test_gone",
    ]
    # a prefix names whole tests, not others that start alike; a failure in the image always counts
    assert not results.Known("tests.sub.test_core.test_layers", "", "").covers("tests.sub.test_core.test_layers_x")
    problems, _ = results.compare(host, {**image, "tests.sub.test_core.TestGroup.test_member": "failed"}, known)
    assert problems == ["failed in the image: tests.sub.test_core.TestGroup.test_member"]


def test_without_host_results_every_skip_in_the_image_must_be_known(runs: dict[str, Path], tmp_path: Path) -> None:
    image = results.read_junit(runs["image"])
    known = _known(
        tmp_path,
        "tests/test_extra.py -- no extra",
        "tests/sub/test_core.py::test_layers -- no b",
        "tests/sub/test_core.py::test_needs_root -- not root",
    )
    problems, _ = results.compare(None, image, known)
    assert problems == ["skipped in the image: tests.sub.test_core.test_always_skips"]


def test_the_command_line_exit_codes_and_lines(runs: dict[str, Path], tmp_path: Path, capsys) -> None:
    assert results.main(["compare", "--host", str(runs["host"]), "--image", str(runs["image"])]) == 1
    cap = capsys.readouterr()
    assert cap.out.splitlines() == ["docker: tests in the image: 2 passed, 4 skipped, 0 failed"]
    assert "docker: 3 problem(s): the image's tests fall short of the host's" in cap.err
    known = tmp_path / "known.txt"
    known.write_text(
        "tests/test_extra.py -- no extra\ntests/sub/test_core.py::test_layers -- no b\n"
        "tests/sub/test_core.py::test_needs_root -- not root\n"
    )
    assert (
        results.main(["compare", "--host", str(runs["host"]), "--image", str(runs["image"]), "--known", str(known)])
        == 0
    )
    assert results.main(["counts", "--junit", str(runs["host"]), "--label", "CI: tests on the host"]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == "CI: tests on the host: 5 passed, 1 skipped, 0 failed"
    known.write_text("tests/test_extra.py no reason given\n")
    with pytest.raises(SystemExit, match=r"known.txt:1: expected 'NODE-ID -- why'"):
        results.read_known(known)


def test_the_repository_s_known_skips_name_tests_that_exist() -> None:
    known = results.read_known(ROOT / ".ci" / "known-skips.txt")
    assert known
    for k in known:
        path, _, test = k.node_id.partition("::")
        assert (ROOT / path).is_file(), k.node_id
        if test:
            assert re.search(rf"^def {re.escape(test.split('[')[0])}\(", (ROOT / path).read_text(), re.M), k.node_id


# -- the docs' block: the run's own numbers --------------------------------------------------------
def test_the_docs_block_is_written_from_what_the_run_printed() -> None:
    # the phase lines as the two scripts print them (their format strings, checked to be theirs)
    assert 'echo "CI: phase $1 took $(($(date +%s) - phase_start)) s"' in (ROOT / ".ci" / "run").read_text()
    assert "printf 'docker: phase %-7s %6d.%d s\\n'" in (ROOT / ".ci" / "docker.sh").read_text()
    log = "\n".join(
        [
            "CI: Python 3.11.7 at /usr/bin/python3",
            "CI: python 3.11.7, torch 2.13.0+cpu",
            "CI: phase setup took 102 s",
            "CI: tests on the host: 493 passed, 2 skipped, 0 failed",
            "some pytest output 12 passed",
            "docker: phase %-7s %6d.%d s" % ("tests", 391, 2),
            "docker: wheelhouse of 45 + 22 wheels, 359 MB",
            "docker: tests in the image: 489 passed, 6 skipped, 0 failed",
            "docker: known: tests/runs/test_ray_backend.py (4 test(s)): the image has no ray",
        ]
    )
    block = results.render(log)
    assert "| `.ci/run` setup | 102 |" in block and "| docker: tests | 391.2 |" in block
    for fact in (
        "tests on the host: 493 passed, 2 skipped, 0 failed",
        "wheelhouse of 45 + 22 wheels, 359 MB",
        "tests in the image: 489 passed, 6 skipped, 0 failed",
        "python 3.11.7, torch 2.13.0+cpu",
        "known: tests/runs/test_ray_backend.py (4 test(s)): the image has no ray",
    ):
        assert f"- {fact}" in block
    assert "/usr/bin" not in block and "12 passed" not in block  # no machine paths, no stray numbers
    doc = f"# head\n\n{results.BEGIN}\nold\n{results.END}\ntail\n"
    assert results.replace_block(doc, block) == f"# head\n\n{results.BEGIN}\n{block}{results.END}\ntail\n"
    with pytest.raises(SystemExit, match="no phase lines"):
        results.render("nothing here")


def test_docs_docker_md_holds_one_block_made_by_the_script() -> None:
    doc = (ROOT / "docs" / "docker.md").read_text()
    assert doc.count(results.BEGIN) == 1 and doc.count(results.END) == 1
    block = doc.split(results.BEGIN)[1].split(results.END)[0].strip()
    assert block == results.NOT_RUN or block.startswith("The last recorded run of `.ci/run`, as it printed them:")
    outside = doc.split(results.BEGIN)[0] + doc.split(results.END)[1]
    assert not re.search(r"\b\d+ passed\b", outside)  # test counts only inside the block, from a run's log
