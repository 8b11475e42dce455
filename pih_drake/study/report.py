"""A run's report.md and its figures, rebuilt from the run directory's files.

``report RUN_DIR`` calls :func:`build_report` again, so a report never depends on the
process that ran the study. Links in a report are relative to the run directory.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from pih_drake.files import atomic_write_text, check_regular
from pih_drake.learning.history import figure4_crossings, rolling_success
from pih_drake.params import PARAM_NAMES
from pih_drake.study import plots, provenance, report_html, tables
from pih_drake.study.config import KERNEL_REPRESENTATIONS, StudyConfig
from pih_drake.study.markup import href, md_text
from pih_drake.study.run_meta import TIME_FORMAT, timestamp_s
from pih_drake.study.rundir import RunDir, model_phrases
from pih_drake.study.selection import (
    RATE_INTERVAL,
    closed_note,
    closed_points,
    contour_membership,
    level_pct,
    naive_summary,
    ordinal,
    rate_cell,
    rate_text,
)
from pih_drake.study.summary import (
    RunSummary,
    peak_force_N,
    summarize,
)


def progress_marks(n: int, count: int = 8) -> tuple[int, ...]:
    """Round iteration numbers (1, 2, 5 x 10^k apart) at which progress.png tabulates the
    points left, as the table under the paper's Figure 4."""
    if n < 2:
        return ()
    raw = n / count
    mag = 10 ** int(np.floor(np.log10(raw)))
    step = next(m * mag for m in (1, 2, 5, 10) if m * mag >= raw)
    step = max(1, int(round(step)))
    return tuple(range(step, n + 1, step))


def _wall(run: RunDir) -> tuple[float, list[dict]]:
    """Total wall time of a run's sessions, and the sessions with ``wall_s`` and ``status``.

    A session that never recorded its end is the running one (this process's: counted up
    to now) or was killed: it ended with its last log row (rows carry their Unix time ``t``),
    and is labelled ``killed``.
    """

    def start_of(s: dict) -> float:
        if isinstance(s.get("started_t"), (int, float)):
            return float(s["started_t"])
        return timestamp_s(s["started"])  # typed by run.json's reader

    sessions = run.read_meta()["sessions"]
    times: list[float] | None = None
    total = 0.0
    for i, s in enumerate(sessions):
        if "ended" not in s:
            start = start_of(s)
            if i == run.current_session:
                s["wall_s"], s["status"] = time.time() - start, "this session"
            else:
                if times is None:  # the rows' times, read once
                    times = [
                        float(r["t"])
                        for log in [*run.path.glob("*.jsonl"), *run.path.glob("*.jsonl.gz")]
                        for r in run.log(log.name.split(".")[0]).read()
                        if isinstance(r.get("t"), (int, float))
                    ]
                end = start_of(sessions[i + 1]) if i + 1 < len(sessions) else math.inf
                last = max((t for t in times if start <= t < end), default=start)
                s["wall_s"], s["status"] = last - start, "killed"
        total += float(s.get("wall_s") or 0.0)
    return total, sessions


def _log_links(run: RunDir, stage: str, flat: str) -> str:
    """Links to a stage's log and its flattened CSV, as they are on disk."""
    log = run.log(stage)
    links = [f"[{log.name}]({log.name})"]
    if run.file(flat).is_file():
        links.append(f"[{flat}]({flat})")
    return ", ".join(links) + "."


def _replay_item(run: RunDir, name: str, what: str) -> str:
    """One replay in the report's list: a link to it if the file is there, its line escaped."""
    label = md_text(Path(name).stem)
    if not check_regular(run.file(name)):
        return f"- {label} (missing): {md_text(what)}"
    return f"- [{label}]({href(name)}) ({md_text(what)})"


def _provenance_lines(run: RunDir) -> list[str]:
    """The report's provenance item; none for a run from before it was recorded (whose
    report stays as it was; the ``report`` command says so on stderr)."""
    lines = provenance.describe(run.read_meta())
    if lines == [provenance.NOT_RECORDED]:
        return []
    return ["- Provenance (run.json `provenance`): " + "; ".join(lines) + "."]


