"""The robot cell in Drake: models, frames, kinematics, fitting slide, control, errors."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from pydrake.geometry import Cylinder, Mesh
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, PrismaticJoint, RevoluteJoint
from pydrake.solvers import Solve
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.trajectories import PiecewisePolynomial

from investigations.cell_tracking import ArmTracking
from pih_drake.cell.diagram import (
    add_cell,
    build_cell,
    frame_pose,
    nominal_configuration,
    prepare_context,
    set_arm_positions,
    solve_pipe_pose,
)
from pih_drake.cell.grasp import palm_gap_m, set_grasp_offset
from pih_drake.cell.models import (
    compensated_radius,
    cylinder_sides,
    part_model_texts,
    pipe_collision_radius,
)
from pih_drake.cell.scenario import MODELS_DIR, load_scenario, welded
from pih_drake.config import ConfigError

pytestmark = pytest.mark.drake

G = 9.81


@pytest.fixture(scope="module")
def cell():
    """The welded cell (the grasp offsets locked)."""
    return build_cell(welded(load_scenario()))


@pytest.fixture()
def ctx(cell):
    return cell.create_context()


def dh_fk(q):
    """Standard-DH forward kinematics B -> F of models/arms/ur5.yaml (independent of the URDF)."""
    dh = yaml.safe_load((MODELS_DIR / "arms" / "ur5.yaml").read_text())["dh"]
    T = np.eye(4)
    for qi, d, a, al in zip(q, dh["d_m"], dh["a_m"], dh["alpha_rad"]):
        ct, st, ca, sa = np.cos(qi), np.sin(qi), np.cos(al), np.sin(al)
        T = T @ np.array(
            [
                [ct, -st * ca, st * sa, a * ct],
                [st, ct * ca, -ct * sa, a * st],
                [0, sa, ca, d],
                [0, 0, 0, 1],
            ]
        )
    return T


# --- models ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name",
    ["ur5.urdf", "robotiq_2f85.sdf", "pipe.sdf", "brass_fitting.sdf", "feeder.sdf", "table.sdf"],
)
def test_model_file_parses_strictly_without_warnings(name):
    plant = MultibodyPlant(0.001)
    parser = Parser(plant)
    parser.SetStrictParsing()  # any parser warning raises
    (model,) = parser.AddModels(str(MODELS_DIR / name))
    assert plant.num_bodies() > 1
    assert plant.GetModelInstanceName(model)


def test_committed_part_models_are_generated_from_the_default_scenario():
    for name, text in part_model_texts(load_scenario()).items():
        assert (MODELS_DIR / name).read_text() == text, f"regenerate models/{name}"


def test_bore_mesh_is_closed_with_outward_normals_and_polygon_volume():
    s = load_scenario()
    v = np.array(
        [
            [float(x) for x in ln.split()[1:]]
            for ln in (MODELS_DIR / "brass_fitting.obj").read_text().splitlines()
            if ln.startswith("v ")
        ]
    )
    t = np.array(
        [
            [int(x) - 1 for x in ln.split()[1:]]
            for ln in (MODELS_DIR / "brass_fitting.obj").read_text().splitlines()
            if ln.startswith("f ")
        ]
    )
    edges = {}
    for a, b, c in t:
        for e in ((a, b), (b, c), (c, a)):
            edges[e] = edges.get(e, 0) + 1
    assert all(
        n == 1 and (e[1], e[0]) in edges for e, n in edges.items()
    )  # closed, manifold, consistent
    P = v[t]
    volume = np.einsum("ij,ij->i", P[:, 0], np.cross(P[:, 1], P[:, 2])).sum() / 6  # > 0: outward
    f = s.fitting
    n = f.bore_sides
    a = f.outer_across_flats_m / 2
    hexagon = 2 * np.sqrt(3) * a * a * (f.bore_depth_m + f.floor_m)
    bore = n * f.bore_radius_m**2 * np.tan(np.pi / n) * f.bore_depth_m  # polygon with flats at r
    assert volume == pytest.approx(hexagon - bore, rel=1e-9)


def test_axis_distance_of_triangles_seen_along_the_axis():
    from pih_drake.cell.models import axis_distance

    tris = np.array(
        [
            [[-1, -1], [2, 0], [0, 3]],  # holds the axis
            [[1, -1], [1, 1], [1, 1]],  # a wall parallel to the axis, seen edge-on
            [[3, 4], [6, 4], [3, 8]],  # off to one side: its nearest corner
        ],
        dtype=float,
    )
    assert axis_distance(tris) == pytest.approx([0.0, 1.0, 5.0])


@pytest.mark.parametrize(
    "yaml_text", ["", "fitting: {outer_across_flats_m: 0.04, bore_sides: 32}\n"]
)
def test_the_collision_copy_keeps_exactly_the_triangles_a_pipe_within_reach_can_touch(
    tmp_path, yaml_text
):
    from pih_drake.cell.models import bore_collision_mesh, bore_mesh, crop_reach_m

    s = load_scenario(_write(tmp_path, yaml_text)) if yaml_text else load_scenario()
    v, t = bore_mesh(s)
    vc, tc = bore_collision_mesh(s)
    assert np.array_equal(v, vc)  # every vertex kept: the same contact polygons
    kept = {tuple(x) for x in tc}
    reach, floor = crop_reach_m(s), -s.fitting.bore_depth_m
    # dense points on each triangle (barycentric grid), checked one by one
    g = np.array([(i, j) for i in range(21) for j in range(21 - i)]) / 20.0
    w = np.column_stack([g, 1.0 - g.sum(axis=1)])
    for tri in t:
        pts = w @ v[tri]
        touchable = (np.hypot(pts[:, 0], pts[:, 1]) < reach - 1e-9) & (pts[:, 2] >= floor - 1e-9)
        assert touchable.any() == (tuple(tri) in kept), v[tri]
    # the outer wall and the back face: 12 + 6 triangles
    assert len(t) - len(tc) == 18


# --- the built plant -------------------------------------------------------------------------


def test_degrees_of_freedom_are_arm_gripper_slide_and_locked_grasp_offsets(cell):
    plant = cell.plant
    kinds = {}
    for i in plant.GetJointIndices():
        j = plant.get_joint(i)
        if j.num_velocities() > 0:
            kinds.setdefault(plant.GetModelInstanceName(j.model_instance()), []).append(type(j))
    assert kinds["ur5"] == [RevoluteJoint] * 6
    assert kinds["gripper"] == [PrismaticJoint] * 2  # the two fingers
    assert kinds["fitting"] == [PrismaticJoint]  # the slide
    assert kinds["pipe"] == [PrismaticJoint] * 2  # grasp offsets
    assert set(kinds) == {"ur5", "gripper", "fitting", "pipe"}
    assert plant.num_positions() == plant.num_velocities() == 11
    assert plant.num_actuators() == 6 and plant.num_actuated_dofs(cell.arm) == 6
    assert plant.time_step() > 0 and (
        plant.get_discrete_contact_approximation().name
        == "k" + cell.scenario.contact.discrete_approximation.capitalize()
    )
    c = cell.plant_context(cell.create_context())
    locked = [j.name() for j in cell.finger_joints + cell.grasp_joints if j.is_locked(c)]
    assert len(locked) == 4 and not cell.slide.is_locked(c)


def test_ur5_forward_kinematics_equals_dh_at_100_random_configurations(cell, ctx):
    pc = cell.plant_context(ctx)
    rng = np.random.default_rng(0)
    B, F = cell.frames["base"], cell.frames["flange"]
    worst_p = worst_r = 0.0
    for _ in range(100):
        q = rng.uniform(-2 * np.pi, 2 * np.pi, 6)
        set_arm_positions(cell, pc, q)
        X = F.CalcPose(pc, B).GetAsMatrix4()
        T = dh_fk(q)
        worst_p = max(worst_p, np.linalg.norm(X[:3, 3] - T[:3, 3]))
        worst_r = max(worst_r, RotationMatrix(X[:3, :3].T @ T[:3, :3]).ToAngleAxis().angle())
    assert worst_p < 1e-9 and worst_r < 1e-9


def test_urdf_limits_match_the_ur5_model_file(cell):
    lim = yaml.safe_load((MODELS_DIR / "arms" / "ur5.yaml").read_text())["limits"]
    for i, j in enumerate(cell.arm_joints):
        assert j.position_lower_limits()[0] == lim["position_lower_rad"][i]
        assert j.position_upper_limits()[0] == lim["position_upper_rad"][i]
        assert j.velocity_upper_limits()[0] == lim["velocity_rad_s"][i]
    efforts = [
        cell.plant.get_joint_actuator(a).effort_limit()
        for a in cell.plant.GetJointActuatorIndices(cell.arm)
    ]
    assert efforts == lim["effort_Nm"]


def test_named_frames_at_rest_match_scenario_poses(cell, ctx):
    s = cell.scenario
    pc = cell.plant_context(ctx)
    set_arm_positions(cell, pc, np.radians([10, -70, 80, -30, 40, 20]))
    checks = [
        (frame_pose(cell, pc, "base"), s.poses.X_WB.matrix()),
        (frame_pose(cell, pc, "hole"), s.poses.X_WH.matrix()),
        (frame_pose(cell, pc, "tcp", "flange"), s.X_FT),
        (
            cell.plant.GetFrameByName("flange").CalcPose(pc, cell.frames["flange"]).GetAsMatrix4(),
            np.eye(4),
        ),
        (frame_pose(cell, pc, "pipe_end", "tcp"), s.X_TP),
        (
            frame_pose(cell, pc, "tcp", "flange"),
            cell.plant.GetFrameByName("pad_centre")
            .CalcPose(pc, cell.frames["flange"])
            .GetAsMatrix4(),
        ),
    ]
    for X, expected in checks:
        np.testing.assert_allclose(X, expected, atol=1e-9)


def test_grasp_offset_moves_the_pipe_along_its_own_axes_without_rebuilding(cell, ctx):
    pc = cell.plant_context(ctx)
    set_grasp_offset(cell, pc, 0.0004, -0.0003)
    X = frame_pose(cell, pc, "pipe_end", "grasp_nominal")
    np.testing.assert_allclose(X[:3, 3], [0.0004, -0.0003, 0.0], atol=1e-12)
    np.testing.assert_allclose(X[:3, :3], np.eye(3), atol=1e-12)
    assert all(j.is_locked(pc) for j in cell.grasp_joints)
    with pytest.raises(ValueError, match="pipe_grasp_x"):
        set_grasp_offset(cell, pc, 0.01, 0.0)


def test_grasp_offset_stays_locked_during_simulation(cell, ctx):
    pc = cell.plant_context(ctx)
    set_arm_positions(cell, pc, nominal_configuration(cell, pc, standoff_m=0.05))
    set_grasp_offset(cell, pc, 0.00035, 0.0002)
    Simulator(cell.diagram, ctx).AdvanceTo(0.1)
    np.testing.assert_allclose(
        [j.get_translation(pc) for j in cell.grasp_joints], [0.00035, 0.0002], atol=1e-12
    )


# --- the compliant grasp -------------------------------------------------------------------


@pytest.fixture(scope="module")
def compliant():
    """The default cell: the compliant grasp's defaults (a second plant in this process)."""
    return build_cell()


