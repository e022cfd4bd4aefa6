"""Every bad input and fault of `robustness_cases` (the table in reports/robustness.md) holds its
contract: the ``mjlander`` console script, run in a fresh process in a folder of its own, exits
2 with one line naming the file and the key and writes nothing, or records the fault as the
run's ``error``, or survives it (campaigns)."""

from __future__ import annotations

import importlib.util

import pytest

from robustness_cases import CASES, Tool


NEEDS = {"hanging-run-ray": ("ray", "ray"), "env-kwargs": ("gymnasium", "gym")}  # case -> (module, extra)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_case(case, tmp_path):
    if case.id in NEEDS and importlib.util.find_spec(NEEDS[case.id][0]) is None:
        pytest.skip(f"needs the '{NEEDS[case.id][1]}' extra (pip install 'mjlander[{NEEDS[case.id][1]}]')")
    seen = case.probe(tmp_path, Tool())
    assert seen.ok, f"{case.fault}: want {case.contract}; saw {seen.text}"
