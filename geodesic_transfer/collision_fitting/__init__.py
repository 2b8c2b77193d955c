"""The offline asset builder of the collision model (``scripts/fit_capsules.py``): capsules
and boxes fitted around a robot's collision meshes (:mod:`.fitting`), the self-collision pair
sets derived from sampled configurations and the meshes (:mod:`.pairs`), the whole model
(:mod:`.build`) and renders of it (:mod:`.render`).

It needs trimesh, scipy and matplotlib, and no runtime module imports it: the runtime reads
the model it wrote (``data/armar6_collision.json``) through
:mod:`geodesic_transfer.collision.robot_geometry`.
"""
