"""A plain reference geodesic solver, the yardstick of the project's solver speed.

Textbook choices throughout, with autograd through everything: its own kinematics (joint
transforms Fix_j Rot(a_j, q_j) chained from the base, Rodrigues' formula), the mass matrix
M(q) = sum_j m_j Jv_j^T Jv_j + Jw_j^T R_j I_j R_j^T Jw_j from cross-product Jacobians of the
composite bodies, a clamped uniform cubic B-spline (Cox-de Boor) with the end points fixed
and K free control points, the energy E = 1/2 sum_k qd_k^T G(q_k) qd_k / N at N midpoints,
and ``torch.optim.LBFGS`` with a strong-Wolfe line search on the straight-line start. The
metric is the one of :func:`geodesic_transfer.benchmarks.geodesic.metric_for`: M, the
inverse barrier sigma / d of the joint limits (diagonal) and of one hand sphere against an
obstacle sphere (rank one along the damped pseudo-inverse direction), both continued below
the floor 1e-3 by their quadratic Taylor polynomial. Only the arm's constants (joint
transforms, axes, composite bodies, the hand's offset) come from the project's robot model.
"""

from __future__ import annotations

import torch

from geodesic_transfer.robot.dynamics import composite_bodies

FLOOR, MU = 1e-3, 1e-4


class ReferenceArm:
    """Constants of a revolute arm for the reference kinematics (float64, CPU)."""

    def __init__(self, arm):
        c = arm._constants(torch.float64, torch.device("cpu"))
        self.R_fix, self.p_fix, self.axis = c["_R_fix"], c["_p_fix"], c["_axis"]
        self.lower, self.upper = arm.lower, arm.upper
        bodies = composite_bodies(arm)
        self.mass, self.com, self.inertia = bodies.mass, bodies.com, bodies.inertia
        q0 = torch.zeros(1, arm.dof, dtype=torch.float64)
        hand, anchor = arm.link_pose(q0)[0], arm.link_anchor[arm.link_index(arm.end_link)]
        frames = arm.joint_frames(q0)
        self.anchor = anchor  # the hand's offset in its anchor joint frame
        self.hand = frames.rotation[0, anchor].T @ (hand[:3, 3] - frames.origin[0, anchor])

    def frames(self, q):
        """Joint rotations (B, d, 3, 3), origins (B, d, 3) and axes (B, d, 3), base frame."""
        a = self.axis
        K = torch.zeros(3, 3, dtype=q.dtype).expand(len(a), 3, 3).clone()
        K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -a[:, 2], a[:, 1], -a[:, 0]
        K = K - K.transpose(1, 2)
        rot = (
            torch.eye(3, dtype=q.dtype)
            + torch.sin(q)[..., None, None] * K
            + (1 - torch.cos(q))[..., None, None] * K @ K
        )
        R, p, Rs, ps = None, None, [], []
        for j in range(q.shape[1]):
            Rj = self.R_fix[j] @ rot[:, j]
            p = self.p_fix[j].expand(len(q), 3) if R is None else p + R @ self.p_fix[j]
            R = Rj if R is None else R @ Rj
            Rs.append(R)
            ps.append(p)
        R, p = torch.stack(Rs, 1), torch.stack(ps, 1)
        return R, p, (R @ self.axis[None, :, :, None])[..., 0]

    def metric(self, q, center, radius):
        """G(q) (B, d, d) = M + joint-limit barrier + rank-one hand-sphere barrier."""
        R, o, z = self.frames(q)
        d = q.shape[1]
        lower = torch.tril(torch.ones(d, d, dtype=q.dtype))  # joint k moves body j for k <= j
        c = (R @ self.com[None, :, :, None])[..., 0] + o  # composite CoMs (B, d, 3)
        Jv = torch.linalg.cross(z[:, None].expand(-1, d, -1, -1), c[:, :, None] - o[:, None]) * lower[None, :, :, None]
        Jw = z[:, None] * lower[None, :, :, None]  # (B, j, k, 3)
        I = R @ self.inertia @ R.transpose(-1, -2)
        M = torch.einsum("j,bjki,bjli->bkl", self.mass, Jv, Jv) + torch.einsum("bjki,bjim,bjlm->bkl", Jw, I, Jw)
        margins = torch.cat([q - self.lower, self.upper - q], 1)
        G = M + torch.diag_embed(barrier(margins).reshape(len(q), 2, d).sum(1))
        x = (R[:, self.anchor] @ self.hand) + o[:, self.anchor]
        Jx = torch.linalg.cross(z, x[:, None] - o).transpose(1, 2) * (torch.arange(d) <= self.anchor)  # (B, 3, d)
        offset = center - x
        n = offset / offset.norm(dim=-1, keepdim=True)
        w = Jx.transpose(1, 2) @ torch.linalg.solve(Jx @ Jx.transpose(1, 2) + MU**2 * torch.eye(3), n[..., None])
        u = w[..., 0] / w[..., 0].norm(dim=-1, keepdim=True)
        b = barrier(offset.norm(dim=-1) - radius)
        return G + b[:, None, None] * u[:, :, None] * u[:, None, :]


