"""Command-line interface: ``geodesic-transfer SUBCOMMAND``. Thin: parsing and printing only.

Exit codes: 0 success, 2 bad input (config, file, arguments), 3 solver failure (a solver
error, or a strict-barrier variant that is not certified), 130 interrupted (Ctrl-C), 1
unexpected error.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

from geodesic_transfer.config.experiment import CONFIG_DIR
from geodesic_transfer.errors import (
    EXIT_BAD_INPUT,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_SOLVER_FAILURE,
    ConfigFileError,
    GeodesicTransferError,
    SolverError,
)


def _log(args):
    if args.quiet:
        return lambda message: None
    return lambda message: print(message, file=sys.stderr, flush=True)


def _cmd_robots(args: argparse.Namespace) -> int:
    import torch

    from geodesic_transfer.robot import available_robots, load_robot

    report = {}
    for name, arms in available_robots().items():
        for arm_name in arms:
            arm = load_robot(name, arm_name)
            q = ((arm.lower + arm.upper) / 2)[None]
            report[f"{name}/{arm_name}"] = {
                "dof": arm.dof,
                "joints": list(arm.joint_names),
                "lower": [round(v, 4) for v in arm.lower.tolist()],
                "upper": [round(v, 4) for v in arm.upper.tolist()],
                "arm_length_m": round(arm.arm_length(), 4),
                "mass_matrix_diag_at_mid_range": [round(v, 5) for v in torch.diagonal(arm.mass_matrix(q)[0]).tolist()],
            }
    print(json.dumps(report, indent=2))
    return EXIT_OK


def _run_config(config, out: Path, args) -> int:
    """Run one experiment into ``out``."""
    from geodesic_transfer.pipeline.outputs import prepare_output_dir

    prepare_output_dir(out, args.overwrite, create=False)  # refused before any work
    return _write_run(_solve(config, args), out, args)


def _solve(config, args):
    from geodesic_transfer.pipeline.experiment import run_experiment

    return run_experiment(config, data_dir=args.data_dir, log=_log(args), progress=not args.quiet)


def _write_run(result, out: Path, args) -> int:
    """Write a finished run into ``out`` (created only now that there is something to write)."""
    from geodesic_transfer.pipeline.outputs import write_run

    scores = write_run(result, out, overwrite=args.overwrite, record=not args.no_record)
    if not args.quiet:
        print(json.dumps(scores["variants"], indent=2))
    from geodesic_transfer.pipeline.experiment import report_uncertified

    return report_uncertified({result.config.name: result.uncertified()})


def _cmd_experiment(args: argparse.Namespace) -> int:
    from geodesic_transfer.config.experiment import load_experiment

    config = load_experiment(args.config)
    return _run_config(config, Path(args.out), args)


#: Variants that ``transfer --variants`` offers whatever the config defines: the
#: parameter-free CollisionIK baseline (the config's own entry of that name wins).
ALWAYS_AVAILABLE_VARIANTS = {"collision_ik": {"metric": "collision_ik"}}


def _cmd_transfer(args: argparse.Namespace) -> int:
    from geodesic_transfer.config.experiment import load_experiment
    from geodesic_transfer.config.strict import load_yaml

    where = args.config or CONFIG_DIR / "transfer.yaml"
    base = load_yaml(where)
    if not isinstance(base, dict):
        raise ConfigFileError(f"{where}: a transfer config is a mapping (name, robot, scene, variants, ...).")
    for key in ("scene", "variants", "robot"):
        if base.get(key) is not None and not isinstance(base[key], dict):
            raise ConfigFileError(f"{where}: '{key}' must be a mapping, got {type(base[key]).__name__}.")
    motion = motion_file(args.motion, args.data_dir)
    if args.tolerance is not None and not 0 < args.tolerance < float("inf"):
        raise ConfigFileError(f"--tolerance: must be a finite number > 0 (rad), got {args.tolerance}.")
    base["scene"] = base.get("scene") or {}
    given = base["scene"].get("motion") or {}
    if not isinstance(given, dict):
        raise ConfigFileError(f"{where}: 'scene.motion' must be a mapping.")
    base["scene"]["motion"] = dict(given, file=str(motion.resolve()))
    if args.tolerance is not None:
        base["scene"]["motion"]["tolerance"] = args.tolerance
    base["name"] = base.get("name") or motion.stem
    if args.variants is not None:
        wanted = [v.strip() for v in args.variants.split(",") if v.strip()]
        if not wanted:
            raise ConfigFileError(
                f"--variants: {args.variants!r} names no variant; give comma-separated names, or leave "
                "--variants out for all of the config's."
            )
        defined = base.get("variants") or {}
        known = {**defined, **{k: v for k, v in ALWAYS_AVAILABLE_VARIANTS.items() if k not in defined}}
        unknown = [v for v in wanted if v not in known]
        if unknown:
            print(
                f"error: --variants: unknown {unknown}; the config defines {sorted(defined) or 'none'}, "
                f"and {', '.join(ALWAYS_AVAILABLE_VARIANTS)} is always available.",
                file=sys.stderr,
            )
            return EXIT_BAD_INPUT
        # in the config's order (a continuation's initial_guess names an earlier variant)
        picked = {v: known[v] for v in known if v in wanted}
        for v, spec in picked.items():
            source = spec.get("initial_guess") if isinstance(spec, dict) else None
            if source is not None and source not in picked:
                print(
                    f"error: --variants: '{v}' continues from '{source}' (its initial_guess); "
                    f"add it: --variants {','.join([source, *picked])}.",
                    file=sys.stderr,
                )
                return EXIT_BAD_INPUT
        base["variants"] = picked
    if args.arm != "both":
        return _run_config(load_experiment(_for_arm(base, args.arm, base["name"])), Path(args.out), args)
    return _transfer_both_arms(base, Path(args.out), args)


def motion_file(given: str, data_dir=None) -> Path:
    """A motion argument as a file: the path as given (relative to the current directory),
    else relative to the data directory (``--data-dir``, default ../shared/data)."""
    from geodesic_transfer.config.experiment import DEFAULT_DATA_DIR

    path = Path(given)
    root = Path(data_dir or DEFAULT_DATA_DIR).resolve()
    searched = [path] if path.is_absolute() else [path, root / path]
    for candidate in searched:
        if candidate.is_file():
            return candidate
    if any(candidate.is_dir() for candidate in searched):
        raise ConfigFileError(f"motion '{given}' is a directory; give an MMM .xml file.")
    raise ConfigFileError(
        f"motion file '{given}' not found (searched {' and '.join(str(c) for c in searched)}; data "
        f"directory {root}); pass --data-dir pointing at your KIT download, or a path to the file."
    )


def _for_arm(base: dict, side: str, name: str) -> dict:
    """A copy of the transfer config ``base`` for one arm: robot and motion arm, run name."""
    import copy

    config = copy.deepcopy(base)
    config["robot"] = dict(config.get("robot") or {}, arm=side)
    config["scene"]["motion"]["arm"] = side
    config["name"] = name
    return config


def _transfer_both_arms(base: dict, out: Path, args) -> int:
    """``--arm both``: each arm is transferred on its own (the other held at its rest
    configuration, as in a single-arm run) into OUT/right and OUT/left; then the two
    executed trajectories are checked together for arm-arm contact (OUT/two_arms.json)."""
    from geodesic_transfer.config.experiment import load_experiment
    from geodesic_transfer.files import write_atomic
    from geodesic_transfer.pipeline.outputs import (
        ARM_DIRECTORIES,
        TWO_ARMS_REPORT,
        prepare_output_dir,
        remove_run_files,
    )
    from geodesic_transfer.pipeline.two_arms import two_arm_report

    prepare_output_dir(out, args.overwrite, create=False)
    configs = {side: load_experiment(_for_arm(base, side, f"{base['name']}_{side}")) for side in ARM_DIRECTORIES}
    # both arms are solved before anything is written: a failure leaves no half a result
    results = {side: _solve(config, args) for side, config in configs.items()}
    # an earlier pair report goes first (new arm directories must not pair with it); a single
    # run's files only once both arms are written (an interruption keeps that run whole)
    (out / TWO_ARMS_REPORT).unlink(missing_ok=True)
    codes = [_write_run(results[side], out / side, args) for side in configs]
    remove_run_files(out)
    report = two_arm_report(results["right"], results["left"])
    write_atomic(out / TWO_ARMS_REPORT, json.dumps(report, indent=2) + "\n")
    if not args.quiet:
        print(json.dumps(report["variants"], indent=2))
    return max(codes)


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
    )


def _cmd_benchmark(args: argparse.Namespace) -> int:
    from geodesic_transfer.benchmarks.suite import run_suite

    if args.out:
        check_output_file(Path(args.out), args.overwrite)  # before minutes of timing
    if args.fuzz is not None:
        from geodesic_transfer.benchmarks.fuzz import run_fuzz

        if args.fuzz < 1:
            raise ConfigFileError(f"--fuzz {args.fuzz}: give the number of problems, >= 1.")
        report = run_fuzz(args.fuzz, seed=args.seed, log=_log(args))
    else:
        report = run_suite(data_dir=args.data_dir, log=_log(args))
    text = json.dumps(report, indent=2)
    if args.out:
        from geodesic_transfer.files import write_atomic

        write_atomic(args.out, text)
    print(text)
    return EXIT_OK


def check_output_file(path: Path, overwrite: bool) -> None:
    """Refuse an output file that could not be written, or would silently replace one."""
    from geodesic_transfer.pipeline.outputs import check_writable

    if path.is_dir():
        raise ConfigFileError(f"--out '{path}' is a directory; give a file name such as {path / 'benchmark.json'}.")
    if path.exists() and not overwrite:
        raise ConfigFileError(f"--out '{path}' exists; pass --overwrite to replace it or choose another file.")
    check_writable(path.parent, "--out")


def _cmd_certify(args: argparse.Namespace) -> int:
    from geodesic_transfer.certification.trajectory import certify_trajectory

    certificate, arm = certify_trajectory(args.trajectory, args.robot, args.arm, args.scene, args.geometry)
    if args.json:
        print(json.dumps({"trajectory": str(args.trajectory), "robot": arm.name, **certificate.to_json()}, indent=2))
    elif not args.quiet or not certificate.proven:
        print(f"{args.trajectory} ({arm.name}):")
        print("\n".join(certificate.summary()))
    return EXIT_OK if certificate.proven else EXIT_SOLVER_FAILURE


def _cmd_replay(args: argparse.Namespace) -> int:
    from geodesic_transfer.visualization.replay import replay

    return replay(Path(args.path), spawn_viewer=not args.summary)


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


def _common(p: argparse.ArgumentParser, out_default: str | None = None) -> None:
    p.add_argument("--out", default=out_default, required=out_default is None, help="output directory")
    p.add_argument("--overwrite", action="store_true", help="allow writing into a non-empty output directory")
    p.add_argument("--data-dir", help="directory the motion paths resolve against (default ../shared/data)")
    p.add_argument("--no-record", action="store_true", help="do not write recording.rrd")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="geodesic-transfer",
        description="Human motion to humanoid robot motion as collision-safe geodesics.",
    )
    parser.add_argument("-q", "--quiet", action="store_true", help="print only errors")
    sub = parser.add_subparsers(dest="command", required=True)
    robots = sub.add_parser("robots", help="list the built-in robot arms and their models")
    robots.set_defaults(func=_cmd_robots)
    demo = sub.add_parser(
        "demo",
        help="the main job: table and arms-crossing scenes and a transfer "
        "(of MOTION, or of the project's synthetic clip)",
    )
    demo.add_argument(
        "motion", nargs="?", help="MMM XML motion, a path or relative to --data-dir (default: data/synthetic_reach.xml)"
    )
    demo.add_argument(
        "--arm", choices=("right", "left"), default="right", help="arm of the motion transfer (default right)"
    )
    _common(demo, "runs/demo")
    demo.set_defaults(func=_cmd_demo)
    experiment = sub.add_parser("experiment", help="run a YAML-configured experiment")
    experiment.add_argument("config", help="experiment YAML (see configs/)")
    _common(experiment)
    experiment.set_defaults(func=_cmd_experiment)
    transfer = sub.add_parser("transfer", help="transfer a KIT/MMM motion file to ARMAR-6")
    transfer.add_argument("motion", help="MMM XML motion file (a path, or relative to --data-dir)")
    transfer.add_argument(
        "--arm", choices=("right", "left", "both"), default="right", help="both: each arm, then a check of the two"
    )
    transfer.add_argument(
        "--variants",
        help="comma-separated variant names of the config, or collision_ik (default: all of the config)",
    )
    transfer.add_argument("--config", help="YAML with robot/variants/solver overrides (default configs/transfer.yaml)")
    transfer.add_argument(
        "--tolerance",
        type=float,
        help="segmentation tolerance (rad; default: the config's, 0.15 in configs/transfer.yaml)",
    )
    _common(transfer)
    transfer.set_defaults(func=_cmd_transfer)
    reproduce = sub.add_parser("reproduce", help="run the paper's experiments and write report.md")
    _common(reproduce)
    reproduce.add_argument("--only", help="comma-separated experiment names (configs/*.yaml), e.g. table,arms_crossing")
    reproduce.set_defaults(func=_cmd_reproduce)
    bench = sub.add_parser("benchmark", help="timing suite, JSON")
    bench.add_argument("--out", help="JSON file to write")
    bench.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    bench.add_argument("--data-dir", help="directory the reaching motion resolves against (default ../shared/data)")
    bench.add_argument(
        "--fuzz", type=int, metavar="N", help="instead: N random problems, every strict variant, continuous mesh check"
    )
    bench.add_argument("--seed", type=int, default=0, help="seed of the --fuzz problems (default 0)")
    bench.set_defaults(func=_cmd_benchmark)
    certify = sub.add_parser(
        "certify", help="prove a trajectory file collision-free and within limits, between samples too (exit 0 / 3)"
    )
    certify.add_argument("trajectory", help="trajectory .npz or .csv (a time column, then one column per joint)")
    certify.add_argument("--robot", default="armar6", help="robot (default armar6)")
    certify.add_argument("--arm", default="right", help="arm of the trajectory (default right)")
    certify.add_argument("--scene", help="experiment or scene YAML with obstacles / other_arm (default: none)")
    certify.add_argument("--geometry", choices=("capsule", "mesh"), default="capsule", help="distance model")
    certify.add_argument("--json", action="store_true", help="print the certificate as JSON")
    certify.set_defaults(func=_cmd_certify)
    replay = sub.add_parser("replay", help="open a run's recording.rrd in the Rerun viewer")
    replay.add_argument("path", help="run directory or .rrd file")
    replay.add_argument("--summary", action="store_true", help="print the summary, do not open a viewer")
    replay.set_defaults(func=_cmd_replay)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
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
