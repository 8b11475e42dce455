"""Meshcat replays of episodes: the visualisers, the camera, the recording, the HTML page.

Only a runner's recording rig (built at the first ``run(..., record=path)``) has these;
episodes without ``record`` never pay for visualisation. The page around Meshcat's static
HTML is ``pih_drake.sim.replay_page``.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from pih_drake.params import ActionParams

#: Replay camera position and target relative to the hole entry, world frame, m.
REPLAY_CAMERA_FROM_HOLE_M = np.array([-0.015, -0.075, 0.02])
REPLAY_TARGET_FROM_HOLE_M = np.array([-0.008, 0.0, 0.0])
#: Illustration geometry of the fitting body in Meshcat (see-through in replays).
FITTING_MESHCAT_PATH = "/drake/visualizer/fitting/fitting/fitting/body"
#: Contact force arrows: a 100 N force is a 10 cm arrow.
NEWTONS_PER_METER = 1000.0
#: The settings a replay's caption shows.
CAPTION_LIMITS = ("success_depth_m", "force_limit_N", "jam_lag_m", "jam_timeout_s")


def add_visualizers(builder, cell, meshcat, fps: float) -> tuple[float, float]:
    """Add Meshcat illustration and contact-force visualisers publishing at ``fps``.

    Returns:
        The contact arrows' scales ``(N per m, N m per m)`` (the replay's legend).
    """
    from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role
    from pydrake.multibody.meshcat import ContactVisualizer, ContactVisualizerParams

    period = 1.0 / fps
    vp = MeshcatVisualizerParams(role=Role.kIllustration, publish_period=period)
    MeshcatVisualizer.AddToBuilder(builder, cell.scene_graph, meshcat, vp)
    cp = ContactVisualizerParams()
    cp.publish_period = period
    cp.newtons_per_meter = NEWTONS_PER_METER
    ContactVisualizer.AddToBuilder(builder, cell.plant, meshcat, cp)
    return cp.newtons_per_meter, cp.newton_meters_per_meter


def place_camera(meshcat, X_WH: np.ndarray) -> None:
    """Look at the bore entry from the side, a little from above and from the robot.

    Close enough that millimetre motion of the pipe in the (see-through) fitting reads in
    the replay (the whole cell is 1 m across).
    """
    h = X_WH[:3, 3]
    meshcat.SetCameraPose(h + REPLAY_CAMERA_FROM_HOLE_M, h + REPLAY_TARGET_FROM_HOLE_M)


def start_recording(meshcat, fps: float) -> None:
    """Start a fresh recording (the previous episode's is deleted)."""
    meshcat.DeleteRecording()
    meshcat.StartRecording(fps, False)


def stop_recording(meshcat) -> None:
    """Stop recording and publish the animation (``StaticHtml`` then contains it)."""
    meshcat.StopRecording()
    meshcat.PublishRecording()


def replay_file(record: str | Path, params: ActionParams, seed: int) -> Path:
    """The replay's path: ``record``, or in a directory ``episode_<x>_<theta>_<phi>_<y>_s<seed>.html``."""
    p = Path(record)
    if not p.is_dir():
        return p
    name = (
        f"episode_{params.x_mm:g}_{params.theta_deg:g}_{params.phi_deg:g}_{params.y_mm:g}"
        f"_s{seed}.html"
    )
    return p / re.sub(r"[^\w.\-]", "_", name)


def write_replay(meshcat, arrow_scales, record, result, segments, settings) -> Path:
    """Write the episode just recorded in ``meshcat`` as a captioned replay page.

    Args:
        meshcat: the recording rig's Meshcat, recording published.
        arrow_scales: the contact arrows' scales (``add_visualizers``).
        record: file or directory (``replay_file``).
        result: the episode's ``EpisodeResult``.
        segments: the path's phases (``InsertionPath.segments``).
        settings: the ``SimSettings`` whose limits the caption shows.
    """
    from pih_drake.sim import replay_page

    if not meshcat.HasPath(FITTING_MESHCAT_PATH):
        raise RuntimeError(f"no fitting geometry at {FITTING_MESHCAT_PATH} to make see-through")
    meshcat.SetProperty(FITTING_MESHCAT_PATH, "modulated_opacity", replay_page.FITTING_OPACITY)
    info = result.to_dict()
    info["phases"] = segments
    info["limits"] = {k: getattr(settings, k) for k in CAPTION_LIMITS}
    info["force_N_per_m"], info["moment_Nm_per_m"] = arrow_scales
    p = replay_file(record, result.params, result.seed)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(replay_page.replay_page(meshcat.StaticHtml(), info))
    return p
