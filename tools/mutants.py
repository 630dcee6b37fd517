"""Physics mutants: put each deliberate error of tools/mutants.toml into a scratch copy of the
tree, one at a time, run the fast tests there, and report whether the tests killed it.

A mutant is (file, anchor, replacement): the anchor must occur exactly once in the file, or the
mutant is reported stale (never silently passed). A surviving mutant is a missing test.

    python tools/mutants.py [--only TEXT] [--tests PATH ...] [--list]

The scratch copy holds the tracked and untracked (not ignored) files of the working tree, so
uncommitted changes are tested too. Each run gets an empty numba cache: numba checks only the
mtime of a cached function's own file, so compiled code of the unmutated tree (or of another
mutant) could otherwise run in place of the mutated code and pass or fail it wrongly.
"""

import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LIST = ROOT / "tools" / "mutants.toml"
PER_RUN_TIMEOUT = 900  # seconds; a hang counts as a kill (CI would fail too)


def load(path=LIST) -> dict:
    with open(path, "rb") as f:
        data = tomllib.load(f)
    return data


def anchor_count(root: Path, mutant: dict) -> int:
    path = root / mutant["file"]
    return path.read_text().count(mutant["anchor"]) if path.is_file() else 0


def stale(root: Path, mutant: dict) -> str:
    """Why the mutant cannot be applied to the tree at root ('' if it can)."""
    count = anchor_count(root, mutant)
    return "" if count == 1 else "stale: anchor not found" if count == 0 else f"stale: anchor found {count} times"


def tree_files(root: Path) -> list[str]:
    out = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=root,
        check=True,
        capture_output=True,
    ).stdout.decode()
    return [f for f in out.split("\0") if f and (root / f).is_file()]


def copy_tree(root: Path, dest: Path):
    for f in tree_files(root):
        (dest / f).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(root / f, dest / f)


def run_tests(scratch: Path, tests: list[str], cache_dir: Path) -> tuple[str, str]:
    """('passed' | 'failed' | 'timeout' | 'error ...', (first failing test, its message) or ('', ''))."""
    env = dict(os.environ, PYTHONPATH=str(scratch), NUMBA_CACHE_DIR=str(cache_dir), PYTHONDONTWRITEBYTECODE="1")
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "--no-header", *tests]
    try:
        proc = subprocess.run(
            cmd, cwd=scratch, env=env, capture_output=True, text=True, timeout=PER_RUN_TIMEOUT, stdin=subprocess.DEVNULL
        )
    except subprocess.TimeoutExpired:
        return "timeout", ("", "")
    if proc.returncode == 0:
        return "passed", ("", "")
    failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", proc.stdout, re.M)
    message = re.findall(r"^E +(\S.*)$", proc.stdout, re.M)  # the first line of the failure
    if proc.returncode in (1, 2):  # a failed test, or one that could not even be collected
        return "failed", (failed[0] if failed else f"pytest exit {proc.returncode}", message[0] if message else "")
    last = (proc.stdout + proc.stderr).strip().splitlines()
    return f"error: pytest exit {proc.returncode}", (last[-1] if last else "", "")


def check_import_path(scratch: Path):
    """The scratch copy, not the installed tree, must be what `import psph` finds there."""
    env = dict(os.environ, PYTHONPATH=str(scratch))
    where = subprocess.run(
        [sys.executable, "-c", "import psph; print(psph.__file__)"],
        cwd=scratch,
        env=env,
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    if not Path(where).resolve().is_relative_to(scratch.resolve()):
        sys.exit(f"mutants: error: psph imports from {where}, not from the scratch copy {scratch}")


def table(rows) -> str:
    lines = ["| mutant | file | result | killed by |", "|---|---|---|---|"]
    lines += [f"| {name} | `{file}` | {result} | {by and f'`{by}`'} |" for name, file, result, by in rows]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="./run mutants", description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", help="run only the mutants whose name contains this text")
    ap.add_argument("--tests", nargs="+", help="test paths to run instead of the list's fast tests")
    ap.add_argument("--list", action="store_true", help="print the mutants and whether their anchors are found")
    args = ap.parse_args(argv)
    # a plain kill ends the running tests and removes the scratch copy, as Ctrl-C does
    signal.signal(signal.SIGTERM, lambda *_: sys.exit("mutants: stopped"))
    spec = load()
    mutants = [m for m in spec["mutant"] if not args.only or args.only in m["name"]]
    tests = args.tests or spec["tests"]
    if args.list:
        for m in mutants:
            print(f"{m['name']}: {m['file']}: {stale(ROOT, m) or 'ok'}")
        return 0
    if not mutants:
        sys.exit(f"mutants: error: no mutant name contains {args.only!r}")

    rows = []
    with tempfile.TemporaryDirectory(prefix="psph-mutants.") as tmp:
        scratch = Path(tmp) / "tree"
        copy_tree(ROOT, scratch)
        check_import_path(scratch)
        t0 = time.perf_counter()
        print(f"mutants: baseline: {' '.join(tests)}", flush=True)
        result, (by, why) = run_tests(scratch, tests, Path(tmp) / "numba-cache-baseline")
        if result != "passed":
            sys.exit(f"mutants: error: the unmutated tree does not pass the fast tests: {by} {why}")
        print(f"mutants: baseline passed ({time.perf_counter() - t0:.0f} s)", flush=True)
        for m in mutants:
            path = scratch / m["file"]
            result = stale(scratch, m)
            if result:
                rows.append((m["name"], m["file"], result, ""))
                print(f"mutants: {m['name']}: {result}", flush=True)
                continue
            t0 = time.perf_counter()
            original = path.read_text()
            path.write_text(original.replace(m["anchor"], m["replacement"]))
            cache = Path(tmp) / f"numba-cache-{len(rows)}"
            try:
                result, (by, why) = run_tests(scratch, tests, cache)
            finally:
                path.write_text(original)
                shutil.rmtree(cache, ignore_errors=True)
            verdict = {"passed": "**survived**", "failed": "killed", "timeout": "killed (timeout)"}.get(result, result)
            rows.append((m["name"], m["file"], verdict, by))
            print(
                f"mutants: {m['name']}: {verdict} {by} ({time.perf_counter() - t0:.0f} s)"
                + (f"\n    {why}" if why else ""),
                flush=True,
            )
    print()
    print(table(rows))
    killed = sum(r[2].startswith("killed") for r in rows)
    print(f"\n{killed} of {len(rows)} mutants killed")
    return 0 if killed == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
