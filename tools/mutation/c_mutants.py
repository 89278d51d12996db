#!/usr/bin/env python3
"""A small mutation tester for c_core (docs/mutation.md).

Copies c_core (its tracked files) to a scratch folder, so the checkout is never
touched, then for each mutant: writes one mutated source file, rebuilds, runs
`make -C c_core test`, and restores the file. Operators, applied outside
comments, strings and preprocessor lines:

  rel     flip a comparison: <  <=  >  >=  ==  != (to its neighbour: < -> <=, == -> !=)
  arith   swap binary + and -
  logic   swap && and ||
  const   an integer literal n -> n + 1 (0 -> 1)
  delete  delete an expression statement (an assignment or call on its own line)

Mutants are enumerated over the given files, then a fixed-seed sample of --max is
run. A mutant that does not compile is "stillborn" and not counted. The score is
killed / (killed + survived). Writes a JSON report (--json) with every mutant.

  python3 tools/mutation/c_mutants.py --max 100 --json /tmp/c_mutants.json \
      c_core/src/fc_quantizer.c c_core/src/fc_can.c c_core/src/fc_can_link.c
"""
from __future__ import annotations

import argparse
import json
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

REL = {"<": "<=", "<=": "<", ">": ">=", ">=": ">", "==": "!=", "!=": "=="}
DECL = re.compile(r"^\s*(const|static|int|unsigned|uint\w*|int\w*|size_t|double|float|long|char|fc_\w+|"
                  r"return|break|continue|case|default|goto|typedef|struct|enum|else|for|if|while|do|switch)\b")


def mask(src: str) -> str:
    """src with comments, string and char literals and preprocessor lines blanked (same length)."""
    out = list(src)
    i, n = 0, len(src)

    def blank(a, b):
        for k in range(a, b):
            if out[k] != "\n":
                out[k] = " "

    line_start = True
    while i < n:
        c = src[i]
        if line_start and c == "#":
            j = i
            while j < n and (src[j] != "\n" or src[j - 1] == "\\"):
                j += 1
            blank(i, j)
            i = j
            continue
        if c in " \t":
            i += 1
            continue
        line_start = c == "\n"
        if src.startswith("/*", i):
            j = src.find("*/", i + 2) + 2
            blank(i, j)
            i = j
        elif src.startswith("//", i):
            j = src.find("\n", i)
            blank(i, j)
            i = j
        elif c in "\"'":
            j = i + 1
            while src[j] != c:
                j += 2 if src[j] == "\\" else 1
            blank(i, j + 1)
            i = j + 1
        else:
            i += 1
    return "".join(out)


def mutants_of(path: Path) -> list[dict]:
    src = path.read_text()
    m = mask(src)
    found = []

    def add(op, start, end, new):
        line = src.count("\n", 0, start) + 1
        found.append({"file": str(path.relative_to(REPO)), "op": op, "line": line, "start": start, "end": end,
                      "old": src[start:end], "new": new})

    for x in re.finditer(r"(?<![<>=!\-+*/&|^%])(<=|>=|==|!=|<|>)(?![<>=])", m):
        if x.group(1) in ("<", ">") and (m[x.start() - 1: x.start()] == "-" or m[x.end(): x.end() + 1] == ">"):
            continue
        add("rel", x.start(), x.end(), REL[x.group(1)])
    for x in re.finditer(r"(?<=[\w\)\]])(\s*)([+\-])(?![+\-=>])(?=\s)", m):
        s = x.start(2)
        add("arith", s, s + 1, "-" if x.group(2) == "+" else "+")
    for x in re.finditer(r"&&|\|\|", m):
        add("logic", x.start(), x.end(), "||" if x.group() == "&&" else "&&")
    for x in re.finditer(r"(?<![\w.])(0x[0-9A-Fa-f]+|\d+)([uUlL]*)(?![\w.])", m):
        v = int(x.group(1), 0)
        new = (hex(v + 1) if x.group(1).lower().startswith("0x") else str(v + 1)) + x.group(2)
        add("const", x.start(), x.end(), new)
    offset = 0
    for text in m.splitlines(keepends=True):
        body = text.strip()
        if body.endswith(";") and "{" not in body and "}" not in body and not DECL.match(text) \
                and ("=" in body or "(" in body) and body.count(";") == 1:
            a = offset + text.index(body[0])
            add("delete", a, a + len(body), ";")
        offset += len(text)
    return found