def _push_pipe(cell, pc, F_P):
    """Apply the constant force ``F_P`` (in the pipe frame P) at the end-face centre."""
    from pydrake.multibody.math import SpatialForce
    from pydrake.multibody.plant import ExternallyAppliedSpatialForce

    pipe = cell.plant.GetBodyByName("pipe", cell.instances["pipe"])
    f = ExternallyAppliedSpatialForce()
    f.body_index, f.p_BoBq_B = pipe.index(), np.zeros(3)
    R_WP = pipe.EvalPoseInWorld(pc).rotation().matrix()
    f.F_Bq_W = SpatialForce(np.zeros(3), R_WP @ np.asarray(F_P, dtype=float))
    cell.plant.get_applied_spatial_force_input_port().FixValue(pc, [f])


def _held_pipe(cell, F_P, seconds=0.15):
    """The grasp's (axial, pivot) after the arm holds still and ``F_P`` pushes the pipe."""
    from pih_drake.cell.grasp import set_grasp_compliance

    ctx = cell.create_context()
    pc = cell.plant_context(ctx)
    set_grasp_compliance(cell)
    q = nominal_configuration(cell, pc, standoff_m=0.05)
    set_arm_positions(cell, pc, q)
    cell.diagram.get_input_port(0).FixValue(ctx, np.r_[q, np.zeros(6)])  # arm.desired_state
    _push_pipe(cell, pc, F_P)
    Simulator(cell.diagram, ctx).AdvanceTo(seconds)
    axial, pivot = cell.grasp_dofs
    return axial.get_translation(pc), pivot.get_angle(pc)


