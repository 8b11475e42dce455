"""The e-Series arms' URDFs: generated from models/arms/*.yaml, exact in Drake, used by the cell."""

import dataclasses

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from pih_drake.cell.arm_urdf import BASE_MASS_KG, GENERATED_ARMS, arm_urdf
from pih_drake.cell.kinematics import fk, load_arm
from pih_drake.cell.scenario import MODELS_DIR, load_scenario


@pytest.mark.parametrize("arm", GENERATED_ARMS)
def test_committed_urdf_is_the_generators_output(arm):
    assert (MODELS_DIR / f"{arm}.urdf").read_text() == arm_urdf(arm)


@pytest.mark.parametrize("arm", GENERATED_ARMS)
def test_urdf_reproduces_the_dh_kinematics_masses_and_limits_in_drake(arm):
    kin = load_arm(arm)
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    parser.SetStrictParsing()
    (inst,) = parser.AddModels(str(MODELS_DIR / kin.urdf))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link", inst))
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    rng = np.random.default_rng(11)
    for q in rng.uniform(-np.pi, np.pi, (40, 6)):
        plant.SetPositions(ctx, q)
        X = plant.GetFrameByName("tool0", inst).CalcPoseInWorld(ctx).GetAsMatrix4()
        np.testing.assert_allclose(X, fk(q, kin), atol=1e-9)
    masses = [plant.GetBodyByName(n, inst).default_mass() for n in (
        "shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link",
        "wrist_3_link")]  # fmt: skip
    assert masses == list(kin.links.mass_kg)
    assert plant.CalcTotalMass(ctx) == pytest.approx(sum(masses) + BASE_MASS_KG[kin.model])
    # Centre of mass of link i in DH frame i, as published: check through the plant at q = 0.
    plant.SetPositions(ctx, np.zeros(6))
    for i, name in enumerate(("shoulder_link", "upper_arm_link", "forearm_link")):
        body = plant.GetBodyByName(name, inst)
        com_W = body.EvalPoseInWorld(ctx).multiply(body.CalcCenterOfMassInBodyFrame(ctx))
        T_i = fk_partial(np.zeros(6), kin, i + 1)
        np.testing.assert_allclose(com_W, T_i[:3, :3] @ kin.links.com_m[i] + T_i[:3, 3], atol=1e-12)
    n = plant.num_actuators()
    assert n == 6 and list(plant.GetEffortUpperLimits()) == list(kin.limits.effort_Nm)
    np.testing.assert_array_equal(plant.GetVelocityUpperLimits(), kin.limits.velocity_rad_s)


def fk_partial(q, kin, k):
    """Pose of DH frame k in the base."""
    from pih_drake.cell.kinematics import fk_frames

    return fk_frames(q, kin)[k]


def test_the_cell_simulates_the_scenarios_arm():
    from pih_drake.cell.diagram import build_cell, frame_pose, set_arm_positions

    sc = dataclasses.replace(load_scenario(), arm="ur5e")
    cell = build_cell(sc)
    ctx = cell.create_context()
    pc = cell.plant_context(ctx)
    q = np.radians([161.0, -92.0, 116.0, -11.0, 72.0, -3.0])
    set_arm_positions(cell, pc, q)
    np.testing.assert_allclose(
        frame_pose(cell, pc, "flange", "base"), fk(q, load_arm("ur5e")), atol=1e-9
    )
    d = np.linalg.norm(
        frame_pose(cell, pc, "flange", "base")[:3, 3] - fk(q, load_arm("ur5"))[:3, 3]
    )
    assert d > 0.03  # a UR5 would be somewhere else
