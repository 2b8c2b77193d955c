"""The offline asset builder of the collision model (``geodesic-transfer fit-collision ROBOT
--out FILE``, ``scripts/fit_capsules.py``): capsules and boxes fitted around a robot's
collision meshes and primitives (:mod:`.fitting`), the self-collision pair sets derived from
sampled configurations and the meshes (:mod:`.pairs`), the whole model (:mod:`.build`) and
renders of it (:mod:`.render`).

It needs trimesh, scipy and matplotlib, and no runtime module imports it (only the command
line does): the runtime reads the models it wrote (``data/<robot>_collision.json``) through
:mod:`geodesic_transfer.collision.robot_geometry`.
"""
