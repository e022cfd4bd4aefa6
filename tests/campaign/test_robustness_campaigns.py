"""The campaign and second-round cases of `robustness_cases` (sections 3 and 4), each holding its
contract as in test_robustness.py; a module of their own, so that two workers share the cases."""

from __future__ import annotations

import pytest

from robustness_cases import check, params

pytestmark = pytest.mark.slow  # each case is a fresh `mjlander` process or several


@pytest.mark.parametrize("case", params({"3", "4"}))
def test_case(case, tmp_path):
    check(case, tmp_path)
