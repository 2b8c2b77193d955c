"""Write docs/cli.md from the command line's own parser (every command and option), with the
exit codes and the output files of each command; tests/test_cli_docs.py fails when the file
and the parser disagree.

    python scripts/cli_docs.py > docs/cli.md
"""

from __future__ import annotations

import argparse
import sys

from geodesic_transfer.cli import build_parser
from geodesic_transfer.config.data_dir import DATA_ENV
from geodesic_transfer.errors import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_OK, EXIT_SOLVER_FAILURE

EXIT_SOME_FAILED = 4  # pipeline/batch.py (not imported here: it imports Ray)

EXIT_CODES = [
    (EXIT_OK, "success (`certify`: the trajectory is proven collision-free and within its limits)"),
    (1, "an unexpected error (a bug: please report it with the command line)"),
    (EXIT_BAD_INPUT, "bad input: a config, file, option or argument, with what was wrong and how to fix it"),
    (
        EXIT_SOLVER_FAILURE,
        "solver failure: a solver error, or a strict-barrier variant whose geodesics are not certified "
        "(`certify`: the trajectory is not proven)",
    ),
    (EXIT_SOME_FAILED, "`batch` only: some motions failed (see `DIR/manifest.jsonl`); the others are written"),
    (EXIT_INTERRUPTED, "interrupted (Ctrl-C): no output file is half-written"),
]

RUN_FILES = [
    "`config.yaml`: the resolved config of the run (runs again with `experiment OUT/config.yaml`)",
    "`scores.json`: the scores of every variant (written last: a directory without it is incomplete)",
    "`trajectory_<variant>.npz` and `.csv`: the trajectory on the human's timing",
    "`trajectory_<variant>_executable.npz` and `.csv`: the trajectory retimed within the robot's velocity, "
    "acceleration and torque limits (with `timing: limits` or `both`)",
    "`joints.png`, `hand_paths.png`: the joint trajectories and the hand paths",
    "`recording.rrd`: the Rerun recording (not with `--no-record`; open it with `replay`)",
]

OUTPUTS = {
    "robots": ["stdout: JSON, per robot arm its joints, limits, arm length and M(q) at mid-range"],
    "demo": [
        "`OUT/table/`, `OUT/arms_crossing/`, `OUT/transfer_<motion>/`: one run directory each (files as `experiment`)",
        "`OUT/report.md`, `OUT/scores.json`, `OUT/paths_vs_kinetic.png`: the report of the three",
    ],
    "experiment": [
        "`OUT/`: a run directory:",
        *RUN_FILES,
        "a config of both arms (`robot.arm: both`, e.g. `arms_crossing_both`): the files of `transfer --arm both`",
    ],
    "transfer": [
        "`OUT/`: a run directory (files as `experiment`)",
        "`--arm both`: `OUT/right/` and `OUT/left/` (each arm's view of the joint trajectory, one run "
        "directory each), `OUT/joint_trajectory_<variant>.csv` and `.npz` (the 16 joints) and "
        "`OUT/two_arms.json` (the joint certificate and scores, arm-arm contact included)",
        "`--arm both --sequential`: `OUT/right/` and `OUT/left/` (each arm solved alone) and "
        "`OUT/two_arms.json` (the two executed trajectories checked together for arm-arm contact)",
    ],
    "retime": ["`RUN/trajectory_<variant>_executable.npz` and `.csv` rewritten; stdout: JSON report of the timing"],
    "batch": [
        "`DIR/<motion>/`: one transfer per motion (files as `transfer`)",
        "`DIR/manifest.jsonl`: one line per motion (status, config hash, error)",
        "`DIR/summary.csv`, `DIR/summary.md`, `DIR/summary.png`: the scores of all motions",
    ],
    "reproduce": [
        "`OUT/<experiment>/`: one run directory per experiment (files as `experiment`)",
        "`OUT/report.md`, `OUT/scores.json`, `OUT/paths_vs_kinetic.png`: the tables against the paper's",
        "`OUT/ablation.json`, `OUT/exp_grid.png`: the region-metric ablation (not with `--no-ablation`)",
    ],
    "benchmark": ["stdout: JSON timings; `--out FILE`: the same JSON into FILE"],
    "certify": ["stdout: the certificate (text, or JSON with `--json`)"],
    "fit-collision": [
        "`OUT`: the collision model JSON (bodies, self-collision pairs kept and excluded with their statistics); "
        "stdout: the pairs kept and excluded per arm, the always-touching pairs by name"
    ],
    "configs": ["stdout: name, kind and file of every shipped config; `--copy DIR`: `DIR/<name>.yaml`"],
    "replay": ["the Rerun viewer, or (no display, `--summary`) a summary on stdout"],
}

