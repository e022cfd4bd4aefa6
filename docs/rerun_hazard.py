"""The hazard-detection chain of a run to Rerun (`mjlander_controllers.hazard`), for
`screenshots.py --hazard`: what the flight software saw and chose, static, in the landing site's
east-north-up frame.

The frame: x east, y north, z up from the reference sphere at the site, metres. Under ``hazard/``:

* ``hazard/lidar``: every lidar return of the scans, coloured by height;
* ``hazard/map``: the elevation map as a mesh through the cells' plane heights, each vertex
  coloured by its hazard score (green 0, yellow 1 = the limit, red 2 and above; grey: unscored);
* ``hazard/candidates``: the safe cells within the landing margin (s_m <= 1);
* ``hazard/chosen``: the chosen site and its footprint circle; ``hazard/target``: the site aimed at
  before (the origin);
* ``hazard/score``: the score map as an image (rows north up), with the same colours.

Three views (`blueprint`): ``points`` (the returns, candidates and choice), ``map`` (the scored
mesh and the choice) and ``score`` (the image).
"""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from mjlander_controllers import hazard as hz

VIEWS = ("points", "map", "score")


def score_colours(score: np.ndarray) -> np.ndarray:
    """(..., 3) uint8: green at 0, yellow at 1, red from 2; grey where unscored."""
    s = np.clip(np.nan_to_num(score, nan=-1.0), 0.0, 2.0)
    r = np.where(s < 1.0, s, 1.0)
    g = np.where(s < 1.0, 1.0, 2.0 - s)
    rgb = np.stack([r, g, np.zeros_like(s)], axis=-1) * 220
    rgb[~np.isfinite(score)] = 90
    return rgb.astype(np.uint8)


def _height_colours(z: np.ndarray) -> np.ndarray:
    t = (z - np.percentile(z, 2)) / max(np.ptp(np.percentile(z, [2, 98])), 1e-6)
    t = np.clip(t, 0.0, 1.0)
    return (np.stack([0.2 + 0.8 * t, 0.4 + 0.4 * t, 1.0 - 0.6 * t], axis=-1) * 255).astype(np.uint8)


def _mesh(hmap: hz.HazardMap) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices at the cell centres on their planes, two triangles per square of four scored
    cells, colours by score."""
    n = hmap.x_m.shape[0]
    z = np.nan_to_num(hmap.height_m)
    verts = np.column_stack([hmap.x_m.ravel(), hmap.y_m.ravel(), z.ravel()])
    ok = np.isfinite(hmap.height_m)
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
    a, b, c, d = i * n + j, i * n + j + 1, (i + 1) * n + j, (i + 1) * n + j + 1
    quad = (ok[:-1, :-1] & ok[:-1, 1:] & ok[1:, :-1] & ok[1:, 1:]).ravel()
    tris = np.concatenate([np.column_stack([a.ravel(), b.ravel(), d.ravel()])[quad],
                           np.column_stack([a.ravel(), d.ravel(), c.ravel()])[quad]])
    return verts, tris, score_colours(hmap.score).reshape(-1, 3)


def log_chain(stream: rr.RecordingStream, divert) -> None:
    """Log a run's `mjlander_controllers.baselines.divert.Divert` (after its scans) as above."""
    hmap, choice = divert.hmap, divert.choice
    points = np.concatenate(divert.points)
    stream.log("hazard/lidar", rr.Points3D(points, colors=_height_colours(points[:, 2]), radii=0.04),
               static=True)
    verts, tris, colours = _mesh(hmap)
    stream.log("hazard/map", rr.Mesh3D(vertex_positions=verts, triangle_indices=tris,
                                       vertex_colors=colours), static=True)
    s_m = hz.margin_score(hmap, divert.s.cell_m, divert.s.landing_margin_m)
    safe = (s_m <= 1.0) & np.isfinite(hmap.height_m)
    stream.log("hazard/candidates", rr.Points3D(
        np.column_stack([hmap.x_m[safe], hmap.y_m[safe], hmap.height_m[safe] + 0.05]),
        colors=[40, 200, 60], radii=0.12), static=True)
    stream.log("hazard/target", rr.Points3D([[0.0, 0.0, 0.0]], colors=[80, 160, 255], radii=0.4,
                                            labels=["target"]), static=True)
    image = score_colours(hmap.score)[::-1]  # rows north up
    if choice is not None:
        x, y, z = *choice.xy_m, choice.height_m
        phi = np.linspace(0.0, 2.0 * np.pi, 73)
        r = divert.limits.footprint_radius_m
        ring = np.column_stack([x + r * np.cos(phi), y + r * np.sin(phi), np.full_like(phi, z + 0.1)])
        stream.log("hazard/chosen", rr.Points3D([[x, y, z + 0.1]], colors=[255, 255, 255], radii=0.35,
                                                labels=[f"chosen: {np.hypot(x, y):.1f} m"]), static=True)
        stream.log("hazard/chosen/footprint", rr.LineStrips3D([ring], colors=[255, 255, 255], radii=0.05),
                   static=True)
        col, row = divert.map.cells(choice.xy_m)
        image = image.copy()
        image[divert.map.n - 1 - row, col] = 255
    stream.log("hazard/score", rr.Image(image), static=True)


def blueprint(view: str) -> rrb.Blueprint:
    """One of `VIEWS` in front."""
    three_d = {"points": ["/hazard/lidar", "/hazard/candidates", "/hazard/chosen/**", "/hazard/target"],
               "map": ["/hazard/map", "/hazard/chosen/**", "/hazard/target"]}
    if view == "score":
        main = rrb.Spatial2DView(name="hazard score", origin="/hazard/score")
    else:
        main = rrb.Spatial3DView(name=f"hazard {view}", origin="/hazard", contents=three_d[view],
                                 eye_controls=rrb.EyeControls3D(position=[-8.0, -13.0, 10.0],
                                                                look_target=[0.0, 0.0, 0.0]))
    return rrb.Blueprint(main, rrb.BlueprintPanel(state="collapsed"),
                         rrb.SelectionPanel(state="collapsed"), rrb.TimePanel(state="collapsed"))
