"""Render a finished run (``experiment``/``demo`` output directory) to a PNG: the robot (its
URDF visual meshes) at a few instants of one variant's trajectory, in the world frame, with the hand paths of every
variant and the obstacles."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
import yaml

from geodesic_transfer.collision.obstacles import base_from_world, drawing_shapes
from geodesic_transfer.collision.other_arm import link_transforms_with_other_arm
from geodesic_transfer.config.loading import load_experiment
from geodesic_transfer.errors import RunDirectoryError
from geodesic_transfer.evaluation.style import variant_style
from geodesic_transfer.pipeline.executable import EXECUTABLE_SUFFIX
from geodesic_transfer.pipeline.experiment import build_arm
from geodesic_transfer.pipeline.outputs import TRAJECTORY_PREFIX
from geodesic_transfer.robot.frames import transform_points
from geodesic_transfer.robot.registry import robot_spec
from geodesic_transfer.visualization.meshes import robot_link_meshes
from geodesic_transfer.visualization.render import render_robot_png


def robot_title(name: str) -> str:
    """The robot as its entry describes it, without the parenthesis ("KIT ARMAR-6 humanoid")."""
    return robot_spec(name).description.split(" (")[0].strip() or name


def render_run(
    run_dir: Path, out_png: Path, *, variant: str = "inv", instants: int = 3, view=(18.0, -60.0), size=(1800, 700)
) -> Path:
    run_dir = Path(run_dir)
    if instants < 1:
        raise RunDirectoryError(f"instants must be >= 1, got {instants}.")
    if not (run_dir / "config.yaml").is_file():
        raise RunDirectoryError(
            f"{run_dir} has no config.yaml: pass the output directory of `geodesic-transfer "
            "experiment` or `transfer` (for `transfer --arm both`, one arm's sub-directory)."
        )
    # one path per variant: the human-timed file, else (timing: limits) the executable one
    files = sorted(run_dir.glob(f"{TRAJECTORY_PREFIX}*.npz"), key=lambda p: not p.stem.endswith(EXECUTABLE_SUFFIX))
    loaded = {p.stem.removeprefix(TRAJECTORY_PREFIX).removesuffix(EXECUTABLE_SUFFIX): p for p in files}
    trajectories = {name: np.load(loaded[name]) for name in sorted(loaded)}
    if variant not in trajectories:
        raise RunDirectoryError(
            f"{run_dir} has no trajectory of variant '{variant}' ({TRAJECTORY_PREFIX}{variant}.npz); "
            f"it has: {', '.join(trajectories) or 'none'}."
        )
    config = load_experiment(yaml.safe_load((run_dir / "config.yaml").read_text()))
    arm = build_arm(config)
    T_world_base = torch.linalg.inv(base_from_world(arm))
    data = trajectories[variant]
    q = torch.tensor(data["q"], dtype=torch.float64)
    picks = np.linspace(0, len(q) - 1, instants).round().astype(int)
    # the held other arm where the collision model put it (robot.other_arm)
    T = (T_world_base @ link_transforms_with_other_arm(arm, q[picks], config.robot.other_arm)).numpy()
    poses = [{n: T[k, i] for i, n in enumerate(arm.link_names)} for k in range(len(picks))]
    order = [n for n in config.variants if n in trajectories] + [n for n in trajectories if n not in config.variants]
    styles = {name: variant_style(name, order) for name in order}  # the plots' colours, in run order
    hands = {}
    for name in order:
        with torch.no_grad():
            x = arm.link_pose(torch.tensor(trajectories[name]["q"], dtype=torch.float64))[:, :3, 3]
        hands[styles[name]["label"]] = transform_points(T_world_base, x).numpy()
    obstacles = drawing_shapes([o.to_mapping() for o in config.scene.obstacles])
    times = data["times"][picks]
    return render_robot_png(
        out_png,
        robot_link_meshes(arm, max_faces_per_link=2500),
        poses,
        hand_paths=hands,
        path_colors={style["label"]: style["color"] for style in styles.values()},
        obstacles=obstacles,
        view=view,
        size=size,
        title=f"{config.name}: {robot_title(arm.robot)} along the {styles[variant]['label']} geodesic",
        panel_titles=[f"t = {t:.2f} s" for t in times],
    )
