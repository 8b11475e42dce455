"""The cell's contact model against the classical quasi-static theory (benchmarks.lib.quasistatic_model).

    PYTHONPATH=. nice -n 10 python -m benchmarks.quasistatic [--quick] [--report]

A Drake rig with the cell's contact settings: the pipe and the fitting are the cell's own
models (pih_drake.cell.models, from models/default_scenario.yaml: radii, 64-gon bore,
hydroelastic modulus, resolution hint, margin, Hunt-Crossley dissipation, plant time step and
discrete approximation), with the friction set per case and the bore made deeper (40 mm
instead of 20 mm) so that small tilts reach two-point contact. The fitting is welded (rigid,
fixed). The pipe hangs on a compliant support: a driver slide along the hole axis (PD-driven
at ``--speed``, stiffness 1e5 N/m), then a lateral slide (spring K_x) and a hinge (spring
K_theta) whose axis passes through the compliance centre, L behind the end face on the pipe
axis. Gravity is off. The springs are relaxed at the start: tilt theta0, the tip's corner
0.05 mm from the bore wall on the side the tip points to, the deepest point 0.5 mm above the
entry face.

Two simulated variants per case (``VARIANTS``): the cell's settings (models/default_scenario.yaml
as it is), and the first releases' contact named explicitly, "margins 0.1 mm at 2 ms" (margin
1e-4 m on both parts, plant step 0.002 s); ``--margin M`` simulates only margin M at the cell's
step instead. The theory is
given twice: with the nominal sizes and "as meshed" (the bore polygon's and Drake's pipe
mesh's sizes in the tilt plane, measured from the built geometry).

Per case it records, every time step: the tip-centre depth, the tilt, the insertion force
(axial contact force) and the contact surface's force-carrying regions, clustered along the
bore axis (two regions = two-point contact). It prints the closed-form numbers, the table of
predicted against simulated events per case (one- and two-point onset, tilt at onset,
insertion force, stall), the insertion force at 25 mm against the theory per case and how far
the contacts sink past the rigid geometry; caches each case as JSON under
benchmarks/results/quasistatic/, keyed by a digest of the rig's whole resolved scenario and
rig constants (a changed default or variant simulates afresh; delete the folder to re-run
anyway); and (full sweep at
the default speed only) writes docs/quasistatic.json (the table, and curves of the figure
cases) and the figures docs/quasistatic_force.png and docs/quasistatic_two_point.png.
``--report`` rebuilds the printout and figures from docs/quasistatic.json without Drake.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.lib import quasistatic_model as qs
from pih_drake.cell.scenario import PartContact, Scenario, load_scenario, welded
from pih_drake.config import to_dict

ROOT = Path(__file__).resolve().parent.parent
CACHE = ROOT / "benchmarks" / "results" / "quasistatic"
DOCS = ROOT / "docs"
SUMMARY = DOCS / "quasistatic.json"

K_X_N_M = 1.0e4
K_THETA_NM_RAD = 10.0
K_DRIVE_N_M = 1.0e5
BORE_DEPTH_M = 0.040
WALL_GAP_M = 0.05e-3
START_ABOVE_M = 0.5e-3
END_TIP_DEPTH_M = 0.030
STOP_FORCE_N = 400.0
#: Force a contact region must carry to count (N): the margin forms force-free regions.
REGION_FORCE_N = 0.2
#: Gap along the bore axis (m) that separates two contact regions.
REGION_GAP_M = 1.0e-3

#: Cases drawn in docs/quasistatic_force.png (theta0 deg, mu, L mm); only these keep their
#: curves in docs/quasistatic.json.
FIGURE_CASES = [
    (5.0, 0.3, 0.0, "wall"),
    (8.0, 0.3, 0.0, "wall"),
    (5.0, 0.3, 50.0, "wall"),
    (12.0, 0.5, 0.0, "wall"),
    (3.0, 0.3, 0.0, "centre"),
]
RIG_R_M = 0.006  # the default pipe radius (checked against the scenario in Rig)
THETAS_DEG = (3.0, 5.0, 8.0, 12.0, 16.0)
MUS = (0.1, 0.3, 0.5)
LS_M = (0.0, 0.05)
QUICK = [(8.0, 0.3, 0.0, "wall"), (12.0, 0.5, 0.0, "wall"), (5.0, 0.3, 0.05, "wall")]
#: Starts with the tip centred on the bore axis: a long one-point phase (the edge pushes the
#: tip across the clearance) before two-point contact.
CENTRED = [(3.0, 0.3, 0.0, "centre"), (5.0, 0.3, 0.0, "centre"), (5.0, 0.3, 0.05, "centre")]
#: Start names: the tip's low corner WALL_GAP_M from the wall, or the tip centre on the axis.
STARTS = ("wall", "centre")


def rig_scenario(
    mu: float,
    margin_m: float | None = None,
    time_step_s: float | None = None,
    resolution_hint_m: float | None = None,
) -> Scenario:
    """The default scenario with friction mu on both parts and the rig's deeper bore
    (and, if given, another hydroelastic margin on both parts, another plant step and another
    resolution hint of the pipe)."""
    s = welded(load_scenario())  # the rig holds the pipe itself; the cache digest stays

    def with_mu(c: PartContact) -> PartContact:
        c = dataclasses.replace(c, mu_static=mu, mu_dynamic=mu)
        return c if margin_m is None else dataclasses.replace(c, margin_m=margin_m)

    pipe = with_mu(s.contact.pipe)
    if resolution_hint_m is not None:
        pipe = dataclasses.replace(pipe, resolution_hint_m=resolution_hint_m)
    contact = dataclasses.replace(s.contact, pipe=pipe, fitting=with_mu(s.contact.fitting))
    fitting = dataclasses.replace(s.fitting, bore_depth_m=BORE_DEPTH_M)
    sim = s.sim if time_step_s is None else dataclasses.replace(s.sim, time_step_s=time_step_s)
    return dataclasses.replace(s, contact=contact, fitting=fitting, sim=sim)


class Rig:
    """The Drake rig for one friction coefficient (friction is a model property: one build
    per mu; the compliance centre, the rest tilt and the rest lateral position are context
    parameters, set per case)."""

    def __init__(
        self,
        mu: float,
        speed_m_s: float,
        margin_m: float | None = None,
        time_step_s: float | None = None,
        resolution_hint_m: float | None = None,
    ) -> None:
        import pydrake.all as d

        from pih_drake.cell.models import part_model_texts

        self.d = d
        self.mu, self.speed = mu, speed_m_s
        s = self.scenario = rig_scenario(mu, margin_m, time_step_s, resolution_hint_m)
        self.r, self.R = s.pipe.radius_m, s.fitting.bore_radius_m
        assert self.r == RIG_R_M, "the rig's analysis assumes the default pipe radius"
        tmp = Path(tempfile.mkdtemp(prefix="pih_quasistatic_"))
        for name, text in part_model_texts(s).items():
            (tmp / name).write_text(text)
        builder = d.DiagramBuilder()
        cfg = d.MultibodyPlantConfig(
            time_step=s.sim.time_step_s,
            discrete_contact_approximation=s.contact.discrete_approximation,
            contact_model=s.contact.model,
        )
        plant, _ = d.AddMultibodyPlant(cfg, builder)
        parser = d.Parser(plant)
        parser.SetStrictParsing()
        (fit_inst,) = parser.AddModels(str(tmp / "brass_fitting.sdf"))
        (pipe_inst,) = parser.AddModels(str(tmp / "pipe.sdf"))
        W = plant.world_frame()
        plant.WeldFrames(W, plant.GetFrameByName("fitting", fit_inst))  # H = W
        pipe = plant.GetBodyByName("pipe", pipe_inst)
        rig = plant.AddModelInstance("support")
        box = d.SpatialInertia.SolidBoxWithMass(0.05, 0.02, 0.02, 0.02)
        cz = plant.AddRigidBody("carriage_z", rig, box)
        cx = plant.AddRigidBody("carriage_x", rig, box)
        self.drive = plant.AddJoint(d.PrismaticJoint("drive", W, cz.body_frame(), [0, 0, 1]))
        self.rest_x = plant.AddFrame(
            d.FixedOffsetFrame("lateral_rest", cz.body_frame(), d.RigidTransform())
        )
        self.lateral = plant.AddJoint(
            d.PrismaticJoint("lateral", self.rest_x, cx.body_frame(), [1, 0, 0], damping=40.0)
        )
        plant.AddForceElement(d.PrismaticSpring(self.lateral, 0.0, K_X_N_M))
        # Hinge: at zero tilt the pipe frame is R_HP = diag(1, -1, -1) (end face into the bore);
        # axis -y of that frame = +y_H, so the angle is the tilt theta (tip towards -x_H).
        parent = plant.AddFrame(
            d.FixedOffsetFrame(
                "hinge_parent",
                cx.body_frame(),
                d.RigidTransform(d.RotationMatrix.MakeXRotation(math.pi)),
            )
        )
        self.centre = plant.AddFrame(
            d.FixedOffsetFrame("compliance_centre", pipe.body_frame(), d.RigidTransform())
        )
        self.tilt = plant.AddJoint(
            d.RevoluteJoint("tilt", parent, self.centre, [0, -1, 0], damping=0.05)
        )
        self.tilt_spring = plant.AddForceElement(d.RevoluteSpring(self.tilt, 0.0, K_THETA_NM_RAD))
        act = plant.AddJointActuator("drive", self.drive)
        act.set_controller_gains(
            d.PdControllerGains(p=K_DRIVE_N_M, d=2 * math.sqrt(K_DRIVE_N_M * 0.2))
        )
        plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
        plant.Finalize()
        self.source = builder.AddSystem(
            d.TrajectorySource(d.PiecewisePolynomial(np.zeros((1, 1))), output_derivative_order=1)
        )
        builder.Connect(self.source.get_output_port(), plant.get_desired_state_input_port(rig))
        self.plant, self.pipe = plant, pipe
        self.pipe_geometries = set(plant.GetCollisionGeometriesForBody(pipe))
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.pristine = self.context.Clone()
        self.sim = d.Simulator(self.diagram, self.context)

    def pipe_mesh_radii(self) -> tuple[float, float, int]:
        """(+x, -x) extent of Drake's pipe volume mesh at zero tilt, less the margin (the
        mesh is inflated by it), and its side count: the as-meshed section radii."""
        sg = next(x for x in self.diagram.GetSystems() if isinstance(x, self.d.SceneGraph))
        (gid,) = self.pipe_geometries
        mesh = sg.model_inspector().maybe_get_hydroelastic_mesh(gid)
        v = np.array([mesh.vertex(i) for i in range(mesh.num_vertices())])
        rho = np.hypot(v[:, 0], v[:, 1])
        sides = len(
            np.unique(
                np.round(np.arctan2(v[rho > rho.max() - 1e-9, 1], v[rho > rho.max() - 1e-9, 0]), 6)
            )
        )
        m = self.scenario.contact.pipe.margin_m
        # pipe frame x_P = x_H at zero tilt (the hinge turns about y), so these are the +-x_H sides
        return float(v[:, 0].max() - m), float(-v[:, 0].min() - m), sides

    def run(self, theta0_deg: float, L_m: float, start: str = "wall") -> dict:
        """Push one case; returns per-step arrays (lists) and the stop reason."""
        d, plant = self.d, self.plant
        ctx = self.context
        ctx.SetTimeStateAndParametersFrom(self.pristine)
        pc = plant.GetMyMutableContextFromRoot(ctx)
        th0 = math.radians(theta0_deg)
        if start not in STARTS:
            raise ValueError(f"start must be one of {STARTS}, got {start!r}")
        x_t0 = -self.R + self.r * math.cos(th0) + WALL_GAP_M if start == "wall" else 0.0
        x_c0 = x_t0 + L_m * math.sin(th0)
        z_t0 = -self.r * math.sin(th0) - START_ABOVE_M  # depth of the tip centre
        z_c0 = z_t0 - L_m * math.cos(th0)
        self.centre.SetPoseInParentFrame(pc, d.RigidTransform([0.0, 0.0, -L_m]))
        self.rest_x.SetPoseInParentFrame(pc, d.RigidTransform([x_c0, 0.0, 0.0]))
        self.tilt_spring.SetNominalAngle(pc, th0)
        self.drive.set_translation(pc, -z_c0)
        self.lateral.set_translation(pc, 0.0)
        self.tilt.set_angle(pc, th0)
        travel = END_TIP_DEPTH_M - z_t0 + STOP_FORCE_N / K_DRIVE_N_M
        T = travel / self.speed
        self.source.UpdateTrajectory(
            d.PiecewisePolynomial.FirstOrderHold([0.0, T], np.array([[-z_c0, -z_c0 - travel]]))
        )
        dt = self.scenario.sim.time_step_s
        self.sim.Initialize()
        rec = {k: [] for k in ("t", "z_tip", "theta", "x_c", "Fz", "Fx", "n_regions", "fA", "fB")}
        reason, t, wall0 = "end", 0.0, time.perf_counter()
        for step in range(1, int(T / dt) + 1):
            t = step * dt
            self.sim.AdvanceTo(t)
            X = self.pipe.EvalPoseInWorld(pc)
            F, regions = self._contact(pc)
            rec["t"].append(t)
            rec["z_tip"].append(-X.translation()[2])
            rec["theta"].append(self.tilt.get_angle(pc))
            rec["x_c"].append(x_c0 + self.lateral.get_translation(pc))
            rec["Fz"].append(F[2])
            rec["Fx"].append(F[0])
            rec["n_regions"].append(len(regions))
            rec["fA"].append(sum(f for x, f in regions if x < 0))
            rec["fB"].append(sum(f for x, f in regions if x >= 0))
            if not np.isfinite(F).all():
                reason = "sim_error"
                break
            if F[2] > STOP_FORCE_N:
                reason = "force_stop"
                break
            if rec["z_tip"][-1] >= END_TIP_DEPTH_M:
                break
        s = self.scenario
        rec.update(
            reason=reason,
            wall_s=time.perf_counter() - wall0,
            sim_s=t,
            theta0_deg=theta0_deg,
            L_m=L_m,
            start=start,
            mu=self.mu,
            x_t0_m=x_t0,
            z_c0_m=z_c0,
            speed_m_s=self.speed,
            margin_m=s.contact.pipe.margin_m,
            time_step_s=dt,
        )
        return rec

    def _contact(self, pc) -> tuple[np.ndarray, list[tuple[float, float]]]:
        """Total contact force on the pipe (H = W) and the force-carrying regions:
        (force-weighted lateral x of the region, its normal-force magnitude)."""
        cr = self.plant.get_contact_results_output_port().Eval(pc)
        F = np.zeros(3)
        regions: list[tuple[float, float]] = []
        for i in range(cr.num_hydroelastic_contacts()):
            info = cr.hydroelastic_contact_info(i)
            f = info.F_Ac_W().translational()
            # F_Ac_W acts on the body of geometry M; make it the force on the pipe.
            surf = info.contact_surface()
            sign = 1.0 if surf.id_M() in self.pipe_geometries else -1.0
            F += sign * f
            regions += _regions(surf)
        for i in range(cr.num_point_pair_contacts()):
            F += np.asarray(cr.point_pair_contact_info(i).contact_force())  # fallback, none seen
        return F, regions


def _regions(surf) -> list[tuple[float, float]]:
    """Cluster the contact surface's faces with positive pressure along the bore axis (gaps
    > REGION_GAP_M split regions); keep regions whose normal force exceeds REGION_FORCE_N."""
    n = surf.num_faces()
    if n == 0:
        return []
    field = surf.tri_e_MN() if surf.is_triangle() else surf.poly_e_MN()
    rows = []
    for j in range(n):
        c = surf.centroid(j)
        p = field.EvaluateCartesian(j, c)
        if p > 0:
            rows.append((c[2], c[0], p * surf.area(j) * np.asarray(surf.face_normal(j))))
    if not rows:
        return []
    rows.sort(key=lambda r: r[0])
    groups, cur = [], [rows[0]]
    for row in rows[1:]:
        if row[0] - cur[-1][0] > REGION_GAP_M:
            groups.append(cur)
            cur = []
        cur.append(row)
    groups.append(cur)
    out = []
    for g in groups:
        fv = sum(r[2] for r in g)
        mag = float(np.linalg.norm(fv))
        if mag > REGION_FORCE_N:
            w = np.array([np.linalg.norm(r[2]) for r in g])
            out.append((float(np.dot(w, [r[1] for r in g]) / w.sum()), mag))
    return out


# --- analysis --------------------------------------------------------------------------------


def predict(case: dict, mesh: dict | None = None) -> dict:
    """The theory's trajectory for a recorded case (same start, same rig numbers).

    With ``mesh`` (``as_meshed``): the bore and pipe as Drake meshes them (the bore's 64-gon
    has vertices on +-x, the pipe's polygon a vertex on +x and a flat on -x), i.e. a peg of
    diameter r_plus + r_minus whose axis sits (r_plus - r_minus) / 2 towards +x.
    """
    s = rig_scenario(case["mu"])
    d, D, x_t0 = 2 * s.pipe.radius_m, 2 * s.fitting.bore_radius_m, case["x_t0_m"]
    if mesh is not None:
        d, D = mesh["r_plus_m"] + mesh["r_minus_m"], mesh["D_m"]
        x_t0 += (mesh["r_plus_m"] - mesh["r_minus_m"]) / 2
    rig = qs.Rig(d, D, K_X_N_M, K_THETA_NM_RAD, case["L_m"], case["mu"])
    zc = np.arange(case["z_c0_m"], case["z_c0_m"] + END_TIP_DEPTH_M + 0.002, 5e-6)
    # The sliding branch (a wedge-prone onset is flagged, not frozen: rigid statics admit both).
    tr = qs.trajectory(rig, math.radians(case["theta0_deg"]), x_t0, zc, stop_at_wedge=False)
    keep = tr["z_tip_m"] <= END_TIP_DEPTH_M + 1e-9
    tr = {k: v[keep] for k, v in tr.items()}
    ev = qs.events(tr)
    if not ev["stall"] and qs.wedging_possible(ev["l_two_point_m"], rig.mu, rig.peg_diameter_m):
        ev["stall"] = "wedge possible"
    return dict(rig=rig, traj=tr, events=ev)


def sim_events(rec: dict) -> dict:
    """Simulated counterparts of qs.events: first depth with a force-carrying region, first
    depth with two regions (both sides), tilt there, and whether the push stalled."""
    z = np.asarray(rec["z_tip"])
    n = np.asarray(rec["n_regions"])
    fa, fb = np.asarray(rec["fA"]), np.asarray(rec["fB"])
    i1 = np.flatnonzero(n >= 1)
    i2 = np.flatnonzero((n >= 2) & (fa > 0) & (fb > 0))
    stalled = rec["reason"] == "force_stop"
    return dict(
        one_point_depth_m=float(z[i1[0]]) if len(i1) else np.nan,
        two_point_depth_m=float(z[i2[0]]) if len(i2) else np.nan,
        theta_two_point_rad=float(rec["theta"][i2[0]]) if len(i2) else np.nan,
        stall=stalled,
        final_depth_m=float(z[-1]),
        peak_Fz_N=float(np.max(rec["Fz"])),
    )


def force_at(z: np.ndarray, F: np.ndarray, depth: float) -> float:
    """Insertion force at a tip depth (mean over +-0.25 mm; nan outside the data)."""
    m = np.abs(z - depth) <= 0.25e-3
    return float(np.mean(F[m])) if m.any() else np.nan


def overlaps(rec: dict, mesh: dict, depths_mm=(12.0, 20.0)) -> list[dict]:
    """How far the simulated pipe sinks past the rigid geometry at both contacts (um): the
    tip's corner beyond the bore wall (A) and the entry edge inside the pipe's side (B), from
    the recorded pose, against the as-meshed bore and the nominal pipe radius."""
    z, th, xc = (np.asarray(rec[k]) for k in ("z_tip", "theta", "x_c"))
    R, r, out = mesh["D_m"] / 2, RIG_R_M, []
    for depth in depths_mm:
        i = int(np.argmin(np.abs(z - depth * 1e-3)))
        if abs(z[i] - depth * 1e-3) > 0.1e-3:
            continue
        s, k = math.sin(th[i]), math.cos(th[i])
        x_t = xc[i] - rec["L_m"] * s
        length = (z[i] + r * s) / k
        out.append(
            dict(
                depth_mm=depth,
                A_um=round((R - (r * k - x_t)) * -1e6, 1),
                B_um=round((x_t + r * k + length * s - R) * 1e6, 1),
                fA_N=round(rec["fA"][i], 1),
                fB_N=round(rec["fB"][i], 1),
            )
        )
    return out


def _pred_row(pe: dict, tr: dict, z_probe: list[float], fin) -> dict:
    return dict(
        one_mm=fin(pe["one_point_depth_m"] * 1e3),
        two_mm=fin(pe["two_point_depth_m"] * 1e3),
        theta2_deg=fin(math.degrees(pe["theta_two_point_rad"])),
        l2_mm=fin(pe["l_two_point_m"] * 1e3),
        stall=pe["stall"],
        Fz_probe_N=[fin(force_at(tr["z_tip_m"], tr["Fz_N"], zz)) for zz in z_probe],
    )


def summarise(rec: dict, mesh: dict) -> dict:
    """One case: the theory (nominal and as-meshed) against the simulation, and curves."""
    p, pm = predict(rec), predict(rec, mesh)
    pe, se = p["events"], sim_events(rec)
    tr = p["traj"]
    z_s, F_s = np.asarray(rec["z_tip"]), np.asarray(rec["Fz"])
    # Compare the insertion force mid-way through the predicted one-point phase, 2 mm past
    # the predicted two-point onset, and at 25 mm.
    z_probe = [
        (pe["one_point_depth_m"] + pe["two_point_depth_m"]) / 2,
        pe["two_point_depth_m"] + 2e-3,
        0.025,
    ]
    fs = [force_at(z_s, F_s, zz) for zz in z_probe]
    idx = np.linspace(0, len(z_s) - 1, min(len(z_s), 250)).astype(int)
    idp = np.linspace(0, len(tr["z_tip_m"]) - 1, 250).astype(int)
    fin = lambda v: None if not np.isfinite(v) else float(v)  # noqa: E731
    return dict(
        start=rec.get("start", "wall"),
        theta0_deg=rec["theta0_deg"],
        mu=rec["mu"],
        L_mm=rec["L_m"] * 1e3,
        pred=_pred_row(pe, tr, z_probe, fin),
        pred_mesh=_pred_row(pm["events"], pm["traj"], z_probe, fin),
        sim=dict(
            one_mm=fin(se["one_point_depth_m"] * 1e3),
            two_mm=fin(se["two_point_depth_m"] * 1e3),
            theta2_deg=fin(math.degrees(se["theta_two_point_rad"])),
            stall=se["stall"],
            final_mm=se["final_depth_m"] * 1e3,
            peak_Fz_N=se["peak_Fz_N"],
            Fz_probe_N=[fin(v) for v in fs],
        ),
        probe_mm=[fin(v * 1e3) for v in z_probe],
        overlap=overlaps(rec, mesh),
        wall_s=rec["wall_s"],
        sim_s=rec["sim_s"],
        curve_sim=dict(
            z_mm=[round(float(v) * 1e3, 4) for v in z_s[idx]],
            Fz_N=[round(float(v), 3) for v in F_s[idx]],
            theta_deg=[round(math.degrees(rec["theta"][i]), 4) for i in idx],
        ),
        curve_pred=dict(
            z_mm=[round(float(v) * 1e3, 4) for v in tr["z_tip_m"][idp]],
            Fz_N=[fin(round(float(v), 3)) for v in tr["Fz_N"][idp]],
            theta_deg=[round(math.degrees(v), 4) for v in tr["theta_rad"][idp]],
        ),
        curve_pred_mesh=dict(
            z_mm=[round(float(v) * 1e3, 4) for v in pm["traj"]["z_tip_m"][idp]],
            Fz_N=[fin(round(float(v), 3)) for v in pm["traj"]["Fz_N"][idp]],
        ),
    )


def _f(v, fmt="{:.2f}") -> str:
    return "-" if v is None else fmt.format(v)


def _stall(sim: dict) -> str:
    return f"stalled {sim['final_mm']:.2f}" if sim["stall"] else "no"


#: Issue 23's target: the insertion force at 25 mm within this fraction of the theory.
FZ25_TOLERANCE = 0.06


def fz25_deviation(sim_N: float | None, theory_N: float | None) -> float | None:
    """Relative deviation of the simulated force at 25 mm from the theory's, or ``None``
    where the theory does not apply (it jams: no finite force at 25 mm)."""
    if theory_N is None:
        return None
    if sim_N is None:
        return math.inf  # the run stalled where the theory slides on: not met
    return sim_N / theory_N - 1.0


def fz25_table(variants: dict[str, list[dict]]) -> str:
    """Markdown table: per case, the force at 25 mm of the theory (nominal / as meshed) and of
    each variant with its deviation from both, and whether the target is met; then, per
    variant, how many of the cases where the theory applies meet it."""
    names = list(variants)
    head = (
        "| start | theta0 deg | mu | L mm | theory / as meshed N | "
        + " | ".join(f"Drake {n}: N (vs theory / as meshed) | within +-6 %" for n in names)
        + " |\n| --- | --- | --- | --- | --- |"
        + " --- | --- |" * len(names)
    )
    lines = [head]
    met = {n: [0, 0] for n in names}  # per variant: cases meeting both, cases the theory applies
    for i, r in enumerate(variants[names[0]]):
        p, pm = r["pred"]["Fz_probe_N"][2], r["pred_mesh"]["Fz_probe_N"][2]
        cells = []
        for n in names:
            f = variants[n][i]["sim"]["Fz_probe_N"][2]
            dev = [fz25_deviation(f, p), fz25_deviation(f, pm)]
            if dev[0] is None:
                cells.append(f"{_f(f, '{:.1f}')} | theory jams")
                continue
            ok = [abs(x) <= FZ25_TOLERANCE for x in dev]
            met[n][1] += 1
            met[n][0] += all(ok)
            devs = " / ".join("stalled" if math.isinf(x) else f"{x * 100:+.1f} %" for x in dev)
            verdict = {(True, True): "yes", (False, False): "**no**"}.get(
                tuple(ok), "as meshed only" if ok[1] else "nominal only"
            )
            cells.append(f"{_f(f, '{:.1f}')} ({devs}) | {verdict}")
        lines.append(
            f"| {r['start']} | {r['theta0_deg']:g} | {r['mu']:g} | {r['L_mm']:g} "
            f"| {_f(p, '{:.1f}')} / {_f(pm, '{:.1f}')} | " + " | ".join(cells) + " |"
        )
    for n, (k, m) in met.items():
        lines.append(
            f"Drake {n}: Fz at 25 mm within +-{FZ25_TOLERANCE * 100:g} % of both the nominal and "
            f"the as-meshed theory in {k} of the {m} cases where the theory applies"
        )
    return "\n".join(lines)


def table(variants: dict[str, list[dict]]) -> str:
    """Markdown table: per case, theory / each simulated variant."""
    names = list(variants)
    sims = " / ".join(f"Drake {n}" for n in names)
    head = (
        f"| start | theta0 deg | mu | L mm | one-point depth mm (theory / as meshed / {sims}) "
        "| Fz mid one-point N | two-point depth mm | tilt at two-point deg "
        "| Fz 2 mm past two-point N | Fz at 25 mm N | stall (depth mm) |\n"
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    )
    lines = [head]
    for i, r in enumerate(variants[names[0]]):
        p, pm = r["pred"], r["pred_mesh"]
        ss = [variants[n][i]["sim"] for n in names]

        def cell(key, fmt="{:.2f}", idx=None, dicts=(p, pm, *ss)):
            return " / ".join(_f(d[key] if idx is None else d[key][idx], fmt) for d in dicts)

        lines.append(
            f"| {r['start']} | {r['theta0_deg']:g} | {r['mu']:g} | {r['L_mm']:g} | {cell('one_mm')} "
            f"| {cell('Fz_probe_N', '{:.1f}', 0)} | {cell('two_mm')} | {cell('theta2_deg')} "
            f"| {cell('Fz_probe_N', '{:.1f}', 1)} | {cell('Fz_probe_N', '{:.1f}', 2)} "
            f"| {p['stall'] or 'no'} / {pm['stall'] or 'no'} / "
            + " / ".join(_stall(x) for x in ss)
            + " |"
        )
    return "\n".join(lines)


def figures(variants: dict[str, list[dict]]) -> list[Path]:
    """docs/quasistatic_force.png (force against depth, a few cases) and
    docs/quasistatic_two_point.png (two-point onset depth against the initial tilt)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(variants)
    rows = variants[names[0]]
    picks = FIGURE_CASES
    sel = [i for key in picks for i, r in enumerate(rows) if case_key(r) == key]
    fig, axes = plt.subplots(1, len(sel), figsize=(3.6 * len(sel), 3.3), squeeze=False)
    for ax, i in zip(axes[0], sel):
        r = rows[i]
        cp = r["curve_pred"]
        ax.plot(cp["z_mm"], [np.nan if v is None else v for v in cp["Fz_N"]], "k-", label="theory")
        cm = r["curve_pred_mesh"]
        ax.plot(
            cm["z_mm"],
            [np.nan if v is None else v for v in cm["Fz_N"]],
            "k--",
            lw=0.8,
            label="theory, as meshed",
        )
        for j, n in enumerate(names):
            cs = variants[n][i]["curve_sim"]
            ax.plot(cs["z_mm"], cs["Fz_N"], f"C{j + 1}-", lw=1, label=f"Drake, {n}")
        ax.set_title(
            f"{r['start']}: theta0 {r['theta0_deg']:g} deg, mu {r['mu']:g}, L {r['L_mm']:g} mm",
            fontsize=9,
        )
        ax.set_xlabel("tip depth (mm)")
        ax.set_xlim(0, 30)
        top = max(
            [v for v in cp["Fz_N"] if v is not None]
            + [max(variants[n][i]["curve_sim"]["Fz_N"]) for n in names]
        )
        ax.set_ylim(-2, 1.1 * top)
    axes[0][0].set_ylabel("insertion force (N)")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    out = [DOCS / "quasistatic_force.png", DOCS / "quasistatic_two_point.png"]
    fig.savefig(out[0], dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5.8, 3.9))
    th = np.radians(np.linspace(2.5, 20.0, 200))
    s = rig_scenario(0.3)
    d, D = 2 * s.pipe.radius_m, 2 * s.fitting.bore_radius_m
    ax.plot(
        np.degrees(th),
        qs.tip_depth_from_length(d / 2, qs.two_point_length(d, D, th), th) * 1e3,
        "k-",
        lw=0.8,
        label="rigid geometry (tilt kept)",
    )
    ax.plot(
        np.degrees(th),
        qs.two_point_length_small_angle(d, D, th) * 1e3,
        "k--",
        lw=0.8,
        label="small angle 2c / theta",
    )
    for j, n in enumerate(names):
        rr = [r for r in variants[n] if r["mu"] == 0.3 and r["start"] == "wall"]
        val = [np.nan if r["sim"]["two_mm"] is None else r["sim"]["two_mm"] for r in rr]
        ax.plot(
            [r["theta0_deg"] + 0.15 * (j + 1) for r in rr],
            val,
            "os"[j % 2],
            color=f"C{j + 1}",
            ms=4,
            label=f"Drake, {n} (mu 0.3, both L)",
        )
    pred = [r for r in rows if r["mu"] == 0.3 and r["start"] == "wall"]
    ax.plot(
        [r["theta0_deg"] for r in pred],
        [np.nan if r["pred"]["two_mm"] is None else r["pred"]["two_mm"] for r in pred],
        "k+",
        label="theory with compliance (mu 0.3)",
    )
    ax.set_xlabel("initial tilt theta0 (deg)")
    ax.set_ylabel("tip depth at two-point contact (mm)")
    ax.set_ylim(0, 25)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out[1], dpi=110)
    plt.close(fig)
    return out


