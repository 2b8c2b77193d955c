"""geodesic-transfer: human motion to humanoid robot motion as collision-safe geodesics.

Stages, in pipeline order: ``motion`` (KIT/MMM loading), ``human`` (MMM arm model),
``segmentation``, ``retarget`` (key poses, IK), ``metrics`` (kinetic-energy and
region-avoiding metrics), ``geodesics`` (spline and ODE solvers), ``evaluation`` and
``visualization``; ``robot`` and ``collision`` are the shared ground.
"""

from geodesic_transfer.errors import GeodesicTransferError

__version__ = "0.1.0"
__all__ = ["GeodesicTransferError", "__version__"]