def test_compliant_grasp_holds_below_the_axial_slip_force_and_slides_above_it(compliant):
    g = compliant.scenario.gripper.grasp
    slip = g.axial_slip_N  # 2 mu F
    assert slip == pytest.approx(2 * g.pad_mu * g.grip_force_N)
    below, _ = _held_pipe(compliant, [0.0, 0.0, -0.95 * slip])  # pushing the end face in
    assert below == pytest.approx(-0.95 * slip / g.axial_stiffness_N_m, rel=1e-6)
    above, _ = _held_pipe(compliant, [0.0, 0.0, -1.05 * slip])
    # slid through the pads, far past the elastic 0.8 mm, until the back end met the palm
    assert above == pytest.approx(-palm_gap_m(compliant.scenario), abs=1e-5)
    assert palm_gap_m(compliant.scenario) == pytest.approx(0.005)  # docs/cell.md's 5 mm


def test_a_slid_pipe_stays_where_it_slid_once_the_load_is_gone(compliant):
    # Coulomb friction in the pads: only the elastic part springs back (a clamped PD alone
    # would push the pipe all the way back out to where it was gripped)
    from pydrake.systems.framework import EventStatus

    from pih_drake.cell.grasp import StickPoints, grasp_reach, set_grasp_compliance

    g, cell = compliant.scenario.gripper.grasp, compliant
    ctx = cell.create_context()
    pc = cell.plant_context(ctx)
    set_grasp_compliance(cell)
    q = nominal_configuration(cell, pc, standoff_m=0.05)
    set_arm_positions(cell, pc, q)
    cell.diagram.get_input_port(0).FixValue(ctx, np.r_[q, np.zeros(6)])
    reach = grasp_reach(g)
    assert reach == pytest.approx((0.0008, 0.015))  # 80 N / 1e5 N/m, 0.75 N m / 50 N m/rad
    stick = StickPoints(cell, pc, (0.0, 0.0), reach)
    sim = Simulator(cell.diagram, ctx)
    sim.set_monitor(lambda c: (stick.update(pc), EventStatus.Succeeded())[1])
    _push_pipe(cell, pc, [0.0, 0.0, -1.2 * g.axial_slip_N])
    sim.AdvanceTo(0.02)
    axial, _ = cell.grasp_dofs
    assert axial.get_translation(pc) == pytest.approx(-palm_gap_m(cell.scenario), abs=1e-5)
    _push_pipe(cell, pc, [0.0, 0.0, 0.0])
    sim.AdvanceTo(0.2)
    assert axial.get_translation(pc) == pytest.approx(
        -palm_gap_m(cell.scenario) + reach[0], abs=1e-6
    )
    assert stick.s[0] == pytest.approx(axial.get_translation(pc), abs=1e-9) and stick.slips > 0


