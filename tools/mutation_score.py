"""Mutation score of twoview's scored code regions, measured with mutmut 3 (see [tool.mutmut] in pyproject.toml).

Scored regions: src/twoview/physics/, src/twoview/analysis/, src/twoview/monitor.py, src/twoview/checks/ (all
functions and methods), and in src/twoview/scenes/*.py only the builders' ``observables`` methods.  mutmut mutates
whole files (``only_mutate`` takes file globs), so the scenes files are mutated completely, but ``mutmut run`` is
given mutant-name patterns (``PATTERNS`` below) and runs only the in-scope mutants; this script counts only those.
(A bare ``mutmut run`` would also run the scenes' other mutants; ``mutmut results`` lists those as "not checked".)

Run it with the project's virtualenv, the test extra installed (pip install -e ".[test]"); it works in the repository
root whatever the current directory.  A whole run takes about an hour on 2 cores (54 min measured):

    python tools/mutation_score.py                # delete mutants/, run mutmut on the scored regions, print the score
    python tools/mutation_score.py --survivors    # the same, then list the surviving mutants by function
    python tools/mutation_score.py --report       # no run: print the score (and --survivors) of the last run
    python tools/mutation_score.py --keep         # run without deleting mutants/ first (mutmut still reruns every
                                                  # in-scope mutant, since it is given names; it reuses its stats)

To rerun part of it after writing tests, call mutmut directly and then report, e.g.:

    mutmut run "twoview.physics.bonds.*"  &&  python tools/mutation_score.py --report --survivors

Output: one row per source file with the number of mutants, killed, survived, timeout, no tests (no test calls the
function), other (suspicious, segfault, not checked, ...), and score = killed / mutants; then the totals, the score
with timeouts counted as killed, and the wall time of the run.  With --survivors: every surviving mutant, grouped by
function, with a one-line form of its change (``mutmut show NAME`` prints the whole diff).  The exit status is
mutmut's if it failed, 2 if the score is under --fail-under, else 0.

Tests: those of the fast suite (tests marked slow are skipped without --runslow) minus the five whole validations
and studies deselected in pyproject.toml (pytest_add_cli_args_test_selection); each mutant runs only the tests that
call its function (mutmut's stats run).  Tests that exercise code only through a subprocess (tests/test_cli.py)
cannot kill mutants: mutmut cannot see which functions a subprocess calls.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import os
import shutil
import subprocess
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MUTANTS = ROOT / "mutants"

# mutant names are <module>.<mangled function>__mutmut_<n>; methods are mangled as xǁClassǁmethod
PATTERNS = [
    "twoview.physics.*",
    "twoview.analysis.*",
    "twoview.monitor.*",
    "twoview.checks.*",
    "twoview.scenes.*ǁobservables__mutmut_*",
]

# mutmut.stats.status_by_exit_code of mutmut 3.10 (used if that cannot be imported)
_STATUS = {1: "killed", 3: "killed", 0: "survived", 5: "no tests", 33: "no tests", 2: "interrupted",
           None: "not checked", 34: "skipped", 35: "suspicious", 36: "timeout", 37: "type check",
           -24: "timeout", 24: "timeout", 152: "timeout", 255: "timeout", -11: "segfault", -9: "segfault"}
COLUMNS = ("killed", "survived", "timeout", "no tests")


def status_of(exit_code):
    try:
        from mutmut.stats import status_by_exit_code
    except ImportError:
        return _STATUS.get(exit_code, "suspicious")
    return status_by_exit_code[exit_code]


def in_scope(name: str) -> bool:
    return any(fnmatch.fnmatchcase(name, p) for p in PATTERNS)


def mutmut_executable() -> str:
    beside = Path(sys.executable).with_name("mutmut")
    found = str(beside) if beside.exists() else shutil.which("mutmut")
    if not found:
        sys.exit("mutation_score: mutmut is not installed (pip install -e '.[test]')")
    return found


def run_mutmut(keep: bool, max_children: int | None) -> int:
    if not keep and MUTANTS.exists():
        shutil.rmtree(MUTANTS)
    cmd = [mutmut_executable(), "run", *PATTERNS]
    if max_children:
        cmd[2:2] = ["--max-children", str(max_children)]
    print("+", " ".join(cmd), flush=True)
    return subprocess.run(cmd, cwd=ROOT).returncode


def load_results() -> dict[str, dict[str, int | None]]:
    """{source path: {mutant name: exit code}} of the in-scope mutants of the last run."""
    results = {}
    for meta in sorted(MUTANTS.glob("src/**/*.py.meta")):
        try:
            codes = json.loads(meta.read_text(encoding="utf-8"))["exit_code_by_key"]
        except (json.JSONDecodeError, KeyError):
            print(f"mutation_score: {meta} cannot be read (is mutmut still writing it?)", file=sys.stderr)
            continue
        mine = {k: v for k, v in codes.items() if in_scope(k)}
        if mine:
            results[str(meta.relative_to(MUTANTS))[: -len(".meta")]] = mine
    return results


def label(path: str) -> str:
    short = path.removeprefix("src/twoview/")
    return short + " (observables)" if short.startswith("scenes/") else short


def report(results, wall: float | None) -> tuple[int, int]:
    rows, total = [], Counter()
    for path, codes in results.items():
        c = Counter(status_of(v) for v in codes.values())
        c["mutants"] = len(codes)
        rows.append((label(path), c))
        total.update(c)
    width = max([len(r[0]) for r in rows] + [len("total")])
    head = f"{'module':<{width}} {'mutants':>7} " + " ".join(f"{h:>8}" for h in COLUMNS) + f" {'other':>6} {'score':>6}"
    print(head)
    print("-" * len(head))
    for name, c in rows + [("total", total)]:
        if name == "total":
            print("-" * len(head))
        other = c["mutants"] - sum(c[h] for h in COLUMNS)
        score = 100.0 * c["killed"] / c["mutants"] if c["mutants"] else 0.0
        print(f"{name:<{width}} {c['mutants']:>7} " + " ".join(f"{c[h]:>8}" for h in COLUMNS)
              + f" {other:>6} {score:>5.1f}%")
    n = total["mutants"] or 1
    print(f"\nscore (killed / mutants): {total['killed']}/{total['mutants']} = {100 * total['killed'] / n:.1f}%;"
          f" counting timeouts as killed: {100 * (total['killed'] + total['timeout']) / n:.1f}%")
    others = {k: v for k, v in total.items() if k not in COLUMNS + ("mutants",)}
    if others:
        print("other:", ", ".join(f"{k} {v}" for k, v in sorted(others.items())))
    if wall is not None:
        print(f"wall time of the run: {wall / 60:.1f} min")
    return total["killed"], total["mutants"]


def one_line(diff: str, limit: int = 150) -> str:
    """The change of a unified diff in one line: removed -> added, cut to what differs plus some context."""
    old = " / ".join(l[1:].strip() for l in diff.splitlines() if l.startswith("-") and not l.startswith("---"))
    new = " / ".join(l[1:].strip() for l in diff.splitlines() if l.startswith("+") and not l.startswith("+++"))
    if not new:
        return f"removed: {old[:limit]}"
    i = 0
    while i < min(len(old), len(new)) and old[i] == new[i]:
        i += 1
    j = 0
    while j < min(len(old), len(new)) - i and old[-1 - j] == new[-1 - j]:
        j += 1
    ctx = 25
    a, b = max(0, i - ctx), j - ctx if j > ctx else 0
    cut = lambda s: ("…" if a else "") + s[a: len(s) - b if b else None] + ("…" if b else "")  # noqa: E731
    o, n = cut(old), cut(new)
    return f"{o[:limit]}  ->  {n[:limit]}"


def diff_of(name: str, path: str) -> str:
    try:
        from mutmut.mutation.diff_apply import get_diff_for_mutant
        return get_diff_for_mutant(name, path=path)
    except Exception:  # another mutmut version: ask the command line
        out = subprocess.run([mutmut_executable(), "show", name], cwd=ROOT, capture_output=True, text=True)
        return out.stdout


def readable(mangled: str) -> str:
    """twoview.m.x_f -> twoview.m.f, twoview.m.xǁCǁf -> twoview.m.C.f"""
    module, _, name = mangled.rpartition(".")
    name = ".".join(name[2:].split("ǁ")[:2]) if name.startswith("xǁ") else name.removeprefix("x_")
    return f"{module}.{name}"


def survivors(results) -> None:
    by_function = defaultdict(list)
    for path, codes in results.items():
        for name, code in codes.items():
            if status_of(code) == "survived":
                by_function[(path, name.partition("__mutmut_")[0])].append(name)
    print(f"\nsurviving mutants: {sum(map(len, by_function.values()))} in {len(by_function)} functions")
    for (path, function), names in sorted(by_function.items()):
        print(f"\n{readable(function)}  ({path})")
        for name in sorted(names, key=lambda s: int(s.rpartition("_")[2])):
            print(f"  {name.rpartition('__')[2]:<12} {one_line(diff_of(name, path))}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--report", action="store_true", help="do not run mutmut; report the last run")
    ap.add_argument("--keep", action="store_true", help="do not delete mutants/ before the run")
    ap.add_argument("--survivors", action="store_true", help="list the surviving mutants by function")
    ap.add_argument("--max-children", type=int, help="parallel mutant workers (mutmut's default: the CPU count)")
    ap.add_argument("--fail-under", type=float, help="exit 2 if the score (killed / mutants, %%) is lower")
    args = ap.parse_args()
    os.chdir(ROOT)  # mutmut reads pyproject.toml and mutants/ relative to the working directory
    wall = None
    if not args.report:
        start = time.monotonic()
        rc = run_mutmut(args.keep, args.max_children)
        wall = time.monotonic() - start
        if rc != 0:
            print(f"mutation_score: mutmut run exited with {rc}", file=sys.stderr)
            return rc
    results = load_results()
    if not results:
        print("mutation_score: no results in mutants/; run without --report first", file=sys.stderr)
        return 1
    print()
    killed, total = report(results, wall)
    if args.survivors:
        survivors(results)
    if args.fail_under is not None and 100 * killed / total < args.fail_under:
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