def run(cmd, cwd, timeout):
    try:
        p = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout)
        return p.returncode, p.stdout + p.stderr
    except subprocess.TimeoutExpired:
        return None, "timeout"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("files", nargs="+")
    ap.add_argument("--max", type=int, default=100, help="mutants to run (a fixed-seed sample)")
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--json", required=True, help="write the report here")
    ap.add_argument("--timeout", type=float, default=300)
    args = ap.parse_args()
    files = [Path(f).resolve() for f in args.files]
    every = [mu for f in files for mu in mutants_of(f)]
    rng = random.Random(args.seed)
    sample = sorted(rng.sample(every, min(args.max, len(every))), key=lambda mu: (mu["file"], mu["start"]))
    scratch = Path(tempfile.mkdtemp(prefix="fc-mutants-"))
    try:
        listed = subprocess.run(["git", "ls-files", "c_core"], cwd=REPO, capture_output=True, text=True,
                                check=True).stdout.split()
        for rel in listed:
            (scratch / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / rel, scratch / rel)
        for rel in {mu["file"] for mu in every}:  # the working copy of the mutated files, committed or not
            shutil.copy2(REPO / rel, scratch / rel)
        build = scratch / "build"
        make = ["make", "-C", "c_core", "test", f"BUILD={build}"]
        rc, out = run(make, scratch, args.timeout)
        if rc != 0:
            print("the unmutated suite fails:\n" + out[-3000:], file=sys.stderr)
            return 2
        t0 = time.time()
        for k, mu in enumerate(sample, 1):
            target = scratch / mu["file"]
            original = target.read_text()
            target.write_text(original[: mu["start"]] + mu["new"] + original[mu["end"]:])
            try:
                brc, bout = run(["make", "-C", "c_core", f"BUILD={build}", "lib"], scratch, args.timeout)
                if brc != 0:
                    mu["status"] = "stillborn"
                else:
                    trc, tout = run(make, scratch, args.timeout)
                    mu["status"] = "timeout" if trc is None else "survived" if trc == 0 else "killed"
                    if mu["status"] == "killed":
                        mu["killed_by"] = sorted(set(re.findall(r"^FAILED (test_\w+)", tout, re.M)))
            finally:
                target.write_text(original)
                shutil.copystat(REPO / mu["file"], target)  # the old mtime: make rebuilds the original
                (build / "obj" / (target.stem + ".o")).unlink(missing_ok=True)
            print(f"[{k}/{len(sample)} {time.time() - t0:.0f}s] {mu['status']:9} {mu['file']}:{mu['line']} "
                  f"{mu['op']} {mu['old']!r} -> {mu['new']!r}", flush=True)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    counts = {s: sum(mu.get("status") == s for mu in sample) for s in ("killed", "survived", "timeout", "stillborn")}
    live = counts["killed"] + counts["timeout"] + counts["survived"]
    score = (counts["killed"] + counts["timeout"]) / live if live else float("nan")
    report = {"enumerated": len(every), "run": len(sample), "counts": counts, "score": score, "seed": args.seed,
              "files": [str(f.relative_to(REPO)) for f in files], "mutants": sample}
    Path(args.json).write_text(json.dumps(report, indent=1))
    print(f"{len(every)} mutants enumerated, {len(sample)} run: {counts}; score {score:.3f}")
    for mu in sample:
        if mu["status"] == "survived":
            print(f"  survived: {mu['file']}:{mu['line']} {mu['op']} {mu['old']!r} -> {mu['new']!r}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
