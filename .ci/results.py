"""CI's test results, checked and reported (the standard library only: it runs on the CI host's python3).

    python3 .ci/results.py counts --junit RUN.xml [--label TEXT]
        One line: how many tests of a run (pytest's JUnit XML) passed, skipped and failed.
    python3 .ci/results.py compare [--host HOST.xml] --image IMAGE.xml [--known .ci/known-skips.txt]
        The tests inside the Docker image against the host's run of the same suite: fails (exit 1)
        when a test that passed on the host did not pass in the image, unless a line of the known
        list names it, or when a test failed in the image. Without --host: when a test skipped in
        the image that the list does not name. Prints the image's counts and each known skip used.
    python3 .ci/results.py doc --log CI.log --doc docs/docker.md
        Rewrites the block between the doc's markers from what a run of `.ci/run` printed (its
        log), so that the doc's numbers are the run's own.

A known skip is a line ``NODE-ID-OR-PREFIX -- why`` (``tests/runs/test_ray_backend.py``, a test
``tests/x.py::test_y``, or one parameter set ``tests/x.py::test_y[a]``); ``#`` starts a comment.
"""

from __future__ import annotations

import argparse
import re
import sys
import xml.etree.ElementTree as ET
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

OUTCOMES = ("passed", "skipped", "failed")


def read_junit(path: Path) -> dict[str, str]:
    """Test id (``tests.pkg.test_mod.test_fn[param]``) -> passed | skipped | failed."""
    out: dict[str, str] = {}
    for case in ET.parse(path).getroot().iter("testcase"):
        classname, name = case.get("classname", ""), case.get("name", "")
        test_id = f"{classname}.{name}" if classname else name  # a module skipped whole: its name alone
        tags = {child.tag for child in case}
        outcome = "failed" if tags & {"failure", "error"} else "skipped" if "skipped" in tags else "passed"
        if out.get(test_id) != "failed":  # a teardown error reports the test a second time
            out[test_id] = outcome
    return out


def as_id(node_id: str) -> str:
    """A pytest node id (``tests/x.py::Class::test[p]``) in the JUnit form (``tests.x.Class.test[p]``)."""
    path, _, rest = node_id.partition("::")
    module = path.removesuffix(".py").replace("/", ".")
    return ".".join([module, *rest.split("::")]) if rest else module


@dataclass(frozen=True)
class Known:
    pattern: str  # in the JUnit form
    node_id: str
    why: str

    def covers(self, test_id: str) -> bool:
        return test_id == self.pattern or test_id.startswith((self.pattern + ".", self.pattern + "["))


