"""Draw docs/trajectory.png: the three movements for a few parameter sets.

Run from the repository root: ``python tools/make_trajectory_figure.py``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pih_drake.cell.scenario import load_scenario  # noqa: E402
from pih_drake.params import ActionParams  # noqa: E402
from pih_drake.trajectory.movements import default_timing, leading_rim_point, plan_insertion  # noqa: E402

OUT = Path(__file__).resolve().parents[1] / "docs" / "trajectory.png"
SETS = [
    ActionParams(1.2, 12.0, 0.0),
    ActionParams(-3.0, 25.0, 33.75),
    ActionParams(3.0, 6.0, 45.0),
    ActionParams(-1.7, 10.0, 11.25),
]


def _outline(X, radius, length):
    """Pipe outline in the x_H-z_H plane (mm): end face plus the two side lines."""
    c, zp, xp = X[:3, 3], X[:3, 2], X[:3, 0]
    pts = [
        c + radius * xp - length * zp,
        c + radius * xp,
        c - radius * xp,
        c - radius * xp - length * zp,
    ]
    pts = np.array(pts) * 1e3
    return pts[:, 2], pts[:, 0]  # (z_H, x_H)


def _fitting(ax, sc):
    rb, d = sc.fitting.bore_radius_m * 1e3, sc.fitting.bore_depth_m * 1e3
    for lo, hi in ((rb, 16.0), (-16.0, -rb)):
        ax.fill([0, -d - 4, -d - 4, 0], [lo, lo, hi, hi], color="#c9b037", alpha=0.45, lw=0)
    ax.fill([-d, -d - 4, -d - 4, -d], [-rb, -rb, rb, rb], color="#c9b037", alpha=0.45, lw=0)
    ax.axvline(0, color="k", lw=0.6, ls=":")
    ax.plot([5, -d - 4], [0, 0], color="0.5", lw=0.6, ls="-.")  # bore axis


def _panel(ax, p, sc):
    R, L = sc.pipe.radius_m, 0.045  # draw only the first 45 mm of the pipe
    path = plan_insertion(p, sc)
    _fitting(ax, sc)
    t = np.linspace(0, path.duration, 400)
    X = path.poses_at(t)
    ax.plot(X[:, 2, 3] * 1e3, X[:, 0, 3] * 1e3, color="k", lw=1.0, label="end-face centre")
    styles = [
        (path.X_start, "0.6", "start"),
        (path.X_touch, "tab:blue", "end of 1: first touch"),
        (path.X_aligned, "tab:orange", "end of 2: parallel"),
        (path.X_end, "tab:green", "end of 3: inserted"),
    ]
    for Xk, col, lab in styles:
        z, x = _outline(Xk, R, L)
        ax.plot(z, x, color=col, lw=1.4, label=lab)
    rp = path.rotation_point * 1e3
    ax.plot(rp[2], rp[0], "o", color="tab:red", ms=4, label="rotation point")
    lead = leading_rim_point(path.c_touch, path.theta_rad, R) * 1e3
    ax.plot(lead[2], lead[0], "x", color="tab:red", ms=7, mew=1.5, label="leading rim point")
    ax.set_title(
        f"x={p.x_mm:g} mm, θ={p.theta_deg:g}°, φ={p.phi_deg:g}°, y={p.y_mm:g} mm\n"
        f"offset after rotation x + y sin θ = {path.final_offset_m * 1e3:+.2f} mm",
        fontsize=9,
    )
    ax.set_xlim(30, -24)  # z_H decreasing to the right: the pipe moves right, as +x_W
    ax.set_ylim(-16, 22)
    ax.set_aspect("equal")
    ax.set_xlabel("z_H (mm)  (insertion direction →)")
    ax.set_ylabel("x_H (mm), world up")


def _touch_zoom(ax, sc):
    p = ActionParams(1.2, 12.0, 0.0)
    path = plan_insertion(p, sc)
    R = sc.pipe.radius_m
    _fitting(ax, sc)
    z, x = _outline(path.X_touch, R, 0.02)
    ax.plot(z, x, color="tab:blue", lw=1.4)
    c = path.c_touch * 1e3
    lead = leading_rim_point(path.c_touch, path.theta_rad, R) * 1e3
    ax.plot(c[2], c[0], "o", color="k", ms=3)
    ax.plot(lead[2], lead[0], "x", color="tab:red", ms=8, mew=1.5)
    zp = path.X_touch[:3, 2]
    back = c - 9 * zp  # the pipe axis, back from the end face
    ax.plot([c[2], back[2]], [c[0], back[0]], color="0.4", lw=0.6, ls="--")
    tip = c + 4 * zp
    ax.annotate(
        "", xy=(tip[2], tip[0]), xytext=(c[2], c[0]), arrowprops=dict(arrowstyle="->", color="k")
    )
    ax.text(tip[2] + 0.2, tip[0] - 0.9, "z_P", fontsize=8)
    ax.annotate(
        "", xy=(c[2] + 1.5, 0), xytext=(c[2] + 1.5, c[0]), arrowprops=dict(arrowstyle="<->", lw=0.7)
    )
    ax.text(c[2] + 2.4, c[0] / 2 - 0.3, "x", fontsize=9)
    ax.plot([c[2], c[2] + 9], [c[0], c[0]], color="0.4", lw=0.6)
    ax.text(c[2] + 7.0, c[0] + 0.55, "θ", fontsize=9)
    ax.text(-0.3, 11.0, "fitting", fontsize=8)
    ax.text(11.5, -3.3, "bore axis (z_H)", fontsize=7, color="0.4")
    ax.set_title(
        "first touch: the leading (upper) rim point\nlies on the entry-face plane z_H = 0",
        fontsize=9,
    )
    ax.set_xlim(12, -6)
    ax.set_ylim(-4, 12)
    ax.set_aspect("equal")
    ax.set_xlabel("z_H (mm)")
    ax.set_ylabel("x_H (mm)")


def _speeds(ax, sc):
    p = ActionParams(1.2, 12.0, 0.0)
    for profile, ls in (("trapezoid", "-"), ("quintic", "--")):
        path = plan_insertion(p, sc, dataclasses.replace(default_timing(), profile=profile))
        t = np.linspace(0, path.duration, 2000)
        v, w = path.velocity_at(t)
        ax.plot(
            t,
            np.linalg.norm(v, axis=1) * 1e3,
            ls=ls,
            color="tab:blue",
            label=f"|v| end face, mm/s ({profile})",
        )
        ax.plot(
            t,
            np.degrees(np.linalg.norm(w, axis=1)),
            ls=ls,
            color="tab:orange",
            label=f"|ω|, deg/s ({profile})",
        )
        for tb in path.segment_times[1:-1]:
            ax.axvline(tb, color="0.7", lw=0.5, ls=ls)
    ax.set_xlabel("t (s)")
    ax.set_title("x=1.2, θ=12, φ=0: speeds (default limits)", fontsize=9)
    ax.legend(fontsize=6.5, loc="upper right")


def main() -> None:
    sc = load_scenario()
    fig, axes = plt.subplots(2, 3, figsize=(15, 9.5))
    for ax, p in zip([axes[0, 0], axes[0, 1], axes[1, 0], axes[1, 1]], SETS):
        _panel(ax, p, sc)
    axes[0, 0].legend(fontsize=7, loc="upper left")
    _touch_zoom(axes[0, 2], sc)
    _speeds(axes[1, 2], sc)
    fig.suptitle(
        "pih_drake insertion path: pipe end-face frame P in the hole frame H "
        "(fitting in brass, bore r 6.4 mm, pipe r 6 mm)",
        fontsize=11,
    )
    fig.tight_layout()
    fig.savefig(OUT, dpi=110)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
