#!/usr/bin/env python3
"""Keeps the house livable (issue 24): the core's modules import each other
without a circle, and no source file grows past what a newcomer can read in
one sitting.

- Circles: every `crate::MODULE` a core file names outside comments and
  outside its `#[cfg(test)]` module is an edge from the file's top-level
  module (`trc/read.rs` is `trc`) to MODULE. A circle means two ideas that
  cannot be read, tested or replaced apart; the data flows one way (bytes →
  motion → skeleton → poses → selection → recovery → measures).
- Size: LIMIT lines per `.rs` file in core/, cli/, web/, tests/ and
  benches/. 700 lines is about what one reads in an hour; past it a file
  holds more than one idea. The files listed in SHRINKING are over it from
  before the rule, each at most the length given: they may only shrink,
  and leave the list when they are under the limit.

Run from the repository root: python3 scripts/check-layout.py
"""
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
LIMIT = 700
SHRINKING: dict[str, int] = {}


def code_lines(path):
    """The file's lines before its test module, with comments removed."""
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.strip().startswith("#[cfg(test)]"):
            break
        out.append(re.sub(r"//.*", "", line))
    return out


def top_module(path, src):
    rel = path.relative_to(src)
    return rel.parts[0].removesuffix(".rs")


def circles():
    src = ROOT / "core" / "src"
    graph = {}
    for path in sorted(src.rglob("*.rs")):
        module = top_module(path, src)
        if module == "lib":
            continue
        deps = graph.setdefault(module, set())
        for line in code_lines(path):
            for name in re.findall(r"\bcrate::([a-z_][a-z0-9_]*)", line):
                if name != module:
                    deps.add(name)
    # Depth-first search for a back edge; report each circle once.
    found, state, stack = [], {}, []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for d in sorted(graph.get(m, ())):
            if state.get(d) == "open":
                found.append(stack[stack.index(d):] + [d])
            elif d not in state:
                visit(d)
        stack.pop()
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m)
    return found


def sizes():
    problems = []
    for folder in ["core", "cli", "web", "tests", "benches"]:
        for path in sorted((ROOT / folder).rglob("*.rs")):
            rel = str(path.relative_to(ROOT))
            n = len(path.read_text(encoding="utf-8").splitlines())
            ceiling = SHRINKING.get(rel, LIMIT)
            if n > ceiling:
                why = "may only shrink" if rel in SHRINKING else f"the limit is {LIMIT}"
                problems.append(f"{rel}: {n} lines, above {ceiling} ({why})")
            elif rel in SHRINKING and n <= LIMIT:
                problems.append(f"{rel}: {n} lines, under {LIMIT}: take it off SHRINKING")
    return problems


def main():
    bad = False
    for c in circles():
        print("import circle in the core: " + " -> ".join(c))
        bad = True
    for p in sizes():
        print(p)
        bad = True
    if bad:
        sys.exit(1)
    print(f"layout: no import circle in the core; every file within its limit ({LIMIT} lines, {len(SHRINKING)} older files shrinking)")


if __name__ == "__main__":
    main()
