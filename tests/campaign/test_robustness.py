"""Every bad input and fault of `robustness_cases` (the table in reports/robustness.md) holds its
contract (sections 1 and 2 here, 3 and 4 in test_robustness_campaigns.py): the ``mjlander``
console script, run in a fresh process in a folder of its own, exits 2 with one line naming the
file and the key and writes nothing, or records the fault as the run's ``error``, or survives it
(campaigns)."""

from __future__ import annotations

import pytest

from robustness_cases import CASES, MODULE_OF_SECTION, TIMING, check, params

pytestmark = pytest.mark.slow  # each case is a fresh `mjlander` process or several


@pytest.mark.parametrize("case", params({"1", "2"}))
def test_case(case, tmp_path):
    check(case, tmp_path)


def test_timing_names_cases_that_exist_and_every_case_has_a_module():
    assert TIMING <= {c.id for c in CASES}
    assert {c.section for c in CASES} == set(MODULE_OF_SECTION)
