"""Command-line interface: ``geodesic-transfer SUBCOMMAND``. Thin: parsing and printing only."""

from __future__ import annotations

import argparse
import json
import sys

from geodesic_transfer.errors import GeodesicTransferError

EXIT_OK, EXIT_BAD_INPUT, EXIT_SOLVER_FAILURE = 0, 2, 3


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
                "mass_matrix_diag_at_mid_range": [
                    round(v, 5) for v in torch.diagonal(arm.mass_matrix(q)[0]).tolist()
                ],
            }
    print(json.dumps(report, indent=2))
    return EXIT_OK


def _cmd_demo(args: argparse.Namespace) -> int:
    from pathlib import Path

    from geodesic_transfer.demo import DEFAULT_CONFIG, run_demo

    out = Path(args.out)
    if out.exists() and any(out.iterdir()) and not args.overwrite:
        print(f"error: output directory '{out}' is not empty; pass --overwrite or choose another --out.",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    report = run_demo(Path(args.config) if args.config else DEFAULT_CONFIG, out)
    print(json.dumps(report, indent=2))
    failed = [name for name, s in report["variants"].items() if name == "inv" and not s["certified"]]
    return EXIT_SOLVER_FAILURE if failed else EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="geodesic-transfer",
        description="Human motion to humanoid robot motion as collision-safe geodesics.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    robots = sub.add_parser("robots", help="list the built-in robot arms and their models")
    robots.set_defaults(func=_cmd_robots)
    demo = sub.add_parser("demo", help="solve one ARMAR-6 geodesic around an obstacle under three metrics")
    demo.add_argument("--config", help="scene YAML (default: configs/demo.yaml)")
    demo.add_argument("--out", default="runs/demo", help="output directory (default runs/demo)")
    demo.add_argument("--overwrite", action="store_true", help="allow a non-empty output directory")
    demo.set_defaults(func=_cmd_demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except GeodesicTransferError as error:
        print(f"error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
