"""How well the discrete hydroelastic contact sees the overlap: one quadrature point per polygon.

    nice python -m investigations.contact_quadrature [--random 50] [--chosen 10]

Drake's discrete hydroelastic contact (``DiscreteUpdateManager``) makes one contact constraint
per contact-surface polygon from the pressure at its centroid: gap ``phi0 = -p(centroid) / g``
and stiffness ``k = area * g`` (g the pressure gradient along the normal). At rest a polygon
pushes with ``area * p(centroid)`` and only if that is > 0; within a step it pushes only if it
closes its gap ``-phi0`` (the lagged law: ``(area * p0 - dt * k * vn)+ (1 - d * vn)+``). The
pressure field is linear on each polygon, so the exact static elastic force is
``integral of max(p, 0) dA``, which this script computes by clipping every polygon at p = 0.
With the 0.1 mm margins the field is negative in the margin band (-E * margin / r at the
inflated surface of the pipe), and the pipe's tetrahedra are large (they reach from its
surface to its axis): a polygon that is mostly in the band has a negative centroid pressure
even where part of it overlaps the fitting. (The script leaves out Drake's filters of
degenerate faces, area or normal gradient below 1e-14: negligible here.)

For every plant step of the episodes (the 50 random grid points of ``bench_episode``, rng seed
0, and the paper study's chosen set, seeds 900 000 000 on) it prints:

* steps with a contact surface, and those where Drake's solved contact force is zero although
  the parts overlap somewhere (a positive pressure at a vertex): their largest overlap
  (``p_max / E * r``, as ``max_penetration_m``) and their exact static elastic force;
* in the steps with a force and an exact force above 1 N, the static one-point elastic force
  against the exact one;
* which episodes had such force-free overlaps, by outcome.

Forces here are sums over polygons of normal-force magnitudes (the exact and the one-point
ones), against the magnitude of Drake's net contact force on the pipe (friction included).
A diagnostic of the contact model, not of this project's code: docs/simulation.md,
"What the solver sees of the overlap".
"""

from __future__ import annotations

import argparse
import math
from collections import Counter

import numpy as np

from pih_drake.params import ActionParams, ParameterGrid

CHOSEN = (-0.5882352941176472, 28.636363636363637, 0.0)


def _fan(pts, vals) -> tuple[float, float]:
    """Area and integral of a linear field over a convex polygon (a fan of triangles)."""
    area = integral = 0.0
    for k in range(1, len(pts) - 1):
        a = 0.5 * float(np.linalg.norm(np.cross(pts[k] - pts[0], pts[k + 1] - pts[0])))
        area += a
        integral += a * (vals[0] + vals[k] + vals[k + 1]) / 3.0
    return area, integral


def _polygons(face_data):
    """Vertex index lists of Drake's polygon encoding ``[n, v_1 .. v_n, n, ...]``."""
    i = 0
    while i < len(face_data):
        n = face_data[i]
        yield list(face_data[i + 1 : i + 1 + n])
        i += 1 + n


def polygon_forces(X: np.ndarray, p: np.ndarray, face_data) -> tuple[float, float]:
    """Exact and one-point elastic force of a polygon mesh with a linear pressure per polygon.

    Args:
        X: (V, 3) vertex positions, m.
        p: (V,) pressure at the vertices, Pa (linear on each polygon).
        face_data: Drake's polygon encoding ``[n, v_1 .. v_n, n, ...]``.

    Returns:
        ``(integral of max(p, 0) dA, sum of area * max(p(centroid), 0))`` in N. The integral
        of a linear field over a triangle is its area times its mean vertex value, so both
        follow from fans of triangles: over the polygon clipped at p = 0 for the first, over
        the whole polygon for the second (area * p(centroid) is the field's integral).
    """
    exact = one_point = 0.0
    for idx in _polygons(face_data):
        one_point += max(_fan([X[v] for v in idx], [p[v] for v in idx])[1], 0.0)
        # clip at p = 0 (Sutherland-Hodgman against one linear half-space)
        pts, vals = [], []
        for a, b in zip(idx, idx[1:] + idx[:1]):
            if p[a] >= 0.0:
                pts.append(X[a])
                vals.append(p[a])
            if (p[a] >= 0.0) != (p[b] >= 0.0):
                s = p[a] / (p[a] - p[b])
                pts.append(X[a] + s * (X[b] - X[a]))
                vals.append(0.0)
        exact += _fan(pts, vals)[1]
    return exact, one_point


