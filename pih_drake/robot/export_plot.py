"""The path plot of an export (insertion.png): a dry look at what the robot will do.

Three panels: the TCP path in the base frame (side and top views, the three movements in
their colours, the hole marked), the joint angles over time and the joint speeds over time
(movement boundaries marked, the arm's speed limit noted). Imports matplotlib when called.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

SEGMENT_COLOURS = ("tab:blue", "tab:orange", "tab:green")


def plot_export(ex, out: str | Path) -> Path:
    """Draw ``ex`` (an ``export.InsertionExport``) into the PNG ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, q, qd = ex.joints.times, ex.joints.q, ex.joints.qd
    p_mm = ex.joints.X_BT[:, :3, 3] * 1e3
    hole_mm = ex.scenario.X_BH[:3, 3] * 1e3
    seg = ex.path.segment_index(t)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    c_mm = ex.path.poses_at(t)[:, :3, 3] * 1e3  # pipe end-face centre in H
    panels = (
        (
            axes[0][0],
            p_mm[:, 0],
            p_mm[:, 2],
            "x_B",
            "z_B",
            f"TCP in the {ex.kin.model} base (side)",
        ),
        (
            axes[0][1],
            -c_mm[:, 2],
            c_mm[:, 0],
            "-z_H (into the bore)",
            "x_H (up)",
            "pipe end-face centre in the hole frame",
        ),
    )
    for ax, x, y, xl, yl, title in panels:
        for k, (name, _, _) in enumerate(ex.path.segments):
            m = seg == k
            ax.plot(x[m], y[m], ".-", ms=2, color=SEGMENT_COLOURS[k], label=f"{k + 1} {name}")
        ax.set_xlabel(f"{xl} (mm)")
        ax.set_ylabel(f"{yl} (mm)")
        ax.set_title(title, fontsize=10)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes[0][0].plot(hole_mm[0], hole_mm[2], "k+", ms=12, label="hole H")
    r_b = ex.scenario.fitting.bore_radius_m * 1e3
    depth = ex.scenario.fitting.bore_depth_m * 1e3
    axes[0][1].plot(
        [-5, 0, 0, depth, depth, 0, 0, -5],
        [r_b + 8, r_b + 8, r_b, r_b, -r_b, -r_b, -r_b - 8, -r_b - 8],
        "k-",
        lw=1,
        label="bore",
    )
    axes[0][0].legend(fontsize=8)
    for ax, y, label in (
        (axes[1][0], np.degrees(q), "joint angle (deg)"),
        (axes[1][1], np.degrees(qd), "joint speed (deg/s)"),
    ):
        for j in range(6):
            ax.plot(t, y[:, j], label=f"q{j + 1}")
        for k, (_, a, b) in enumerate(ex.path.segments):
            ax.axvspan(a, b, color=SEGMENT_COLOURS[k], alpha=0.08)
            ax.axvline(a, color="0.5", lw=0.6)
        ax.set_xlabel("time (s)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[1][0].legend(fontsize=8, ncol=3)
    vmax = np.degrees(ex.kin.velocity.min())
    axes[1][1].set_title(
        f"largest |speed| {np.degrees(np.abs(qd).max()):.0f} deg/s (limit {vmax:.0f} deg/s)",
        fontsize=10,
    )
    p = ex.params
    fig.suptitle(
        f"x={p.x_mm:g} mm, theta={p.theta_deg:g} deg, phi={p.phi_deg:g} deg, y={p.y_mm:g} mm: "
        f"{ex.path.duration:.2f} s at {ex.rate_hz:g} Hz ({ex.kin.model})"
    )
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out, dpi=90, format="png")
    plt.close(fig)
    return out
