"""Tests of geodesic_transfer.visualization; ``write_synthetic_recording`` is shared."""

from __future__ import annotations

from pathlib import Path

import numpy as np

T_STEPS = 50
DT = 0.1
N_ITER = 20
VARIANTS = ("baseline", "ours")
LINKS = ("torso", "upper_arm", "forearm")
JOINTS = ("j1", "j2")


def tiny_meshes() -> dict[str, tuple[np.ndarray, np.ndarray, tuple]]:
    """A tetrahedron per link (link frame), grey, blue, red."""
    v = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.2]], float)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    colors = [(0.8, 0.8, 0.8, 1.0), (0.1, 0.3, 0.9, 1.0), (0.9, 0.2, 0.2, 1.0)]
    return {name: (v, f, c) for name, c in zip(LINKS, colors, strict=True)}


def link_transforms(times: np.ndarray, phase: float = 0.0) -> dict[str, np.ndarray]:
    """T_world_link (T, 4, 4): a torso at the origin and a swinging two-link arm."""
    T = len(times)
    out = {}
    for k, name in enumerate(LINKS):
        angle = 0.5 * k * np.sin(2 * np.pi * times / times[-1] + phase)
        M = np.tile(np.eye(4), (T, 1, 1))
        c, s = np.cos(angle), np.sin(angle)
        M[:, 0, 0], M[:, 0, 1], M[:, 1, 0], M[:, 1, 1] = c, -s, s, c
        M[:, :3, 3] = np.stack([0.3 * k * np.ones(T), 0.1 * k * np.cos(angle), 1.0 + 0 * times], 1)
        out[name] = M
    return out


def write_synthetic_recording(out_dir: Path) -> Path:
    """A small recording: 3 links with tiny meshes, 50 steps, 2 variants, 20 energies each."""
    from geodesic_transfer.visualization.rerun_log import RunRecorder

    times = np.arange(T_STEPS) * DT
    rng = np.random.default_rng(0)
    human = np.stack(
        [
            np.zeros(T_STEPS),
            np.full(T_STEPS, 0.3),
            np.full(T_STEPS, 0.1),
            times * 0.01,
            times * 0.02,
        ],
        axis=1,
    )[:, :, None] * np.ones(3)
    with RunRecorder(out_dir, recording_name="synthetic") as rec:
        rec.log_human_skeleton(times, human, labels=["torso", "shoulder", "elbow", "wrist", "hand"])
        rec.log_human_hand_path(human[:, -1])
        rec.log_segment_boundaries(human[[0, 25, 49], -1], labels=["s0", "s1", "s2"])
        rec.log_human_keyposes(human[[0, 49], -1])
        rec.log_keyposes_robot(human[[0, 49], -1] + 0.1)
        rec.log_ik(0, [0.5, 0.2, 1.0], [0.501, 0.2, 1.0], residuals=np.logspace(-1, -6, 8))
        rec.log_obstacles(
            boxes=[((0.6, 0.0, 0.8), (0.3, 0.4, 0.02), None)],
            spheres=[((0.4, 0.3, 1.1), 0.05)],
            capsules=[((0.0, 0.5, 0.0), (0.0, 0.5, 1.0), 0.05)],
        )
        for i, variant in enumerate(VARIANTS):
            tfs = link_transforms(times, phase=i)
            rec.log_robot_meshes(variant, tiny_meshes())
            rec.log_robot_trajectory(variant, times, tfs)
            rec.log_link_capsules(variant, {"forearm": [((0, 0, 0), (0, 0, 0.2), 0.04)]})
            rec.log_capsules(
                variant,
                times,
                rng.normal(size=(T_STEPS, 2, 3)),
                rng.normal(size=(T_STEPS, 2, 3)),
                [0.05, 0.04],
            )
            rec.log_robot_hand_path(variant, tfs["forearm"][:, :3, 3])
            rec.log_min_self_distance(variant, times, 0.1 + 0.01 * np.sin(times))
            rec.log_min_obstacle_distance(variant, times, 0.2 + 0.01 * np.cos(times))
            rec.log_joint_margins(variant, times, {j: rng.random(T_STEPS) for j in JOINTS})
            rec.log_barriers(variant, times, {"self": rng.random(T_STEPS)})
            rec.log_solver_energy(variant, np.logspace(2, 0, N_ITER) + i)
        rec.log_scores({"baseline": {"energy": 1.0, "collisions": 3}, "ours": {"energy": 1.2, "collisions": 0}})
    return out_dir / "recording.rrd"
