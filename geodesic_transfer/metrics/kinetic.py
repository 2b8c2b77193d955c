"""The kinetic-energy metric M(q): the robot's joint-space mass matrix."""

from __future__ import annotations

import torch

from geodesic_transfer.metrics.base import Metric
from geodesic_transfer.robot.kinematics_cache import forget_at_block_exit


class KineticEnergyMetric(Metric):
    """G(q) = M(q) of a chain with a ``mass_matrix`` (robot arm or human arm model):
    q (B, d) -> (B, d, d), kg m^2, symmetric positive definite.

    Geodesics of M are the passive motions of the arm: M qdd + C(q, qd) qd = 0.

    Inside a :func:`~geodesic_transfer.robot.kinematics_cache.shared_kinematics` block, M(q) and the
    Cholesky factor of M(q) are memoised for the same q tensor, so region terms that are
    measured relative to M (:mod:`geodesic_transfer.metrics.regions`) share one evaluation.
    """

    def __init__(self, arm):
        self.arm = arm
        self.dof = arm.dof
        self._memo: dict[str, tuple] = {}

    def _memoised(self, key: str, q: torch.Tensor, compute):
        hit = self._memo.get(key)
        if hit is not None and hit[0] is q and hit[1] == q._version:
            return hit[2]
        value = compute()
        if forget_at_block_exit(lambda: self._memo.pop(key, None)):
            self._memo[key] = (q, q._version, value)
        return value

    def metric_tensor(self, q: torch.Tensor) -> torch.Tensor:
        return self._memoised("M", q, lambda: self.arm.mass_matrix(q))

    def cholesky(self, q: torch.Tensor) -> torch.Tensor:
        """Lower Cholesky factor L of M(q) = L L^T, (B, d, d)."""
        return self._memoised("L", q, lambda: torch.linalg.cholesky(self.metric_tensor(q)))

    def __repr__(self) -> str:
        return f"KineticEnergyMetric({self.arm.name})"
