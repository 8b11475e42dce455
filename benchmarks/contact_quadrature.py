"""How well the discrete hydroelastic contact sees the overlap: one quadrature point per polygon.

    nice python -m benchmarks.contact_quadrature [--random 50] [--chosen 10]

Drake's discrete hydroelastic contact (``DiscreteUpdateManager``) makes one contact constraint
per contact-surface polygon, with the elastic force ``area * p(centroid)`` and nothing where
that is <= 0. The pressure field is linear on each polygon, so its exact elastic force is
``integral of max(p, 0) dA``, which this script computes by clipping every polygon at p = 0.
With the 0.1 mm margins the field is negative in the margin band (-E * margin / r at the
inflated surface of the pipe), and the pipe's tetrahedra are large (they reach from its
surface to its axis): a polygon that is mostly in the band has a negative centroid pressure
even where part of it overlaps the fitting.

For every plant step of the episodes (the 50 random grid points of ``bench_episode``, rng seed
0, and the paper study's chosen set, seeds 900 000 000 on) it prints:

* steps with a contact surface, and those where Drake applied no force at all although the
  parts overlap somewhere (a positive pressure at a vertex): their largest overlap
  (``p_max / E * r``, as ``max_penetration_m``) and their exact elastic force;
* in the steps with a force, the one-point elastic force against the exact one;
* which episodes had such force-free overlaps, by outcome.

A diagnostic of the contact model, not of this project's code: docs/simulation.md,
"Contact model and calibration".
"""

from __future__ import annotations

import argparse
import math
from collections import Counter

import numpy as np

from pih_drake.params import ActionParams, ParameterGrid

CHOSEN = (-0.5882352941176472, 28.636363636363637, 0.0)


def clipped_force(mesh, field) -> tuple[float, float, float]:
    """``(exact integral of max(p, 0) dA, sum of area * max(p(centroid), 0), max vertex p)``.

    The field is linear on each polygon (a plane cut through a linear tetrahedron), so the
    integral over each clipped triangle of a fan is its area times its mean vertex value.
    """
    nv = mesh.num_vertices()
    X = np.array([mesh.vertex(v) for v in range(nv)])
    p = np.array([field.EvaluateAtVertex(v) for v in range(nv)])
    data = mesh.face_data()
    exact = one_point = 0.0
    i = f = 0
    while i < len(data):
        n = data[i]
        idx = data[i + 1 : i + 1 + n]
        i += 1 + n
        c = mesh.element_centroid(f)
        p0 = field.EvaluateCartesian(f, c)
        one_point += mesh.area(f) * max(p0, 0.0)
        f += 1
        # clip the polygon at p = 0 (Sutherland-Hodgman against one linear half-space)
        pts, vals = [], []
        for k in range(n):
            a, b = idx[k], idx[(k + 1) % n]
            if p[a] >= 0.0:
                pts.append(X[a])
                vals.append(p[a])
            if (p[a] >= 0.0) != (p[b] >= 0.0):
                s = p[a] / (p[a] - p[b])
                pts.append(X[a] + s * (X[b] - X[a]))
                vals.append(0.0)
        for k in range(1, len(pts) - 1):
            area = 0.5 * np.linalg.norm(np.cross(pts[k] - pts[0], pts[k + 1] - pts[0]))
            exact += area * (vals[0] + vals[k] + vals[k + 1]) / 3.0
    return exact, one_point, float(p.max()) if nv else 0.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--random", type=int, default=50, help="random grid points (rng seed 0)")
    ap.add_argument("--chosen", type=int, default=10, help="seeds of the chosen set")
    args = ap.parse_args(argv)

    import pih_drake.sim as S

    runner = S.EpisodeRunner()
    E = runner.scenario.contact.pipe.hydroelastic_modulus_Pa
    r_pipe = runner.scenario.pipe.radius_m
    grid = ParameterGrid.paper()
    rng = np.random.default_rng(0)
    idx = rng.integers(0, len(grid), args.random)
    seeds = rng.integers(0, 2**31 - 1, args.random)
    jobs = [(grid.params(int(i)), int(s)) for i, s in zip(idx, seeds)]
    jobs += [(ActionParams(*CHOSEN), 900_000_000 + k) for k in range(args.chosen)]

    steps: list[tuple] = []  # (episode, drake force N, exact N, one-point N, p_max Pa)
    base = S._Monitor.__call__
    episode = [0]

    def watched(self, context):
        k = self.k
        status = base(self, context)
        if self.k > k:  # a plant step was judged
            cr = self.rig.contact_port.Eval(self.rig.plant_context)
            for i in range(cr.num_hydroelastic_contacts()):
                info = cr.hydroelastic_contact_info(i)
                cs = info.contact_surface()
                if cs.is_triangle():
                    raise SystemExit("expected polygon contact surfaces")
                f = math.hypot(*info.F_Ac_W().translational().tolist())
                steps.append((episode[0], f, *clipped_force(cs.poly_mesh_W(), cs.poly_e_MN())))
        return status

    S._Monitor.__call__ = watched
    results = []
    try:
        for e, (p, s) in enumerate(jobs):
            episode[0] = e
            results.append(runner.run(p, s))
    finally:
        S._Monitor.__call__ = base

    a = np.array(steps) if steps else np.zeros((0, 5))
    ep, f_drake, exact, one, pmax = a.T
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
            f"{pen.max() * 1e3:.3f} mm; exact elastic force: median {np.median(exact[free]):.1f} N,"
            f" max {exact[free].max():.1f} N"
        )
    on = (f_drake > 0) & (exact > 1.0)
    if on.any():
        q = one[on] / exact[on]
        print(
            f"steps with a force (exact > 1 N): one-point / exact elastic force median "
            f"{np.median(q):.2f}, 10-90 % {np.percentile(q, 10):.2f}-{np.percentile(q, 90):.2f}"
        )
    hit = {int(e) for e in ep[free]}
    by = Counter(results[e].reason for e in hit)
    print(f"episodes with such steps: {len(hit)} of {len(jobs)}, by outcome {dict(by)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
