"""``python -m pih_drake.study <command>``: run studies, resume them, report, replay, export.

Commands (``--help`` on each for its options)::

    learn      the paper's online learning (default config: studies/paper.yaml)
               (without a command: this list)
    naive      naive sampling: every grid point (or a subset) N times
    resample   re-simulate a finished run's best separated candidates N times each
    bandwidth  cross-validated KDE bandwidth from uniform samples, written into a config
    replay     Meshcat HTML replay of a parameter set, or of a run's best and bad points
               (--compare: side by side in one page)
    export     trajectory files of a parameter set or of a run's choice, for the robot
    calibrate  the real cell's scenario from a taught hole pose (pih_drake.robot.calibrate)
    report     (re)build a run's report.md (and report.html), figures and tables
    status     what a learn run knows now (running or stopped): candidates, the stopping
               rule's state, the best set so far (reads only)

Exit codes: 0 done, 1 failed while running (also: a file-system error after episodes ran;
what is logged stays), 2 bad command line, config or run directory, or a file that cannot be
read or written (one line naming the field, file or line, or the path and the cause; nothing
written; also: the run directory is being written by another process), 130 interrupted by Ctrl-C or SIGTERM (the run directory can be
resumed).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from pih_drake.config import ConfigError
from pih_drake.study.executors import ExecutorError
from pih_drake.study.rundir import RunDirError

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


class UsageError(Exception):
    """Bad command line: exit code 2 with a one-line message."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage block
        raise UsageError(f"{self.prog}: {message} (see --help)")


# --- options -----------------------------------------------------------------------------
#: CLI flag -> dotted config field it overrides.
OVERRIDES = {
    "seed": "seed",
    "iterations": "iterations",
    "workers": "execution.workers",
    "executor": "execution.executor",
    "scheduler": "execution.scheduler",
    "representation": "learner.representation",
    "bandwidth_selection": "learner.bandwidth_selection",
    "batch_size": "learner.batch_size",
    "learn_stop": "learn.stop.kind",
    "simulator": "simulator.backend",
    "out": "output.run_dir",
    "repeats": None,  # command specific
    "stop_after_failures": None,  # naive
}
#: Options that may change when resuming (they do not change the results).
RESUMABLE = {"workers", "executor", "scheduler", "iterations"}


def _seed_arg(text: str) -> int:
    """An episode seed as ``learn`` accepts it: an integer in [0, 2**63)."""
    try:
        seed = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text[:40]!r}") from None
    if not 0 <= seed < 2**63:
        raise argparse.ArgumentTypeError(f"must be in [0, 2**63), got {text[:40]}")
    return seed


def _add_run_options(p: argparse.ArgumentParser, learn: bool = True) -> None:
    p.add_argument(
        "--config",
        metavar="FILE",
        help="study YAML, or a shipped study by name: paper (default), quick, paper_map",
    )
    p.add_argument("--resume", metavar="RUN_DIR", help="continue an interrupted run")
    _add_unverified(p)
    p.add_argument("--seed", type=int, metavar="S", help="study seed")
    if learn:
        p.add_argument("--iterations", type=int, metavar="N", help="simulations to learn from")
        from pih_drake.learning import REPRESENTATIONS

        p.add_argument("--representation", choices=tuple(REPRESENTATIONS))
        p.add_argument(
            "--bandwidth-selection",
            choices=("online_cv", "fixed"),
            help="online_cv or fixed (the paper's method exactly); default: online_cv for kde",
        )
        p.add_argument("--batch-size", type=int, metavar="N", help="points per learner round")
        p.add_argument(
            "--stop",
            dest="learn_stop",
            choices=("stable", "iterations"),
            help="when learning ends: stable (the default rule) or iterations (all of them, "
            "the paper's fixed budget)",
        )
    _add_exec_options(p)
    p.add_argument("--simulator", choices=("drake", "surrogate"), help="simulator backend")
    p.add_argument("--out", metavar="DIR", help="run directory to create (default runs/...)")


def _add_unverified(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--accept-unverified",
        action="store_true",
        help="open a run whose run.json has no config_sha256 (written before the hash existed)",
    )


def _open_run(args, path):
    """``RunDir.open(path)`` with the command's ``--accept-unverified``."""
    from pih_drake.study.rundir import RunDir

    return RunDir.open(path, accept_unverified=getattr(args, "accept_unverified", False))