def _fmt_s(s: float) -> str:
    if s < 120:
        return f"{s:.1f} s"
    if s < 7200:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.2f} h"


def _pct(p: float) -> str:
    return "n/a" if p != p else f"{100 * p:.1f}"


def learner_summary(lc, learner) -> str:
    """One line on the learner of a run: representation, bandwidth and how it was chosen."""
    text = f"{lc.representation.upper()} representation"
    if lc.representation in KERNEL_REPRESENTATIONS:
        text += f", bandwidth {list(lc.bandwidth)}"
        if lc.representation == "adaptive":
            text += f" x {list(lc.adaptive_scales)}"
        if lc.online_cv:
            text += f" re-selected by CV online after {lc.cv_first}, 2x, 4x ... outcomes"
            history = getattr(learner, "bandwidth_history", None)
            if history:
                steps = "; ".join(f"{n}: [{', '.join(f'{v:.3g}' for v in h)}]" for n, h in history)
                text += f" (outcomes: bandwidth {steps})"
            else:
                text += " (not reached: the start bandwidth throughout)"
        else:
            text += " (fixed)"
    if lc.selection == "batch_aware":
        text += ", batch-aware selection"
    return text


def resample_summary(cfg: StudyConfig, table: list[dict], n_res: int) -> str:
    """One sentence: how the candidates were re-sampled and what it cost."""
    r = cfg.resample
    if r.mode == "fixed":
        return f"{n_res} of {r.candidates} x {r.repeats} re-sampling simulations (fixed)."
    rs = r.race()
    if r.entry == "lazy":
        return (
            f"{n_res} re-sampling simulations, sequential with lazy entry (at most"
            f" {r.candidates} x {r.max_per_candidate} = {r.candidates * r.max_per_candidate}):"
            f" candidates enter one at a time in the learner's order, each screened with"
            f" {r.batch} episodes (exact Clopper-Pearson, Bonferroni over candidates, sides and"
            f" rounds: {100 * r.confidence:g} % for all at once), and one that can still reach"
            f" the target is certified once {rs.confirm_size} fresh episodes in a row succeed,"
            f" run in chunks of {rs.confirm_batch or r.batch} (one-sided"
            f" {100 * r.confidence:g} % lower bound >= {100 * r.target:g} %, at most"
            f" {r.attempts} confirmation runs; pih_drake.learning.racing)."
        )
    return (
        f"{n_res} re-sampling simulations, sequential (at most {r.candidates} x "
        f"{r.max_per_candidate} = {r.candidates * r.max_per_candidate}): rounds of {r.batch}"
        f" per candidate drop those whose upper bound falls below the best lower bound "
        f"(exact Clopper-Pearson, Bonferroni over candidates, sides and rounds: "
        f"{100 * r.confidence:g} % for all at once), and the leader is certified once "
        f"{rs.confirm_size} fresh episodes in a row succeed (one-sided {100 * r.confidence:g} %"
        f" lower bound >= {100 * r.target:g} %, at most {r.attempts} confirmation runs; "
        "pih_drake.learning.racing)."
    )


def certificate_line(cfg: StudyConfig, chosen: dict) -> str:
    """The sequential procedure's statement about the chosen set (empty in fixed mode)."""
    r = cfg.resample
    if r.mode != "sequential" or "certified" not in chosen:
        return ""
    if chosen["certified"]:
        return (
            f" **Certified: success rate >= {100 * r.target:g} % with {100 * r.confidence:g} %"
            f" confidence** ({chosen['status']})."
        )
    return (
        f" Not certified at {100 * r.target:g} % ({chosen['status'] or 'no confirmation run'}):"
        " the best of the candidates, not proven to reach the target."
    )