@pytest.mark.parametrize(
    "position, set_point, moved_to",
    [(0.5, 0.0, 0.0), (-0.5, 0.0, 0.0), (3.0, 0.0, 2.0), (-3.0, 0.0, -2.0), (3.0, 2.5, 2.5)],
)
def test_the_stick_point_follows_only_past_the_elastic_range(position, set_point, moved_to):
    from pih_drake.cell.grasp import stick_point

    assert stick_point(position, set_point, 1.0) == moved_to


def test_compliant_grasp_pivots_about_the_pad_normal_and_slips_at_the_slip_torque(compliant):
    g = compliant.scenario.gripper.grasp
    axial, pivot = compliant.grasp_dofs
    lever = 0.07  # end face to the TCP (poses.X_TP)
    side = np.cross(np.asarray(pivot.revolute_axis()), [0.0, 0.0, 1.0])  # across the axis
    F = 0.95 * g.pivot_slip_N_m / lever
    _, below = _held_pipe(compliant, F * side)
    assert below == pytest.approx(F * lever / g.pivot_stiffness_N_m_rad, rel=1e-3)
    _, above = _held_pipe(compliant, 1.1 * g.pivot_slip_N_m / lever * side)
    assert above > 0.2  # turned in the pads, far past the elastic 0.014 rad


