"""Contact calibration prototype: a compliant-hydroelastic pipe driven into a rigid bore.

Standalone (no UR5): the pipe hangs on a stiff PD-driven chain (x, y, z slides and a tilt
hinge at the rotation point), the fitting slides upward on a prismatic spring. It runs the
credibility cases of issue 4 for a set of contact parameters and prints one line per case.

    python investigations/calibrate_contact.py [--dt 0.002] [--E 1e8] ...
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import numpy as np
import pydrake.all as d


def write_bore_block_obj(
    path: Path, bore_r: float, bore_depth: float, half: float, block_depth: float, n: int
) -> None:
    """Closed OBJ of a square block with a blind cylindrical bore, entry face at z=0.

    Material lies at z < 0; the bore runs from z=0 to z=-bore_depth. Outward normals.
    n must be a multiple of 8 so the square's corners are ring vertices.
    """
    assert n % 8 == 0
    v, f = [], []
    ang = 2 * math.pi * np.arange(n) / n
    circ = np.c_[bore_r * np.cos(ang), bore_r * np.sin(ang)]
    sq = np.c_[np.cos(ang), np.sin(ang)]
    sq = half * sq / np.max(np.abs(sq), axis=1, keepdims=True)

    def add(pts, z):
        i0 = len(v)
        v.extend([(p[0], p[1], z) for p in pts])
        return i0

    c0 = add(circ, 0.0)  # bore rim on the entry face
    s0 = add(sq, 0.0)  # square outline on the entry face
    s1 = add(sq, -block_depth)  # square outline at the back
    b1 = add(circ, -bore_depth)  # bore bottom rim
    v.append((0.0, 0.0, -block_depth))
    cb = len(v) - 1  # noqa: E702
    v.append((0.0, 0.0, -bore_depth))
    cbb = len(v) - 1  # noqa: E702
    for i in range(n):
        j = (i + 1) % n
        # entry face (normal +z): ring between circle and square
        f += [(c0 + i, s0 + i, s0 + j), (c0 + i, s0 + j, c0 + j)]
        # outer sides (normal outward)
        f += [(s0 + i, s1 + i, s1 + j), (s0 + i, s1 + j, s0 + j)]
        # back face (normal -z)
        f += [(cb, s1 + j, s1 + i)]
        # bore wall (normal towards the axis, i.e. out of the material)
        f += [(c0 + i, c0 + j, b1 + j), (c0 + i, b1 + j, b1 + i)]
        # bore bottom (normal +z, into the bore)
        f += [(cbb, b1 + i, b1 + j)]
    with open(path, "w") as fh:
        for p in v:
            fh.write(f"v {p[0]:.9g} {p[1]:.9g} {p[2]:.9g}\n")
        for t in f:
            fh.write(f"f {t[0] + 1} {t[1] + 1} {t[2] + 1}\n")


def build(a):
    builder = d.DiagramBuilder()
    plant, sg = d.AddMultibodyPlantSceneGraph(builder, a.dt)
    plant.set_discrete_contact_approximation(getattr(d.DiscreteContactApproximation, a.approx))
    rob = plant.AddModelInstance("rig")
    fit = plant.AddModelInstance("fit")
    M_link = d.SpatialInertia.SolidBoxWithMass(0.5, 0.05, 0.05, 0.05)
    bx = plant.AddRigidBody("bx", rob, M_link)
    by = plant.AddRigidBody("by", rob, M_link)
    bz = plant.AddRigidBody("bz", rob, M_link)
    pipe = plant.AddRigidBody(
        "pipe",
        rob,
        d.SpatialInertia.SolidCylinderWithMass(0.1, a.pipe_r, a.pipe_len, [0, 0, 1]),
    )
    W = plant.world_frame()
    jx = plant.AddJoint(d.PrismaticJoint("jx", W, bx.body_frame(), [1, 0, 0]))
    jy = plant.AddJoint(d.PrismaticJoint("jy", bx.body_frame(), by.body_frame(), [0, 1, 0]))
    jz = plant.AddJoint(d.PrismaticJoint("jz", by.body_frame(), bz.body_frame(), [0, 0, 1]))
    # hinge frame on bz: R = Ry(90deg) so the pipe's z axis is world +x at zero tilt
    Fh = plant.AddFrame(
        d.FixedOffsetFrame(
            "hinge_p",
            bz.body_frame(),
            d.RigidTransform(d.RotationMatrix.MakeYRotation(math.pi / 2)),
        )
    )
    # pipe body frame at the cylinder centre; end face at +L/2; rotation point y behind
    Fc = plant.AddFrame(
        d.FixedOffsetFrame(
            "hinge_c", pipe.body_frame(), d.RigidTransform([0, 0, a.pipe_len / 2 - a.y_rot])
        )
    )
    jt = plant.AddJoint(d.RevoluteJoint("jt", Fh, Fc, [0, 1, 0]))
    for j, kp in [(jx, a.kp), (jy, a.kp), (jz, a.kp), (jt, a.kr)]:
        act = plant.AddJointActuator("a_" + j.name(), j)
        kd = 2 * math.sqrt(kp * (1.5 if j is not jt else 1e-3)) * a.zeta
        act.set_controller_gains(d.PdControllerGains(p=kp, d=kd))
    # fitting
    fb = plant.AddRigidBody(
        "fitting", fit, d.SpatialInertia.SolidBoxWithMass(a.fit_mass, 0.03, 0.03, 0.03)
    )
    X_WH = d.RigidTransform(d.RotationMatrix.MakeYRotation(-math.pi / 2), [0, 0, 0])
    Fs = plant.AddFrame(d.FixedOffsetFrame("slot", W, X_WH))
    # prismatic along world up = +x_H
    js = plant.AddJoint(
        d.PrismaticJoint(
            "slide",
            Fs,
            fb.body_frame(),
            [1, 0, 0],
            pos_lower_limit=0.0,
            pos_upper_limit=a.travel,
            damping=a.fit_damping,
        )
    )
    plant.AddForceElement(d.PrismaticSpring(js, -a.preload / a.k_spring, a.k_spring))
    obj = Path(tempfile.mkdtemp()) / "bore.obj"
    write_bore_block_obj(obj, a.bore_r, a.bore_depth, 0.015, 0.03, a.ngon)
    rp = d.ProximityProperties()
    d.AddRigidHydroelasticProperties(0.002, rp)
    rp.AddProperty("material", "coulomb_friction", d.CoulombFriction(a.mu, a.mu))
    if a.margin > 0:
        rp.AddProperty("hydroelastic", "margin", a.margin)
    plant.RegisterCollisionGeometry(fb, d.RigidTransform(), d.Mesh(str(obj)), "bore", rp)
    plant.RegisterVisualGeometry(
        fb, d.RigidTransform(), d.Mesh(str(obj)), "bore_v", [0.8, 0.6, 0.2, 1]
    )
    cp = d.ProximityProperties()
    d.AddCompliantHydroelasticProperties(a.res, a.E, cp)
    cp.AddProperty("material", "coulomb_friction", d.CoulombFriction(a.mu, a.mu))
    cp.AddProperty("material", "hunt_crossley_dissipation", a.hc)
    cp.AddProperty("material", "relaxation_time", a.tau)
    if a.margin > 0:
        cp.AddProperty("hydroelastic", "margin", a.margin)
    plant.RegisterCollisionGeometry(
        pipe, d.RigidTransform(), d.Cylinder(a.pipe_r, a.pipe_len), "pipe", cp
    )
    plant.RegisterVisualGeometry(
        pipe, d.RigidTransform(), d.Cylinder(a.pipe_r, a.pipe_len), "pipe_v", [0.6, 0.6, 0.7, 1]
    )
    plant.mutable_gravity_field().set_enabled(rob, False)
    plant.Finalize()
    src = builder.AddSystem(d.ConstantVectorSource(np.zeros(8)))
    builder.Connect(src.get_output_port(), plant.get_desired_state_input_port(rob))
    diagram = builder.Build()
    return dict(
        diagram=diagram,
        plant=plant,
        src=src,
        joints=(jx, jy, jz, jt),
        slide=js,
        pipe=pipe,
        fitting=fb,
        X_WH=X_WH,
    )


def hinge_q(a, e, t):
    """Rig joint positions putting the end-face centre at world point e with tilt t (rad).

    At tilt t the pipe axis is (cos t, 0, -sin t) (t > 0: pointing down into the bore) and
    the hinge (rotation point) sits y_rot behind the end face on the axis.
    """
    ax = np.array([math.cos(t), 0.0, -math.sin(t)])
    h = np.asarray(e, float) - a.y_rot * ax
    return np.array([h[0], h[1], h[2], t])


def straight_path(a, start, goal_x, speed):
    x0, y0, z0, t0 = start
    T = (goal_x - x0) / speed

    def f(t):
        s = min(t, T)
        return hinge_q(a, (x0 + speed * s, y0, z0), t0), np.r_[speed if t < T else 0.0, 0, 0, 0]

    return f, T


def tilt_path(a, x_off, theta, dy, dz, speed, omega, goal_x):
    """Three movements (phi = 0): approach at tilt theta until the lower rim reaches the
    entry plane with the end-face centre at height x_off; rotate about the hinge to zero
    tilt; push along the bore axis. (dy, dz) is the grasp perturbation."""
    t0 = theta
    e_touch = np.array([a.pipe_r * math.sin(t0), 0.0, x_off])
    q_touch = hinge_q(a, e_touch, t0)
    d1 = 0.003
    T1 = d1 / speed
    T2 = t0 / omega
    q_rot_end = q_touch.copy()
    q_rot_end[3] = 0.0  # noqa: E702
    T3 = (goal_x - (q_rot_end[0] + a.y_rot)) / speed
    pert = np.array([0.0, dy, dz, 0.0])

    def f(t):
        if t < T1:
            q = q_touch.copy()
            q[0] -= speed * (T1 - t)  # noqa: E702
            v = np.r_[speed, 0, 0, 0]
        elif t < T1 + T2:
            q = q_touch.copy()
            q[3] = t0 - omega * (t - T1)  # noqa: E702
            v = np.r_[0, 0, 0, -omega]
        else:
            s = min(t - T1 - T2, T3)
            q = q_rot_end.copy()
            q[0] += speed * s  # noqa: E702
            v = np.r_[speed if s < T3 else 0.0, 0, 0, 0]
        return q + pert, v

    return f, T1 + T2 + T3


def run_case(m, a, path, T):
    """Track the rig path (qd, vd) = path(t) for T + 0.3 s; report the outcome figures."""
    diagram, plant = m["diagram"], m["plant"]
    sim = d.Simulator(diagram)
    ctx = sim.get_mutable_context()
    pc = plant.GetMyMutableContextFromRoot(ctx)
    sc = m["src"].GetMyContextFromRoot(ctx)
    q0, _ = path(0.0)
    for j, qi in zip(m["joints"], q0):
        j.set_translation(pc, qi) if hasattr(j, "set_translation") else j.set_angle(pc, qi)
    sim.Initialize()
    wall0 = time.perf_counter()
    dt_ctl = a.dt
    peak_f, peak_s, t = 0.0, 0.0, 0.0
    contact_t = 0.0
    while t < T + 0.3:
        t += dt_ctl
        qd, vd = path(t)
        m["src"].get_mutable_source_value(sc).set_value(np.r_[qd, vd])
        sim.AdvanceTo(t)
        cr = plant.get_contact_results_output_port().Eval(pc)
        F = np.zeros(3)
        for i in range(cr.num_hydroelastic_contacts()):
            info = cr.hydroelastic_contact_info(i)
            F += info.F_Ac_W().translational()
        if cr.num_hydroelastic_contacts():
            contact_t += dt_ctl
        peak_f = max(peak_f, np.linalg.norm(F))
        peak_s = max(peak_s, m["slide"].get_translation(pc))
    wall = time.perf_counter() - wall0
    X_WP = plant.EvalBodyPoseInWorld(pc, m["pipe"])
    end = X_WP.multiply([0, 0, a.pipe_len / 2])
    X_WF = plant.EvalBodyPoseInWorld(pc, m["fitting"])
    e_H = X_WF.inverse().multiply(end)  # end face in fitting frame: depth = -z
    return dict(
        depth_mm=-e_H[2] * 1e3,
        lat_mm=math.hypot(e_H[0], e_H[1]) * 1e3,
        peakF=peak_f,
        slide_mm=peak_s * 1e3,
        sim_t=t,
        wall=wall,
        contact_t=contact_t,
    )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dt", type=float, default=0.002)
    ap.add_argument("--approx", default="kLagged")
    ap.add_argument("--E", type=float, default=1e8)
    ap.add_argument("--hc", type=float, default=5.0)
    ap.add_argument("--tau", type=float, default=0.01)
    ap.add_argument("--mu", type=float, default=0.3)
    ap.add_argument("--res", type=float, default=0.002)
    ap.add_argument("--margin", type=float, default=0.0)
    ap.add_argument("--ngon", type=int, default=64)
    ap.add_argument("--kp", type=float, default=2e4)
    ap.add_argument("--kr", type=float, default=200.0)
    ap.add_argument("--zeta", type=float, default=1.0)
    ap.add_argument("--speed", type=float, default=0.02)
    ap.add_argument("--omega", type=float, default=0.5)
    ap.add_argument("--cases", default="centre,off_up,off_down,off_side,face,miss5")
    a = ap.parse_args()
    a.pipe_r, a.pipe_len, a.bore_r, a.bore_depth, a.y_rot = 0.006, 0.12, 0.0064, 0.02, 0.01
    a.fit_mass, a.k_spring, a.preload, a.travel, a.fit_damping = 0.2, 500.0, 1.0, 0.005, 5.0
    t0 = time.perf_counter()
    m = build(a)
    print(f"build {time.perf_counter() - t0:.2f}s  args {vars(a)}")
    cases = {
        "centre": (-0.003, 0.0, 0.0, 0.0),
        "off_up": (-0.003, 0.0, 0.00049, 0.0),
        "off_down": (-0.003, 0.0, -0.00049, 0.0),
        "off_side": (-0.003, 0.00049, 0.0, 0.0),
        "off_035": (-0.003, 0.00035, 0.0, 0.0),
        "face": (-0.003, 0.0, 0.002, 0.0),
        "miss5": (-0.003, 0.0, 0.005, 0.0),
    }
    for name in a.cases.split(","):
        if name.startswith("tilt"):  # tilt:x_mm:theta_deg:dy_mm:dz_mm
            _, xo, th, dy, dz = name.split(":")
            path, T = tilt_path(
                a,
                float(xo) * 1e-3,
                math.radians(float(th)),
                float(dy) * 1e-3,
                float(dz) * 1e-3,
                a.speed,
                a.omega,
                0.015,
            )
        else:
            path, T = straight_path(a, cases[name], 0.015, a.speed)
        r = run_case(m, a, path, T)
        print(
            f"{name:9s} depth {r['depth_mm']:7.3f} mm  lat {r['lat_mm']:6.3f} mm  "
            f"peakF {r['peakF']:8.1f} N  slide {r['slide_mm']:6.3f} mm  "
            f"sim {r['sim_t']:.2f}s contact {r['contact_t']:.2f}s wall {r['wall']:.2f}s"
        )


if __name__ == "__main__":
    main()