def stop_line(stage: dict, n: int, iterations: int) -> str:
    """Where and why learning stopped (run.json's learn stage), one sentence."""
    if stage.get("stop_reason"):
        at = stage.get("stopped_at", n)
        queued = f" (decided at {at}; the batch queued by then was told too)" if at != n else ""
        return f"Learning stopped after {n} simulations: {stage['stop_reason']}{queued}."
    if n >= iterations:  # a run from before the stopping rule: its fixed budget
        return f"Learning stopped after {n} simulations: the budget of {iterations} simulations."
    return f"Learning has not stopped yet ({n} simulations so far)."


def force_limit_line(cfg: StudyConfig) -> str:
    """The report's line on the protective stop (the Drake backend only)."""
    if cfg.simulator.backend != "drake":
        return "- Protective stop: none (the surrogate backend models no contact force)."
    return (
        f"- Protective stop: {cfg.simulator.resolved_force_limit_N:g} N on the contact force "
        "averaged over the stop's window (`simulator.force_limit_N`; the UR's default safety "
        "force is 150 N); `report . --force-limit N` recomputes this report for a lower limit."
    )


def _unknowns_lines(cfg: StudyConfig, run=None) -> list[str]:
    """The grasp and the model's unknowns (the Drake backend; a run before the fields: the
    weld, nominal)."""
    grasp, text = model_phrases(cfg.simulator, run.read_meta() if run is not None else None)
    lines = [] if grasp is None else [f"- Grasp: {md_text(grasp)}."]
    return lines + ([] if text is None else [f"- Unknowns: {md_text(text)}."])


def peak_force_stats(rows: list[dict]) -> dict[int, tuple[float, float]]:
    """Per grid index, the median and 95th percentile of the episodes' logged peak forces, N."""
    by: dict[int, list[float]] = {}
    for r in rows:
        f = peak_force_N(r)
        if f is not None:
            by.setdefault(int(r["index"]), []).append(f)
    return {i: (float(np.median(v)), float(np.percentile(v, 95))) for i, v in by.items()}