def test_weld_has_no_grasp_actuators_and_the_compliant_grasp_two(cell, compliant):
    assert cell.grasp_dofs == [] and cell.plant.num_actuators() == 6
    assert [j.name() for j in compliant.grasp_dofs] == ["pipe_grasp_axial", "pipe_grasp_pivot"]
    assert compliant.plant.num_actuated_dofs(compliant.instances["pipe"]) == 2


def test_part_sizes_read_back_from_the_built_plant_equal_the_scenario(cell):
    s = cell.scenario
    plant, inspector = cell.plant, cell.scene_graph.model_inspector()
    (pipe_geom,) = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("pipe"))
    cyl = inspector.GetShape(pipe_geom)
    assert isinstance(cyl, Cylinder)
    assert cyl.radius() == pytest.approx(pipe_collision_radius(s), rel=1e-11)
    assert cyl.length() == s.pipe.length_m
    props = inspector.GetProximityProperties(pipe_geom)
    assert (
        props.GetProperty("hydroelastic", "hydroelastic_modulus")
        == s.contact.pipe.hydroelastic_modulus_Pa
    )
    (bore_geom,) = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("fitting"))
    mesh = inspector.GetShape(bore_geom)
    assert isinstance(mesh, Mesh)
    bore_props = inspector.GetProximityProperties(bore_geom)
    assert bore_props.HasProperty("hydroelastic", "compliance_type")  # rigid hydroelastic
    assert not bore_props.HasProperty("hydroelastic", "hydroelastic_modulus")
    assert props.HasProperty("hydroelastic", "compliance_type")
    # Narrowest bore section: the flats of the bore polygon (vertices inside the hexagon's ring).
    v = np.array(
        [
            [float(x) for x in ln.split()[1:]]
            for ln in open(mesh.source().path())
            if ln.startswith("v ")
        ]
    )
    r = np.hypot(v[:, 0], v[:, 1])
    inner = v[
        (r > 1e-9)
        & (r < s.fitting.outer_across_flats_m / 2)
        & (v[:, 2] < -s.fitting.chamfer_m - 1e-9)
    ]
    flats = np.hypot(inner[:, 0], inner[:, 1]).min() * np.cos(np.pi / s.fitting.bore_sides)
    assert flats == pytest.approx(s.fitting.bore_radius_m, abs=1e-12)
    assert flats - s.pipe.radius_m == pytest.approx(s.clearance_m, abs=1e-12)


def _pipe_section(cell) -> np.ndarray:
    """Radii and angles of the surface vertices of the pipe's hydroelastic mesh, as Drake built it."""
    inspector = cell.scene_graph.model_inspector()
    (gid,) = cell.plant.GetCollisionGeometriesForBody(cell.plant.GetBodyByName("pipe"))
    mesh = inspector.maybe_get_hydroelastic_mesh(gid)
    v = np.array([mesh.vertex(i) for i in range(mesh.num_vertices())])
    r = np.hypot(v[:, 0], v[:, 1])
    rim = v[r > 0.5 * r.max()]
    return np.hypot(rim[:, 0], rim[:, 1]), np.unique(np.round(np.arctan2(rim[:, 1], rim[:, 0]), 9))


def test_pipe_mesh_is_drakes_76_gon_with_its_vertices_on_the_pipe_radius(cell):
    s = cell.scenario
    r, angles = _pipe_section(cell)
    n = cylinder_sides(pipe_collision_radius(s), s.contact.pipe.resolution_hint_m)
    assert len(angles) == n == 76  # the 0.5 mm hint on a 6 mm radius
    assert s.contact.pipe.radius_compensation == "none"
    assert np.allclose(r, s.pipe.radius_m, atol=1e-12)  # vertices on the radius, flats inside


