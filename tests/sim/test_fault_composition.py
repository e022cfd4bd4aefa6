"""Faults compose (`mjlander.sim.faults`, its docstring's rule): every pair of kinds that can share a
target, in four layouts of their edges (overlapping, nested with an edge on a tick, abutting,
starting together), the plant's value (thrust factor, valve time constant, thrust axis, held
ctrl, gimbal lock, leak, CoM) and the packet flight software sees, checked between every two
edges against the rule written out here from the docstring, not from the code.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mjlander.sim import faults
from mjlander.plant.actuators import Edge
from mjlander.scenario.faults import KINDS, Fault
from mjlander.plant.config import PlantConfig
from mjlander.plant.physics import Physics
from mjlander.plant.sensors import make as make_sensors

from test_plant_physics import MULTIRATE, _scenario

PERIOD_S = 0.1  # a tick [s]
TICKS = 10
JET_CLOSE_S = 0.05  # the command opens jet_01 at each tick and closes it this far into it [s]
LAYOUTS = {  # (onset, end) of the first fault, of the second [s]
    "overlapping": ((0.15, 0.55), (0.35, 0.75)),
    "nested-tick-edge": ((0.15, 0.55), (0.3, 0.45)),
    "abutting": ((0.15, 0.55), (0.55, 0.75)),
    "same-onset": ((0.15, 0.55), (0.15, 0.35)),
}
# for each kind, the two faults' keys (the first on the group where there is one, the second on
# a member, so a group and a member share it)
JET = {"jet_stuck_closed": ({}, {}), "jet_stuck_open": ({}, {}),
       "jet_thrust_scale": ({"magnitude": 0.5}, {"magnitude": 0.8}),
       "valve_lag": ({"magnitude": 0.05}, {"magnitude": 0.2})}
ENGINE = {"thrust_scale": ({"magnitude": 0.5}, {"magnitude": 0.8}), "engine_out": ({}, {}),
          "throttle_stuck": ({}, {}),
          "thrust_misalignment": ({"vector": (0.0, 0.0, 0.01)}, {"vector": (0.02, 0.0, 0.0)})}
VEHICLE = {"propellant_leak": ({"magnitude": 0.5}, {"magnitude": 0.25}),
           "com_offset": ({"vector": (0.0, 0.0, 0.05)}, {"vector": (0.0, 0.03, 0.0)})}
SENSOR = {"sensor_frozen": ({}, {}), "sensor_dropout": ({}, {}),
          "sensor_bias": ({"vector": (3.0, -2.0, 1.0)}, {"vector": (-0.5, 0.25, 4.0)}),
          "sensor_noise_scale": ({"magnitude": 3.0}, {"magnitude": 0.5})}
TARGETS = {**{k: ("jets", "jet_01") for k in JET}, **{k: ("engines", "main_engine") for k in ENGINE},
           **{k: ("vehicle", "vehicle") for k in VEHICLE}, "gimbal_stuck": ("gimbal", "gimbal"),
           **{k: ("position", "position") for k in SENSOR}, "sensor_frozen": ("all", "all")}
KEYS = {**JET, **ENGINE, **VEHICLE, **SENSOR, "gimbal_stuck": ({}, {})}
GROUPS = [list(JET), list(ENGINE), list(VEHICLE), ["gimbal_stuck"], list(SENSOR)]
PAIRS = [(a, b) for group in GROUPS for a, b in itertools.product(group, repeat=2)]


def test_every_kind_that_shares_a_target_is_paired():
    assert sorted({k for pair in PAIRS for k in pair}) == sorted(KINDS)


def _faults(pair, layout) -> tuple[Fault, Fault]:
    out = []
    for i, (kind, (onset, end)) in enumerate(zip(pair, LAYOUTS[layout])):
        out.append(Fault(kind, TARGETS[kind][i], start_s=onset, duration_s=end - onset,
                         **KEYS[kind][i]))
    return out[0], out[1]


def _acting(fs, t):
    """(index, fault) acting at t, onset order (entry order on a tie)."""
    on = [(i, f) for i, f in enumerate(fs) if f.start_s <= t < f.start_s + f.duration_s]
    return sorted(on, key=lambda x: (x[1].start_s, x[0]))


def _command(kind_of_actuator: str, t: float) -> float:
    k = int(math.floor(t / PERIOD_S + 1e-9))
    if kind_of_actuator == "jet":
        return 1.0 if t - k * PERIOD_S < JET_CLOSE_S else 0.0
    return 0.2 + 0.05 * k  # the main throttle, a new value each tick


def _expected_ctrl(fs, t, which: str) -> float:
    """The rule for held commands: the latest onset rules; throttle_stuck holds what the valve
    had at its onset, lower-ranked holds included; no hold: the command."""
    holds = [(i, f) for i, f in _acting(fs, t) if f.kind in faults.HOLDS]
    if not holds:
        return _command(which, t)
    i, f = holds[-1]
    if f.kind == "jet_stuck_closed":
        return 0.0
    if f.kind == "jet_stuck_open":
        return 1.0
    earlier = [g for j, g in enumerate(fs) if (g.start_s, j) < (f.start_s, i)]
    return _expected_ctrl(earlier, f.start_s, which)


def _plant_expected(fs, t, nominal):
    on = [f for _, f in _acting(fs, t)]
    scale = math.prod(0.0 if f.kind == "engine_out" else f.magnitude for f in on
                      if f.kind in ("jet_thrust_scale", "thrust_scale", "engine_out"))
    lags = [f.magnitude for f in on if f.kind == "valve_lag"]
    turn = np.eye(3)
    for f in on:
        if f.kind == "thrust_misalignment":
            turn = Rotation.from_rotvec(f.vector).as_matrix() @ turn
    return {"thrust_scale": scale,
            "lag_s": max(lags) if lags else nominal["lag_s"],
            "axis_body": turn @ nominal["axis_body"],
            "gimbal_locked": any(f.kind == "gimbal_stuck" for f in on),
            "leak_kgps": sum(f.magnitude for f in on if f.kind == "propellant_leak"),
            "com_shift_m": sum((np.array(f.vector) for f in on if f.kind == "com_offset"),
                               np.zeros(3)) * nominal["com_ratio"]}


def _plant_seen(ph, act, nominal):
    site = ph.index.site_rot_body[act] if act in ph.index.site_rot_body else np.eye(3)
    axis = site @ ph.model.actuator_gear[act, :3]
    return {"thrust_scale": float(ph.thrust_scale[act]),
            "lag_s": float(ph.model.actuator_dynprm[act, 0]),
            "axis_body": axis / np.linalg.norm(axis) if np.linalg.norm(axis) else axis,
            "gimbal_locked": bool(ph.index.act_gimbal) and bool(np.all(
                ph.model.dof_armature[ph.index.gimbal_dofs] > 100.0 * nominal["armature"] + 1.0)),
            "leak_kgps": ph.leak_kgps,
            "com_shift_m": ph.model.body_ipos[ph.index.root] - nominal["ipos"]}


def _nominal(ph, act):
    site = ph.index.site_rot_body[act] if act in ph.index.site_rot_body else np.eye(3)
    axis = site @ ph.model.actuator_gear[act, :3]
    return {"lag_s": float(ph.model.actuator_dynprm[act, 0]),
            "axis_body": axis / np.linalg.norm(axis) if np.linalg.norm(axis) else axis,
            "armature": float(np.max(ph.model.dof_armature[ph.index.gimbal_dofs], initial=0.0)),
            "ipos": ph.model.body_ipos[ph.index.root].copy(),
            "com_ratio": ph.model.body_subtreemass[ph.index.root] / ph.model.body_mass[ph.index.root]}


@pytest.mark.parametrize("layout", LAYOUTS)
@pytest.mark.parametrize("pair", [p for p in PAIRS if p[0] not in SENSOR],
                         ids=["+".join(p) for p in PAIRS if p[0] not in SENSOR])
def test_plant_faults_on_one_target_compose_at_every_edge(pair, layout):
    sc = _scenario("pontani2023", MULTIRATE, vehicle={"main_engine": {"gimbal": True}})
    ph = Physics(PlantConfig.of(sc))
    fs = _faults(pair, layout)
    which = "jet" if pair[0] in JET else "engine"
    act = ph.model.actuator("jet_01" if which == "jet" else "main_engine").id
    nominal = _nominal(ph, act)
    sched = faults.Schedule(fs, ph, np.random.default_rng(0), lambda *a: None)
    bad = []
    for k in range(TICKS):
        t = k * PERIOD_S
        ph.data.ctrl[act] = _command(which, t)
        cmd_edges = ([Edge(JET_CLOSE_S, act, 0.0)] if which == "jet" else [])
        edges = sched.actuate(t, PERIOD_S, cmd_edges)
        pending = list(edges)
        for sample in (0.025, 0.075):  # between every two edges (all on multiples of 0.05 s)
            while pending and pending[0].offset_s < sample:
                pending.pop(0).apply(ph)
            ts = t + sample
            want, seen = _plant_expected(fs, ts, nominal), _plant_seen(ph, act, nominal)
            want["ctrl"], seen["ctrl"] = _expected_ctrl(fs, ts, which), float(ph.data.ctrl[act])
            for key in want:
                if not np.allclose(seen[key], want[key], rtol=1e-12, atol=1e-15):
                    bad.append(f"t = {ts:.3f} s {key}: {seen[key]} want {want[key]}")
        for e in pending:  # the stepper applies every edge of the tick
            e.apply(ph)
    assert not bad, "\n".join(bad[:8])


def _packets(ph, n):
    """A raw packet per tick whose errors grow with the tick (so a repeated one shows)."""
    base = make_sensors(_scenario("hover50", MULTIRATE).sensors, np.random.default_rng(0)).read(ph)
    return [dataclasses.replace(base, t_s=k * PERIOD_S, r_pci_m=base.r_pci_m + (k + 1.0, 0.0, 0.0),
                                v_pci_mps=base.v_pci_mps + (0.0, 0.1 * k, 0.0),
                                omega_body_radps=base.omega_body_radps + (0.0, 0.0, 0.01 * k))
            for k in range(n)]


def _expected_packet(fs, k, raw, truth):
    """The rule for sensor faults: freeze (one packet over overlapping freezes: the raw one before
    the first), then noise scales multiply the error, then biases add, then dropouts."""
    t = k * PERIOD_S
    on = [f for _, f in _acting(fs, t)]
    out = raw[k]
    if any(f.kind == "sensor_frozen" for f in on):
        first = k
        while first > 0 and any(f.kind == "sensor_frozen" for _, f in _acting(fs, (first - 1) * PERIOD_S)):
            first -= 1
        out = dataclasses.replace(raw[max(first - 1, 0)], pad_contact=raw[k].pad_contact)
    r = np.array(out.r_pci_m)
    scale = math.prod(f.magnitude for f in on if f.kind == "sensor_noise_scale")
    r = truth.r_pci_m + scale * (r - truth.r_pci_m)
    for f in on:
        if f.kind == "sensor_bias":
            r = r + np.array(f.vector)
    if any(f.kind == "sensor_dropout" for f in on):
        r = np.full(3, np.nan)
    return r, out


@pytest.mark.parametrize("layout", LAYOUTS)
@pytest.mark.parametrize("pair", [p for p in PAIRS if p[0] in SENSOR],
                         ids=["+".join(p) for p in PAIRS if p[0] in SENSOR])
def test_sensor_faults_compose_at_every_tick(pair, layout):
    sc = _scenario("hover50", MULTIRATE)
    ph = Physics(PlantConfig.of(sc))
    fs = _faults(pair, layout)
    raw, truth = _packets(ph, TICKS), ph.state()
    sched = faults.Schedule(fs, ph, np.random.default_rng(0), lambda *a: None)
    bad = []
    for k in range(TICKS):
        got = sched.sense(k * PERIOD_S, raw[k], ph)
        want_r, want_rest = _expected_packet(fs, k, raw, truth)
        if not np.allclose(got.r_pci_m, want_r, rtol=1e-12, atol=0.0, equal_nan=True):
            bad.append(f"tick {k}: position {got.r_pci_m} want {want_r}")
        if not np.array_equal(got.v_pci_mps, want_rest.v_pci_mps):  # frozen or live: untouched
            bad.append(f"tick {k}: velocity {got.v_pci_mps} want {want_rest.v_pci_mps}")
    assert not bad, "\n".join(bad[:8])
