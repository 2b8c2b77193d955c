"""Limit ratios of a written executable trajectory recomputed from its .npz alone: qd and qdd
by finite differences of q, the torque by pinocchio's rnea on the robot's own URDF."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from tests.robot import pinocchio_oracle as oracle


def finite_differences(times: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Central differences on a non-uniform grid at the interior samples (T-2, d): each is a
    weighted mean of the true qd (qdd) around the sample, so it never exceeds its maximum."""
    h1, h2 = np.diff(times)[:-1, None], np.diff(times)[1:, None]
    qd = (q[2:] - q[:-2]) / (h1 + h2)
    qdd = 2.0 / (h1 + h2) * ((q[2:] - q[1:-1]) / h2 - (q[1:-1] - q[:-2]) / h1)
    return qd, qdd


def recomputed_ratios(path: Path, arm) -> dict:
    """Velocity, acceleration and torque ratios of ``trajectory_<v>_executable.npz`` (and the
    largest difference of its stored torque from rnea at its stored qd, qdd)."""
    with np.load(path) as data:
        assert tuple(data["joint_names"]) == arm.joint_names
        times, q = data["times"], data["q"]
        qd, qdd = finite_differences(times, q)
        model = oracle.reduced_model(arm)
        model.gravity.linear = data["gravity"]
        pdata = model.createData()
        torque = np.stack(
            [pin.rnea(model, pdata, oracle.to_pinocchio(model, arm, q[i + 1]), qd[i], qdd[i]) for i in range(len(qd))]
        )
        stored = np.stack(
            [
                pin.rnea(model, pdata, oracle.to_pinocchio(model, arm, q[i]), data["qd"][i], data["qdd"][i])
                for i in range(0, len(q), 7)
            ]
        )
        effort = data["effort_limits"]
        return {
            "velocity": float(np.abs(qd / data["velocity_limits"]).max()),
            "acceleration": float(np.abs(qdd / data["acceleration_limits"]).max()),
            "torque": float(np.abs(torque / effort).max()) if np.isfinite(effort).all() else 0.0,
            "stored_torque_error": float(np.abs(stored - data["torque"][::7]).max()),
            "duration": float(times[-1]),
            "at_rest": float(np.abs(data["qd"][[0, -1]]).max()),
        }
