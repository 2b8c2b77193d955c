"""Run every paper experiment and write ``report.md`` with our tables beside the paper's.

Experiments (the shipped configs): reaching, waving short, waving long (Trial_75 stands in for
waving_neutral04), hand to mouth (stands in for throwing and pointing), arms crossing,
table, waving long with an obstacle. Each runs into ``OUT/<name>/`` like ``experiment``.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from geodesic_transfer.config.loading import load_experiment_file
from geodesic_transfer.errors import EXIT_BAD_INPUT, EXIT_SOLVER_FAILURE, GeodesicTransferError, SolverError
from geodesic_transfer.evaluation.comparison_plots import plot_exp_grid, plot_paths_against_kinetic
from geodesic_transfer.files import write_atomic
from geodesic_transfer.motion import load_motion
from geodesic_transfer.pipeline.ablation import ablation_markdown, run_ablation
from geodesic_transfer.pipeline.experiment import report_uncertified, run_experiment
from geodesic_transfer.pipeline.outputs import created_directories, prepare_output_dir, remove_created, write_run
from geodesic_transfer.pipeline.timing_report import timing_section
from geodesic_transfer.resources import CONFIG_DIR, CONFIG_SUFFIX, shipped_config

EXPERIMENTS = (
    "reaching",
    "waving_short",
    "waving_long",
    "hand_to_mouth",
    "arms_crossing",
    "table",
    "waving_long_obstacle",
)
PAPER_ONLY = {  # rows of the paper whose motions are not available here
    "throwing": {
        "joint_limit_violation_pct": {"kinetic": 20.7, "exp": 20.3, "inv_paper": 0},
        "self_collision_pct": {"kinetic": 2.9, "exp": 3.2, "inv_paper": 0},
    },
    "pointing": {
        "joint_limit_violation_pct": {"kinetic": 15.2, "exp": 15.8, "inv_paper": 0},
        "self_collision_pct": {"kinetic": 0, "exp": 2.3, "inv_paper": 0},
    },
}
TABLE_I = ("joint_limit_violation_pct", "self_collision_pct")
TABLE_II = ("obstacle_collision_pct", "length_kinetic")
EXTRA = (
    "certified",
    "mesh_collision_pct",
    "min_distance_m",
    "keypose_error_m",
    "hand_path_deviation_m",
    "velocity_limit_ratio",
    "geodesics",
    "solve_seconds",
)
VARIANTS = ("kinetic", "exp", "inv_paper", "inv", "collision_ik")
LABEL = {
    "kinetic": "M",
    "exp": "G, b_exp",
    "inv_paper": "G, b_inv (paper)",
    "inv": "G, b_inv rel. M",
    "collision_ik": "C-IK",
}


def _fmt(value, key: str = "") -> str:
    """A cell's number: distances in metres (keys ending in ``_m``) to 0.1 mm, so that
    millimetre clearances against the 2 mm guard stay readable; the rest to two decimals
    (four below 0.01)."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if key.endswith("_m"):
            return f"{value:.4f}"
        return f"{value:.2f}" if abs(value) >= 0.01 or value == 0 else f"{value:.4f}"
    return str(value)


def _cell(ours, paper) -> str:
    return f"{_fmt(ours)} ({_fmt(paper)})" if paper is not None else _fmt(ours)


def _paper_ratio(paper: dict, name: str, variant: str):
    """The paper's l_M ratio to M for an experiment and variant, where it gives both."""
    lengths = paper.get(name, {}).get("length_kinetic", {})
    if lengths.get(variant) is None or not lengths.get("kinetic"):
        return None
    return lengths[variant] / lengths["kinetic"]


def paths_markdown(results: dict, paper: dict) -> list[str]:
    """Every variant's path against M's geodesics of the same experiment (the comparison
    scores, the paper's l_M ratio in brackets where it gives one), with the figure
    ``paths_vs_kinetic.png``."""
    rows = [
        (name, v, scores)
        for name, variants in results.items()
        for v, scores in variants.items()
        if v != "kinetic" and scores.get("length_ratio_to_kinetic") is not None
    ]
    if not rows:
        return []
    lines = [
        "## Paths beside M's geodesics",
        "",
        "![every variant's length ratio, hand-deviation ratio and joint deviation against M](paths_vs_kinetic.png)",
        "",
        "`l_M ratio`: l_M / M's; `hand ratio`: hand_path_deviation_m / M's; `joint dev.`: max over "
        "joints of the mean |q - q_M| (rad) on the samples where M's own path is inside every limit "
        "and free of collision. A strict variant that keeps to M where no region is near has ratios "
        "close to 1 and a small joint deviation; it must leave M where M itself violates a region. "
        "In brackets: the paper's ratio (Table II), for its setting.",
        "",
        "| experiment | variant | l_M ratio | hand ratio | joint dev. (rad) | certified |",
        "|---|---|---|---|---|---|",
    ]
    for name, v, scores in rows:
        ratio = _cell(scores.get("length_ratio_to_kinetic"), _paper_ratio(paper, name, v))
        lines.append(
            f"| {name} | {LABEL.get(v, v)} | {ratio} | "
            f"{_fmt(scores.get('hand_deviation_ratio_to_kinetic'))} | "
            f"{_fmt(scores.get('joint_deviation_from_kinetic_rad'))} | {_fmt(scores.get('certified'))} |"
        )
    return lines + [""]


