"""The reference navigation filter (`mjlander_controllers.navigation`, the EKF of ``navigated``) on
the raw sensor suite: its innovations are consistent, each fix's mean NIS within the chi-square
bounds of its dimension (`benchmarks/ekf_consistency.py` runs the same case over 50 whole flights
and tables NEES too; reports/sensors.md)."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from scipy.stats import chi2

from mjlander.paths import project_root


def _benchmark():
    path = project_root() / "benchmarks" / "ekf_consistency.py"
    spec = importlib.util.spec_from_file_location("ekf_consistency", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_the_filter_s_innovations_are_consistent_on_the_raw_suite():
    bench = _benchmark()
    runs = [bench.one_run((seed, 10.0)) for seed in range(3)]
    assert [r[3] for r in runs] == ["timeout"] * 3  # 10 s of the descent, no error
    for name in ("star_tracker", "altimeter"):  # fixed dimensions (the velocimeter's varies)
        values = np.concatenate([r[2][name] for r in runs])
        dim = bench.NIS_DIMS[name]
        lo, hi = chi2.ppf([0.0005, 0.9995], dim * len(values)) / len(values)
        assert len(values) >= 500 and lo <= values.mean() <= hi, (name, len(values), values.mean())
    for r in runs:  # every tick's NEES is a finite number: the filter ran from the first tick
        assert len(r[1]) >= 190 and np.all(np.isfinite(r[1]))