def surface_forces(mesh, field) -> tuple[float, float, float, float]:
    """``polygon_forces`` of a Drake contact surface, its largest vertex pressure (Pa), and
    the largest difference (Pa) between Drake's centroid pressure and the vertices' one."""
    nv = mesh.num_vertices()
    X = np.array([mesh.vertex(v) for v in range(nv)])
    p = np.array([field.EvaluateAtVertex(v) for v in range(nv)])
    data = mesh.face_data()
    exact, one_point = polygon_forces(X, p, data)
    # the premise, a linear field on each polygon, against Drake's own evaluation
    diff = 0.0
    for f, idx in enumerate(_polygons(data)):
        area, integral = _fan([X[v] for v in idx], [p[v] for v in idx])
        if area > 0.0:
            drake = field.EvaluateCartesian(f, mesh.element_centroid(f))
            diff = max(diff, abs(integral / area - drake))
    return exact, one_point, float(p.max()) if nv else 0.0, diff


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--random", type=int, default=50, help="random grid points (rng seed 0)")
    ap.add_argument("--chosen", type=int, default=10, help="seeds of the chosen set")
    args = ap.parse_args(argv)

    import pih_drake.sim.monitor as M
    import pih_drake.sim.runner as S
    from pih_drake.cell.scenario import load_scenario
    from pih_drake.sim.settings import fixed_model, load_sim_settings

    # the fixed model (the weld, nothing drawn) its figures were made on
    runner = S.EpisodeRunner(*fixed_model(load_scenario(), load_sim_settings()))
    E = runner.scenario.contact.pipe.hydroelastic_modulus_Pa
    r_pipe = runner.scenario.pipe.radius_m
    grid = ParameterGrid.paper()
    rng = np.random.default_rng(0)
    idx = rng.integers(0, len(grid), args.random)
    seeds = rng.integers(0, 2**31 - 1, args.random)
    jobs = [(grid.params(int(i)), int(s)) for i, s in zip(idx, seeds)]
    jobs += [(ActionParams(*CHOSEN), 900_000_000 + k) for k in range(args.chosen)]

    # one row per plant step with contact surfaces (summed over them; today there is one, the
    # pipe against the fitting): (episode, drake N, exact N, one-point N, p_max Pa, check Pa)
    steps: list[tuple] = []
    base = M.EpisodeMonitor.__call__
    episode = [0]

    def watched(self, context):
        k = self.k
        status = base(self, context)
        if self.k > k:  # a plant step was judged
            cr = self.rig.contact_port.Eval(self.rig.plant_context)
            row = np.zeros(5)
            for i in range(cr.num_hydroelastic_contacts()):
                info = cr.hydroelastic_contact_info(i)
                cs = info.contact_surface()
                if cs.is_triangle():
                    raise SystemExit("expected polygon contact surfaces")
                exact, one, pmax, diff = surface_forces(cs.poly_mesh_W(), cs.poly_e_MN())
                row += [math.hypot(*info.F_Ac_W().translational().tolist()), exact, one, 0, 0]
                row[3:] = max(row[3], pmax), max(row[4], diff)
            if cr.num_hydroelastic_contacts():
                steps.append((episode[0], *row))
        return status

    M.EpisodeMonitor.__call__ = watched
    results = []
    try:
        for e, (p, s) in enumerate(jobs):
            episode[0] = e
            results.append(runner.run(p, s))
    finally:
        M.EpisodeMonitor.__call__ = base

    a = np.array(steps) if steps else np.zeros((0, 6))
    ep, f_drake, exact, one, pmax, diff = a.T
    free = (f_drake == 0.0) & (pmax > 0.0)
    print(
        f"{len(jobs)} episodes ({args.random} random grid points, {args.chosen} of the chosen "
        f"set); {len(a)} steps with a contact surface, {int((f_drake > 0).sum())} with a force"
    )
    print(f"steps with no force although the parts overlap (p > 0 at a vertex): {int(free.sum())}")
    if free.any():
        pen = pmax[free] / E * r_pipe
        print(
            f"  their overlap p_max / E * r: median {np.median(pen) * 1e3:.3f} mm, max "
            f"{pen.max() * 1e3:.3f} mm; exact static elastic force: median {np.median(exact[free]):.1f} N,"
            f" max {exact[free].max():.1f} N"
        )
    print(
        f"premise check: centroid pressure from the vertex values against Drake's, largest "
        f"difference {diff.max() if len(diff) else 0.0:.3g} Pa (E = {E:.3g} Pa)"
    )
    on = (f_drake > 0) & (exact > 1.0)
    if on.any():
        q = one[on] / exact[on]
        print(
            f"steps with a force (exact > 1 N): static one-point / exact elastic force median "
            f"{np.median(q):.2f}, 10-90 % {np.percentile(q, 10):.2f}-{np.percentile(q, 90):.2f}"
        )
    hit = {int(e) for e in ep[free]}
    by = Counter(results[e].reason for e in hit)
    print(f"episodes with such steps: {len(hit)} of {len(jobs)}, by outcome {dict(by)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