def build_report(
    run: RunDir,
    cfg: StudyConfig,
    naive=None,
    summary: RunSummary | None = None,
    note: list[str] | None = None,
) -> Path:
    """(Re)build a run's report.md, tables and figures from its files.

    Args:
        naive: ``(run, cfg)`` of a naive run, whose per-point rates join the candidates table.
        summary: the learn run's summary if the caller has it (else it is computed here).
        note: markdown lines put first under the title (what this report is, if not the run's).
    """
    kind = run.kind
    if kind == "naive":
        return build_naive_report(run, cfg, run.log("naive").read())
    if kind == "bandwidth":
        return run.file("report.md")
    s = summary if summary is not None else summarize(run, cfg)
    grid, learner, rows, res_rows = s.grid, s.learner, s.rows, s.resample_rows
    cands, table, chosen = s.candidates, s.table, s.chosen
    if rows and not run.log("learn").archived:  # an archived run keeps only its log
        tables.write_samples_csv(run, "learn", rows)
    tables.write_candidates(run, cands)
    n_res = sum(t["n"] for t in table)
    if res_rows:
        tables.write_resample(run, table)
    it = np.array([r["iteration"] for r in rows])
    cand = np.array([r["candidates"] for r in rows])
    out = np.array([r["success"] for r in rows], dtype=bool)
    window = cfg.learner.rolling_window
    rep = cfg.learner.representation.upper()
    plots.plot_progress(
        run.file("progress.png"),
        it,
        cand,
        out,
        window,
        f"{cfg.name}: {rep}, {len(grid)} points, seed {cfg.seed}",
        progress_marks(len(rows)),
    )
    mean, hw = learner.estimate()
    has_slices = plots.plot_slices(
        run.file("slices.png"),
        grid,
        mean,
        f"{cfg.name}: {rep} success estimate after {len(rows)} simulations",
        best=tuple(c["index"] for c in cands),
        bad=tuple(s.bad),
        chosen=chosen["index"] if chosen else None,
    )
    naive_tab = None
    if naive is not None:
        nrun, ncfg = naive
        naive_tab = naive_summary(ncfg.grid.build(), nrun.log("naive").read(), ncfg.learner.z)
    roll = 100.0 * rolling_success(out, window)
    wall, sessions = _wall(run)
    sims = len(rows) + len(res_rows)
    sim_wall = sum(r["wall_s"] for r in rows) + sum(r["wall_s"] for r in res_rows)
    replays = run.stage("replays")
    lines = [
        f"# Study report: {md_text(cfg.name)}",
        "",
        *(note or []),
        "## What was run",
        "",
        f"- Learner: {learner_summary(cfg.learner, learner)}"
        + f", z = {cfg.learner.z}, {cfg.learner.batch_size} points per round.",
        f"- Grid: {' x '.join(str(a.steps) for a in grid.axes)} = {len(grid)} points over "
        + ", ".join(f"{a.name} [{a.lo:g}, {a.hi:g}]" for a in grid.axes)
        + (
            ", fixed " + ", ".join(f"{k} = {v:g}" for k, v in grid.fixed.items())
            if grid.fixed
            else ""
        )
        + ".",
        f"- Simulator: {cfg.simulator.backend}; perturbation {cfg.simulator.perturbation.describe()};"
        f" study seed {cfg.seed}.",
        *_unknowns_lines(cfg, run),
        force_limit_line(cfg),
        f"- Iterations: {len(rows)} of {cfg.iterations} learning simulations; "
        + resample_summary(cfg, table, n_res),
        f"- Wall time: {_fmt_s(wall)} over {len(sessions)} session(s) ("
        + "; ".join(
            f"{s.get('executor', '?')}: {_fmt_s(float(s.get('wall_s') or 0))}, {s.get('status', 'this session')}"
            for s in sessions
        )
        + f"); {sims / wall:.1f} simulations/s overall, {1000 * sim_wall / max(sims, 1):.1f} ms"
        " per episode (worker wall time)."
        if wall > 0
        else f"- Wall time: not finished ({len(sessions)} session(s)).",
        "- Resolved config: [config.yaml](config.yaml); sample log: "
        + _log_links(run, "learn", "samples.csv"),
        *_provenance_lines(run),
        "",
        "## Chosen parameter set",
        "",
    ]
    if chosen is not None and chosen["n"] > 0:
        lines += [
            f"**x = {chosen['x_mm']:.3f} mm, theta = {chosen['theta_deg']:.3f} deg, "
            f"phi = {chosen['phi_deg']:.3f} deg, y = {chosen['y_mm']:.3f} mm** "
            f"(grid index {chosen['index']}, candidate {chosen['rank']}):",
            f"re-sampled success {rate_text(chosen['successes'], chosen['n'], cfg.learner.z)};"
            " learner estimate "
            f"{_pct(chosen['estimate'])} % +- {_pct(chosen['half_width'])} %."
            + certificate_line(cfg, chosen),
            "",
            "Export it for the robot, from this folder: `python -m pih_drake.study export .`"
            f" (or `--params {chosen['x_mm']:g} {chosen['theta_deg']:g} {chosen['phi_deg']:g}"
            f" {chosen['y_mm']:g}`).",
        ]
    elif chosen is not None:
        lines += [
            f"Best candidate (not re-sampled): x = {chosen['x_mm']:.3f} mm, theta = "
            f"{chosen['theta_deg']:.3f} deg, phi = {chosen['phi_deg']:.3f} deg, estimate "
            f"{_pct(chosen['estimate'])} % +- {_pct(chosen['half_width'])} %."
        ]
    lines += ["", "## Candidates (the paper's Table 1)", ""]
    head = "| # | index | x [mm] | theta [deg] | phi [deg] | learner [%] |"
    sep = "| --- | --- | --- | --- | --- | --- |"
    z = cfg.learner.z
    interval = f"{level_pct(z):g} % {RATE_INTERVAL}"
    if naive_tab is not None:
        head += f" naive [%] ({interval}) |"
        sep += " --- |"
    head += f" re-sampled [%] ({interval}) |"
    sep += " --- |"
    if table and "status" in table[0]:
        head += " sequential |"
        sep += " --- |"
    peaks = peak_force_stats(res_rows)
    if peaks:
        head += " peak force [N], median / 95 % |"
        sep += " --- |"
    lines += [head, sep]
    for t in table:
        line = (
            f"| {t['rank']} | {t['index']} | {t['x_mm']:.3f} | {t['theta_deg']:.3f} | "
            f"{t['phi_deg']:.2f} | {_pct(t['estimate'])} +- {_pct(t['half_width'])} |"
        )
        if naive_tab is not None:
            nt = naive_tab.get(t["index"])
            line += f" {rate_cell(nt[3], nt[2], z)} (n={nt[2]}) |" if nt else " - |"
        line += f" {rate_cell(t['successes'], t['n'], z)} (n={t['n']}) |" if t["n"] else " - |"
        if "status" in t:
            line += f" {t['status'] or '-'} |"
        if peaks:
            pk = peaks.get(t["index"])
            line += f" {pk[0]:.0f} / {pk[1]:.0f} |" if pk else " - |"
        lines.append(line)
    mark = 2000 if len(grid) > 2000 else len(grid) // 2
    crossings = figure4_crossings(out, cand, window, mark)
    m80, m90, cmark = crossings["to_80"], crossings["to_90"], crossings["to_lt_mark"]
    if peaks:
        lines += [
            "",
            "Peak force: the largest contact force on the pipe averaged over the protective"
            " stop's window, per re-sampling episode (the number the stop compares with its"
            " limit).",
        ]
    lines += [
        "",
        "## Progress (the paper's Figure 4)",
        "",
        "![progress](progress.png)",
        "",
        f"Blue: grid points still in consideration after global exclusion; red: success rate over"
        f" the last {window} simulations. Rolling success reached 80 % at iteration "
        f"{m80 or '- (not reached)'}, 90 % at {m90 or '- (not reached)'}; fewer than {mark}"
        f" points were left from iteration {cmark or '- (not reached)'}"
        + (" (paper, KDE: 633, 1610, 722)" if mark == 2000 else "")
        + ". Final: "
        f"{int(cand[-1]) if len(cand) else '-'} points in consideration, rolling success "
        f"{roll[-1]:.1f} %."
        if len(roll)
        else "No simulations yet.",
        "",
        stop_line(run.stage("learn"), len(rows), cfg.iterations),
        "",
    ]
    if has_slices:
        lines += [
            "## Success estimate (the paper's Figure 5)",
            "",
            "![slices](slices.png)",
            "",
            "Cross-sections of the learner's success estimate over x and theta at each phi; "
            "blue: the separated best candidates, star: the chosen set, yellow: bad points "
            "(sampled failures next to it), red line: the 99 % contour.",
            "",
        ]
    lines += ["## Replays", ""]
    files = replays.get("files", [])
    if files:
        lines += [_replay_item(run, f, d) for f, d in zip(files, replays.get("what", files))]
    else:
        why = replays.get("why", "not requested (report.replays: false)")
        lines.append(f"No replays: {md_text(why)}.")
    lines.append("")
    text = "\n".join(lines)
    path = run.file("report.md")
    atomic_write_text(path, text)
    report_html.write_beside(path)
    run.set_stage("report", status="done", written=time.strftime(TIME_FORMAT, time.gmtime()))
    return path