ENVIRONMENT = [
    (
        DATA_ENV,
        "the data directory (the KIT download, holding `kit/` and `mmm/`) when neither `--data-dir` "
        "nor the config's `data_dir` gives one",
    ),
    ("GEODESIC_TRANSFER_THREADS", "torch's intra-op threads (default 1)"),
]


def _commands(parser: argparse.ArgumentParser) -> tuple[dict[str, argparse.ArgumentParser], dict[str, str]]:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {choice.dest: choice.help for choice in action._choices_actions}
    return dict(action.choices), helps


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _option_rows(parser: argparse.ArgumentParser, *, with_help: bool = False) -> list[str]:
    rows = []
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction) and not with_help:
            continue
        if action.option_strings:
            name = ", ".join(f"`{s}`" for s in action.option_strings)
            if action.nargs != 0:
                name += f" `{action.metavar or action.dest.upper()}`"
        else:
            name = f"`{action.metavar or action.dest.upper()}`" + (
                " (optional)" if action.nargs == "?" else " ..." if action.nargs in ("+", "*") else ""
            )
        help_text = action.help or ""
        if action.choices and not isinstance(action, argparse._SubParsersAction):
            help_text += f" (one of: {', '.join(map(str, action.choices))})"
        if action.required and action.option_strings:
            help_text += " (required)"
        if action.default not in (None, False, argparse.SUPPRESS, []) and action.option_strings:
            help_text += f" (default: `{action.default}`)"
        rows.append(f"| {name} | {_cell(help_text)} |")
    return rows


def _usage(name: str, parser: argparse.ArgumentParser) -> str:
    positional = [
        (a.metavar or a.dest.upper()) + ("..." if a.nargs in ("+", "*") else "")
        for a in parser._actions
        if not a.option_strings
    ]
    optional = [a for a in parser._actions if a.nargs == "?" and not a.option_strings]
    words = [f"[{w}]" if any(w.startswith(o.metavar or o.dest.upper()) for o in optional) else w for w in positional]
    return " ".join(["geodesic-transfer", name, "[OPTIONS]", *words])


def generate() -> str:
    parser = build_parser()
    commands, helps = _commands(parser)
    lines = [
        "# Command-line reference",
        "",
        "<!-- generated by `python scripts/cli_docs.py > docs/cli.md` from the parser of",
        "geodesic_transfer/cli.py; tests/test_cli_docs.py checks that it is current -->",
        "",
        f"`{parser.prog}` — {parser.description}",
        "",
        "A config is a YAML file or the name of a shipped one (`geodesic-transfer configs` lists them,",
        "`configs --copy DIR` copies them for editing). `--set KEY=VALUE` changes one field of it by its",
        "YAML path (e.g. `--set solver.starts=4 --set variants.inv.sigma=0.1`; VALUE is YAML), checked",
        "as the file is: a wrong key or type is refused with the field's path. Motion files are paths,",
        f"relative to the data directory (`--data-dir`, the config's `data_dir`, or `${DATA_ENV}`), or",
        "the shipped `synthetic_reach.xml`.",
        "",
        "## Global options",
        "",
        "Given before or after the command (`-h` also: the command's help).",
        "",
        "| option | meaning |",
        "| --- | --- |",
        *_option_rows(parser, with_help=True)[:-1],  # the last row is the COMMAND positional
        "",
        "## Commands",
        "",
        "| command | what it does |",
        "| --- | --- |",
        *(f"| [`{name}`](#{name}) | {_cell(helps[name])} |" for name in commands),
        "",
    ]
    for name, sub in commands.items():
        lines += [
            f"### {name}",
            "",
            _cell(helps[name]) + ".",
            "",
            "```",
            _usage(name, sub),
            "```",
            "",
            "| argument or option | meaning |",
            "| --- | --- |",
            *_option_rows(sub),
            "",
            "Output:",
            "",
            *(f"- {item}" for item in OUTPUTS[name]),
            "",
        ]
    lines += [
        "## Exit codes",
        "",
        "| code | meaning |",
        "| --- | --- |",
        *(f"| {code} | {_cell(text)} |" for code, text in EXIT_CODES),
        "",
        "## Environment",
        "",
        "| variable | meaning |",
        "| --- | --- |",
        *(f"| `{name}` | {_cell(text)} |" for name, text in ENVIRONMENT),
        "",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.stdout.write(generate())