def _add_exec_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=int, metavar="N", help="local worker processes")
    p.add_argument("--executor", choices=("local", "dask", "inline"))
    p.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler, e.g. tcp://HOST:8786")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(
        prog="python -m pih_drake.study",
        description="Learn robust peg-in-hole insertion parameters (Sorensen et al. 2016).",
    )
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser("learn", help="online learning (the paper's study)")
    _add_run_options(p)
    p.add_argument(
        "--stop-now",
        action="store_true",
        help="with --resume: end learning at the logged simulations, go on to certification",
    )

    p = sub.add_parser("naive", help="naive sampling of every grid point N times")
    _add_run_options(p, learn=False)
    p.add_argument("--repeats", type=int, metavar="N", help="episodes per point (paper: 100)")
    p.add_argument("--points", metavar="I,J,..", help="grid indices (default: all)")
    p.add_argument(
        "--slice",
        action="append",
        metavar="AXIS=V,..",
        help="only the points with these values of a grid axis, e.g. phi_deg=0,11.25",
    )
    p.add_argument(
        "--stop-after-failures",
        type=_count_or_none,
        metavar="K|none",
        help="close a point at its K-th failure (none: every point N times)",
    )

    p = sub.add_parser(
        "resample", help="re-simulate a run's best candidates (sequential or N each)"
    )
    p.add_argument("run_dir", metavar="RUN_DIR")
    _add_unverified(p)
    p.add_argument("--candidates", type=int, metavar="K", help="candidates (paper: 10)")
    p.add_argument("--repeats", type=int, metavar="N", help="N episodes each, fixed (paper: 500)")
    p.add_argument(
        "--target", type=float, metavar="P", help="sequential: success rate to certify (0.99)"
    )
    _add_exec_options(p)

    p = sub.add_parser("bandwidth", help="cross-validated KDE bandwidth from uniform samples")
    _add_run_options(p, learn=False)
    p.add_argument("--repetitions", type=int, metavar="R", help="repetitions (paper: 5)")
    p.add_argument("--samples", type=int, metavar="N", help="samples each (paper: 5000)")
    p.add_argument("--write-config", metavar="FILE", help="write the study config with it")

    p = sub.add_parser("replay", help="Meshcat HTML replay of an episode")
    p.add_argument("run_dir", nargs="?", metavar="RUN_DIR", help="a run: its best and bad points")
    p.add_argument(
        "--params", nargs="+", type=float, metavar="V", help="X_MM THETA_DEG PHI_DEG [Y_MM]"
    )
    p.add_argument("--seed", type=_seed_arg, default=7, help="episode seed (default 7)")
    p.add_argument("--scenario", metavar="FILE", help="cell scenario YAML")
    p.add_argument("--out", metavar="PATH", help="HTML file (or folder for a run)")
    p.add_argument(
        "--compare",
        action="store_true",
        help="RUN_DIR: write replays/compare.html, its replays side by side (records them if none)",
    )
    _add_unverified(p)

    p = sub.add_parser("export", help="trajectory files for the robot")
    p.add_argument("run_dir", nargs="?", metavar="RUN_DIR", help="a run: its chosen point")
    from pih_drake.robot.export import add_arguments as add_export_arguments

    add_export_arguments(p, params_required=False)  # the same options as pih_drake.robot.export
    _add_unverified(p)

    from pih_drake.robot.calibrate import add_arguments as add_calibrate_arguments

    add_calibrate_arguments(
        sub.add_parser("calibrate", help="real cell scenario from a taught hole")
    )

    p = sub.add_parser("status", help="a learn run's candidates and stopping rule now")
    p.add_argument("run_dir", metavar="RUN_DIR")

    p = sub.add_parser("report", help="(re)build a run's report from its files")
    p.add_argument("run_dir", metavar="RUN_DIR")
    p.add_argument("--naive", metavar="NAIVE_RUN", help="a naive run to compare with")
    _add_unverified(p)
    p.add_argument(
        "--force-limit",
        type=float,
        metavar="N",
        help="recompute the map and candidates for a lower protective-stop limit, from the log",
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        help="with --force-limit: the output folder (default: RUN_DIR-force-limit-NN beside it)",
    )
    return ap


