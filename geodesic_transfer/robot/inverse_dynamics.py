"""Inverse dynamics of an arm: the joint torques tau = M(q) qdd + C(q, qd) qd + g(q).

Computed by Newton-Euler in the base frame on the composite bodies of
:mod:`~geodesic_transfer.robot.dynamics` (body j: everything rigidly attached to arm joint j,
mass m_j, CoM c_j, inertia I_j about c_j), batched over samples. Forward, joint by joint
(z_k the axis, o_k the origin of joint frame k, r_k = o_k - o_{k-1}):

    w_k = w_{k-1} + z_k qd_k                                     (revolute; prismatic: w_{k-1})
    alpha_k = alpha_{k-1} + z_k qdd_k + w_{k-1} x z_k qd_k       (revolute; prismatic: alpha_{k-1})
    a_k = a_{k-1} + alpha_{k-1} x r_k + w_{k-1} x (w_{k-1} x r_k)
          [+ 2 w_{k-1} x z_k qd_k + z_k qdd_k, prismatic]

Body j: a_cj = a_j + alpha_j x (c_j - o_j) + w_j x (w_j x (c_j - o_j)), force
F_j = m_j (a_cj - g_base), moment about c_j N_j = I_j^w alpha_j + w_j x I_j^w w_j. Backward,
the torque of joint k is the axis component of what the bodies beyond it need:

    tau_k = z_k . sum_{j >= k} (N_j + (c_j - o_k) x F_j)   (revolute; prismatic: z_k . sum F_j)

``gravity`` (3,) m/s^2 is given in the URDF root frame (default -9.81 along its z axis, the
convention of URDF and pinocchio) and rotated into the base frame once. Units: N m (revolute)
and N (prismatic). Equals pinocchio's ``rnea`` on the same model (tested).
"""

from __future__ import annotations

import torch

from geodesic_transfer.errors import ConfigurationError
from geodesic_transfer.robot.dynamics import composite_bodies

STANDARD_GRAVITY = (0.0, 0.0, -9.81)  # m/s^2 in the URDF root frame (z up)


class InverseDynamics:
    """Callable ``(q, qd, qdd) (B, d) each -> tau (B, d)`` (or (d,) -> (d,)) for an arm."""

    def __init__(self, chain, gravity=STANDARD_GRAVITY):
        g = torch.as_tensor(gravity, dtype=torch.float64)
        if g.shape != (3,) or not bool(torch.isfinite(g).all()):
            raise ConfigurationError(
                f"gravity must be 3 finite numbers (m/s^2, URDF root frame), got {gravity!r}; e.g. (0, 0, -9.81)."
            )
        self.chain = chain
        self.bodies = composite_bodies(chain)
        # the root link's pose in the base frame is static (it is no arm link): R_base_root
        R_base_root = chain._T_link[chain.link_index(chain.urdf.root_link), :3, :3]
        self.gravity_base = R_base_root @ g
        self._revolute = torch.tensor(chain._revolute)

    def __call__(self, q: torch.Tensor, qd: torch.Tensor, qdd: torch.Tensor) -> torch.Tensor:
        q2 = self.chain.check_configuration(q)
        qd2 = self.chain.check_configuration(qd, "qd")
        qdd2 = self.chain.check_configuration(qdd, "qdd")
        if not qd2.shape == qdd2.shape == q2.shape:
            raise ConfigurationError(
                f"q {tuple(q.shape)}, qd {tuple(qd.shape)} and qdd {tuple(qdd.shape)} must have the same shape."
            )
        dt, dev = q2.dtype, q2.device
        frames = self.chain.joint_frames(q2)
        R, o, z = frames.rotation, frames.origin, frames.axis  # (B, d, 3, 3), (B, d, 3), (B, d, 3)
        B, d = q2.shape
        mass = self.bodies.mass.to(dtype=dt, device=dev)
        com = self.bodies.com.to(dtype=dt, device=dev)
        inertia = self.bodies.inertia.to(dtype=dt, device=dev)
        g = self.gravity_base.to(dtype=dt, device=dev)
        zero = q2.new_zeros(B, 3)
        w, alpha, a, o_prev = zero, zero, zero, q2.new_zeros(B, 3)
        ws, alphas, accs = [], [], []
        for k in range(d):
            zk, r = z[:, k], o[:, k] - o_prev
            a = a + torch.linalg.cross(alpha, r) + torch.linalg.cross(w, torch.linalg.cross(w, r))
            if self._revolute[k]:
                alpha = alpha + zk * qdd2[:, k, None] + torch.linalg.cross(w, zk) * qd2[:, k, None]
                w = w + zk * qd2[:, k, None]
            else:
                a = a + 2.0 * torch.linalg.cross(w, zk) * qd2[:, k, None] + zk * qdd2[:, k, None]
            ws.append(w)
            alphas.append(alpha)
            accs.append(a)
            o_prev = o[:, k]
        w, alpha, a = torch.stack(ws, 1), torch.stack(alphas, 1), torch.stack(accs, 1)  # (B, d, 3)
        lever = torch.einsum("bjxy,jy->bjx", R, com)  # c_j - o_j
        c = o + lever
        a_c = a + torch.linalg.cross(alpha, lever) + torch.linalg.cross(w, torch.linalg.cross(w, lever))
        F = mass[None, :, None] * (a_c - g)
        Iw = R @ inertia @ R.transpose(-1, -2)  # (B, d, 3, 3) inertia about c_j in the base frame
        N = torch.einsum("bjxy,bjy->bjx", Iw, alpha) + torch.linalg.cross(w, torch.einsum("bjxy,bjy->bjx", Iw, w))
        # suffix sums over bodies j >= k: sum (N_j + c_j x F_j) - o_k x sum F_j
        moment = (N + torch.linalg.cross(c, F)).flip(1).cumsum(1).flip(1)
        force = F.flip(1).cumsum(1).flip(1)
        moment = moment - torch.linalg.cross(o, force)
        revolute = self._revolute.to(dev)[None, :]
        tau = torch.where(revolute, (z * moment).sum(-1), (z * force).sum(-1))
        return tau if q.dim() == 2 else tau[0]
