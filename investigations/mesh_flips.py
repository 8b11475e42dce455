"""The pairs on which the pipe's 1 mm mesh and the 0.5 mm mesh disagree, re-run at 0.25 mm.

The mesh row of ``python -m benchmarks.bench_fidelity converge`` (margin 0, 1 ms; the pipe's
resolution hint 1 mm against 0.5 mm) flips a few of the 1260 fidelity pairs. This reads those
flips from the converge log and simulates each once more at a 0.25 mm hint, to tell which of
the two meshes the finer one agrees with.

    python -m benchmarks.bench_fidelity converge        # first: the log
    python -m investigations.mesh_flips [--log benchmarks/results/fidelity_converge.jsonl]

The log's config names carry a hash of the simulator code; the newest complete pair of
``m0_1ms`` and ``m0_1ms_res05`` runs is used whatever its hash (the configurations name every
setting, so the outcomes do not depend on the defaults).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

from benchmarks import bench_fidelity as bf

FINE = bf.CONVERGENCE["m0_1ms_res025"]


def flips(log: Path) -> list[tuple[dict, dict]]:
    """(1 mm row, 0.5 mm row) of every pair whose outcome differs between the two meshes."""
    rows: dict = defaultdict(dict)
    for line in log.read_text().splitlines():
        try:
            d = json.loads(line)
        except json.JSONDecodeError:
            continue  # a line cut by a kill
        rows[bf.key(d)][d["config"].rsplit("-", 1)[0]] = d
    both = [
        (v["m0_1ms"], v["m0_1ms_res05"])
        for v in rows.values()
        if {"m0_1ms", "m0_1ms_res05"} <= set(v)
    ]
    print(f"{len(both)} pairs run with both meshes in {log.name}")
    return [(a, b) for a, b in both if a["success"] != b["success"]]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--log", type=Path, default=bf.RESULTS / "fidelity_converge.jsonl")
    a = ap.parse_args(argv)
    if not a.log.is_file():
        print(
            f"error: --log: {a.log} not found (run bench_fidelity converge first)", file=sys.stderr
        )
        return 2
    pairs = flips(a.log)
    bf._init({"r025": FINE})
    agree_05 = 0
    for coarse, fine in pairs:
        job = {k: coarse[k] for k in ("stratum", "x_mm", "theta_deg", "phi_deg", "y_mm", "seed")}
        r = bf._episode("r025", job)
        agree_05 += r["success"] == fine["success"]
        print(
            f"x {job['x_mm']:+.2f} mm theta {job['theta_deg']:5.2f} phi {job['phi_deg']:5.2f}"
            f" ({job['stratum']}, seed {job['seed']}): 1 mm {coarse['reason']}"
            f" ({coarse['peak_force_N']:.0f} N), 0.5 mm {fine['reason']} ({fine['peak_force_N']:.0f} N),"
            f" 0.25 mm {r['reason']} ({r['peak_force_N']:.0f} N; {r['cpu_s']:.2f} s CPU)",
            flush=True,
        )
    print(f"0.25 mm agrees with 0.5 mm on {agree_05} of {len(pairs)} flips")
    return 0


if __name__ == "__main__":
    sys.exit(main())