# --- config assembly ---------------------------------------------------------------------
def _overrides(args) -> dict:
    out = {}
    for opt, field_name in OVERRIDES.items():
        if field_name is None:
            continue
        v = getattr(args, opt, None)
        if v is not None:
            out[field_name] = v
    if getattr(args, "command", None) == "naive":
        if args.repeats is not None:
            out["naive.repeats"] = args.repeats
        if args.points is not None:
            try:
                points = [int(s) for s in args.points.split(",") if s.strip()]
            except ValueError:
                points = []
            if not points:
                raise UsageError(
                    f"--points must be comma-separated grid indices, got {args.points[:40]!r}"
                )
            out["naive.points"] = points
        if args.slice:
            out["naive.slices"] = _slices(args.slice)
        if args.stop_after_failures is not None:
            out["naive.stop_after_failures"] = args.stop_after_failures.value
    if getattr(args, "command", None) == "bandwidth":
        if args.repetitions is not None:
            out["bandwidth.repetitions"] = args.repetitions
        if args.samples is not None:
            out["bandwidth.samples"] = args.samples
    return out


class _Given:
    """An option's value as given, ``None`` included (argparse's ``None`` means "not given")."""

    def __init__(self, value) -> None:
        self.value = value


def _count_or_none(text: str) -> _Given:
    """``--stop-after-failures``: ``none`` is null; a number or word goes to the config's
    check as it is typed (``2.5`` a number, ``x`` a word), whose message names the range."""
    if text.strip().lower() in ("none", "null"):
        return _Given(None)
    for kind in (int, float):
        try:
            return _Given(kind(text))
        except ValueError:
            pass
    return _Given(text)


def _slices(items: list[str]) -> dict:
    """``["phi_deg=0,11.25"]`` -> ``{"phi_deg": [0.0, 11.25]}`` (--slice)."""
    out = {}
    for item in items:
        name, _, vals = item.partition("=")
        try:
            values = [float(v) for v in vals.split(",") if v.strip()]
        except ValueError:
            values = []
        if not name.strip() or not values:
            raise UsageError(
                f"--slice must look like AXIS=V1,V2 (e.g. phi_deg=0,11.25), got {item!r}"
            )
        out[name.strip()] = values
    return out


def _flag_for(message: str, overrides: dict) -> str:
    for opt, field_name in OVERRIDES.items():
        if field_name and field_name in overrides and message.find(field_name) >= 0:
            return f" (set by --{opt.replace('_', '-')})"
    return ""


def _new_or_resumed(args, kind: str):
    """Validate everything, then return (run_dir_path, cfg, is_new). Writes nothing."""
    from pih_drake.study.config import config_from_data, dump, load_study, resolve
    from pih_drake.study.rundir import RunDir

    overrides = _overrides(args)
    if args.resume:
        run, cfg = _open_run(args, args.resume)
        if run.kind != kind:
            raise ConfigError(f"--resume: {args.resume} is a {run.kind} run, not {kind}")
        given = {k for k in OVERRIDES if getattr(args, k, None) is not None}
        given |= {"config"} if args.config else set()
        bad = sorted(given - RESUMABLE)
        if bad or overrides.keys() - {OVERRIDES[k] for k in RESUMABLE}:
            name = bad[0] if bad else sorted(overrides)[0]
            raise UsageError(
                f"--{name.replace('_', '-')} cannot change when resuming (the run keeps its config);"
                " allowed: --workers, --executor, --scheduler, --iterations"
            )
        from pih_drake.study.config import apply_overrides

        data = apply_overrides(dump(cfg), overrides)
        try:
            cfg = config_from_data(data, where="--resume")
        except ConfigError as e:
            raise ConfigError(f"{e}{_flag_for(str(e), overrides)}") from None
        from pih_drake.study.provenance import check_resumable

        check_resumable(run.read_meta(), cfg, f"--resume {run.path}")
        if kind == "learn" and args.iterations is not None:
            done = len(run.log("learn").read())
            if args.iterations < done:
                raise UsageError(
                    f"--iterations {args.iterations} is below the {done} simulations already done"
                )
        return run.path, cfg, False
    try:
        cfg = resolve(load_study(args.config, overrides))
    except ConfigError as e:
        raise ConfigError(f"{e}{_flag_for(str(e), overrides)}") from None
    return RunDir.plan(cfg, kind), cfg, True


# --- commands --------------------------------------------------------------------------------
def _run_stage(args, argv, kind: str, body) -> int:
    from pih_drake.study.rundir import RunDir

    path, cfg, new = _new_or_resumed(args, kind)
    if not new:
        RunDir(path).lock()  # before the executor starts: a second writer is refused at once
        _open_run(args, path)  # and, locked, the run checked again: no writer changed it since
    try:
        return _run_stage_locked(args, argv, kind, body, path, cfg, new)
    finally:
        RunDir(path).unlock()


