"""Motion segmentation: a recorded arm trajectory as a sequence of geodesics (or lines).

:func:`segment_trajectory` cuts a joint trajectory q (T, d); :func:`segment_motion` takes a
:class:`~geodesic_transfer.motion.Motion` and one arm side, builds the subject's MMM arm and its
kinetic-energy metric, and segments that arm's 7 recorded joints. Methods:

* ``'riemannian'`` (:mod:`.riemannian`): geodesics of the human metric M(q) (paper Sec. VI-A);
* ``'euclidean'`` (:mod:`.euclidean`): straight joint-space lines, the baseline;

the search both share is :mod:`.search`.

Both return a frozen :class:`Segmentation` (boundary frames incl. 0 and T - 1, the maximum
deviation of each segment, the tolerance, distance and method).
"""

from __future__ import annotations

from geodesic_transfer.errors import SegmentationError
from geodesic_transfer.human.mmm_arm import mmm_arm
from geodesic_transfer.metrics.kinetic import KineticEnergyMetric
from geodesic_transfer.segmentation.euclidean import segment_euclidean
from geodesic_transfer.segmentation.riemannian import SEGMENTATION_SOLVER, segment_riemannian
from geodesic_transfer.segmentation.search import DISTANCES, PARAMETERS, Segmentation

__all__ = [
    "DISTANCES",
    "METHODS",
    "PARAMETERS",
    "SEGMENTATION_SOLVER",
    "Segmentation",
    "segment_euclidean",
    "segment_motion",
    "segment_riemannian",
    "segment_trajectory",
]

METHODS = ("riemannian", "euclidean")
ARM_SIDES = ("right", "left")


def segment_trajectory(
    q, metric=None, *, tolerance: float, method: str = "riemannian", distance: str = "joint", **options
) -> Segmentation:
    """Segment q (T, d) rad with ``method``; ``metric`` is the human metric (required for
    'riemannian' and for distance='riemannian'). ``options``: see :func:`segment_riemannian`."""
    if method == "riemannian":
        return segment_riemannian(q, metric, tolerance=tolerance, distance=distance, **options)
    if method == "euclidean":
        return segment_euclidean(q, tolerance=tolerance, distance=distance, metric=metric, **options)
    raise SegmentationError(
        f"unknown segmentation method {method!r}; valid methods are: {', '.join(repr(m) for m in METHODS)}."
    )


def segment_motion(
    motion,
    side: str,
    *,
    tolerance: float,
    method: str = "riemannian",
    distance: str = "joint",
    human_arm=None,
    **options,
) -> Segmentation:
    """Segment the ``side`` ('right' | 'left') arm of ``motion`` (its 7 MMM arm joints) under
    the subject's human metric (``human_arm`` defaults to ``mmm_arm(side, height, mass)``)."""
    if side not in ARM_SIDES:
        raise SegmentationError(f"unknown arm {side!r}; segment one arm at a time: 'right' or 'left'.")
    arm = human_arm or mmm_arm(side, motion.subject_height, motion.subject_mass)
    q = arm.arm_configuration(motion)
    return segment_trajectory(
        q, KineticEnergyMetric(arm), tolerance=tolerance, method=method, distance=distance, **options
    )
