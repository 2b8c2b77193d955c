"""Visualisation: all Rerun logging (:mod:`.rerun_log`; its timelines and entity paths in
:mod:`.entities`, link meshes in :mod:`.meshes`), replay of recordings (:mod:`.replay`) and
matplotlib snapshots of the robot (:mod:`.render`).

Only this package imports ``rerun``; import the submodules explicitly, e.g.
``from geodesic_transfer.visualization.rerun_log import RunRecorder``.
"""

from __future__ import annotations

__all__ = ["RunRecorder", "replay", "render_robot_png"]


def __getattr__(name: str):
    # Lazy, so `import geodesic_transfer.visualization` stays cheap (rerun, matplotlib).
    if name == "RunRecorder":
        from geodesic_transfer.visualization.rerun_log import RunRecorder

        return RunRecorder
    if name == "replay":
        from geodesic_transfer.visualization.replay import replay

        return replay
    if name == "render_robot_png":
        from geodesic_transfer.visualization.render import render_robot_png

        return render_robot_png
    raise AttributeError(f"module 'geodesic_transfer.visualization' has no attribute '{name}'")