def _run_stage_locked(args, argv, kind, body, path, cfg, new) -> int:
    if new:
        return _run_stage_body(args, argv, kind, body, path, cfg, new)
    from pih_drake.study.rundir import RunDir

    kept = _keep_meta(RunDir(path))
    try:
        return _run_stage_body(args, argv, kind, body, path, cfg, new)
    except (ConfigError, RunDirError):  # a refused resume leaves the run as it was
        _restore_meta(RunDir(path), kept)
        raise


def _keep_meta(run) -> dict[str, bytes]:
    """The bytes of run.json and config.yaml, to put back when a resume is refused."""
    from pih_drake.files import open_read

    kept = {}
    for name in (run.META, run.CONFIG):
        with open_read(run.file(name)) as f:
            kept[name] = f.read()
    return kept


def _restore_meta(run, kept: dict[str, bytes]) -> None:
    from pih_drake.files import atomic_write_bytes

    for name, data in kept.items():
        atomic_write_bytes(run.file(name), data)


def _run_stage_body(args, argv, kind, body, path, cfg, new) -> int:
    from pih_drake.study.executors import make_executor
    from pih_drake.study.provenance import physics_changes
    from pih_drake.study.rundir import RunDir

    executor = make_executor(cfg)  # connects to Dask before anything is written
    try:
        if new:
            run = RunDir.create(path, cfg, kind, argv)  # locks it
        else:
            run = RunDir(path, cfg)
            _write_config(run, cfg)
            for change in physics_changes(run.read_meta(), cfg):
                print(f"note: {change}; the episodes from now on use the new ones", file=sys.stderr)
        print(f"run directory: {run.path}", file=sys.stderr, flush=True)
        code = _session(
            run,
            argv,
            executor,
            lambda: body(run, cfg, executor, not args.no_progress),
            f"python -m pih_drake.study {kind} --resume {run.path}",
        )
    finally:
        executor.close()
    if code is not None:
        return code
    print(f"done: {run.path}", file=sys.stderr)
    return EXIT_OK


def os_error_text(e: OSError) -> str:
    """One line for a file-system error: the path and the cause (``EROFS``, ``ENOSPC``...)."""
    import errno

    code = errno.errorcode.get(e.errno or 0, "")
    cause = (e.strerror or type(e).__name__) + (f" ({code})" if code else "")
    where = e.filename if e.filename is not None else "a file"
    extra = f" -> {e.filename2}" if e.filename2 is not None else ""
    return f"{where}{extra}: {cause}"


def _end_session(run, session: int, wall_s: float, status: str) -> None:
    """Record the session's end; a disk that fails here too is said, not raised again."""
    try:
        run.end_session(session, wall_s, status)
    except OSError as e:
        print(f"note: the session's end is not recorded ({os_error_text(e)})", file=sys.stderr)