def build_naive_report(run: RunDir, cfg: StudyConfig, rows: list[dict]) -> Path:
    """naive.csv, slices.png and report.md of a naive run."""
    grid = cfg.grid.build()
    summ = naive_summary(grid, rows, cfg.learner.z)
    header = ["index", *PARAM_NAMES, "n", "successes", "mean", "half_width"]
    table = []
    for i, (p, hw, n, k) in sorted(summ.items()):
        table.append([i, *grid.params(i).as_dict().values(), n, k, p, hw])
    atomic_write_text(run.file("naive.csv"), tables.csv_text(header, table))
    if rows and not run.log("naive").archived:
        tables.write_samples_csv(run, "naive", rows)
    mean = np.full(len(grid), np.nan)
    for i, v in summ.items():
        mean[i] = v[0]
    note = closed_note(cfg.naive.stop_after_failures, cfg.naive.repeats)
    plots.plot_slices(
        run.file("slices.png"),
        grid,
        mean,
        f"{cfg.name}: naive sampling ({len(rows)} simulations)" + (f"\n{note}" if note else ""),
        contour=(0.95, 0.99),
        only_populated=True,
        label="naive success [%]",
    )
    wall, sessions = _wall(run)
    best = sorted(summ.items(), key=lambda kv: (-kv[1][0], -kv[1][2]))[:10]
    lines = [
        f"# Naive sampling report: {md_text(cfg.name)}",
        "",
        f"- {len(rows)} simulations over {len(summ)} grid points ({cfg.naive.repeats} each planned"
        f"{_stop_text(cfg, summ)}), simulator {cfg.simulator.backend}, seed {cfg.seed}.",
        f"- Perturbation {cfg.simulator.perturbation.describe()}.",
        *_unknowns_lines(cfg, run),
        *_contour_lines(cfg, summ),
        f"- Wall time {_fmt_s(wall)} over {len(sessions)} session(s).",
        "- Per-point table: [naive.csv](naive.csv); samples: "
        + _log_links(run, "naive", "naive.samples.csv"),
        "",
        "![slices](slices.png)",
        "",
        f"| index | x [mm] | theta [deg] | phi [deg] | success [%]"
        f" ({level_pct(cfg.learner.z):g} % {RATE_INTERVAL}) | n |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for i, (_p, _hw, n, k) in best:
        q = grid.params(i)
        lines.append(
            f"| {i} | {q.x_mm:.3f} | {q.theta_deg:.3f} | {q.phi_deg:.2f}"
            f" | {rate_cell(k, n, cfg.learner.z)} | {n} |"
        )
    path = run.file("report.md")
    atomic_write_text(path, "\n".join(lines) + "\n")
    report_html.write_beside(path)
    return path


def _stop_text(cfg: StudyConfig, summ: dict) -> str:
    """``, a point closed at its 2nd failure: 130 closed after 2-15 episodes`` ('' if no stop)."""
    k_stop, repeats = cfg.naive.stop_after_failures, cfg.naive.repeats
    if k_stop is None:
        return ""
    n = np.array([v[2] for v in summ.values()], int)
    k = np.array([v[3] for v in summ.values()], int)
    closed = n[closed_points(k, n, repeats, k_stop)].tolist()
    where = f" after {min(closed)}-{max(closed)} episodes" if closed else ""
    return (
        f"; a point is closed at its {ordinal(k_stop)} failure (naive.stop_after_failures):"
        f" {len(closed)} closed{where}"
    )


def _contour_lines(cfg: StudyConfig, summ: dict) -> list[str]:
    """The points inside the map's 99 % and 95 % contours (``contour_membership``)."""
    if not summ:
        return []
    n = np.array([v[2] for v in summ.values()])
    k = np.array([v[3] for v in summ.values()])
    repeats = cfg.naive.repeats
    parts, undecided = [], 0
    for level in (0.99, 0.95):
        inside, decided = contour_membership(k, n, repeats, level)
        need = math.ceil(level * repeats - 1e-9)
        least = "" if need == repeats else "at least "
        parts.append(
            f"{int(inside.sum())} inside the {100 * level:g} % contour ({least}{need} of {repeats})"
        )
        undecided = max(undecided, int((~decided).sum()))
    line = "- " + ", ".join(parts)
    if undecided:
        line += f"; {undecided} points undecided (fewer than {repeats} episodes, too few failures)"
    return [line + "."]