@pytest.mark.parametrize(
    "radius_m,hint_m",
    [(0.006, 0.001), (0.006, 0.0005), (0.006, 0.00025), (0.004, 0.0013), (0.006, 0.0009924)],
)
def test_mean_width_radius_gives_drakes_polygon_the_pipes_mean_width(radius_m, hint_m):
    from pydrake.geometry import AddCompliantHydroelasticProperties, ProximityProperties
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.multibody.tree import SpatialInertia

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.001)
    body = plant.AddRigidBody(
        "p", SpatialInertia.SolidCylinderWithMass(0.03, radius_m, 0.1, [0, 0, 1])
    )
    props = ProximityProperties()
    AddCompliantHydroelasticProperties(hint_m, 1e11, props)
    R = compensated_radius(radius_m, hint_m)
    gid = plant.RegisterCollisionGeometry(body, RigidTransform(), Cylinder(R, 0.1), "c", props)
    plant.Finalize()
    mesh = scene_graph.model_inspector().maybe_get_hydroelastic_mesh(gid)
    v = np.array([mesh.vertex(i) for i in range(mesh.num_vertices())])
    rim = v[np.hypot(v[:, 0], v[:, 1]) > 0.5 * R]
    n = len(np.unique(np.round(np.arctan2(rim[:, 1], rim[:, 0]), 9)))
    assert n == cylinder_sides(R, hint_m) == cylinder_sides(radius_m, hint_m)
    # exact, or (R held below one more side: 2 pi r / hint = 37.99 for the last case) within
    # (pi / n)^2 / 6 of the diameter
    width = 2 * R * (n / np.pi) * np.sin(np.pi / n)
    assert width <= 2 * radius_m + 1e-12
    assert width == pytest.approx(2 * radius_m, rel=(np.pi / n) ** 2 / 6)


def test_nominal_configuration_puts_pipe_end_face_coaxial_at_the_bore_entry(cell, ctx):
    pc = cell.plant_context(ctx)
    q = nominal_configuration(cell, pc)
    set_arm_positions(cell, pc, q)
    X_HP = frame_pose(cell, pc, "pipe_end", "hole")
    np.testing.assert_allclose(X_HP[:3, 3], 0.0, atol=1e-6)
    # Coaxial: the pipe axis (-z_P) is the bore axis; points 20 mm down the pipe stay on it.
    for depth in (0.0, 0.01, 0.02):
        p = X_HP[:3, :3] @ [0, 0, depth] + X_HP[:3, 3]
        assert np.hypot(p[0], p[1]) < 1e-6
    assert X_HP[2, 2] == pytest.approx(-1.0, abs=1e-12)


def test_solve_pipe_pose_moves_only_the_arm_and_is_exact_from_a_nearby_guess(cell):
    pc = cell.plant.CreateDefaultContext()
    prepare_context(cell, pc)
    R = RotationMatrix(np.diag([1.0, -1.0, -1.0]))
    q = nominal_configuration(cell, pc, standoff_m=0.005)
    for z in (0.004, 0.0, -0.01):  # each from the previous solution, as a path would be
        X_target = RigidTransform(R, [0.0, 0.0, z])
        q = solve_pipe_pose(cell, X_target, q, pc)
        check = cell.plant.CreateDefaultContext()
        prepare_context(cell, check)
        set_arm_positions(cell, check, q)
        np.testing.assert_allclose(
            frame_pose(cell, check, "pipe_end", "hole"), X_target.GetAsMatrix4(), atol=1e-12
        )


# --- fitting slide ---------------------------------------------------------------------------


def _run_slide(cell, ctx, force_N, t_end):
    pc = cell.plant_context(ctx)
    tau = np.zeros(cell.plant.num_velocities())
    tau[cell.slide.velocity_start()] = force_N
    cell.diagram.GetInputPort("applied_generalized_force").FixValue(ctx, tau)
    sim = Simulator(cell.diagram, ctx)
    sim.AdvanceTo(ctx.get_time() + t_end)
    return cell.slide.get_translation(pc)


def test_fitting_rests_at_lower_stop_deflects_as_spring_and_gravity_predict_and_returns(cell, ctx):
    f = cell.scenario.feeder
    m = cell.scenario.fitting.mass_kg
    pc = cell.plant_context(ctx)
    set_arm_positions(cell, pc, nominal_configuration(cell, pc, standoff_m=0.05))
    cell.slide.set_translation(pc, 0.003)  # let it drop onto the stop
    assert abs(_run_slide(cell, ctx, 0.0, 0.5)) < 1e-5
    force = 4.0
    expected = (force - m * G - f.spring_preload_N) / f.spring_stiffness_N_m
    assert 0.2 * f.travel_m < expected < 0.8 * f.travel_m  # inside the travel: a real test
    assert _run_slide(cell, ctx, force, 1.0) == pytest.approx(expected, rel=0.05)
    assert abs(_run_slide(cell, ctx, 0.0, 1.0)) < 1e-5


