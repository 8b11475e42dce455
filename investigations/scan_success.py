"""Success of the default cell: straight insertion over many seeds, and a coarse grid scan.

    nice python investigations/scan_success.py [--straight 200] [--seeds 20]
        [--every 4] [--phi 0 11.25] [--csv docs/scan.csv] [--png docs/scan.png]

``--seeds 0``: the straight insertion only (the scan's files are not written).

1. Straight insertion (x = 0, theta = 0, phi = 0) over ``--straight`` seeds: success rate
   with its Wilson 95 % interval, and the outcome mix.
2. Every ``--every``-th grid point in x and theta of ParameterGrid.paper() at each ``--phi``,
   ``--seeds`` seeds each (seeds 0..n-1 at every point: common random numbers): success
   rate per point, written to the CSV and drawn as one heat map per phi into the PNG.
"""

from __future__ import annotations

import argparse
import csv
import math
import time
from collections import Counter
from pathlib import Path

import numpy as np

from pih_drake.params import ActionParams, ParameterGrid


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval (low, high) of k successes in n trials."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return c - h, c + h


def plot(rows: list[dict], phis: list[float], xs, thetas, n_seeds: int, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(phis), figsize=(5.2 * len(phis), 4.4), squeeze=False)
    for ax, phi in zip(axes[0], phis):
        M = np.full((len(thetas), len(xs)), np.nan)
        for r in rows:
            if r["phi_deg"] == phi:
                M[thetas.index(r["theta_deg"]), xs.index(r["x_mm"])] = r["success_rate"]
        dx = (xs[1] - xs[0]) / 2 if len(xs) > 1 else 0.5
        dt = (thetas[1] - thetas[0]) / 2 if len(thetas) > 1 else 0.5
        im = ax.imshow(
            M,
            origin="lower",
            aspect="auto",
            vmin=0,
            vmax=1,
            cmap="RdYlGn",
            extent=[xs[0] - dx, xs[-1] + dx, thetas[0] - dt, thetas[-1] + dt],
        )
        for i, th in enumerate(thetas):
            for j, x in enumerate(xs):
                if not np.isnan(M[i, j]):
                    ax.text(
                        x,
                        th,
                        f"{M[i, j]:.2f}".lstrip("0") if M[i, j] < 1 else "1",
                        ha="center",
                        va="center",
                        fontsize=7,
                    )
        y = 10.0  # mm: the paper's rotation point; x = -y sin(theta) ends on the bore axis
        tt = np.linspace(thetas[0], thetas[-1], 50)
        ax.plot(-y * np.sin(np.radians(tt)), tt, "k--", lw=1, label="x = -y sin(theta)")
        ax.set_xlim(xs[0] - dx, xs[-1] + dx)
        ax.set_title(f"phi = {phi:g} deg")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("theta (deg)")
        ax.legend(loc="upper right", fontsize=7)
    fig.colorbar(im, ax=axes[0].tolist(), label=f"success rate ({n_seeds} seeds)")
    fig.suptitle("Simulated success of the three-movement insertion (default cell)", fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--straight", type=int, default=200)
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--every", type=int, default=4)
    ap.add_argument("--phi", type=float, nargs="+", default=[0.0, 11.25])
    ap.add_argument("--csv", default="docs/scan.csv")
    ap.add_argument("--png", default="docs/scan.png")
    a = ap.parse_args()

    from pih_drake.cell.scenario import load_scenario
    from pih_drake.sim.runner import EpisodeRunner
    from pih_drake.sim.settings import fixed_model, load_sim_settings

    # the fixed model (the weld, nothing drawn) its figures were made on
    runner = EpisodeRunner(*fixed_model(load_scenario(), load_sim_settings()))
    t0, c0 = time.perf_counter(), time.process_time()
    if a.straight:
        res = [runner.run(ActionParams(0.0, 0.0, 0.0), s) for s in range(a.straight)]
        k = sum(r.success for r in res)
        lo, hi = wilson(k, len(res))
        mix = Counter(r.reason for r in res)
        big = [r for r in res if r.perturbation.radial_mm > 0.4]
        print(
            f"straight insertion (x=0, theta=0, phi=0), {len(res)} seeds: success "
            f"{k}/{len(res)} = {k / len(res):.3f} (Wilson 95% [{lo:.3f}, {hi:.3f}]); "
            f"outcomes {dict(mix)}; radial offset > 0.4 mm in {len(big)} seeds, of which "
            f"{sum(r.success for r in big)} inserted; max penetration "
            f"{max(r.max_penetration_m for r in res) * 1e6:.1f} um; "
            f"{time.perf_counter() - t0:.0f} s wall, per episode "
            f"{(time.process_time() - c0) / len(res):.3f} s CPU "
            f"({(time.perf_counter() - t0) / len(res):.3f} s wall)"
        )

    if a.seeds == 0:  # the straight insertion only; the scan's files are left as they are
        return
    grid = ParameterGrid.paper()
    xs_all, th_all = grid.axes[0].values, grid.axes[1].values  # x_mm, theta_deg
    xs = [float(v) for v in xs_all[:: a.every]]
    thetas = [float(v) for v in th_all[:: a.every]]
    rows = []
    t1 = time.perf_counter()
    n_ep = 0
    max_pen = 0.0
    for phi in a.phi:
        for th in thetas:
            for x in xs:
                p = ActionParams(x, th, phi)
                res = [runner.run(p, s) for s in range(a.seeds)]
                n_ep += len(res)
                k = sum(r.success for r in res)
                mix = Counter(r.reason for r in res)
                max_pen = max([max_pen] + [r.max_penetration_m for r in res])
                rows.append(
                    dict(
                        x_mm=x,
                        theta_deg=th,
                        phi_deg=phi,
                        n=len(res),
                        successes=k,
                        success_rate=k / len(res),
                        reasons=";".join(f"{key}:{v}" for key, v in sorted(mix.items())),
                        mean_wall_s=float(np.mean([r.wall_time_s for r in res])),
                    )
                )
            print(
                f"  phi {phi:g} theta {th:g}: "
                + " ".join(f"{r['success_rate']:.2f}" for r in rows[-len(xs) :]),
                flush=True,
            )
    rates = np.array([r["success_rate"] for r in rows])
    print(
        f"scan: {len(rows)} points x {a.seeds} seeds = {n_ep} episodes in "
        f"{time.perf_counter() - t1:.0f} s; points with rate 1: {(rates == 1).sum()}, "
        f">= 0.9: {(rates >= 0.9).sum()}, 0: {(rates == 0).sum()}; best "
        f"{rates.max():.2f}; max penetration {max_pen * 1e6:.1f} um"
    )
    best = sorted(rows, key=lambda r: -r["success_rate"])[:5]
    for r in best:
        print(
            f"  best: x={r['x_mm']:.3f} theta={r['theta_deg']:.2f} phi={r['phi_deg']:g} "
            f"-> {r['successes']}/{r['n']} ({r['reasons']})"
        )
    if a.csv:
        Path(a.csv).parent.mkdir(parents=True, exist_ok=True)
        with open(a.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    if a.png:
        plot(rows, a.phi, xs, thetas, a.seeds, Path(a.png))
        print(f"wrote {a.png}")


if __name__ == "__main__":
    main()
