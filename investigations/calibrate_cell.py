"""Contact calibration on the real cell: the credibility cases of issue 4 for a contact setup.

Builds one EpisodeRunner with the contact section of the default scenario overridden from the
command line, runs the cases and prints one line per episode plus a summary.

    python investigations/calibrate_cell.py --E 1e12 --margin 1e-4 --seeds 20
    python investigations/calibrate_cell.py --cases straight --seeds 200 --quiet \
        --margin 1e-4 --dt 0.002 --rule per_axis_mm     # the first releases' settings

``--rule`` draws each seed's grasp perturbation with that truncation rule
(pih_drake.sim.perturbation; default: the default rule).
"""

from __future__ import annotations

import argparse
import dataclasses as dc
import time

import numpy as np

from pih_drake.cell.scenario import load_scenario, welded
from pih_drake.params import ActionParams
from pih_drake.sim.perturbation import (
    DEFAULT_RULE,
    RULES,
    SIGMA_MM,
    sample_perturbation,
    truncation_mm,
)
from pih_drake.sim.runner import EpisodeRunner, load_sim_settings


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--E", type=float)
    ap.add_argument("--res", type=float)
    ap.add_argument("--margin", type=float)
    ap.add_argument("--mu", type=float)
    ap.add_argument("--hc", type=float)
    ap.add_argument("--approx", choices=["sap", "lagged", "similar"])
    ap.add_argument("--dt", type=float)
    ap.add_argument("--force-limit", type=float)
    ap.add_argument("--rule", choices=RULES, default=DEFAULT_RULE)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--cases", default="straight,miss,tilt")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args()
    sc = welded(load_scenario())  # the fixed model its numbers were made on
    c = sc.contact
    pipe, fit = c.pipe, c.fitting
    if a.E is not None:
        pipe = dc.replace(pipe, hydroelastic_modulus_Pa=a.E)
    if a.res is not None:
        pipe = dc.replace(pipe, resolution_hint_m=a.res)
    if a.margin is not None:
        pipe, fit = dc.replace(pipe, margin_m=a.margin), dc.replace(fit, margin_m=a.margin)
    if a.mu is not None:
        pipe = dc.replace(pipe, mu_static=a.mu, mu_dynamic=a.mu)
        fit = dc.replace(fit, mu_static=a.mu, mu_dynamic=a.mu)
    if a.hc is not None:
        pipe = dc.replace(pipe, hunt_crossley_dissipation_s_m=a.hc)
        fit = dc.replace(fit, hunt_crossley_dissipation_s_m=a.hc)
    c = dc.replace(c, pipe=pipe, fitting=fit)
    if a.approx:
        c = dc.replace(c, discrete_approximation=a.approx)
    sc = dc.replace(sc, contact=c)
    st = load_sim_settings()
    st = dc.replace(st, uncertainty=dc.replace(st.uncertainty, mode="nominal"))
    if a.dt:
        st = dc.replace(st, time_step_s=a.dt)
    if a.force_limit:
        st = dc.replace(st, force_limit_N=a.force_limit)
    r = EpisodeRunner(sc, st)
    bound_mm = truncation_mm(a.rule, SIGMA_MM)
    print(
        f"contact {c}\nsettings {st}\nperturbation {a.rule} (per-axis bound {bound_mm:g} mm)"
        f"\nbuild {r.build_time_s:.2f} s"
    )
    cases = []
    if "straight" in a.cases:
        cases += [("straight", ActionParams(0, 0, 0), s) for s in range(a.seeds)]
    if "miss" in a.cases:
        cases += [("miss", ActionParams(x, 0, 0), 0) for x in (5.0, -5.0, 2.0, -2.0)]
    if "tilt" in a.cases:
        for x, th, ph in [
            (-2.6, 15, 0),
            (-1.0, 15, 0),
            (0.0, 10, 0),
            (-1.7, 10, 0),
            (-3.5, 20, 0),
            (-1.0, 20, 0),
            (-2.6, 15, 11.25),
            (0.0, 0, 22.5),
        ]:
            cases += [("tilt", ActionParams(x, th, ph), s) for s in range(min(a.seeds, 5))]
    summary = {}
    walls = []
    for name, p, s in cases:
        t0 = time.perf_counter()
        res = r.run(p, s, perturbation=sample_perturbation(s, SIGMA_MM, bound_mm))
        walls.append(time.perf_counter() - t0)
        key = (name, p.x_mm, p.theta_deg, p.phi_deg)
        summary.setdefault(key, []).append(res)
        if not a.quiet:
            g = res.perturbation
            print(
                f"{name:8s} x={p.x_mm:5.1f} th={p.theta_deg:4.1f} ph={p.phi_deg:5.2f} s={s:3d} "
                f"pert=({g.dx_mm:+.3f},{g.dy_mm:+.3f}) r={g.radial_mm:.3f} -> {res.reason:15s} "
                f"depth {res.depth_m * 1e3:6.2f} lat {res.lateral_m * 1e3:5.2f} "
                f"F {res.peak_force_N:6.1f} trav {res.peak_travel_m * 1e3:5.2f} "
                f"pen {res.max_penetration_m * 1e6:6.1f}um sim {res.sim_time_s:.2f} "
                f"wall {res.wall_time_s:.2f} {res.message}"
            )
    print("summary (case x theta phi: successes/n, reasons)")
    for k, v in summary.items():
        reasons = {}
        for x in v:
            reasons[x.reason] = reasons.get(x.reason, 0) + 1
        print(f"  {k}: {sum(x.success for x in v)}/{len(v)} {reasons}")
    print(f"wall per episode: median {np.median(walls):.3f} s, max {np.max(walls):.3f} s")


if __name__ == "__main__":
    main()
