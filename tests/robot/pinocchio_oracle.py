"""pinocchio as an independent oracle: the same sanitised URDF, non-arm joints locked."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from geodesic_transfer.robot import RobotArm, sanitize_urdf_text


def reduced_model(arm: RobotArm) -> pin.Model:
    full = pin.buildModelFromXML(sanitize_urdf_text(open(arm.urdf.source).read()))
    q_full = pin.neutral(full)
    for name, value in arm.frozen_values.items():
        _set(full, q_full, name, value)
    locked = [full.getJointId(n) for n in full.names[1:] if n not in arm.joint_names]
    return pin.buildReducedModel(full, locked, q_full)


def _set(model: pin.Model, q: np.ndarray, name: str, value: float) -> None:
    joint = model.joints[model.getJointId(name)]
    if joint.nq == 2:  # continuous joints are (cos, sin) in pinocchio
        q[joint.idx_q : joint.idx_q + 2] = [np.cos(value), np.sin(value)]
    else:
        q[joint.idx_q] = value


def to_pinocchio(model: pin.Model, arm: RobotArm, q: np.ndarray) -> np.ndarray:
    out = pin.neutral(model)
    for k, name in enumerate(arm.joint_names):
        _set(model, out, name, q[k])
    return out


def mass_matrix(model: pin.Model, data: pin.Data, q_pin: np.ndarray) -> np.ndarray:
    M = pin.crba(model, data, q_pin)
    return np.triu(M) + np.triu(M, 1).T


def link_poses(model: pin.Model, data: pin.Data, q_pin: np.ndarray, base: str, links) -> dict:
    pin.framesForwardKinematics(model, data, q_pin)
    T_base_inv = data.oMf[model.getFrameId(base)].inverse()
    return {n: (T_base_inv * data.oMf[model.getFrameId(n)]).homogeneous for n in links}


def coriolis(model: pin.Model, data: pin.Data, q_pin: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """C(q, qd) qd = rnea(q, qd, 0) - rnea(q, 0, 0)."""
    zero = np.zeros(model.nv)
    return pin.rnea(model, data, q_pin, qd, zero) - pin.rnea(model, data, q_pin, zero, zero)
