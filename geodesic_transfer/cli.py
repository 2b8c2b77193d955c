"""Command-line interface: ``geodesic-transfer SUBCOMMAND``. Thin: each command parses its
options, calls one library function and prints its result (docs/cli.md lists them all).

Exit codes: 0 success, 2 bad input (config, file, arguments), 3 solver failure (a solver
error, or a strict-barrier variant that is not certified), 130 interrupted (Ctrl-C), 1
unexpected error; ``batch`` also 4: some motions failed (pipeline/batch.py).

The modules that import torch are imported inside the commands (the one exception to
importing at the top): parsing, ``--help``, ``--version`` and ``configs`` stay fast.

One concept, the command line: its length is one parser and one short function per command.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from collections import Counter
from pathlib import Path

from geodesic_transfer import __version__
from geodesic_transfer.config.data_dir import motion_file
from geodesic_transfer.errors import (
    EXIT_BAD_INPUT,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_SOLVER_FAILURE,
    ConfigFileError,
    GeodesicTransferError,
    SolverError,
)
from geodesic_transfer.resources import TRANSFER_CONFIG, config_file, copy_configs, shipped_config


def _log(args):
    if args.quiet:
        return lambda message: None
    return lambda message: print(message, file=sys.stderr, flush=True)


def _cmd_robots(args: argparse.Namespace) -> int:
    from geodesic_transfer.robot.registry import robots_report

    print(json.dumps(robots_report(), indent=2))
    return EXIT_OK


def _run_config(config, out: Path, args) -> int:
    """Run one experiment into ``out`` and report it."""
    from geodesic_transfer.pipeline.experiment_run import run_experiment_into

    return _report_runs(run_experiment_into(config, out, _run_options(args)), args)


def _overrides(args: argparse.Namespace) -> list[str]:
    """The ``--set KEY=VALUE`` overrides, ``--timing`` as one of them."""
    timing = [f"timing={args.timing}"] if getattr(args, "timing", None) is not None else []
    return [*args.set, *timing]


def _cmd_experiment(args: argparse.Namespace) -> int:
    from geodesic_transfer.config.loading import load_experiment_file

    config = load_experiment_file(args.config, _overrides(args), data_dir=args.data_dir)
    return _run_config(config, Path(args.out), args)


def _cmd_retime(args: argparse.Namespace) -> int:
    from geodesic_transfer.pipeline.retime_run import retime_run

    variants = [v.strip() for v in args.variants.split(",")] if args.variants else None
    report = retime_run(Path(args.run), variants=variants, log=_log(args))
    if not args.quiet:
        print(json.dumps(report, indent=2))
    return EXIT_OK


def _cmd_transfer(args: argparse.Namespace) -> int:
    from geodesic_transfer.config.transfer import transfer_mapping
    from geodesic_transfer.pipeline.transfer import run_transfer

    where = config_file(args.config) if args.config else shipped_config(TRANSFER_CONFIG)
    motion = motion_file(args.motion, args.data_dir)
    base = transfer_mapping(where, motion, tolerance=args.tolerance, variants=args.variants, overrides=_overrides(args))
    return _report_runs(run_transfer(base, args.arm, Path(args.out), _run_options(args)), args)


def _run_options(args):
    from geodesic_transfer.pipeline.transfer import TransferOptions

    if getattr(args, "sequential", False) and args.arm != "both":
        raise ConfigFileError("--sequential: applies to --arm both only (a one-arm run is one solve).")
    return TransferOptions(
        data_dir=args.data_dir,
        overwrite=args.overwrite,
        record=not args.no_record,
        log=_log(args),
        progress=not args.quiet,
        sequential=getattr(args, "sequential", False),
    )


def _report_runs(outcome, args) -> int:
    """Print the scores of an experiment or a transfer (each arm's, then the two-arm check)
    and its uncertified variants; returns its exit code."""
    from geodesic_transfer.pipeline.experiment import report_uncertified

    if not args.quiet:
        for scores in outcome.scores.values():
            print(json.dumps(scores["variants"], indent=2))
        if outcome.two_arms is not None:
            print(json.dumps(outcome.two_arms["variants"], indent=2))
    return report_uncertified(outcome.uncertified)


def _cmd_batch(args: argparse.Namespace) -> int:
    from geodesic_transfer.pipeline.batch import BatchOptions, plan, run_batch
    from geodesic_transfer.pipeline.batch_inputs import collect_items

    if args.workers is not None and args.workers < 1:
        raise ConfigFileError(f"--workers: must be >= 1, got {args.workers}.")
    options = BatchOptions(
        out=Path(args.out),
        arm=args.arm,
        config=config_file(args.config) if args.config else None,
        tolerance=args.tolerance,
        variants=args.variants,
        overrides=tuple(args.set),
        data_dir=args.data_dir,
        record=not args.no_record,
        overwrite=args.overwrite,
        retry_failed=args.retry_failed,
        workers=args.workers,
        address=args.address,
        log=_log(args),
        progress=not args.quiet,
    )
    return run_batch(plan(collect_items(args.inputs, args.data_dir), options), options)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from geodesic_transfer.pipeline.reproduce import reproduce

    return reproduce(
        Path(args.out),
        data_dir=args.data_dir,
        overwrite=args.overwrite,
        only=args.only,
        log=_log(args),
        record=not args.no_record,
        progress=not args.quiet,
        ablation=not args.no_ablation,
        overrides=args.set,
        robot=args.robot,
    )


def _cmd_benchmark(args: argparse.Namespace) -> int:
    from geodesic_transfer.benchmarks.suite import run_suite
    from geodesic_transfer.pipeline.outputs import check_output_file

    if args.out:
        check_output_file(Path(args.out), args.overwrite)  # before minutes of timing
    if args.retiming:
        from geodesic_transfer.benchmarks.retiming import run as run_retiming

        report = {"retiming": run_retiming(data_dir=args.data_dir)}
    elif args.keys:
        from geodesic_transfer.benchmarks.keys import run_keys

        report = run_keys(data_dir=args.data_dir, log=_log(args))
    elif args.fuzz is not None:
        from geodesic_transfer.benchmarks.fuzz import run_fuzz

        if args.fuzz < 1:
            raise ConfigFileError(f"--fuzz {args.fuzz}: give the number of problems, >= 1.")
        if args.workers is not None and args.workers < 1:
            raise ConfigFileError(f"--workers: must be >= 1, got {args.workers}.")
        report = run_fuzz(
            args.fuzz, seed=args.seed, workers=args.workers or 1, records_file=args.records, log=_log(args)
        )
    else:
        report = run_suite(data_dir=args.data_dir, log=_log(args), quick=args.quick)
    text = json.dumps(report, indent=2)
    if args.out:
        from geodesic_transfer.files import write_atomic

        write_atomic(args.out, text)
    print(text)
    return EXIT_OK


def _cmd_certify(args: argparse.Namespace) -> int:
    from geodesic_transfer.certification.trajectory import certify_trajectory

    certificate, arm = certify_trajectory(
        args.trajectory, args.robot, args.arm, config_file(args.scene) if args.scene else None, args.geometry
    )
    if args.json:
        print(json.dumps({"trajectory": str(args.trajectory), "robot": arm.name, **certificate.to_json()}, indent=2))
    elif not args.quiet or not certificate.proven:
        print(f"{args.trajectory} ({arm.name}):")
        print("\n".join(certificate.summary()))
    return EXIT_OK if certificate.proven else EXIT_SOLVER_FAILURE


def _cmd_fit_collision(args: argparse.Namespace) -> int:
    from geodesic_transfer.collision.robot_geometry import save_collision_model
    from geodesic_transfer.collision_fitting.build import build_collision_model
    from geodesic_transfer.pipeline.outputs import check_output_file

    out = Path(args.out)
    check_output_file(out, args.overwrite)  # before minutes of fitting
    if args.samples < 1:
        raise ConfigFileError(f"--samples {args.samples}: give the number of sampled configurations, >= 1.")
    if args.margin <= 0:
        raise ConfigFileError(f"--margin {args.margin}: give the never-close margin in m, > 0.")
    start = time.perf_counter()
    model = build_collision_model(
        args.robot,
        seed=args.seed,
        samples=args.samples,
        margin=args.margin,
        mesh_margin=None if args.mesh_margin < 0 else args.mesh_margin,
        box_factor=args.box_factor,
        max_boxes=args.max_boxes,
        split_gain=args.split_gain,
        progress=_log(args),
    )
    model.provenance["fit_seconds"] = round(time.perf_counter() - start, 1)
    path = save_collision_model(model, out)
    if not args.quiet:
        for side in model.pairs:
            reasons = dict(Counter(p.reason for p in model.excluded[side]))
            print(f"{side}: kept {len(model.pairs[side])} pairs, excluded {reasons}")
            for p in model.excluded[side]:
                if p.reason == "always_touching":
                    print(f"  always touching: {p.link_a} - {p.link_b} (excluded: the model cannot separate them)")
        print(f"wrote {path} ({model.provenance['fit_seconds']} s)")
    return EXIT_OK


def _cmd_replay(args: argparse.Namespace) -> int:
    from geodesic_transfer.visualization.replay import replay

    return replay(Path(args.path), spawn_viewer=not args.summary, full=args.full)


def _cmd_configs(args: argparse.Namespace) -> int:
    if args.copy:
        written = copy_configs(args.copy, overwrite=args.overwrite)
        if not args.quiet:
            print(
                f"copied {len(written)} configs to {args.copy}; run one with: geodesic-transfer experiment "
                f"{Path(args.copy) / 'table.yaml'}"
            )
        return EXIT_OK
    from geodesic_transfer.config.catalog import shipped_catalog

    for c in shipped_catalog():
        print(f"{c.name:22s} {c.kind:9s} geodesic-transfer {c.command:34s} {c.path}")
    return EXIT_OK


def _cmd_demo(args: argparse.Namespace) -> int:
    from geodesic_transfer.demo import run_demo

    return run_demo(
        Path(args.out),
        motion_file(args.motion, args.data_dir) if args.motion else None,
        arm=args.arm,
        data_dir=args.data_dir,
        overwrite=args.overwrite,
        log=_log(args),
        record=not args.no_record,
        progress=not args.quiet,
    )


def _set_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one config field by its YAML path, e.g. --set solver.starts=4 --set variants.inv.sigma=0.1 "
        "(VALUE is YAML; repeatable; checked as the config file is)",
    )


def _common(p: argparse.ArgumentParser, out_default: str | None = None) -> None:
    p.add_argument("--out", default=out_default, required=out_default is None, help="output directory")
    p.add_argument("--overwrite", action="store_true", help="allow writing into a non-empty output directory")
    p.add_argument(
        "--data-dir",
        help="directory the motion paths resolve against (default: the config's data_dir, else "
        "$GEODESIC_TRANSFER_DATA)",
    )
    p.add_argument("--no-record", action="store_true", help="do not write recording.rrd")


def _timing_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--timing",
        choices=("human", "limits", "both"),
        help="timed trajectories to write: the human's, the executable one (within the robot's "
        "velocity, acceleration and torque limits), or both (default: the config's, both)",
    )


def _transfer_options_arguments(p: argparse.ArgumentParser, both: str) -> None:
    """--arm (``both``: the help of its value 'both'), --variants, --config and --tolerance of
    ``transfer`` (and ``batch``)."""
    p.add_argument("--arm", choices=("right", "left", "both"), default="right", help=f"both: {both}")
    p.add_argument(
        "--variants",
        help="comma-separated variant names of the config, or collision_ik (default: all of the config)",
    )
    p.add_argument(
        "--config", help="transfer config: a YAML file, or a shipped config's name (default: the shipped 'transfer')"
    )
    p.add_argument(
        "--tolerance",
        type=float,
        help="segmentation tolerance (rad; default: the config's, 0.15 in the shipped 'transfer')",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="geodesic-transfer",
        description="Human motion to humanoid robot motion as collision-safe geodesics.",
    )
    parser.add_argument("--version", action="version", version=f"geodesic-transfer {__version__}")
    parser.add_argument("-q", "--quiet", action="store_true", help="print only errors (also after the command)")
    # the global options again on every command (so `COMMAND ... -q` works); SUPPRESS keeps
    # the value given before the command when the command's own is absent
    shared = argparse.ArgumentParser(add_help=False)
    shared.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS, help="print only errors")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, **kwargs) -> argparse.ArgumentParser:
        return sub.add_parser(name, parents=[shared], **kwargs)

    robots = command("robots", help="list the built-in robot arms and their models")
    robots.set_defaults(func=_cmd_robots)
    demo = command(
        "demo",
        help="the main job: table and arms-crossing scenes and a transfer "
        "(of MOTION, or of the project's synthetic clip)",
    )
    demo.add_argument(
        "motion",
        nargs="?",
        help="MMM XML motion, a path or relative to --data-dir (default: the shipped synthetic_reach.xml)",
    )
    demo.add_argument(
        "--arm", choices=("right", "left"), default="right", help="arm of the motion transfer (default right)"
    )
    _common(demo, "runs/demo")
    demo.set_defaults(func=_cmd_demo)
    experiment = command("experiment", help="run a YAML-configured experiment")
    experiment.add_argument(
        "config", help="experiment config: a YAML file, or a shipped config's name (`geodesic-transfer configs`)"
    )
    _common(experiment)
    _timing_option(experiment)
    _set_option(experiment)
    experiment.set_defaults(func=_cmd_experiment)
    transfer = command("transfer", help="transfer a KIT/MMM motion file to ARMAR-6")
    transfer.add_argument(
        "motion", help="MMM XML motion file: a path, relative to --data-dir, or the shipped synthetic_reach.xml"
    )
    _transfer_options_arguments(transfer, "both arms as one geodesic per segment (see --sequential)")
    transfer.add_argument(
        "--sequential",
        action="store_true",
        help="with --arm both: solve each arm alone (the other at rest) and check the two afterwards, "
        "instead of both arms as one geodesic",
    )
    _common(transfer)
    _timing_option(transfer)
    _set_option(transfer)
    transfer.set_defaults(func=_cmd_transfer)
    retime = command("retime", help="retime an earlier run's geodesics within the robot's limits (no new solve)")
    retime.add_argument("run", help="output directory of an earlier experiment or transfer")
    retime.add_argument("--variants", help="comma-separated variant names (default: all of the run)")
    retime.set_defaults(func=_cmd_retime)
    batch = command(
        "batch", help="transfer many motions on Ray into DIR/<motion>/ (exit 4: some failed, see DIR/manifest.jsonl)"
    )
    batch.add_argument("inputs", nargs="+", metavar="INPUT", help="MMM .xml files, directories, or manifests")
    _transfer_options_arguments(batch, "each arm, then a check of the two")
    batch.add_argument("--workers", type=int, help="motions at a time (default: the CPUs of the machine or cluster)")
    batch.add_argument("--address", help="Ray cluster to use (e.g. 10.0.0.1:6379; default: a local Ray)")
    batch.add_argument("--retry-failed", action="store_true", help="rerun the motions that failed in DIR before")
    _common(batch)
    _set_option(batch)
    batch.set_defaults(func=_cmd_batch)
    reproduce = command("reproduce", help="run the paper's experiments and write report.md")
    _common(reproduce)
    reproduce.add_argument(
        "--only", help="comma-separated experiment names (shipped configs), e.g. table,arms_crossing"
    )
    reproduce.add_argument(
        "--robot",
        default="armar6",
        help="robot whose shipped configs run (default armar6; g1: configs/g1/, written with the same report)",
    )
    reproduce.add_argument(
        "--no-ablation",
        action="store_true",
        help="leave out the region-metric ablation on the motion experiments (about 14 variants per motion)",
    )
    _set_option(reproduce)
    reproduce.set_defaults(func=_cmd_reproduce)
    bench = command("benchmark", help="timing suite, JSON")
    bench.add_argument("--out", help="JSON file to write")
    bench.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    bench.add_argument(
        "--data-dir",
        help="directory the motions resolve against (default $GEODESIC_TRANSFER_DATA)",
    )
    bench.add_argument(
        "--retiming", action="store_true", help="only the retiming cost per geodesic (waving_long, stop vs free)"
    )
    bench.add_argument(
        "--keys",
        action="store_true",
        help="only the key configurations' smoothness (wrist travel, limit margin, key-pose errors, velocity "
        "ratios) per motion, retarget settings swept",
    )
    bench.add_argument(
        "--quick",
        action="store_true",
        help="a smoke run of the speed section (fewer repeats, batches 1 and 4, no transfers): checks, not figures",
    )
    bench.add_argument(
        "--fuzz", type=int, metavar="N", help="instead: N random problems, every strict variant, continuous mesh check"
    )
    bench.add_argument("--seed", type=int, default=0, help="seed of the --fuzz problems (default 0)")
    bench.add_argument(
        "--workers", type=int, metavar="N", help="--fuzz: solve N problems at a time as Ray tasks (default 1, no Ray)"
    )
    bench.add_argument(
        "--records",
        metavar="FILE",
        help="--fuzz: JSON-lines file of each problem's record; a stopped run resumes from it",
    )
    bench.set_defaults(func=_cmd_benchmark)
    certify = command(
        "certify", help="prove a trajectory file collision-free and within limits, between samples too (exit 0 / 3)"
    )
    certify.add_argument("trajectory", help="trajectory .npz or .csv (a time column, then one column per joint)")
    certify.add_argument("--robot", default="armar6", help="robot (default armar6)")
    certify.add_argument("--arm", default="right", help="arm of the trajectory (default right)")
    certify.add_argument(
        "--scene",
        help="experiment or scene YAML with obstacles / other_arm, or a shipped config's name (default: none)",
    )
    certify.add_argument("--geometry", choices=("capsule", "mesh"), default="capsule", help="distance model")
    certify.add_argument("--json", action="store_true", help="print the certificate as JSON")
    certify.set_defaults(func=_cmd_certify)
    fit = command(
        "fit-collision",
        help="fit the collision model of a robot (capsules/boxes, self-collision pairs) from its URDF, JSON",
    )
    fit.add_argument("robot", help="robot name (`geodesic-transfer robots`) or the path of a robot entry (.yaml)")
    fit.add_argument("--out", required=True, help="collision model JSON to write")
    fit.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    fit.add_argument("--seed", type=int, default=0, help="seed of the fits and the sampling (default 0)")
    fit.add_argument("--samples", type=int, default=20000, help="sampled configurations (default 20000)")
    fit.add_argument("--margin", type=float, default=0.05, help="never-close margin, m (default 0.05)")
    fit.add_argument(
        "--mesh-margin",
        type=float,
        default=0.02,
        help="mesh_never_close threshold, m (default 0.02; negative: skip the mesh stages)",
    )
    fit.add_argument(
        "--box-factor", type=float, default=None, help="box if volume <= this x capsule (default: the entry's fit, 0.8)"
    )
    fit.add_argument(
        "--max-boxes", type=int, default=None, help="most boxes of a static link's compound (default: the entry's, 3)"
    )
    fit.add_argument(
        "--split-gain",
        type=float,
        default=None,
        help="a compound's split must lower its volume to <= this x (default: the entry's, 0.85)",
    )
    fit.set_defaults(func=_cmd_fit_collision)
    configs = command("configs", help="list the shipped configs, or copy them for editing (--copy DIR)")
    configs.add_argument("--copy", metavar="DIR", help="copy every shipped config into DIR")
    configs.add_argument("--overwrite", action="store_true", help="replace configs of the same name in DIR")
    configs.set_defaults(func=_cmd_configs)
    replay = command("replay", help="open a run's recording.rrd in the Rerun viewer")
    replay.add_argument("path", help="run directory or .rrd file")
    replay.add_argument("--summary", action="store_true", help="print the summary, do not open a viewer")
    replay.add_argument(
        "--full", action="store_true", help="the summary lists every entity (default: one line per group)"
    )
    replay.set_defaults(func=_cmd_replay)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.func is not _cmd_configs:  # the one command without torch
        from geodesic_transfer.runtime import configure_threads

        configure_threads()
    try:
        with warnings.catch_warnings():  # restored on return: main() may be called from Python
            _configure_warnings(args.quiet)
            return args.func(args)
    except SolverError as error:
        print(f"solver failure: {error}", file=sys.stderr)
        return EXIT_SOLVER_FAILURE
    except GeodesicTransferError as error:
        print(f"error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(
            "interrupted: no output file was half-written (a run directory keeps its earlier files).", file=sys.stderr
        )
        return EXIT_INTERRUPTED


def _configure_warnings(quiet: bool) -> None:
    """Warnings (e.g. a key pose out of reach) as one line each, ``warning: message`` on
    stderr (Python's default adds the source line); none under ``--quiet`` (errors only).
    Call it inside ``warnings.catch_warnings()``, which restores both settings."""
    if quiet:
        warnings.simplefilter("ignore")
        return
    warnings.showwarning = lambda message, *rest, **kw: print(f"warning: {message}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
