"""Hand-path figures draw obstacles where the solver sees them and to scale: a rotated box is
drawn rotated in the 3-D panel and as the outline of its projection in the side, front and top
views, a capsule as its radius-wide projection; the 3-D panel has one scale on all axes; a
held arm is drawn in every panel. Joint figures mark assumed limits apart from the file's."""

import math

import numpy as np
import pytest

from geodesic_transfer.evaluation import plots
from geodesic_transfer.rotations import rpy_matrices


def test_convex_hull_of_a_rotated_square():
    c, s = math.cos(0.3), math.sin(0.3)
    square = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]], dtype=float) @ np.array([[c, -s], [s, c]]).T
    inner = np.array([[0.1, 0.2], [-0.3, 0.0]])
    hull = plots._convex_hull(np.concatenate([square, inner, square]))  # duplicates and inner points
    assert len(hull) == 4
    x, y = hull[:, 0], hull[:, 1]
    area = 0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    assert area == pytest.approx(4.0)  # counter-clockwise, the square's area


def test_rotated_box_is_drawn_rotated(tmp_path, monkeypatch):
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path, **kw: figures.append(fig))
    yaw = math.pi / 4
    box = {"type": "box", "center": [0.7, -0.1, 0.8], "size": [0.4, 0.2, 0.04], "rpy": [0.0, 0.0, yaw]}
    path = np.array([[0.3, -0.3, 0.6], [0.6, 0.2, 1.0]])
    plots.plot_hand_paths(tmp_path / "h.png", {"inv": path}, obstacles=[box])
    (fig,) = figures
    ax3, side, front, top = fig.axes
    # top view (x-y): the outline is the yawed rectangle, its area the box's footprint
    outline = top.patches[0].get_xy()[:-1]  # matplotlib closes the polygon
    R = rpy_matrices(box["rpy"])[:2, :2]
    corners = np.array([[sx * 0.2, sy * 0.1] for sx in (-1, 1) for sy in (-1, 1)]) @ R.T + [0.7, -0.1]
    assert len(outline) == 4
    for corner in corners:
        assert np.min(np.linalg.norm(outline - corner, axis=1)) < 1e-9
    # side view (x-z): the projection's x extent is that of the rotated box, not 0.4
    x_side = side.patches[0].get_xy()[:, 0]
    half_x = 0.2 * math.cos(yaw) + 0.1 * math.sin(yaw)
    assert x_side.max() - x_side.min() == pytest.approx(2 * half_x)
    # 3-D panel: 12 edges between the rotated corners
    edges = [line.get_data_3d() for line in ax3.get_lines() if line.get_color() == "black"]
    assert len(edges) == 12
    xs = np.concatenate([e[0] for e in edges])
    assert xs.max() - xs.min() == pytest.approx(2 * half_x)


def test_other_variants_never_take_a_known_variants_colour(tmp_path, monkeypatch):
    """A variant the style table does not know (``compact_from_inv``) gets the next colour of
    a palette apart from the four known ones (it used to be matplotlib's C3, a red next to
    the inverse barrier's), in the run's order, and the same in the plots and in Rerun."""
    from matplotlib.colors import to_hex

    from geodesic_transfer.evaluation.style import OTHER_COLORS, STYLE, rgba, variant_style

    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path, **kw: figures.append(fig))
    names = ["kinetic", "inv", "compact", "compact_from_inv"]
    path = np.array([[0.3, -0.3, 0.6], [0.6, 0.2, 1.0]])
    plots.plot_hand_paths(tmp_path / "h.png", {n: path + i * 0.01 for i, n in enumerate(names)})
    plots.plot_joint_trajectories(
        tmp_path / "j.png", ["a"], [-1.0], [1.0], {n: (np.array([0.0, 1.0]), np.zeros((2, 1))) for n in names}
    )
    known = {s["color"] for s in STYLE.values()}
    assert not known & set(OTHER_COLORS)
    for fig in figures:  # the 3-D panel of the hand paths, the first joint's panel
        drawn = {line.get_label(): to_hex(line.get_color()) for line in fig.axes[0].get_lines()}
        assert drawn["M"] == STYLE["kinetic"]["color"] and drawn["G, b_inv rel. M"] == STYLE["inv"]["color"]
        assert drawn["compact"] == OTHER_COLORS[0] and drawn["compact_from_inv"] == OTHER_COLORS[1]
    assert variant_style("compact_from_inv", names)["color"] == OTHER_COLORS[1]
    many = [f"v{i}" for i in range(7)]  # past the palette: the colours come back in another line style
    styles = [(variant_style(n, many)["color"], variant_style(n, many)["linestyle"]) for n in many]
    assert len(set(styles)) == 7 and styles[5] == (OTHER_COLORS[0], "-.")
    assert rgba("compact", names) == (0x2C, 0xA0, 0x2C, 255)


