"""The CSV files of a run: samples, candidates, the re-sampled table (Table 1), naive."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

from pih_drake.files import atomic_write_text
from pih_drake.params import PARAM_NAMES
from pih_drake.study.rundir import RunDir


def csv_text(header: list[str], rows: list[list]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        w.writerow([f"{v:.6g}" if isinstance(v, float) else v for v in r])
    return buf.getvalue()


def write_samples_csv(run: RunDir, stage: str, rows: list[dict]) -> Path:
    """The stage's JSONL log flattened (diagnostics as columns) for spreadsheets."""
    base = [k for k in rows[0] if k != "diag"] if rows else []
    diag_keys: list[str] = []
    for r in rows:
        for k in r.get("diag", {}):
            if k not in diag_keys:
                diag_keys.append(k)
    table = []
    for r in rows:
        d = r.get("diag", {})
        table.append(
            [r.get(k) for k in base]
            + [
                json.dumps(d[k]) if isinstance(d.get(k), (list, dict)) else d.get(k)
                for k in diag_keys
            ]
        )
    name = "samples.csv" if stage == "learn" else f"{stage}.samples.csv"
    out = run.file(name)
    atomic_write_text(out, csv_text(base + diag_keys, table))
    return out


def write_candidates(run: RunDir, cands: list[dict]) -> None:
    header = ["rank", "index", *PARAM_NAMES, "estimate", "half_width"]
    atomic_write_text(
        run.file("candidates.csv"), csv_text(header, [[c[h] for h in header] for c in cands])
    )


def write_resample(run: RunDir, table: list[dict]) -> None:
    header = ["rank", "index", *PARAM_NAMES, "estimate", "n", "successes", "mean", "ci"]
    if table and "status" in table[0]:
        header.append("status")
    atomic_write_text(
        run.file("resample.csv"), csv_text(header, [[t[h] for h in header] for t in table])
    )
