"""A collision check of the cell in Drake before export: the arm's path against the fixtures.

The simulation lets only the pipe touch the fitting (``cell.diagram`` filters every other
pair: contact is its cost), so nothing there says whether the arm, the gripper and the pipe
clear the table, the feeder and the fitting. ``path_collisions`` builds the cell once more
for the check, with

- the table's and the feeder's visual shapes (they have no collision shapes) copied in as
  anchored proximity geometry, and optional planted obstacles (boxes);
- the arm, the gripper and the pipe checked against those and against the fitting, except
  the pipe-fitting pair the simulation is about; the arm's own links against each other
  are not checked (the controller's self-collision model does that);

and evaluates Drake's point-pair penetration at each configuration. ``check_export`` runs it
over the way in (a joint-space move to the start from ``PRE_APPROACH_M`` back along +z_H,
the pose to jog to before the start, docs/robot.md) and every sample of the three
movements, and names the first colliding bodies and sample.

Needs pydrake (cell layer); the exporter calls it when pydrake is installed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pih_drake.cell.kinematics import follow_branch
from pih_drake.cell.scenario import Scenario
from pih_drake.cell.transforms import inv_pose

#: The way in: a movej to the start from the start pose moved this far back along +z_H.
PRE_APPROACH_M = 0.10
#: Configurations of that movej checked (evenly in joint space, as movej moves).
PRE_APPROACH_SAMPLES = 25


@dataclass(frozen=True)
class Box:
    """A planted obstacle: a box of ``size_m`` (x, y, z) at ``X_W`` (4x4) in world."""

    name: str
    size_m: tuple[float, float, float]
    X_W: np.ndarray


@dataclass(frozen=True)
class Collision:
    """A colliding pair at a configuration of the checked path."""

    label: str
    body_a: str
    body_b: str
    depth_m: float


class _Checker:
    """The check's own cell diagram (built once per scenario and obstacles)."""

    def __init__(self, scenario: Scenario, obstacles: tuple[Box, ...]):
        from pydrake.geometry import (
            Box as DrakeBox,
        )
        from pydrake.geometry import (
            CollisionFilterDeclaration,
            GeometryInstance,
            GeometrySet,
            ProximityProperties,
        )
        from pydrake.math import RigidTransform
        from pydrake.systems.framework import DiagramBuilder

        from pih_drake.cell.diagram import add_cell

        builder = DiagramBuilder()
        cell = add_cell(builder, scenario)
        plant, sg = cell.plant, cell.scene_graph
        insp = sg.model_inspector()
        source = sg.RegisterSource("pih_drake_collision_check")
        plant_ctx = plant.CreateDefaultContext()
        self.names: dict = {}
        anchored = []

        def anchor(name, shape, X_WG):
            gid = sg.RegisterAnchoredGeometry(source, GeometryInstance(X_WG, shape, name))
            sg.AssignRole(source, gid, ProximityProperties())
            self.names[gid] = name
            anchored.append(gid)

        for inst_name in ("table", "feeder"):
            for bi in plant.GetBodyIndices(cell.instances[inst_name]):
                body = plant.get_body(bi)
                X_WB = plant.EvalBodyPoseInWorld(plant_ctx, body)
                for k, gid in enumerate(plant.GetVisualGeometriesForBody(body)):
                    X_WG = X_WB.multiply(insp.GetPoseInFrame(gid))
                    anchor(f"{inst_name}::{body.name()}[{k}]", insp.GetShape(gid).Clone(), X_WG)
        for box in obstacles:
            anchor(f"obstacle::{box.name}", DrakeBox(*box.size_m), RigidTransform(box.X_W))

        def geoms(*instances):
            s = GeometrySet()
            for n in instances:
                for bi in plant.GetBodyIndices(cell.instances[n]):
                    s.Add(plant.GetCollisionGeometriesForBody(plant.get_body(bi)))
            return s

        fixtures = GeometrySet(anchored)
        manager = sg.collision_filter_manager()
        manager.Apply(
            CollisionFilterDeclaration()
            .ExcludeBetween(geoms("pipe"), geoms("fitting"))  # the contact simulated
            .ExcludeBetween(fixtures, geoms("fitting"))  # the fitting stands in the feeder
        )
        # The base stands on the table: its own foot is not a collision.
        base = GeometrySet(
            plant.GetCollisionGeometriesForBody(plant.GetBodyByName("base_link", cell.arm))
        )
        manager.Apply(CollisionFilterDeclaration().ExcludeBetween(base, fixtures))
        self.diagram = builder.Build()
        self.cell, self.plant, self.sg, self.insp = cell, plant, sg, insp
        self.context = self.diagram.CreateDefaultContext()

    def name(self, gid) -> str:
        if gid in self.names:
            return self.names[gid]
        body = self.plant.GetBodyFromFrameId(self.insp.GetFrameId(gid))
        return f"{self.plant.GetModelInstanceName(body.model_instance())}::{body.name()}"

    def collisions(self, q) -> list[tuple[str, str, float]]:
        from pih_drake.cell.diagram import prepare_context, set_arm_positions

        pc = self.plant.GetMyMutableContextFromRoot(self.context)
        prepare_context(self.cell, pc)
        set_arm_positions(self.cell, pc, q)
        sgc = self.sg.GetMyContextFromRoot(self.context)
        query = self.sg.get_query_output_port().Eval(sgc)
        out = []
        for pair in query.ComputePointPairPenetration():
            a, b = sorted((self.name(pair.id_A), self.name(pair.id_B)))
            out.append((a, b, float(pair.depth)))
        return out