def theory_lines() -> list[str]:
    """The closed-form numbers the docs quote: clearance, wedging ranges, jam lengths."""
    s = rig_scenario(0.3)
    d, D = 2 * s.pipe.radius_m, 2 * s.fitting.bore_radius_m
    out = [
        f"d {d * 1e3:g} mm, D {D * 1e3:g} mm, radial clearance c {(D - d) / 2 * 1e3:.2f} mm, "
        f"clearance ratio c* = (D - d) / D = {(D - d) / D:.4f}; min two-point length "
        f"sqrt(D^2 - d^2) = {math.sqrt(D * D - d * d) * 1e3:.3f} mm (at cos theta = d / D, "
        f"{math.degrees(math.acos(d / D)):.1f} deg); wedging needs mu > "
        f"sqrt(D^2 / d^2 - 1) = {math.sqrt(D * D / (d * d) - 1):.4f}"
    ]
    for mu in MUS:
        rng = qs.wedging_angle_range(d, D, mu)
        rtxt = (
            "none" if rng is None else f"{math.degrees(rng[0]):.2f}-{math.degrees(rng[1]):.1f} deg"
        )
        out.append(
            f"mu {mu:g}: wedging range (exact) {rtxt}; small-angle threshold (D - d) / (mu d) = "
            f"{math.degrees(qs.wedging_angle_small_angle(d, D, mu)):.2f} deg"
        )
    for th in THETAS_DEG:
        t = math.radians(th)
        l2 = qs.two_point_length(d, D, t)
        jl = " ".join(
            f"mu {mu:g}, L {L * 1e3:g}: {qs.jam_length(qs.Rig(d, D, K_X_N_M, K_THETA_NM_RAD, L, mu), t) * 1e3:.2f}"
            for L in LS_M
            for mu in MUS
        )
        out.append(
            f"theta {th:g} deg: l2 exact {l2 * 1e3:.2f} mm, small angle "
            f"{qs.two_point_length_small_angle(d, D, t) * 1e3:.2f} mm, tip depth "
            f"{qs.tip_depth_from_length(d / 2, l2, t) * 1e3:.2f} mm; l_jam mm: {jl}"
        )
    return out


