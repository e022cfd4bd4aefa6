"""Read a Rerun recording back from Python: fly hover50 into an .rrd, then read the altitude and
pad-clearance plots out of the file as arrays.

    python examples/read_recording.py [--rrd FILE.rrd] [--quick]

`mjlander.viz.recording.RerunRecorder` is a listener of the run (it changes nothing in it). The file
is Apache Arrow data: `rerun.chunk.RrdReader` streams its chunks, each one entity on one
timeline, as Arrow record batches (``sim_time`` a duration column). Asserts that the pad
clearance (the lowest pad above the ground) reaches 0 at touchdown.
``--quick`` records at 5 Hz instead of 20.
"""

from __future__ import annotations

import argparse
import collections
from pathlib import Path

import numpy as np


def read_series(path: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """entity path -> (t [s], value) of every scalar plot in the recording, in time order."""
    import pyarrow as pa
    import rerun as rr

    parts = collections.defaultdict(lambda: ([], []))
    for chunk in rr.chunk.RrdReader(path).stream().to_chunks():
        batch = chunk.to_record_batch()
        if chunk.is_static or "Scalars:scalars" not in batch.schema.names:
            continue
        t = batch.column("sim_time").cast(pa.int64()).to_numpy() * 1e-9
        values = [v[0] if v else np.nan for v in batch.column("Scalars:scalars").to_pylist()]
        parts[chunk.entity_path][0].extend(t)
        parts[chunk.entity_path][1].extend(values)
    out = {}
    for entity, (t, v) in parts.items():
        order = np.argsort(t, kind="stable")
        out[entity] = (np.asarray(t)[order], np.asarray(v, float)[order])
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rrd", type=Path, default=Path("out/hover50.rrd"))
    ap.add_argument("--quick", action="store_true", help="record at 5 Hz")
    args = ap.parse_args(argv)
    from mjlander import scenario
    from mjlander.viz.recording import RerunRecorder
    from mjlander.sim.simulation import Simulation

    args.rrd.parent.mkdir(parents=True, exist_ok=True)
    recorder = RerunRecorder(args.rrd, rate_hz=5.0 if args.quick else 20.0)
    try:
        report = Simulation(scenario.load("hover50"), seed=0, listeners=[recorder]).run().report
    finally:
        recorder.close()
    series = read_series(args.rrd)
    print(f"{args.rrd}: {args.rrd.stat().st_size / 1e6:.1f} MB, {len(series)} scalar series")
    for entity in sorted(series)[:8]:
        t, v = series[entity]
        print(f"  {entity}: {len(t)} samples, {t[0]:.2f}-{t[-1]:.2f} s, {np.nanmin(v):.3g} to {np.nanmax(v):.3g}")
    clearance, altitude = "/plots/pad_clearance_m", "/plots/altitude_m"
    t, c = series[clearance]
    t_td = report["touchdown"]["t_s"]
    assert np.nanmin(c[t <= t_td + 0.1]) <= 0.02, "the pad clearance never reached the ground"
    print(f"pad clearance {np.nanmin(c):.3f} m at touchdown (t = {t_td:.2f} s); "
          f"altitude {series[altitude][1][0]:.1f} m at the start")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
