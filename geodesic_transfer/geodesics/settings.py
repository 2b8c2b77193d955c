"""Settings of the boundary-value geodesic solver (:func:`~geodesic_transfer.geodesics.bvp.solve_geodesic`).

They hold the fields of :class:`~geodesic_transfer.geodesics.lbfgs.LbfgsSettings` (the
optimiser reads them directly) and those of the discretisation, restoration, guard and
certification.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from geodesic_transfer.errors import SolverError


@dataclass(frozen=True)
class SolverSettings:
    """Discretisation and optimiser settings of :func:`solve_geodesic`."""

    num_control_points: int = 6  # K
    num_samples: int = 32  # N energy samples
    max_iterations: int = 150
    energy_tolerance: float = 1e-6  # stop when |dE| <= tol * max(1, E)
    gradient_tolerance: float = 1e-8  # or when max |dE/dc| <= tol
    # or when two steps in a row needed 6 or more halvings and each gained less than
    # stall_tolerance x E: the energy is not smooth there (a crease where the closest features
    # of two bodies switch) and further progress costs many evaluations for little; the
    # energy can end up to ~10 x stall_tolerance (relative) higher; 0 disables the rule
    stall_tolerance: float = 1e-4
    history: int = 8  # L-BFGS memory
    # times a problem whose line search failed or stalled starts again from an empty memory
    # (the preconditioned gradient) before it counts as converged: curvature pairs gathered
    # across a crease can point the quasi-Newton step into a dead end
    restarts: int = 2
    max_line_search: int = 25
    dense_factor: int = 10  # certification samples = dense_factor * num_samples
    initial_perturbation: float = 1e-3  # breaks the symmetry of a path through a region centre
    refinements: int = 2  # times N is doubled when the dense check finds a violation
    restoration_margin: float = 0.01  # phase-1 target clearance of every sample (m or rad)
    guard_margin: float = 0.002  # phase-2 steps may not bring a sample closer than this
    # initial guesses per problem, solved as one batch; the best is kept (certified and
    # converged first, then the lowest energy). Start j bends the straight line by
    # initial_perturbation x (1, -1, 2, -2, 1/2, -1/2, 4, -4, ...)[j]: the barrier energy has
    # several local minima and which one a start reaches can hinge on that bend
    starts: int = 1

    def __post_init__(self):
        for name in (
            "num_control_points",
            "num_samples",
            "max_iterations",
            "history",
            "max_line_search",
            "dense_factor",
            "refinements",
            "restarts",
            "starts",
        ):
            value, least = getattr(self, name), 0 if name in ("refinements", "restarts") else 1
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < least:
                raise SolverError(f"SolverSettings.{name} must be an integer >= {least}, got {value!r}.")
        for name in (
            "energy_tolerance",
            "gradient_tolerance",
            "stall_tolerance",
            "restoration_margin",
            "guard_margin",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not 0 <= value < math.inf:
                raise SolverError(f"SolverSettings.{name} must be a finite number >= 0, got {value!r}.")
        value = self.initial_perturbation
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
            raise SolverError(
                f"SolverSettings.initial_perturbation must be a finite number, got {self.initial_perturbation!r}."
            )
        if self.starts > 1 and self.initial_perturbation == 0:
            raise SolverError(
                f"SolverSettings.starts={self.starts} needs initial_perturbation != 0 (the starts "
                "differ only in the bend of the initial guess)."
            )
        if self.dense_factor < 10 or self.dense_factor % 2:
            raise SolverError(
                f"SolverSettings.dense_factor={self.dense_factor}: certification needs an even factor of "
                "at least 10 x the optimisation samples (even, so that the line-search guard's "
                "2 N + 1 samples are among the dense check's)."
            )