def read_known(path: Path | None) -> list[Known]:
    known = []
    for number, line in enumerate(path.read_text().splitlines() if path else [], 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        node_id, sep, why = (part.strip() for part in line.partition(" -- "))
        if not sep or not node_id or not why:
            raise SystemExit(f"{path}:{number}: expected 'NODE-ID -- why', got {line!r}")
        known.append(Known(as_id(node_id), node_id, why))
    return known


def counts(results: dict[str, str]) -> str:
    c = Counter(results.values())
    return ", ".join(f"{c[k]} {k}" for k in OUTCOMES)


def compare(host: dict[str, str] | None, image: dict[str, str], known: list[Known]) -> tuple[list[str], list[str]]:
    """(problems, notes): what fails the check, and what only informs. Without the host's results,
    every test that did not pass in the image must be a known one."""
    problems = [f"failed in the image: {t}" for t, o in sorted(image.items()) if o == "failed"]
    excused: Counter[str] = Counter()
    if host is None:
        short = sorted(t for t, o in image.items() if o == "skipped")
    else:
        short = sorted(t for t, o in host.items() if o == "passed" and image.get(t) not in ("passed", "failed"))
    for test_id in short:
        hit = next((k for k in known if k.covers(test_id)), None)
        if hit is None:
            where = "" if host is None else "passed on the host, "
            problems.append(f"{where}{image.get(test_id, 'not run')} in the image: {test_id}")
        else:
            excused[hit.node_id] += 1
    notes = [f"known: {k.node_id} ({excused[k.node_id]} test(s)): {k.why}" for k in known if excused[k.node_id]]
    notes += [f"known skip that matched nothing (remove it?): {k.node_id}" for k in known if not excused[k.node_id]]
    return problems, notes


# -- the doc's block, from a run's log --------------------------------------------------------------
BEGIN = "<!-- ci-run:begin (written by .ci/results.py doc from a run's log; do not edit) -->"
END = "<!-- ci-run:end -->"
NOT_RUN = "No run of `.ci/run` has been recorded here since it began to compare the image's tests with the host's."
PHASE = re.compile(r"^(CI|docker): phase\s+(\S+)\s+(?:took\s+)?([0-9.]+) s$")
FACTS = {  # what the doc quotes, and the line of the log that says it
    "host_tests": re.compile(r"^CI: tests on the host: (.+)$"),
    "image_tests": re.compile(r"^docker: tests in the image: (.+)$"),
    "wheelhouse": re.compile(r"^docker: wheelhouse of (.+)$"),
    "image": re.compile(r"^docker: built (.+)$"),
    "smoke": re.compile(r"^docker: learn-reward printed (.+)$"),
    "known": re.compile(r"^docker: known: (.+)$"),
    "python": re.compile(r"^CI: python (\S+), torch (\S+)$"),
}


def render(log: str) -> str:
    """The block's markdown: every number in it is one the log printed."""
    phases: list[tuple[str, str]] = []
    facts: dict[str, list[str]] = {}
    for line in log.splitlines():
        line = line.strip()
        m = PHASE.match(line)
        if m:
            phases.append((f"{'`.ci/run`' if m[1] == 'CI' else 'docker:'} {m[2]}", m[3]))
            continue
        for key, pattern in FACTS.items():
            hit = pattern.match(line)
            if hit:
                facts.setdefault(key, []).append(hit[0].split(": ", 1)[1])
    if not phases:
        raise SystemExit("the log holds no phase lines ('CI: phase NAME took N s', 'docker: phase NAME N s')")
    rows = ["| phase | seconds |", "|---|---:|", *(f"| {name} | {secs} |" for name, secs in phases)]
    lines = ["The last recorded run of `.ci/run`, as it printed them:", "", *rows, ""]
    lines += [f"- {line}" for key in FACTS for line in facts.get(key, [])]
    return "\n".join(lines).rstrip() + "\n"


def replace_block(doc: str, block: str) -> str:
    if doc.count(BEGIN) != 1 or doc.count(END) != 1 or doc.index(BEGIN) > doc.index(END):
        raise SystemExit(f"the doc needs one block: {BEGIN} ... {END}")
    head, rest = doc.split(BEGIN)
    _, tail = rest.split(END)
    return f"{head}{BEGIN}\n{block}{END}{tail}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="results.py", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    count = sub.add_parser("counts")
    count.add_argument("--junit", type=Path, required=True)
    count.add_argument("--label", default="tests")
    cmp = sub.add_parser("compare")
    cmp.add_argument("--host", type=Path)
    cmp.add_argument("--image", type=Path, required=True)
    cmp.add_argument("--known", type=Path)
    doc = sub.add_parser("doc")
    doc.add_argument("--log", type=Path, required=True)
    doc.add_argument("--doc", type=Path, required=True)
    args = parser.parse_args(argv)

    if args.command == "doc":
        args.doc.write_text(replace_block(args.doc.read_text(), render(args.log.read_text(errors="replace"))))
        print(f"results: {args.doc} rewritten from {args.log}")
        return 0
    if args.command == "counts":
        print(f"{args.label}: {counts(read_junit(args.junit))}")
        return 0
    host = read_junit(args.host) if args.host is not None else None
    image, known = read_junit(args.image), read_known(args.known)
    problems, notes = compare(host, image, known)
    print(
        f"docker: tests in the image: {counts(image)}"
        + ("" if host is not None else " (no host results given: every skip must be a known one)")
    )
    for note in notes:
        print(f"docker: {note}")
    for problem in problems[:50]:
        print(f"docker: {problem}", file=sys.stderr)
    if problems:
        print(f"docker: {len(problems)} problem(s): the image's tests fall short of the host's", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