def cases(quick: bool) -> list[tuple[float, float, float, str]]:
    """(theta0 deg, mu, L m, start) per case."""
    if quick:
        return QUICK
    return [(th, mu, L, "wall") for mu in MUS for L in LS_M for th in THETAS_DEG] + CENTRED


def case_key(r: dict) -> tuple[float, float, float, str]:
    """(theta0 deg, mu, L mm, start) of a summary row (FIGURE_CASES' form)."""
    return (r["theta0_deg"], r["mu"], r["L_mm"], r["start"])


def as_meshed() -> dict:
    """The section sizes Drake uses in the tilt plane: the bore polygon's vertex radius on
    +-x (cell_models' rings start at angle 0) and the pipe mesh's +x / -x extents."""
    s = rig_scenario(0.3, 0.0)
    r_plus, r_minus, sides = Rig(0.3, 0.005, 0.0).pipe_mesh_radii()
    D = 2 * s.fitting.bore_radius_m / math.cos(math.pi / s.fitting.bore_sides)
    return dict(D_m=D, r_plus_m=r_plus, r_minus_m=r_minus, pipe_sides=sides)


def rig_constants() -> dict:
    """The rig's own numbers (springs, start, end, stop), as docs/quasistatic.json records them."""
    return dict(
        K_x_N_m=K_X_N_M,
        K_theta_Nm_rad=K_THETA_NM_RAD,
        K_drive_N_m=K_DRIVE_N_M,
        bore_depth_m=BORE_DEPTH_M,
        wall_gap_m=WALL_GAP_M,
        start_above_m=START_ABOVE_M,
        end_tip_depth_m=END_TIP_DEPTH_M,
        stop_force_N=STOP_FORCE_N,
    )