def _session(run, argv, executor, work, resume_hint: str) -> int | None:
    """Run ``work()`` as a session of ``run`` (recorded in run.json with its wall time and
    status); the exit code if it was interrupted or its executor failed, else ``None``."""
    session = run.start_session(argv, f"{executor.name}x{executor.workers}")
    t0 = time.perf_counter()
    status = "failed"
    try:
        work()
        status = "done"
    except KeyboardInterrupt:
        status = "interrupted"
        print(f"interrupted; continue with: {resume_hint}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except ExecutorError as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_FAILED
    except OSError as e:  # the disk failed after work was done: what is logged stays
        print(f"error: {os_error_text(e)}", file=sys.stderr)
        return EXIT_FAILED
    finally:
        _end_session(run, session, time.perf_counter() - t0, status)
    return None


def cmd_learn(args, argv) -> int:
    from pih_drake.study import finish, runner

    if args.stop_now and not args.resume:
        raise UsageError("--stop-now needs --resume RUN_DIR (the run whose learning ends)")

    def body(run, cfg, executor, progress):
        if args.stop_now:
            runner.record_user_stop(run)
        learner = runner.run_learn(run, cfg, executor, progress=progress)
        finish.finish_learn(run, cfg, executor, learner, progress=progress)

    return _run_stage(args, argv, "learn", body)


def cmd_naive(args, argv) -> int:
    from pih_drake.study import finish, runner

    def body(run, cfg, executor, progress):
        rows = runner.run_naive(run, cfg, executor, progress=progress)
        finish.finish_naive(run, cfg, rows)

    return _run_stage(args, argv, "naive", body)


def cmd_bandwidth(args, argv) -> int:
    from pih_drake.study import finish, runner

    if args.write_config:
        from pih_drake.study.config import check_writable_folder

        check_writable_folder(Path(args.write_config).absolute().parent, "--write-config")

    def body(run, cfg, executor, progress):
        rows = runner.run_bandwidth_samples(run, cfg, executor, progress=progress)
        finish.finish_bandwidth(run, cfg, rows, args.write_config)

    return _run_stage(args, argv, "bandwidth", body)


def cmd_resample(args, argv) -> int:

    run, cfg = _open_run(args, args.run_dir)
    run.lock()
    try:
        return _resample_locked(args, argv, run, cfg)
    finally:
        run.unlock()


def _resample_locked(args, argv, run, cfg) -> int:
    from pih_drake.study import finish
    from pih_drake.study.config import apply_overrides, config_from_data, dump
    from pih_drake.study.executors import make_executor
    from pih_drake.study.provenance import check_resumable

    if run.kind != "learn":
        raise ConfigError(
            f"RUN_DIR: {args.run_dir} is a {run.kind} run; resample needs a learn run"
        )
    if not run.checkpoint_path("learn").exists():
        raise ConfigError(f"RUN_DIR: {args.run_dir} has no learner checkpoint yet")
    ov = {}
    for opt, field_name in (
        ("candidates", "resample.candidates"),
        ("repeats", "resample.repeats"),
        ("target", "resample.target"),
    ):
        if getattr(args, opt) is not None:
            ov[field_name] = getattr(args, opt)
    if args.repeats is not None:
        ov["resample.mode"] = "fixed"  # N episodes each: the paper's fixed re-sampling
    for opt in ("workers", "executor", "scheduler"):
        if getattr(args, opt) is not None:
            ov[OVERRIDES[opt]] = getattr(args, opt)
    try:
        cfg = config_from_data(apply_overrides(dump(cfg), ov), where="resample")
    except ConfigError as e:
        raise ConfigError(f"{e}{_flag_for(str(e), ov)}") from None
    check_resumable(run.read_meta(), cfg, f"resample {run.path}")
    executor = make_executor(cfg)
    try:
        _write_config(run, cfg)  # the re-sampling settings now in force (report reads them)
        code = _session(
            run,
            argv,
            executor,
            lambda: finish.resample_and_report(run, cfg, executor, progress=not args.no_progress),
            f"python -m pih_drake.study resample {run.path}"
            f" (then `report {run.path}` for a report of what is done)",
        )
    finally:
        executor.close()
    if code is not None:
        return code
    print(f"done: {run.file('resample.csv')}", file=sys.stderr)
    return EXIT_OK


def _write_config(run, cfg) -> None:
    import yaml

    from pih_drake.files import atomic_write_text
    from pih_drake.study.config import dump
    from pih_drake.study.rundir import RunDir

    atomic_write_text(
        run.file(RunDir.CONFIG),
        f"# Resolved config of a pih_drake {run.kind} run (python -m pih_drake.study).\n"
        + yaml.safe_dump(dump(cfg), sort_keys=False),
    )


def _params_arg(values):
    from pih_drake.params import ActionParams, ParameterError

    if values is None:
        return None
    if len(values) not in (3, 4):
        raise UsageError("--params takes X_MM THETA_DEG PHI_DEG [Y_MM]")
    try:
        return ActionParams(*values)
    except ParameterError as e:
        raise UsageError(f"--params: {e}") from None


def cmd_replay(args, argv) -> int:
    from pih_drake.study import replay

    params = _params_arg(args.params)
    if (params is None) == (args.run_dir is None):
        raise UsageError("replay needs either RUN_DIR or --params")
    if args.compare and (args.run_dir is None or args.out):
        raise UsageError("replay --compare needs RUN_DIR and no --out")
    if params is not None:
        out = Path(
            args.out or f"replay-{params.x_mm:g}-{params.theta_deg:g}-{params.phi_deg:g}.html"
        )
        from pih_drake.study.config import check_writable_folder

        if out.is_dir():
            raise UsageError(f"--out: {out} is a folder; give the HTML file to write")
        check_writable_folder(out.absolute().parent, "--out")
        res = replay.replay_params(params, args.seed, out, scenario=args.scenario)
        print(f"{out}: {res['reason']}", file=sys.stderr)
        return EXIT_OK

    run, cfg = _open_run(args, args.run_dir)
    if not args.compare:
        _replay_notes(run, cfg)
    if args.compare or not args.out:  # writes into the run directory
        run.lock()
    try:
        if args.compare:
            print(replay.compare_run(run, cfg), file=sys.stderr)
            return EXIT_OK
        files = replay.replay_run(run, cfg, out_dir=Path(args.out) if args.out else None)
    finally:
        run.unlock()
    for f in files:
        print(f, file=sys.stderr)
    return EXIT_OK


def _replay_notes(run, cfg) -> None:
    """What a run's replays are simulated with: its perturbation, and today's physics if the
    run's were other (a replay only shows an episode; it is not added to the run)."""
    from pih_drake.study.provenance import physics_changes

    print(f"perturbation: {cfg.simulator.perturbation.describe()}", file=sys.stderr)
    for change in physics_changes(run.read_meta(), cfg):
        print(f"note: {change}; the replays show this installation's physics", file=sys.stderr)


def cmd_export(args, argv) -> int:
    from pih_drake.study import export_run

    return export_run.export(args, args.run_dir)


def cmd_report(args, argv) -> int:
    from pih_drake.study import finish
    from pih_drake.study.provenance import NOT_RECORDED, describe

    run, cfg = _open_run(args, args.run_dir)
    from pih_drake.study.report import FORCE_LIMIT_KEY

    source = run.read_meta().get(FORCE_LIMIT_KEY)
    if source is not None:
        raise ConfigError(
            f"RUN_DIR: {run.path} is a force-limit recomputation of {source.get('source')};"
            " rebuild it with report SOURCE_RUN --force-limit N"
        )
    if args.force_limit is not None or args.out is not None:
        return _force_limit_report(args, run, cfg)
    naive = _open_run(args, args.naive) if args.naive else None
    run.lock()  # the report is written into the run directory
    try:
        out = finish.build_report(run, cfg, naive=naive)
    finally:
        run.unlock()
    for line in describe(run.read_meta()):
        print(line if line == NOT_RECORDED else f"provenance: {line}", file=sys.stderr)
    print(f"{out}", file=sys.stderr)
    return EXIT_OK


def cmd_status(args, argv) -> int:
    from pih_drake.study.status import status_lines

    run, cfg = _open_run(args, args.run_dir)  # no lock: a live run goes on undisturbed
    if run.kind != "learn":
        raise ConfigError(f"RUN_DIR: {args.run_dir} is a {run.kind} run; status needs a learn run")
    print("\n".join(status_lines(run, cfg)))
    return EXIT_OK


def _force_limit_report(args, run, cfg) -> int:
    """``report RUN --force-limit N [--out DIR]``: into a new folder, never over the run's."""
    from pih_drake.study import report

    if args.force_limit is None:
        raise ConfigError("--out applies with --force-limit only")
    out = Path(args.out) if args.out else report.force_limit_folder(run.path, args.force_limit)
    print(report.build_force_limit_report(run, cfg, args.force_limit, out), file=sys.stderr)
    return EXIT_OK


def cmd_calibrate(args, argv) -> int:
    from pih_drake.robot.calibrate import run
    from pih_drake.study.config import load_study

    grid = load_study(args.config).grid.build() if args.config else None
    return run(args, grid)


COMMANDS = {
    "learn": cmd_learn,
    "naive": cmd_naive,
    "resample": cmd_resample,
    "bandwidth": cmd_bandwidth,
    "replay": cmd_replay,
    "export": cmd_export,
    "calibrate": cmd_calibrate,
    "report": cmd_report,
    "status": cmd_status,
}


def _on_sigterm(signum, frame):
    raise KeyboardInterrupt  # SIGTERM stops a run like Ctrl-C: session status, resume hint


def main(argv: list[str] | None = None) -> int:
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return _main(argv)
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return _main(argv)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if not argv:  # a bare call lists the commands (the paper's study is `learn`)
        parser.print_help()
        return EXIT_OK
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            raise UsageError("python -m pih_drake.study: a COMMAND is required (see --help)")
        return COMMANDS[args.command](args, argv)
    except (UsageError, ConfigError, RunDirError) as e:  # bad input, a run's files included
        print(f"error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except ExecutorError as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_FAILED
    except OSError as e:  # a file that cannot be read or written: nothing was done with it
        print(f"error: {os_error_text(e)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
