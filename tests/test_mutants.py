"""tools/mutants.toml, the list `./run mutants` runs: every mutant must still apply to the tree.

A refactor that moves or rewrites a mutated line must update the mutant's anchor, or the mutant
would silently test nothing."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import mutants  # noqa: E402

SPEC = mutants.load()


@pytest.mark.parametrize("mutant", SPEC["mutant"], ids=lambda m: m["name"])
def test_anchor_is_found_exactly_once(mutant):
    assert mutants.anchor_count(ROOT, mutant) == 1, (
        f"{mutant['file']}: anchor {mutant['anchor']!r} is not found exactly once: update tools/mutants.toml"
    )
    assert mutant["replacement"] != mutant["anchor"]


def test_mutants_are_named_once_and_their_tests_exist():
    names = [m["name"] for m in SPEC["mutant"]]
    assert len(names) == len(set(names))
    assert all((ROOT / t).exists() for t in SPEC["tests"]), SPEC["tests"]


def test_a_missing_or_repeated_anchor_is_stale():
    base = dict(name="x", file="psph/physics/conduction.py", replacement="y")
    assert mutants.stale(ROOT, dict(base, anchor="no such text in the file")) == "stale: anchor not found"
    assert mutants.stale(ROOT, dict(base, anchor="kappa_i")).startswith("stale: anchor found ")
    assert mutants.stale(ROOT, dict(base, file="psph/no_such_module.py", anchor="x")) == "stale: anchor not found"


def test_run_mutants_kills_a_mutant_in_a_scratch_copy():
    """`./run mutants`, on one mutant and its quick test: the scratch tree passes unmutated, fails
    mutated, and the working tree is left as it was."""
    source = (ROOT / "psph/sph/kernels.py").read_bytes()
    proc = subprocess.run(
        [str(ROOT / "run"), "mutants", "--only", "Wendland C2 gradient", "--tests", "tests/test_kernels.py"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=1200,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "| Wendland C2 gradient 10 % weak | `psph/sph/kernels.py` | killed |" in proc.stdout
    assert "1 of 1 mutants killed" in proc.stdout
    assert (ROOT / "psph/sph/kernels.py").read_bytes() == source