def report_markdown(
    results: dict,
    paper: dict,
    failures: dict,
    paper_only_rows: bool = True,
    title: str = "Reproduction of Tables I and II",
    note: str | None = None,
    ablation: dict | None = None,
) -> str:
    """The Markdown report; ``note``, if given, follows the introduction (what the run is);
    ``ablation``: the content of :func:`~geodesic_transfer.pipeline.ablation.run_ablation`."""
    lines = [
        f"# {title}",
        "",
        "Each cell: ours (paper). Scores on the executed trajectory sampled at the motion's "
        "rate; capsule geometry for the percentages, the original collision meshes for "
        "`mesh_collision_pct` (self-collision and obstacles together, on every "
        "`evaluation.mesh_check_stride`-th sample, default 5). `hand_path_deviation_m` is the "
        "mean distance of the robot hand to the scaled human hand at the same time.",
        "",
    ]
    if note:
        lines += [note, ""]
    for title, keys in (
        ("Table I: % out of joint limits / % with self-collisions", TABLE_I),
        ("Table II: % with obstacle collision / Riemannian length l_M", TABLE_II),
    ):
        lines += [f"## {title}", ""]
        for key in keys:
            lines += [
                f"### `{key}`",
                "",
                "| experiment | " + " | ".join(LABEL[v] for v in VARIANTS) + " |",
                "|---|" + "---|" * len(VARIANTS),
            ]
            # Table I rows: every experiment; Table II rows: the obstacle scenes
            names = [n for n in results if key in TABLE_I or n in ("table", "waving_long_obstacle")]
            for name in names:
                row = [
                    _cell(
                        results[name].get(v, {}).get(key),
                        paper.get(name, {}).get(key, {}).get(v),
                    )
                    for v in VARIANTS
                ]
                lines.append(f"| {name} | " + " | ".join(row) + " |")
            if key in TABLE_I and paper_only_rows:
                for name, numbers in PAPER_ONLY.items():
                    row = [f"- ({_fmt(numbers[key].get(v))})" if v in numbers[key] else "-" for v in VARIANTS]
                    lines.append(f"| {name} (paper only) | " + " | ".join(row) + " |")
            lines.append("")
    lines += [
        "## Certification and more",
        "",
        "`certified`: the variant converged and every geodesic clears every strict-barrier region "
        "(joint limits, self-collision, obstacles) on 10x denser samples than it was optimised "
        "on. Only a variant with a strict barrier (inv, log, inv_pow, compact) can be certified: "
        "M, the exponential barrier and CollisionIK guarantee nothing, so they read `no` even "
        "where their percentages are 0. `geodesics` is 0 for CollisionIK, which solves IK per "
        "waypoint instead.",
        "",
        "| experiment | variant | " + " | ".join(EXTRA) + " |",
        "|---|---|" + "---|" * len(EXTRA),
    ]
    for name, variants in results.items():
        for v, scores in variants.items():
            lines.append(f"| {name} | {LABEL.get(v, v)} | " + " | ".join(_fmt(scores.get(k), k) for k in EXTRA) + " |")
    lines += ["", *paths_markdown(results, paper), *ablation_markdown(ablation or {})]
    if failures:
        lines += ["", "## Experiments that did not run", ""]
        lines += [f"- **{name}**: {reason}" for name, reason in failures.items()]
    lines += ["", *timing_section(results), "## Differences from the paper", "", DIFFERENCES, ""]
    return "\n".join(lines)