def test_capsules_are_drawn_to_scale_and_the_3d_panel_is_not_stretched(tmp_path, monkeypatch):
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path, **kw: figures.append(fig))
    capsule = {"type": "capsule", "a": [0.5, -0.2, 0.9], "b": [0.9, -0.2, 0.9], "radius": 0.04}
    path = np.array([[0.3, -0.6, 0.6], [0.6, 0.3, 0.7]])  # spans 0.3 / 0.9 / 0.1 m in x / y / z
    arm = np.array([[0.0, 0.2, 1.3], [0.1, 0.3, 1.0], [0.4, 0.1, 0.95]])
    plots.plot_hand_paths(tmp_path / "h.png", {"inv": path}, obstacles=[capsule], held_arm=("left arm (held)", arm))
    (fig,) = figures
    ax3, side, front, top = fig.axes
    # top view (x-y): the stadium is 2 r wide across the axis and |b - a| + 2 r along it
    outline = top.patches[0].get_xy()
    assert np.ptp(outline[:, 1]) == pytest.approx(0.08, abs=1e-9)
    assert np.ptp(outline[:, 0]) == pytest.approx(0.48, abs=1e-9)
    # front view (y-z): seen end-on, a disc of radius r
    disc = front.patches[0].get_xy()
    assert np.ptp(disc[:, 0]) == pytest.approx(0.08, abs=1e-9) and np.ptp(disc[:, 1]) == pytest.approx(0.08, abs=1e-9)
    # one metre is as long on every 3-D axis: equal spans and a cubic box
    spans = [np.ptp(limits) for limits in (ax3.get_xlim3d(), ax3.get_ylim3d(), ax3.get_zlim3d())]
    assert spans == pytest.approx([spans[0]] * 3) and spans[0] >= 0.9
    box = list(ax3.get_box_aspect())  # (scaled by the zoom)
    assert box == pytest.approx([box[0]] * 3)
    # the held arm: its link origins in every panel, named in the legend
    for ax, (i, j) in ((side, (0, 2)), (front, (1, 2)), (top, (0, 1))):
        drawn = [line.get_xydata() for line in ax.get_lines()]
        assert any(d.shape == (3, 2) and np.allclose(d, arm[:, [i, j]]) for d in drawn)
    assert "left arm (held)" in [t.get_text() for t in ax3.get_legend().get_texts()]


def test_joint_figure_marks_assumed_limits_and_units(tmp_path, monkeypatch):
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path, **kw: figures.append(fig))
    t = np.array([0.0, 1.0])
    plots.plot_joint_trajectories(
        tmp_path / "j.png",
        ["a_joint", "b_joint"],
        [-1.0, -math.pi],
        [1.0, math.pi],
        {"inv": (t, np.zeros((2, 2)))},
        assumed=[False, True],
        units=["rad", "rad"],
    )
    (fig,) = figures
    a, b = fig.axes[:2]
    assert a.get_ylabel() == "a [rad]" and b.get_ylabel() == "b [rad]"
    styles = lambda ax: sorted({line.get_linestyle() for line in ax.get_lines()[1:]})  # noqa: E731
    assert styles(a) == ["-"] and styles(b) == [":"]  # the file's limits solid, assumed ones dotted
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == ["G, b_inv rel. M", "joint limit", "assumed joint limit (none in the robot file)"]


def test_the_3d_scale_ignores_non_finite_points_and_far_obstacles(tmp_path, monkeypatch):
    """A NaN sample or an empty path does not break the figure, and an obstacle far away
    does not shrink the paths to a dot: the scale follows the paths, widened to obstacles
    by at most 0.5 m."""
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path, **kw: figures.append(fig))
    path = np.array([[0.3, -0.3, 0.6], [np.nan, 0.0, 0.8], [0.6, 0.2, 1.0]])
    far = {"type": "sphere", "center": [50.0, 0.0, 1.0], "radius": 0.5}
    plots.plot_hand_paths(tmp_path / "h.png", {"inv": path, "exp": np.zeros((0, 3))}, obstacles=[far])
    ax3 = figures[0].axes[0]
    spans = [np.ptp(limits) for limits in (ax3.get_xlim3d(), ax3.get_ylim3d(), ax3.get_zlim3d())]
    assert spans == pytest.approx([spans[0]] * 3) and spans[0] < 1.0 * 1.05 + 1e-9


def test_joint_figure_velocity_panels_show_both_timings_and_the_limits(tmp_path, monkeypatch):
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path, **kw: figures.append(fig))
    t, slow = np.array([0.0, 1.0]), np.array([0.0, 1.0, 2.5])
    plots.plot_joint_trajectories(
        tmp_path / "j.png",
        ["a_joint", "b_joint"],
        [-1.0, -1.0],
        [1.0, 1.0],
        {"inv": (t, np.zeros((2, 2)))},
        velocities={("inv", False): (t, np.full((2, 2), 3.0)), ("inv", True): (slow, np.full((3, 2), 1.5))},
        velocity_limits=np.array([1.5, 2.0]),
    )
    (fig,) = figures
    position, velocity = fig.axes[0], fig.axes[1]  # joint a: its position and its velocity panel
    assert position.get_ylabel() == "a [rad]" and velocity.get_ylabel() == "qd [rad/s]"
    human, executable, *limits = velocity.get_lines()
    assert human.get_linestyle() == "-" and executable.get_linestyle() == ":"
    assert np.allclose(executable.get_xdata(), slow)  # the executable trajectory on its own timeline
    assert sorted(line.get_ydata()[0] for line in limits) == [-1.5, 1.5]
    assert "velocity limit" in [t.get_text() for t in fig.legends[0].get_texts()]