def barrier(d, sigma=1.0):
    """sigma / d, continued below FLOOR by its quadratic Taylor polynomial."""
    f = torch.full_like(d, FLOOR)
    e = torch.minimum(d, f) - f
    return torch.where(
        d >= FLOOR, sigma / torch.maximum(d, f), sigma / FLOOR - sigma / FLOOR**2 * e + sigma / FLOOR**3 * e**2
    )


def bspline_basis(K: int, t: torch.Tensor):
    """Values and derivatives (N, K + 2) of the clamped uniform cubic B-spline basis."""
    inner = torch.linspace(0, 1, K, dtype=torch.float64)
    knots = torch.cat([torch.zeros(3, dtype=torch.float64), inner, torch.ones(3, dtype=torch.float64)])

    def basis(p, tt):
        B = ((knots[:-1] <= tt[:, None]) & (tt[:, None] < knots[1:])).double()
        for k in range(1, p + 1):
            left = (tt[:, None] - knots[: -k - 1]) / (knots[k:-1] - knots[: -k - 1]).clamp(min=1e-12)
            right = (knots[k + 1 :] - tt[:, None]) / (knots[k + 1 :] - knots[1:-k]).clamp(min=1e-12)
            B = left * B[:, :-1] + right * B[:, 1:]
        return B

    A0 = basis(3, t)
    B2 = basis(2, t)  # derivative: 3 (B2_i / dt_i - B2_{i+1} / dt_{i+1})
    D = B2[:, 1:-1] * 3 / (knots[4:-1] - knots[1:-4]).clamp(min=1e-12)  # (N, K + 1)
    A1 = torch.cat([torch.zeros(len(t), 1, dtype=t.dtype), D], 1) - torch.cat(
        [D, torch.zeros(len(t), 1, dtype=t.dtype)], 1
    )
    return A0, A1


def solve_reference(ref: ReferenceArm, q_i, q_f, center, radius, K=8, N=64, max_iter=150):
    """Control points (K, d) and energy of one geodesic, from the straight line."""
    A0, A1 = bspline_basis(K, (torch.arange(N, dtype=torch.float64) + 0.5) / N)
    s = torch.linspace(0, 1, K + 2, dtype=torch.float64)[1:-1, None]
    c = ((1 - s) * q_i + s * q_f).clone().requires_grad_(True)
    opt = torch.optim.LBFGS(
        [c],
        lr=1,
        max_iter=max_iter,
        history_size=8,
        tolerance_grad=1e-8,
        tolerance_change=1e-12,
        line_search_fn="strong_wolfe",
    )

    def closure():
        opt.zero_grad()
        P = torch.cat([q_i[None], c, q_f[None]])
        q, qd = A0 @ P, A1 @ P
        G = ref.metric(q, center, radius)
        E = 0.5 * torch.einsum("ni,nij,nj->", qd, G, qd) / N
        E.backward()
        return E

    opt.step(closure)  # returns the first evaluation's energy: the final one is computed below
    with torch.no_grad():
        P = torch.cat([q_i[None], c, q_f[None]])
        qd = A1 @ P
        E = 0.5 * torch.einsum("ni,nij,nj->", qd, ref.metric(A0 @ P, center, radius), qd) / N
    return c.detach(), float(E)