DIFFERENCES = """\
- **Motions.** Only reaching (take_book_from_shelf_right_arm_01) and waving short (wave_left01)
  are the paper's recordings. Waving long uses Trial_75 (two-handed waving, right arm
  transferred) instead of waving_neutral04; hand to mouth stands in for throwing and pointing,
  whose rows are shown from the paper only.
- **Scenes.** Table and arms crossing are our own reconstructions (start/goal found by IK,
  obstacle sizes chosen by us), and so is the obstacle of waving long with obstacle; the paper
  gives no coordinates, so percentages and lengths are comparable in kind, not in value.
- **Joint limits.** ARMAR-6's continuous joints t23/t45/t67 have no limits in the URDF; we use
  [-pi, pi] (see `geodesic_transfer/robot/registry.py`). The paper's limits are unknown.
- **Segmentation and key poses** follow our reading of Klein et al. 2022 (joint-space
  tolerance, arm-length scaling); the number of geodesics differs from the paper's.
- **Exponential barrier.** The paper tuned it per experiment; we use sigma = 1, lambda = 5 cm /
  5 cm-rad for every scene.
- **CollisionIK** is our torch re-implementation of Rakita et al.'s weighted sum, not the
  original code: RelaxedIK's groove losses on the hand position and orientation (the key poses'
  hand orientations, slerped) and on the joint velocity, acceleration and jerk, hinge losses on
  our capsule distances instead of its neural collision estimate, solved per waypoint by
  Levenberg-Marquardt with each step bounded by twice the velocity limits; weights per scene in
  the config. It tracks the scaled human hand path in the motion scenes. On the table the
  straight hand line runs through the table top and the greedy tracking stalls under it, so
  detours of intermediate targets around the table top are tracked in turn until one reaches
  the goal (within 1 cm, collision-free): its length and solve time are those of a planner
  with restarts, beside the paper's single solve (l_M 6.14).
- **Two inverse-barrier variants.** `inv_paper` is the paper's setting: b = 1/d for every
  joint limit and every one of about 130 capsule pairs, summed. Beside M's small wrist and
  forearm inertia, those terms dominate the metric far from any region, so its paths leave
  M's geodesics everywhere (the ablation below: joint-limit and self-collision terms alone,
  sigma swept). `inv` is ours and the default: the inverse barrier with compact support,
  b = sigma (1 - d/d0)^3 / d (zero beyond d0 = 0.2 rad from a joint limit and 5 cm from a
  capsule pair), each term scaled by M's effective inertia along its direction,
  b(d) u u^T / (u^T M^-1 u), so that sigma = 0.1 is dimensionless and the metric is exactly M
  away from every region; it continues from M's geodesics. Both are strict and certified.
- **Inverse-barrier optima touch the guard.** The rank-one barrier b(d) u u^T penalises only
  motion towards a region, and the metric distance to a boundary is finite for b = sigma/d,
  so an energy minimiser may run along a region at the solver's guard margin (2 mm):
  `min_distance_m` (over self-collision and obstacles) reads 2-3 mm where a path slides along
  a region.
- **Local optima.** The barrier energy is not convex. From the straight line, the table's
  paper-setting solve ended in one of several minima depending on a tiny change of the
  initial guess (over 20 perturbations of 0.5e-3 to 4e-3: energies 184.4-1062, median 197).
  Both inverse-barrier variants of the table therefore continue from the M geodesic
  (`initial_guess: kinetic`); `geodesic-transfer benchmark` (key `sensitivity`) measures the
  spread over five perturbations. The paper's single numbers may likewise be one of several
  optima.
- **Key poses moved out of collision.** IK places the hand without regard to collisions; key
  configurations in self-collision are moved out before solving (`keypose_error_m` is the
  hand error this costs), because a barrier geodesic cannot start inside a region.
- **Capsules are conservative.** Capsule self-collision percentages can be positive where the
  original meshes do not touch (`mesh_collision_pct`, which counts self-collision and
  obstacle contacts together on every fifth sample by default).
- **Execution speed.** The tables score each geodesic executed over the human segment's
  duration; the robot's URDF velocity limits are exceeded where `velocity_limit_ratio` > 1
  (the paper does not report it). The velocity jumps where one geodesic ends and the next
  begins; the ratio counts both sides. The executable timing (section above) keeps the path
  and respects the limits.
"""


def run_many(
    configs: dict,
    out: Path,
    *,
    overwrite=False,
    log=print,
    record: bool = True,
    title: str = "Reproduction of Tables I and II",
    progress: bool = False,
    paper_only_rows: bool = True,
    note: str | None = None,
    ablation: bool = False,
) -> int:
    """Run several experiments (loaded configs: their motions resolved) into ``OUT/<name>/``
    and write ``OUT/report.md``. Returns the
    exit code (``ablation``: also run :mod:`geodesic_transfer.pipeline.ablation` on the motion
    experiments): 0; 2 when an experiment was refused (bad input: a missing motion file, a
    refused configuration); 3 on a solver failure (a solver error, or a strict-barrier
    variant that is not certified: ``uncertified`` in ``OUT/scores.json``)."""
    created = created_directories(out)
    out = prepare_output_dir(out, overwrite)
    try:
        return _run_all(configs, out, log, record, title, progress, paper_only_rows, note, ablation)
    except KeyboardInterrupt:
        remove_created(created)  # where nothing was written yet: no empty directories left
        raise


