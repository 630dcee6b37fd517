"""Bitwise regression: short runs of every built-in and test scene give the recorded checksums
(tests/regression/checksums.json). A change meant to change physics updates the file with
`python -m tests.regression.checksums --update` and says which checksums changed and why."""

import pytest

from psph.parallel import Comm
from tests.regression.checksums import CASES, reference, run_case

REFERENCE = reference()


def test_every_case_has_a_reference():
    assert sorted(REFERENCE) == sorted(c[0] for c in CASES)


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_snapshots_bitwise_unchanged(case, tmp_path):
    assert run_case(case, Comm(), tmp_path) == REFERENCE[case[0]], (
        f"{case[0]}: snapshots differ from the recorded checksum (a physics change? then update "
        "tests/regression/checksums.json and say why)"
    )
