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
    runs = [bench.one_run((seed, None, 10.0)) for seed in range(3)]
    assert [r[3] for r in runs] == ["timeout"] * 3  # 10 s of the descent, no error
    for name in ("star_tracker", "altimeter"):  # fixed dimensions (the velocimeter's varies)
        values = np.concatenate([r[2][name] for r in runs])
        dim = bench.NIS_DIMS[name]
        lo, hi = chi2.ppf([0.0005, 0.9995], dim * len(values)) / len(values)
        assert len(values) >= 500 and lo <= values.mean() <= hi, (name, len(values), values.mean())
    for r in runs:  # every tick's NEES is a finite number: the filter ran from the first tick
        assert len(r[1]) >= 190 and np.all(np.isfinite(r[1]))


def _random_points(rng, n, radius_m):
    u = rng.normal(size=(n, 3))
    return radius_m * u / np.linalg.norm(u, axis=1, keepdims=True)


def test_position_plus_keeps_the_radius_under_a_horizontal_error_and_inverts():
    from mjlander_controllers.navigation import position_minus, position_plus

    rng = np.random.default_rng(1)
    R = 1.738e6
    for r in _random_points(rng, 20, R + 50.0):
        u = r / np.linalg.norm(r)
        e = rng.normal(size=3) * 400.0
        e_h = e - (e @ u) * u
        # a horizontal error moves along the sphere: the radius is that of r exactly, while
        # the Cartesian r + e_h is higher by the chord's sag |e_h|^2 / (2 |r|) (to 1e-6 m)
        assert abs(np.linalg.norm(position_plus(r, e_h)) - np.linalg.norm(r)) < 1e-6
        sag = np.linalg.norm(r + e_h) - np.linalg.norm(r)
        assert abs(sag - (e_h @ e_h) / (2.0 * np.linalg.norm(r))) < 1e-6
        # the arc's length is |e_h|: the angle between r and r (+) e_h, times |r|
        p = position_plus(r, e)
        angle = np.arccos(np.clip(p @ r / np.linalg.norm(p) / np.linalg.norm(r), -1.0, 1.0))
        assert abs(angle * np.linalg.norm(r) - np.linalg.norm(e_h)) < 1e-5
        assert abs(np.linalg.norm(p) - np.linalg.norm(r) - e @ u) < 1e-6
        np.testing.assert_allclose(position_minus(p, r), e, atol=1e-6)
        small = 1e-3 * e  # to first order r + e
        np.testing.assert_allclose(position_plus(r, small), r + small, atol=1e-6)


def test_a_consider_update_moves_no_horizontal_position_and_keeps_p_symmetric_positive():
    from mjlander_controllers.navigation import N, ErrorStateEkf

    rng = np.random.default_rng(2)
    f = ErrorStateEkf.__new__(ErrorStateEkf)  # the update alone: no vehicle needed
    f.consider_horizontal, f.last_nis = True, {}
    f.r = np.array([1.738e6 + 50.0, 0.0, 0.0])
    f.v, f.q, f.bg, f.ba = np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3)
    A = rng.normal(size=(N, N))
    f.P = A @ A.T + np.eye(N)
    H = rng.normal(size=(2, N))
    r0 = f.r.copy()
    f._update("test", np.array([0.3, -0.2]), H, np.eye(2) * 0.01, gate=1e9)
    d = f.r - r0
    assert abs(d[1]) < 1e-12 and abs(d[2]) < 1e-12 and abs(d[0]) > 0.0  # only the radius moves
    assert np.allclose(f.P, f.P.T) and np.all(np.linalg.eigvalsh(f.P) > 0.0)
