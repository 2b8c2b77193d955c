"""Continuous certification of the solver's geodesics (the splines, before time scaling).

A time parameterisation does not change the path, so certifying the spline zeta(t),
t in [0, 1], certifies the executed trajectory. Each geodesic g is certified on the
``dense_factor * num_samples + 1`` samples of the solver's own check, then between them
(:func:`~geodesic_transfer.certification.continuous.certify_curve`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from geodesic_transfer.certification.continuous import Certificate, certify_curve
from geodesic_transfer.certification.curves import PiecewiseCubic
from geodesic_transfer.certification.regions import Regions, build_regions
from geodesic_transfer.robot.model import RobotArm


@dataclass(frozen=True)
class SplineCertifier:
    """Certify every problem of a CubicSpline against ``regions`` and the arm's limits."""

    arm: RobotArm
    regions: Regions
    samples: int
    margin: float = 0.05

    @classmethod
    def build(cls, arm, model, obstacles=(), other_arm_q=None, geometry="capsule", samples=321):
        regions = build_regions(arm, model, obstacles, other_arm_q, geometry=geometry)
        return cls(arm, regions, samples, float(model.sampling.get("margin_m", 0.05)))

    def certificates(self, spline) -> list[Certificate]:
        t = np.linspace(0.0, 1.0, self.samples)
        lower, upper = self.arm.lower.numpy(), self.arm.upper.numpy()
        return [
            certify_curve(
                PiecewiseCubic.from_spline(spline, g), self.regions, lower, upper, self.arm.joint_names, t,
                margin=self.margin,
            )
            for g in range(spline.batch_size)
        ]  # fmt: skip

    def __call__(self, spline) -> dict:
        """A JSON-able summary of all geodesics of ``spline``: proven, smallest proven clearance
        per kind, the findings (described), excluded pairs within the margin, seconds."""
        started = time.perf_counter()
        certs = self.certificates(spline)
        clearance: dict[str, float] = {}
        for c in certs:
            for kind, value in c.clearance.items():
                clearance[kind] = min(clearance.get(kind, float("inf")), value)
        return {
            "proven": all(c.proven for c in certs),
            "geometry": self.regions.geometry,
            "clearance": clearance,
            "findings": [f"geodesic {g}: {f.describe()}" for g, c in enumerate(certs) for f in c.findings],
            "violations": sum(f.status == "violation" for c in certs for f in c.findings),
            "unproven": sum(f.status == "unproven" for c in certs for f in c.findings),
            "excluded_close": sorted({e["name"] for c in certs for e in c.excluded_close}),
            "midpoints": sum(c.midpoints for c in certs),
            "seconds": round(time.perf_counter() - started, 4),
        }

    @staticmethod
    def scores(summary: dict) -> dict:
        """The flat score entries of a summary (scores.json, the recording's table): the solver's
        own ``sample_certified`` verdict (in ``summary`` as the pipeline passes it), whether the
        certificate is proven, its smallest proven distance (m; self and obstacles), joint margin
        (rad), the numbers of violations and unproven findings, and its seconds."""
        distances = [v for k, v in summary["clearance"].items() if k != "joint_limits"]
        return {
            "sample_certified": bool(summary.get("sample_certified", True)),
            "continuous_certified": bool(summary["proven"]),
            "continuous_geometry": summary["geometry"],
            "continuous_clearance_m": round(min(distances), 6) if distances else None,
            "continuous_joint_margin_rad": round(summary["clearance"]["joint_limits"], 6),
            "continuous_violations": int(summary["violations"]),
            "continuous_unproven": int(summary["unproven"]),
            "continuous_seconds": summary["seconds"],
        }
