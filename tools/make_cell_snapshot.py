"""Write a self-contained Meshcat page of the cell (the picture in docs/cell.md).

    python tools/make_cell_snapshot.py docs/cell.html

The pipe is 30 mm in front of the bore, coaxial with it. ``tests/test_cell_browser.py`` runs
this script and renders the page in headless Chromium.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from pih_drake.cell.diagram import (
    Cell,
    build_cell,
    make_meshcat,
    nominal_configuration,
    set_arm_positions,
)

#: Snapshot camera (world frame): in front of the cell, left of the bore axis, slightly above.
SNAPSHOT_CAMERA_M = (0.78, -0.50, 0.42)
SNAPSHOT_TARGET_M = (0.42, 0.0, 0.24)


def write_snapshot(cell: Cell, path: str | Path, standoff_m: float = 0.03) -> Path:
    """Publish the cell with the pipe ``standoff_m`` in front of the bore, coaxial with it, to
    the cell's Meshcat and save ``Meshcat.StaticHtml()`` (a self-contained page) to ``path``."""
    if cell.meshcat is None:
        raise ValueError("write_snapshot needs a cell built with a meshcat")
    ctx = cell.create_context()
    pc = cell.plant_context(ctx)
    set_arm_positions(cell, pc, nominal_configuration(cell, pc, standoff_m))
    cell.diagram.ForcedPublish(ctx)
    cell.meshcat.SetProperty("/Grid", "visible", False)
    cell.meshcat.SetProperty("/Axes", "visible", False)
    cell.meshcat.SetCameraPose(np.array(SNAPSHOT_CAMERA_M), np.array(SNAPSHOT_TARGET_M))
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(cell.meshcat.StaticHtml())
    return p


if __name__ == "__main__":
    print(write_snapshot(build_cell(meshcat=make_meshcat()), sys.argv[1]))