@dataclasses.dataclass(frozen=True)
class Variant:
    """The contact settings of one simulated variant; ``None`` keeps the cell's value.

    Attributes:
        margin_m: hydroelastic margin on both parts (m).
        time_step_s: the plant's time step (s).
        resolution_hint_m: the pipe's mesh resolution hint (m).
    """

    margin_m: float | None = None
    time_step_s: float | None = None
    resolution_hint_m: float | None = None


#: Simulated variants: the cell's settings (models/default_scenario.yaml as it is), and the
#: first releases' contact, named explicitly so that it stays what it was after the default
#: changed.
VARIANTS = {
    "cell": Variant(),
    "margins 0.1 mm at 2 ms": Variant(margin_m=1.0e-4, time_step_s=0.002, resolution_hint_m=1e-3),
}


def settings_tag(v: Variant, mu: float) -> str:
    """Cache tag of a variant at friction mu: its margin and step, readable, and a digest of
    the rig's whole resolved scenario and rig constants, so that a case cached under other
    settings (a changed default) is never reused."""
    s = rig_scenario(mu, v.margin_m, v.time_step_s, v.resolution_hint_m)
    text = json.dumps(dict(scenario=to_dict(s), rig=rig_constants()), sort_keys=True, default=str)
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    return (
        f"m{s.contact.pipe.margin_m * 1e3:g}_{s.contact.fitting.margin_m * 1e3:g}"
        f"_dt{s.sim.time_step_s * 1e3:g}_{digest}"
    )


