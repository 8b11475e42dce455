"""benchmarks/paper_reproduction.py on small surrogate runs: the tables it prints are the runs'."""

import json

import yaml

from benchmarks import paper_reproduction as PR
from pih_drake.study.__main__ import main
from pih_drake.study.rundir import RunDir

FAST = ["--executor", "inline", "--no-progress", "--simulator", "surrogate"]


def test_reproduction_tables_come_from_the_map_and_the_studies(tmp_path, capsys):
    cfg = tmp_path / "study.yaml"
    cfg.write_text(
        yaml.safe_dump(
            {
                "iterations": 160,
                "grid": {
                    "axes": [
                        {"name": "x_mm", "lo": -5.0, "hi": 5.0, "steps": 9},
                        {"name": "theta_deg", "lo": 0.0, "hi": 30.0, "steps": 7},
                        {"name": "phi_deg", "lo": 0.0, "hi": 22.5, "steps": 3},
                    ]
                },
                "resample": {"candidates": 4, "repeats": 5, "mode": "fixed"},
                "report": {"replays": False},
                "naive": {"repeats": 1, "slices": {"phi_deg": [0.0, 11.25]}},
            }
        )
    )
    runs = {name: tmp_path / name for name in ("map", "kde")}
    assert main(["naive", "--config", str(cfg), "--out", str(runs["map"]), *FAST]) == 0
    kde = ["learn", "--config", str(cfg), "--bandwidth-selection", "fixed"]
    assert main([*kde, "--out", str(runs["kde"]), *FAST]) == 0
    capsys.readouterr()
    out = tmp_path / "docs"
    args = ["--map", str(runs["map"]), "--default", str(runs["kde"]), "--paper-method"]
    args += [str(runs["kde"]), "--wilson", str(runs["kde"]), "--out", str(out)]
    assert PR.main(args) == 0
    text = capsys.readouterr().out
    assert "126 naive episodes over 126 grid points, 1-1 per point" in text
    summary = json.loads((out / "paper_reproduction.json").read_text())
    # every candidate of the study is in Table 1 with the map's own count at its grid point
    naive = RunDir(runs["map"]).log("naive").read()
    cands = [
        int(line.split(",")[1])
        for line in (runs["kde"] / "candidates.csv").read_text().splitlines()[1:]
    ]
    on_map = [i for i in cands if any(r["index"] == i for r in naive)]
    s = summary["default study (online CV)"]
    assert s["candidates"] == 4 and s["on_map"] == len(on_map)
    full = [i for i in on_map if all(r["success"] for r in naive if r["index"] == i)]
    assert s["in99"] == len(full)  # a success at the point (1 of 1): inside the 99 % contour
    for name in ("KDE, paper's method", "Wilson score"):
        assert summary[f"fig4 {name}"]["simulations"] == 160
    assert (out / "paper_reproduction_map.png").stat().st_size > 5000
    assert (out / "paper_reproduction_fig4.png").stat().st_size > 5000
