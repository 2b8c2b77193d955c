"""The kinetic-energy metric M(q): the robot's joint-space mass matrix."""

from __future__ import annotations

import torch

from geodesic_transfer.metrics.base import Metric


class KineticEnergyMetric(Metric):
    """G(q) = M(q) of a chain with a ``mass_matrix`` (robot arm or human arm model).

    Geodesics of M are the passive motions of the arm: M qdd + C(q, qd) qd = 0.
    """

    def __init__(self, arm):
        self.arm = arm
        self.dof = arm.dof

    def metric_tensor(self, q: torch.Tensor) -> torch.Tensor:
        return self.arm.mass_matrix(q)

    def __repr__(self) -> str:
        return f"KineticEnergyMetric({self.arm.name})"