# --- arm control -----------------------------------------------------------------------------


def test_arm_pd_tracks_insertion_speeds_to_well_under_a_tenth_of_a_millimetre():
    """A second diagram (add_cell + trajectory source), as an episode runner would build it."""
    rig = ArmTracking()
    q0 = nominal_configuration(rig.cell, rig.scratch, standoff_m=0.08)
    # Joint sinusoids: the wrist at up to ~45 deg/s, the TCP at up to ~0.2 m/s.
    amp = np.array([0.03, 0.03, 0.03, 0.25, 0.25, 0.25])
    w = np.array([1.0, 1.3, 1.1, 2.9, 2.6, 3.1])
    ts = np.linspace(0.0, 1.5, 301)
    Q = q0[:, None] + amp[:, None] * np.sin(np.outer(w, ts))
    traj = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
        ts, Q, (amp * w)[:, None], (amp * w * np.cos(w * ts[-1]))[:, None]
    )
    r = rig.run(traj, q0, amp * w, t_end_s=1.2, skip_s=0.05)
    speed, err_now, err_lag = r["speed_m_s"], r["err_now_m"], r["err_lag_m"]
    dt = rig.cell.scenario.sim.time_step_s
    assert 0.1 < max(speed) < 0.3  # m/s, the rotation of movement 2 at 45 deg/s is ~0.15
    assert max(err_now) < max(speed) * dt + 1e-5  # the one-step sampling lag (speed * dt)
    assert max(err_lag) < 1e-5  # the state at t reaches the desired state sampled at t - dt


def test_ur5_reaches_the_parameter_grid_extremes_away_from_singularities(cell):
    """Touch poses for tilt +-30 deg and x +-6 mm, approach starts 30 mm out along +-45 deg,
    and 20 mm inserted: all solved by IK, wrist and elbow well away from singular."""
    plant = cell.plant
    pc = plant.CreateDefaultContext()
    prepare_context(cell, pc)
    qn = nominal_configuration(cell, pc)
    P, H = cell.frames["pipe_end"], cell.frames["hole"]
    iv = [j.velocity_start() for j in cell.arm_joints]
    worst_sv = np.inf
    for th in np.radians([-30.0, 0.0, 30.0]):
        R = RotationMatrix.MakeYRotation(th) @ RotationMatrix(np.diag([1.0, -1.0, -1.0]))
        for p_H in (
            [0.006, 0, 0],
            [-0.006, 0, 0],
            [0.03 * np.sin(np.pi / 4), 0, 0.03 * np.cos(np.pi / 4)],
            [-0.03 * np.sin(np.pi / 4), 0, 0.03 * np.cos(np.pi / 4)],
            [0, 0, -0.02],
        ):
            ik = InverseKinematics(plant, pc)
            ik.AddPositionConstraint(P, np.zeros(3), H, p_H, p_H)
            ik.AddOrientationConstraint(H, R, P, RotationMatrix(), 0.0)
            plant.SetPositions(pc, cell.arm, qn)
            guess = plant.GetPositions(pc)
            ik.get_mutable_prog().AddQuadraticErrorCost(np.eye(len(guess)), guess, ik.q())
            result = Solve(ik.get_mutable_prog(), guess)
            assert result.is_success(), (np.degrees(th), p_H)
            plant.SetPositions(pc, result.GetSolution(ik.q()))
            J = plant.CalcJacobianSpatialVelocity(
                pc,
                JacobianWrtVariable.kV,
                cell.frames["flange"],
                np.zeros(3),
                plant.world_frame(),
                plant.world_frame(),
            )[:, iv]
            worst_sv = min(worst_sv, np.linalg.svd(J, compute_uv=False).min())
            q = plant.GetPositions(pc, cell.arm)
            assert abs(np.sin(q[4])) > 0.5 and abs(np.sin(q[2])) > 0.3  # wrist, elbow
    assert worst_sv > 0.05