def variant_name(name: str, v: Variant) -> str:
    """The printed name of a variant: the cell's says its settings, which follow the default."""
    if name != "cell":
        return name
    s = rig_scenario(0.3, v.margin_m, v.time_step_s, v.resolution_hint_m)
    return f"cell (margins {s.contact.pipe.margin_m * 1e3:g} mm at {s.sim.time_step_s * 1e3:g} ms)"


def run_variant(name: str, v: Variant, quick: bool, speed: float, mesh: dict) -> list[dict]:
    """Simulate (or read from the cache) every case of one variant; its summary rows."""
    CACHE.mkdir(parents=True, exist_ok=True)
    rigs: dict[float, Rig] = {}
    rows = []
    for th, mu, L, start in cases(quick):
        suffix = "" if start == "wall" else f"_{start}"
        tag = settings_tag(v, mu)
        key = CACHE / f"{tag}_th{th:g}_mu{mu:g}_L{L * 1e3:g}_v{speed * 1e3:g}{suffix}.json"
        if key.is_file():
            rec = json.loads(key.read_text())
        else:
            if mu not in rigs:
                rigs[mu] = Rig(mu, speed, v.margin_m, v.time_step_s, v.resolution_hint_m)
            rec = rigs[mu].run(th, L, start)
            tmp = key.with_suffix(".tmp")
            tmp.write_text(json.dumps(rec))
            tmp.replace(key)  # a killed run leaves no half-written case
        r = summarise(rec, mesh)
        rows.append(r)
        print(
            f"{name}: {start} theta0 {th:4.1f} mu {mu:.1f} L {L * 1e3:4.1f}: two-point {_f(r['pred']['two_mm'])} / "
            f"{_f(r['sim']['two_mm'])} mm, {rec['reason']}, sim {rec['sim_s']:.2f} s, wall {rec['wall_s']:.1f} s",
            flush=True,
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m benchmarks.quasistatic", description=__doc__.split("\n")[0]
    )
    ap.add_argument("--quick", action="store_true", help="three cases only (a minute or two)")
    ap.add_argument(
        "--report", action="store_true", help="table and figures from docs/quasistatic.json"
    )
    ap.add_argument("--speed", type=float, default=0.005, help="driver speed, m/s (default 0.005)")
    ap.add_argument(
        "--margin",
        type=float,
        default=None,
        help="simulate only this hydroelastic margin (m, both parts) instead of the two variants",
    )
    a = ap.parse_args(argv)
    if not 0 < a.speed <= 0.05:
        print(f"--speed must be in (0, 0.05] m/s, got {a.speed!r}", file=sys.stderr)
        return 2
    if a.margin is not None and not 0 <= a.margin <= 0.001:
        print(f"--margin must be in [0, 0.001] m, got {a.margin!r}", file=sys.stderr)
        return 2
    if a.margin is not None and a.report:
        print("--margin simulates: it cannot be combined with --report", file=sys.stderr)
        return 2
    official = not a.quick and a.speed == 0.005 and a.margin is None
    if a.report:
        variants = json.loads(SUMMARY.read_text())["variants"]
    else:
        mesh = as_meshed()
        print(
            f"as meshed: bore D {mesh['D_m'] * 1e3:.4f} mm, pipe {mesh['pipe_sides']}-gon, "
            f"+x radius {mesh['r_plus_m'] * 1e3:.4f} mm, -x radius {mesh['r_minus_m'] * 1e3:.4f} mm"
        )
        todo = (
            {variant_name(n, v): v for n, v in VARIANTS.items()}
            if a.margin is None
            else {f"margin {a.margin * 1e3:g} mm": Variant(a.margin)}
        )
        variants = {n: run_variant(n, m, a.quick, a.speed, mesh) for n, m in todo.items()}
        if official:
            meta = dict(
                command="python -m benchmarks.quasistatic",
                speed_m_s=a.speed,
                **rig_constants(),
                as_meshed=mesh,
            )
            keep = {
                n: [
                    r
                    if case_key(r) in FIGURE_CASES
                    else {k: v for k, v in r.items() if not k.startswith("curve")}
                    for r in rows
                ]
                for n, rows in variants.items()
            }
            SUMMARY.write_text(json.dumps(dict(meta=meta, variants=keep)) + "\n")
    print("\n".join(theory_lines()))
    print(table(variants))
    print(fz25_table(variants))
    for n, rows in variants.items():
        for r in rows:
            if case_key(r) in ((8.0, 0.3, 0.0, "wall"), (12.0, 0.5, 0.0, "wall")):
                txt = "; ".join(
                    f"{o['depth_mm']:g} mm: corner A {o['A_um']:.1f} um past the wall ({o['fA_N']:.1f} N), "
                    f"edge B {o['B_um']:.1f} um into the side ({o['fB_N']:.1f} N)"
                    for o in r["overlap"]
                )
                print(f"{n}, theta0 {r['theta0_deg']:g} mu {r['mu']:g} L {r['L_mm']:g}: {txt}")
    if official or a.report:
        for p in figures(variants):
            print(p.relative_to(ROOT))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
