#!/usr/bin/env python3
"""Plants each mutation of tools/mutations.json, one at a time, in a copy of the tree, rebuilds
the suites that should catch it and runs them; reports which mutations survive.

  tools/mutation-check.py                      every mutation (the tree is copied, never touched)
  tools/mutation-check.py --only limiter-clip-sign yaml-nonscalar-key
  tools/mutation-check.py --list               the mutations, without running anything
  tools/mutation-check.py --update-doc docs/testing.md
                                               also writes the result table into the doc

A mutation is a bug we want the suite to catch: its `find` text must occur exactly once in its
file, and `suites` names the ctest labels (test executables) that must fail for it. The copy and
its build live in --work (default build-mutation/), reused between runs so that only the mutated
file and what links it rebuild. Exit status: 0 when every mutation is caught, 1 when one survives,
2 when the list or the unmutated suites are broken.
"""

import argparse
import datetime
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BEGIN, END = "<!-- mutation-results:begin -->", "<!-- mutation-results:end -->"


def load(path):
    try:
        entries = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as e:
        sys.exit(f"{path}: cannot read the mutation list: {e}")
    seen = set()
    for i, m in enumerate(entries):
        for key in ("id", "file", "find", "replace", "suites", "why"):
            if key not in m:
                sys.exit(f"{path}: entry {i}: missing key '{key}'")
        if m["id"] in seen:
            sys.exit(f"{path}: entry {i}: duplicate id '{m['id']}'")
        seen.add(m["id"])
        if m["find"] == m["replace"]:
            sys.exit(f"{path}: {m['id']}: find and replace are the same text")
        text = (ROOT / m["file"]).read_text(encoding="utf-8")
        n = text.count(m["find"])
        if n != 1:
            sys.exit(f"{path}: {m['id']}: the find text occurs {n} times in {m['file']} "
                     "(it must occur exactly once)")
    return entries


def sync(src, dst):
    """Copies the tracked and untracked-but-not-ignored files, rewriting only changed ones."""
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=src,
                           check=True, capture_output=True).stdout.decode().split("\0")
    for rel in filter(None, files):
        a, b = src / rel, dst / rel
        if not a.is_file():
            continue
        if b.is_file() and b.read_bytes() == a.read_bytes():
            continue
        b.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(a, b)


def run(cmd, log, cwd=None):
    with open(log, "a", encoding="utf-8") as f:
        f.write("$ " + " ".join(cmd) + "\n")
        f.flush()
        return subprocess.run(cmd, cwd=cwd, stdout=f, stderr=subprocess.STDOUT).returncode


def failed_tests(log):
    """The names under ctest's 'The following tests FAILED:' of the last ctest run in log."""
    text = Path(log).read_text(encoding="utf-8", errors="replace")
    tail = text.rsplit("The following tests FAILED:", 1)
    if len(tail) < 2:
        return []
    return re.findall(r"^\s*\d+ - (\S+)", tail[1], re.M)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--list-file", type=Path, default=ROOT / "tools" / "mutations.json")
    ap.add_argument("--work", type=Path, default=ROOT / "build-mutation")
    ap.add_argument("--only", nargs="+", metavar="ID")
    ap.add_argument("--list", action="store_true", help="print the mutations and exit")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--update-doc", type=Path, metavar="MD",
                    help=f"replace the block between {BEGIN} and {END} with the results")
    args = ap.parse_args()

    mutations = load(args.list_file)
    if args.only:
        unknown = set(args.only) - {m["id"] for m in mutations}
        if unknown:
            sys.exit(f"--only: no mutation named {', '.join(sorted(unknown))}")
        mutations = [m for m in mutations if m["id"] in args.only]
    if args.list:
        for m in mutations:
            print(f"{m['id']:28} {m['file']}: {m['why']}  [{', '.join(m['suites'])}]")
        return 0

    src, build, logs = args.work / "src", args.work / "build", args.work / "logs"
    for d in (src, logs):
        d.mkdir(parents=True, exist_ok=True)
    sync(ROOT, src)
    setup = logs / "setup.log"
    setup.write_text("")
    if not (build / "CMakeCache.txt").exists():
        if run(["cmake", "-S", str(src), "-B", str(build), "-DDEFORMSERVO_BUILD_BENCH=OFF"],
               setup) != 0:
            print(f"configure failed: see {setup}")
            return 2
    suites = sorted({s for m in mutations for s in m["suites"]})
    label = lambda names: "^(" + "|".join(re.escape(n) for n in names) + ")$"  # noqa: E731
    ctest = ["ctest", "--test-dir", str(build), "-j", str(args.jobs), "--timeout", "600",
             "--output-on-failure"]
    build_cmd = lambda names: ["cmake", "--build", str(build), "-j", str(args.jobs),  # noqa: E731
                               "--target", *names]
    print(f"baseline: building and running {', '.join(suites)}", flush=True)
    if run(build_cmd(suites), setup) != 0 or run(ctest + ["-L", label(suites)], setup) != 0:
        print(f"the unmutated suites do not pass: see {setup}")
        return 2

    results = []
    for n, m in enumerate(mutations, 1):
        path = src / m["file"]
        original = path.read_text(encoding="utf-8")
        log = logs / f"{m['id']}.log"
        log.write_text("")
        t0 = time.monotonic()
        try:
            path.write_text(original.replace(m["find"], m["replace"], 1), encoding="utf-8")
            if run(build_cmd(m["suites"]), log) != 0:
                outcome, by = "does not build", []
            elif run(ctest + ["-L", label(m["suites"])], log) != 0:
                by = failed_tests(log)
                outcome = "caught"
            else:
                outcome, by = "SURVIVED", []
        finally:
            path.write_text(original, encoding="utf-8")
        seconds = time.monotonic() - t0
        results.append((m, outcome, by))
        shown = ", ".join(by[:3]) + (f" (+{len(by) - 3})" if len(by) > 3 else "")
        print(f"[{n}/{len(mutations)}] {m['id']}: {outcome} in {seconds:.0f} s"
              + (f" by {shown}" if by else ""), flush=True)

    survivors = [m["id"] for m, o, _ in results if o == "SURVIVED"]
    broken = [m["id"] for m, o, _ in results if o == "does not build"]
    rows = ["| mutation | file | the bug | caught by |", "| --- | --- | --- | --- |"]
    for m, outcome, by in results:
        caught = ", ".join(f"`{t}`" for t in by) if by else f"**{outcome}**"
        rows.append(f"| `{m['id']}` | `{m['file']}` | {m['why']} | {caught} |")
    summary = (f"{len(results) - len(survivors) - len(broken)} of {len(results)} caught, "
               f"{len(survivors)} survived, {len(broken)} did not build "
               f"({datetime.date.today().isoformat()}, `python3 tools/mutation-check.py`)")
    print("\n".join(rows) + "\n\n" + summary)
    if args.update_doc:
        text = args.update_doc.read_text(encoding="utf-8")
        if BEGIN not in text or END not in text:
            print(f"{args.update_doc}: no {BEGIN} ... {END} block to replace")
            return 2
        head, rest = text.split(BEGIN, 1)
        tail = rest.split(END, 1)[1]
        block = "\n" + summary + ".\n\n" + "\n".join(rows) + "\n"
        args.update_doc.write_text(head + BEGIN + block + END + tail, encoding="utf-8")
    if broken:
        return 2
    return 1 if survivors else 0


if __name__ == "__main__":
    sys.exit(main())