_CHECKERS: dict = {}


def _checker(scenario: Scenario, obstacles: tuple[Box, ...]) -> _Checker:
    key = (repr(scenario), tuple((b.name, b.size_m, b.X_W.tobytes()) for b in obstacles))
    if key not in _CHECKERS:
        _CHECKERS[key] = _Checker(scenario, obstacles)
    return _CHECKERS[key]


def path_collisions(scenario: Scenario, q, labels, obstacles=()) -> list[Collision]:
    """Every colliding pair at each configuration ``q[i]`` (labelled ``labels[i]``)."""
    checker = _checker(scenario, tuple(obstacles))
    out = []
    for qi, label in zip(np.asarray(q, dtype=float), labels):
        out += [Collision(label, a, b, d) for a, b, d in checker.collisions(qi)]
    return out


def checked_path(ex) -> tuple[np.ndarray, list[str]]:
    """The configurations of an export that are checked, with labels: the way in, then every
    sample of the three movements."""
    X_start = ex.joints.X_BT[0].copy()
    X_start[:3, 3] += PRE_APPROACH_M * ex.scenario.X_BH[:3, 2]
    X_BF = (X_start @ inv_pose(ex.scenario.X_FT))[None]
    q_pre, _, _ = follow_branch(np.zeros(1), X_BF, ex.kin, q_seed=ex.q[0])
    u = np.linspace(0.0, 1.0, PRE_APPROACH_SAMPLES)[:, None]
    way_in = (1 - u) * q_pre[0] + u * ex.q[0]
    seg = ex.path.segment_index(ex.times)
    names = [n for n, _, _ in ex.path.segments]
    labels = [f"the way in ({k}/{PRE_APPROACH_SAMPLES - 1})" for k in range(PRE_APPROACH_SAMPLES)]
    labels += [f"sample {i} ({names[int(s)]})" for i, s in enumerate(seg)]
    return np.concatenate([way_in, ex.q]), labels


def check_export(ex, obstacles=()) -> str | None:
    """One line naming the first collision of an export's path, or None if it is clear."""
    q, labels = checked_path(ex)
    hits = path_collisions(ex.scenario, q, labels, obstacles)
    if not hits:
        return None
    h = hits[0]
    return (
        f"collision check: {h.body_a} hits {h.body_b} at {h.label}, {h.depth_m * 1e3:.1f} mm deep"
        f" ({len(hits)} colliding pairs in all)"
    )


def export_collision_problem(ex) -> tuple[str | None, str | None]:
    """``(problem, note)`` for the exporter: the collision line or None, and a note when the
    check could not run (pydrake not installed: the robot-side install has no Drake)."""
    try:
        import pydrake  # noqa: F401
    except ImportError:
        return None, "note: collision check skipped (pydrake is not installed)"
    return check_export(ex), None
