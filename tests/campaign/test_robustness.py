"""Every bad input and fault of `robustness_cases` (the table in reports/robustness.md) holds its
contract: the ``mjlander`` console script, run in a fresh process in a folder of its own, exits
2 with one line naming the file and the key and writes nothing, or records the fault as the
run's ``error``, or survives it (campaigns)."""

from __future__ import annotations

import importlib.util

import pytest

from robustness_cases import CASES, Tool


NEEDS = {"hanging-run-ray": ("ray", "ray"), "env-kwargs": ("gymnasium", "gym")}  # case -> (module, extra)
# cases that wait on their processes: a signal at a moment, a wall-clock limit, a lock's holder
TIMING = {"interrupt-run", "concurrent-resume", "hanging-run", "hanging-run-ray", "parent-killed-early",
          "worker-killed-at-startup"}

pytestmark = pytest.mark.slow  # each case is a fresh `mjlander` process or several


@pytest.mark.parametrize("case", [pytest.param(c, id=c.id, marks=[pytest.mark.timing] * (c.id in TIMING))
                                  for c in CASES])
def test_case(case, tmp_path):
    if case.id in NEEDS and importlib.util.find_spec(NEEDS[case.id][0]) is None:
        pytest.skip(f"needs the '{NEEDS[case.id][1]}' extra (pip install 'mjlander[{NEEDS[case.id][1]}]')")
    seen = case.probe(tmp_path, Tool())
    assert seen.ok, f"{case.fault}: want {case.contract}; saw {seen.text}"


def test_timing_names_cases_that_exist():
    assert TIMING <= {c.id for c in CASES}