# --- errors ----------------------------------------------------------------------------------


def _write(tmp_path, text, name="s.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_unknown_key_in_a_cell_section_is_a_one_line_error(tmp_path):
    with pytest.raises(ConfigError, match=r"contact\.pipe\.modulus is not a known key") as e:
        load_scenario(_write(tmp_path, "contact: {pipe: {modulus: 1.0e7}}\n"))
    assert "\n" not in str(e.value)


def test_missing_directives_file_is_a_one_line_error(tmp_path):
    with pytest.raises(
        ConfigError, match=r"models\.directives: model file not found: .*nope\.dmd\.yaml"
    ) as e:
        load_scenario(_write(tmp_path, "models: {directives: nope.dmd.yaml}\n"))
    assert "\n" not in str(e.value)


def test_missing_model_file_in_directives_fails_before_building(tmp_path):
    text = (
        (MODELS_DIR / "cell.dmd.yaml").read_text().replace("robotiq_2f85.sdf", "robotiq_2f58.sdf")
    )
    dmd = _write(tmp_path, text, "cell.dmd.yaml")
    s = load_scenario(_write(tmp_path, f"models: {{directives: {dmd}}}\n"))
    with pytest.raises(
        ConfigError,
        match=r"cell\.dmd\.yaml: model file not found: package://pih_drake/robotiq_2f58\.sdf",
    ) as e:
        add_cell(DiagramBuilder(), s)
    assert "\n" not in str(e.value)


def test_negative_clearance_is_a_one_line_error(tmp_path):
    with pytest.raises(
        ConfigError,
        match=r"fitting\.bore_radius_m must exceed pipe\.radius_m \(clearance -0\.0002 m\)",
    ) as e:
        load_scenario(_write(tmp_path, "pipe: {radius_m: 0.0066}\n"))
    assert "\n" not in str(e.value)


def test_bad_feeder_and_contact_values_name_the_field(tmp_path):
    with pytest.raises(
        ConfigError, match=r"feeder\.spring_stiffness_N_m must be in \(0, 1e\+07\], got -5"
    ):
        load_scenario(_write(tmp_path, "feeder: {spring_stiffness_N_m: -5}\n"))
    with pytest.raises(ConfigError, match=r"contact\.fitting: mu_dynamic must be <= mu_static"):
        load_scenario(_write(tmp_path, "contact: {fitting: {mu_static: 0.2, mu_dynamic: 0.4}}\n"))
    with pytest.raises(ConfigError, match=r"contact\.fitting: radius_compensation must be 'none'"):
        load_scenario(_write(tmp_path, "contact: {fitting: {radius_compensation: mean_width}}\n"))
    with pytest.raises(
        ConfigError, match=r"contact\.pipe: radius_compensation must be 'none' unless"
    ):
        load_scenario(
            _write(
                tmp_path, "contact: {pipe: {radius_compensation: mean_width, margin_m: 0.0001}}\n"
            )
        )
    with pytest.raises(ConfigError, match=r"contact\.pipe\.radius_compensation must be one of"):
        load_scenario(_write(tmp_path, "contact: {pipe: {radius_compensation: mean}}\n"))
    with pytest.raises(ConfigError, match=r"contact\.discrete_approximation must be one of"):
        load_scenario(_write(tmp_path, "contact: {discrete_approximation: tamsi}\n"))


def test_changed_clearance_builds_a_cell_with_the_new_bore(tmp_path):
    """A non-default bore is written to its own parts folder (models/ is left as it is)."""
    s = load_scenario(_write(tmp_path, "fitting: {bore_radius_m: 0.0062, chamfer_m: 0.0005}\n"))
    builder = DiagramBuilder()
    cell = add_cell(builder, s)
    (g,) = cell.plant.GetCollisionGeometriesForBody(cell.plant.GetBodyByName("fitting"))
    mesh = cell.scene_graph.model_inspector().GetShape(g)
    assert "pih_drake_parts_" in str(mesh.source().path())
    text = open(mesh.source().path()).read()
    assert (
        text
        == part_model_texts(s)["brass_fitting_collision.obj"]
        != (MODELS_DIR / "brass_fitting_collision.obj").read_text()
    )
