"""Visualisation: all Rerun logging (:mod:`.rerun_log`; its timelines and entity paths in
:mod:`.entities`, link meshes in :mod:`.meshes`), replay of recordings (:mod:`.replay`) and
matplotlib snapshots of the robot (:mod:`.render`).

It takes plain data (meshes, link poses, arrays) and reads recordings; it never builds a
scene: :mod:`geodesic_transfer.pipeline.recording` and :mod:`geodesic_transfer.pipeline.render_run`
turn a run into such data and drive it.

Only this package imports ``rerun``; import the submodules explicitly, e.g.
``from geodesic_transfer.visualization.rerun_log import RunRecorder``.
"""