def _run_all(configs: dict, out: Path, log, record, title, progress, paper_only_rows, note, ablation) -> int:
    results, paper, failures, uncertified = {}, {}, {}, {}
    bad_input = solver_failed = False
    started = time.perf_counter()
    for i, (name, config) in enumerate(configs.items(), start=1):  # before any solve
        paper[name] = config.paper
        try:
            check_motion(config)
        except GeodesicTransferError as error:
            failures[name] = str(error)
            bad_input = True
            print(f"error: [{i}/{len(configs)}] {name} skipped: {error}", file=sys.stderr, flush=True)
    for i, (name, config) in enumerate(configs.items(), start=1):
        if name in failures:
            continue
        log(f"[{i}/{len(configs)}] {name}")
        try:
            result = run_experiment(config, log=log, progress=progress)
        except GeodesicTransferError as error:
            failures[name] = str(error)
            solver_failed |= isinstance(error, SolverError)
            bad_input |= not isinstance(error, SolverError)
            # an error, printed even with --quiet ("only errors")
            print(f"error: [{i}/{len(configs)}] {name} skipped: {error}", file=sys.stderr, flush=True)
            continue
        write_run(result, out / name, overwrite=True, record=record)
        results[name] = {v: r.scores for v, r in result.variants.items()}
        uncertified[name] = result.uncertified()
    ablation_content = {}
    if ablation:
        ablation_content = run_ablation({n: c for n, c in configs.items() if n in results}, out, log=log)
        if ablation_content.get("exp_grid"):
            plot_exp_grid(ablation_content["exp_grid"], out / "exp_grid.png")
    if any(len(v) > 1 for v in results.values()):
        plot_paths_against_kinetic(results, out / "paths_vs_kinetic.png")
    text = report_markdown(results, paper, failures, paper_only_rows, title, note, ablation_content)
    write_atomic(out / "report.md", text)
    write_atomic(
        out / "scores.json",
        json.dumps(
            {
                "experiments": results,
                "paper": paper,
                "failures": failures,
                "uncertified": {name: v for name, v in uncertified.items() if v},
                "seconds": round(time.perf_counter() - started, 1),
            },
            indent=2,
        ),
    )
    log(f"report: {out / 'report.md'}")
    code = report_uncertified(uncertified)
    if bad_input:
        return EXIT_BAD_INPUT  # a missing motion file, a refused configuration
    return EXIT_SOLVER_FAILURE if solver_failed else code


def robot_experiments(robot: str = "armar6") -> dict[str, str]:
    """Experiment name -> shipped config name of ``robot``: ARMAR-6's are the top-level
    configs, another robot's those of :data:`EXPERIMENTS` in its folder (``g1/table``)."""
    if robot == "armar6":
        return {n: n for n in EXPERIMENTS}
    found = {n: f"{robot}/{n}" for n in EXPERIMENTS if (CONFIG_DIR / robot / f"{n}{CONFIG_SUFFIX}").is_file()}
    if not found:
        raise GeodesicTransferError(
            f"--robot {robot}: no shipped experiment configs for this robot (a folder configs/{robot}/ with "
            f"any of {', '.join(EXPERIMENTS)})."
        )
    return found


def check_motion(config) -> None:
    """Refuse an experiment whose motion file is missing or not a readable MMM motion (a
    cheap check, so that every experiment's bad input is reported before the first solve)."""
    if config.scene.motion is None:
        return
    load_motion(config.existing_motion_path(), repair_nan=config.scene.motion.repair_nan)


def reproduce(
    out: Path,
    *,
    data_dir=None,
    overwrite=False,
    only=None,
    log=print,
    record: bool = True,
    progress: bool = False,
    ablation: bool = True,
    overrides: list[str] | tuple[str, ...] | None = None,
    robot: str = "armar6",
) -> int:
    """Every experiment of :data:`EXPERIMENTS` (or ``only`` those) into ``out`` with the
    report; ``ablation`` adds the region-metric ablation on the motion experiments run;
    ``overrides`` (``--set KEY=VALUE``) apply to every experiment. ``robot``: ARMAR-6's configs
    (the shipped ones), or those of another robot's folder (``configs/g1/``: the experiments
    of :data:`EXPERIMENTS` it has)."""
    known = robot_experiments(robot)
    names = [n.strip() for n in only.split(",") if n.strip()] if only is not None else list(known)
    if not names:
        raise GeodesicTransferError(
            f"--only: {only!r} names no experiment; give comma-separated names ({', '.join(known)}) "
            "or leave --only out for all."
        )
    unknown = [n for n in names if n not in known]
    if unknown:
        raise GeodesicTransferError(
            f"--only: unknown experiment(s) {unknown} for robot '{robot}'; known: {', '.join(known)}"
        )
    configs = {
        n: load_experiment_file(shipped_config(known[n]), overrides, data_dir=data_dir) for n in names
    }  # all checked first
    return run_many(
        configs,
        out,
        overwrite=overwrite,
        log=log,
        record=record,
        progress=progress,
        ablation=ablation,
    )
