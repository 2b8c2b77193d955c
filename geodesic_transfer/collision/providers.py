"""Distance providers of the collision model for the task-space region metric.

:class:`SelfCollisionProvider` (kind ``"self"``): one region per kept self-collision pair of
the arm (``model.self_pairs(arm.arm)``, see :mod:`~geodesic_transfer.collision_fitting.pairs`).
:class:`ObstacleProvider` (kind ``"obstacle"``): one region per (moving arm link, obstacle).
Both return :class:`~geodesic_transfer.metrics.task_space.RegionDistances`:

* ``link_a`` is the moving arm link (the capsule on the robot side) and ``point_a`` the
  primitive's witness point on it, expressed in ``link_a``'s frame;
* when the other body moves with the arm too (a pair inside the arm), ``link_b`` is its
  link and ``point_b`` is in that link's frame; for bodies that are static in the arm's
  base frame (torso, neck, head, platform, clavicles, the other arm held at its
  configuration, obstacles) ``link_b = -1`` and ``point_b`` is in the base frame;
* ``distance`` is the signed primitive distance, ``normal`` the unit vector from the
  robot point towards the other body (``point_b = point_a + distance normal``).

A compound body (ARMAR-6's platform: two boxes) gives one region per part. The other arm
is held at ``other_arm_q`` (default: the arm's frozen values of those joints, i.e. what
``arm.link_transforms`` shows, 0 unless ``frozen_joints`` says otherwise).

No aggregation: every pair stays its own region. A min over pairs would be non-smooth
where the closest pair switches and a smooth-min would blur the barrier of each pair; with
one region per pair the summed barrier metric keeps the strict guarantee pair by pair, and
the cost is small (all pairs are evaluated in two or three batched primitive calls).

Everything is batched over configurations and differentiable by autograd through the
forward kinematics and the closed-form primitive distances. Static shapes are computed
once per provider; moving capsules are mapped with one batched product from the arm's
``joint_frames`` (only the anchor joint frames of the needed links; the full 25-link
``link_transforms`` is never formed, :mod:`~geodesic_transfer.collision.bodies`), and the
pair distances run in the region-major kernels of
:mod:`~geodesic_transfer.collision.kernels`. The other arm's placement is
:mod:`~geodesic_transfer.collision.other_arm`. Timing: see
:mod:`geodesic_transfer.benchmarks.collision`.
"""

from __future__ import annotations

import torch

from geodesic_transfer.collision.bodies import ArmCapsules
from geodesic_transfer.collision.obstacles import as_obstacles, base_from_world
from geodesic_transfer.collision.other_arm import other_arm_link_poses
from geodesic_transfer.collision.pair_evaluator import PairEvaluator
from geodesic_transfer.collision.robot_geometry import body_parts, load_collision_model
from geodesic_transfer.errors import CollisionModelError
from geodesic_transfer.metrics.task_space import RegionDistances
from geodesic_transfer.robot.kinematics_cache import forget_at_block_exit, in_shared_kinematics
from geodesic_transfer.robot.model import RobotArm

F64 = torch.float64


def _static_primitives(shape, T: torch.Tensor) -> list:
    """(kind, base-frame primitive) of each part of a static body at pose T (4, 4)."""
    return [(part.kind, part.in_frame(T.to(F64))) for part in body_parts(shape)]


class _PairProvider:
    """What the two providers share: evaluation by a :class:`PairEvaluator` (``_eval``,
    None without regions) of regions ``_regions`` on ``capsules``, optionally through a
    :class:`SharedEvaluation` with other providers of the same arm."""

    arm: RobotArm
    capsules: ArmCapsules
    num_regions: int
    link_a: torch.Tensor
    link_b: torch.Tensor
    _regions: list
    _eval: PairEvaluator | None
    _shared: tuple | None = None  # (SharedEvaluation, this provider's columns of its output)

    def _empty(self, q2: torch.Tensor) -> RegionDistances:
        z = q2.new_zeros(q2.shape[0], 0, 3)
        return RegionDistances(q2.new_zeros(q2.shape[0], 0), z, self.link_a, z, self.link_b, z, z, z)

    def distances(self, q: torch.Tensor, frames=None) -> RegionDistances:
        q2 = self.arm.check_configuration(q)
        if self._eval is None:
            return self._empty(q2)
        d, n, pa, pb = self._eval.evaluate(frames or self.arm.joint_frames(q2))
        return RegionDistances(d, n, self.link_a, pa, self.link_b, pb)

    def witnesses(self, q: torch.Tensor, frames=None) -> RegionDistances:
        """As :meth:`distances` with both points in the base frame (``position_a``,
        ``position_b``; ``point_a = point_b = None``): what the region metric needs. With
        ``frames`` given and a :class:`SharedEvaluation`, all its providers' regions are
        evaluated once for these frames."""
        q2 = self.arm.check_configuration(q)
        if self._eval is None:
            return self._empty(q2)
        if frames is not None and self._shared is not None:
            shared, columns = self._shared
            d, n, xa, xb = (t.index_select(1, columns) for t in shared.evaluate(frames))
        else:
            d, n, xa, xb = self._eval.evaluate(frames or self.arm.joint_frames(q2), link_frames=False)
        return RegionDistances(d, n, self.link_a, None, self.link_b, None, xa, xb)

    def witnesses_of(self, q: torch.Tensor, frames, columns: torch.Tensor) -> RegionDistances:
        """As :meth:`witnesses` for the output regions ``columns`` (ascending indices) only,
        each region's values as in the evaluation of all (the kernels are elementwise per
        region): the active set of a compactly supported barrier. The evaluator of a region
        set is built once and kept (the most recent 64 sets)."""
        q2 = self.arm.check_configuration(q)
        if self._eval is None or len(columns) == 0:
            return self._empty(q2).select(columns.new_zeros(0))
        key = tuple(columns.tolist())
        cache = self.__dict__.setdefault("_subsets", {})
        sub = cache.pop(key, None)
        if sub is None:
            if key[0] < 0 or key[-1] >= len(self._eval.order):
                raise CollisionModelError(f"witnesses_of: columns out of range ({self.num_regions} regions).")
            sub = PairEvaluator(self.capsules, [self._regions[self._eval.order[r]] for r in key])
            sub = (sub, torch.argsort(torch.tensor(sub.order, dtype=torch.long)))
            if len(cache) >= 64:
                cache.pop(next(iter(cache)))
        cache[key] = sub  # most recently used last
        evaluator, position = sub
        d, n, xa, xb = evaluator.evaluate(frames or self.arm.joint_frames(q2), link_frames=False)
        if not bool((position == torch.arange(len(key))).all()):
            d, n, xa, xb = (t.index_select(1, position.to(t.device)) for t in (d, n, xa, xb))
        columns = columns.to(self.link_a.device)
        return RegionDistances(d, n, self.link_a[columns], None, self.link_b[columns], None, xa, xb)

    def signed_distances(self, q: torch.Tensor, frames=None) -> torch.Tensor:
        """Only the signed distances (B, R): cheaper, for checks and scores."""
        q2 = self.arm.check_configuration(q)
        if self._eval is None:
            return q2.new_zeros(q2.shape[0], 0)
        # FK of q itself (not of the reshaped q2): inside shared_kinematics, the checks of one
        # tensor (self collision, obstacles) share one FK pass and, with a SharedEvaluation,
        # one evaluation of all their regions (the same values)
        frames = frames or self.arm.joint_frames(q)
        if self._shared is not None and in_shared_kinematics():
            shared, columns = self._shared
            return shared.signed_distances(frames).index_select(1, columns)
        return self._eval.evaluate(frames, distance_only=True)

    def distances_of(self, q: torch.Tensor, regions: torch.Tensor) -> torch.Tensor:
        """The signed distance (M,) of region ``regions[m]`` at ``q[m]``, each region
        evaluated alone (the same values as :meth:`signed_distances`, a fraction of the work
        when few regions are asked for: the guard's suspects)."""
        q2 = self.arm.check_configuration(q)
        out = q2.new_empty(q2.shape[0])
        alone = self.__dict__.setdefault("_alone", {})  # region -> its evaluator by itself
        for r in regions.unique().tolist():
            if self._eval is None or not 0 <= r < len(self._eval.order):
                raise CollisionModelError(f"distances_of: region {r} out of range ({self.num_regions} regions).")
            rows = torch.nonzero(regions == r).flatten()
            if r not in alone:  # r is an output column: the evaluator's order names its region
                alone[r] = PairEvaluator(self.capsules, [self._regions[self._eval.order[r]]])
            out[rows] = alone[r].evaluate(self.arm.joint_frames(q2[rows]), distance_only=True)[:, 0]
        return out


class SharedEvaluation:
    """One batched evaluation of the regions of several providers of the same arm (e.g. self
    collision and obstacles): their capsules are posed once and each primitive kernel runs
    once over all their regions (the robot's platform boxes and a table share one box
    kernel). Created by :func:`share_evaluation`; the last result is kept for the frames
    object it was computed for, so the metric terms of one energy evaluation (which share
    one forward-kinematics pass) share it too."""

    def __init__(self, providers):
        providers = [p for p in providers if p is not None and p._eval is not None]
        arms = {id(p.arm) for p in providers}
        if len(arms) > 1:
            raise CollisionModelError("share_evaluation: the providers belong to different arm objects.")
        links: list[str] = []
        for p in providers:
            links += [n for n in p.capsules.links if n not in links]
        self.providers = tuple(providers)
        self.capsules = ArmCapsules(providers[0].arm, providers[0].model, links) if providers else None
        index = {n: i for i, n in enumerate(links)}
        regions, offsets = [], []
        for p in providers:
            offsets.append(len(regions))
            remap = [index[n] for n in p.capsules.links]
            for ka, (kind, other) in p._regions:
                regions.append((remap[ka], (kind, remap[other] if kind == "moving" else other)))
        self._eval = PairEvaluator(self.capsules, regions) if regions else None
        position = torch.empty(len(regions), dtype=torch.long)
        if regions:
            position[torch.tensor(self._eval.order)] = torch.arange(len(regions))
        self.columns = [
            position[offset + torch.tensor(p._eval.order)] for p, offset in zip(providers, offsets, strict=True)
        ]
        self._last = None
        self._last_distances = None

    def evaluate(self, frames):
        """(distance, normal, position_a, position_b) of all regions, base frame. The result
        is kept for the frames object it was computed for, until the next call or, inside a
        :func:`~geodesic_transfer.robot.kinematics_cache.shared_kinematics` block, until the block ends
        (so no autograd graph outlives the energy evaluation that built it)."""
        if self._last is None or self._last[0] is not frames:
            self._last = (frames, self._eval.evaluate(frames, link_frames=False))
            forget_at_block_exit(self._forget)
        return self._last[1]

    def signed_distances(self, frames) -> torch.Tensor:
        """The distances (B, R) of all regions, kept for ``frames`` until the enclosing
        :func:`~geodesic_transfer.robot.kinematics_cache.shared_kinematics` block ends."""
        if self._last_distances is None or self._last_distances[0] is not frames:
            distances = self._eval.evaluate(frames, distance_only=True)
            if not forget_at_block_exit(self._forget):
                return distances
            self._last_distances = (frames, distances)
        return self._last_distances[1]

    def _forget(self) -> None:
        self._last = None
        self._last_distances = None


def share_evaluation(*providers) -> SharedEvaluation:
    """Let ``providers`` (of one arm; None entries are skipped) evaluate their regions
    together in :meth:`_PairProvider.witnesses`. Values are unchanged. With fewer than two
    providers with regions there is nothing to share and nothing is attached."""
    shared = SharedEvaluation(providers)
    if len(shared.providers) >= 2:
        for provider, columns in zip(shared.providers, shared.columns, strict=True):
            provider._shared = (shared, columns)
    return shared


class SelfCollisionProvider(_PairProvider):
    """Self-collision distances of one arm: one region per kept pair of ``model`` (per part
    of a compound body). ``pairs[r]``, ``region_parts[r]`` and ``region_names[r]`` describe
    region r.

    For a :class:`~geodesic_transfer.robot.two_arms.TwoArmModel` the pairs are both arms' and a
    pair between the arms has both bodies moving (``link_b`` the other arm's link), so its
    region direction is pulled back through the Jacobians of both witness points.

    Args:
        arm: RobotArm (e.g. ``load_robot("armar6", "right")``) or a TwoArmModel.
        model: CollisionModel (default: :func:`load_collision_model`).
        other_arm_q: (d,) configuration of the other arm, held fixed (default: the arm's
            frozen values of those joints, as in ``arm.link_transforms``).
    """

    kind = "self"

    def __init__(self, arm, model=None, other_arm_q=None):
        model = model or load_collision_model(robot=arm.robot)
        self.arm = arm
        self.model = model
        if model.robot != arm.robot:
            raise CollisionModelError(f"collision model is for robot '{model.robot}', the arm is {arm.name}")
        self.pairs = model.self_pairs(arm.arm)
        moving = set(arm.moving_links())
        moving_links = []
        for p in self.pairs:
            if p.link_a not in moving:
                raise CollisionModelError(
                    f"self-collision pair ({p.link_a}, {p.link_b}): link_a must move with "
                    f"{arm.name}; moving links are {', '.join(sorted(moving))}"
                )
            for n in (p.link_a, p.link_b):
                if n in moving and n not in moving_links:
                    moving_links.append(n)
        self.capsules = ArmCapsules(arm, model, moving_links)
        k = {n: i for i, n in enumerate(moving_links)}
        q0 = torch.zeros(1, arm.dof, dtype=F64)
        with torch.no_grad():
            T0 = arm.link_transforms(q0)[0]
        static_pose = {n: T0[arm.link_index(n)] for n in arm.link_names}
        if other_arm_q is not None:
            static_pose.update(other_arm_link_poses(arm, other_arm_q))
        regions, region_pairs = [], []
        for p in self.pairs:
            if p.link_b in moving:
                regions.append((k[p.link_a], ("moving", k[p.link_b])))
                region_pairs.append((p, None))
            else:
                parts = _static_primitives(model.body(p.link_b), static_pose[p.link_b])
                for j, prim in enumerate(parts):
                    regions.append((k[p.link_a], prim))
                    region_pairs.append((p, j if len(parts) > 1 else None))
        self._regions = regions
        self._eval = PairEvaluator(self.capsules, regions)
        # regions come in the evaluator's group order (moving bodies, static capsules, boxes);
        # a compound body (e.g. the platform) gives one region per part
        region_pairs = [region_pairs[r] for r in self._eval.order]
        self.pairs = tuple(p for p, _ in region_pairs)
        self.region_parts = tuple(j for _, j in region_pairs)
        self.num_regions = len(self.pairs)
        self.link_a = torch.tensor([arm.link_index(p.link_a) for p in self.pairs], dtype=torch.long)
        self.link_b = torch.tensor(
            [arm.link_index(p.link_b) if p.link_b in moving else -1 for p in self.pairs],
            dtype=torch.long,
        )
        self.region_names = tuple(f"{p.link_a}|{p.link_b}" + ("" if j is None else f"#{j}") for p, j in region_pairs)


class ObstacleProvider(_PairProvider):
    """Obstacle distances of one arm: one region per (moving arm link, obstacle).

    Args:
        arm: RobotArm.
        model: CollisionModel (default: :func:`load_collision_model`).
        obstacles: obstacle objects (:mod:`~geodesic_transfer.collision.obstacles`) or
            config mappings, in the world frame (URDF root link).
        links: the arm links checked (default: every moving link with a collision body).

    Regions are grouped by obstacle type (capsules, boxes, spheres), obstacle-major within a
    type; ``region_links`` / ``region_obstacles`` / ``region_names`` say which is which.
    """

    kind = "obstacle"

    def __init__(self, arm, model=None, obstacles=(), links=None):
        model = model or load_collision_model(robot=arm.robot)
        if model.robot != arm.robot:
            raise CollisionModelError(f"collision model is for robot '{model.robot}', the arm is {arm.name}")
        self.arm = arm
        self.model = model
        self.obstacles = as_obstacles(obstacles)
        if links is None:
            links = [n for n in arm.moving_links() if n in model.bodies]
        if isinstance(links, str):
            raise CollisionModelError(
                f"links must be a list of link names; got the string {links!r}: pass [{links!r}]."
            )
        self.links = tuple(links)
        self.capsules = ArmCapsules(arm, model, self.links)
        T_bw = base_from_world(arm)
        regions = []
        for ob in self.obstacles:
            prim = ob.primitive(T_bw)
            for k in range(len(self.links)):
                regions.append((k, (ob.kind, prim)))
        self.num_regions = len(regions)
        self._regions = regions
        self._eval = PairEvaluator(self.capsules, regions) if regions else None
        order = self._eval.order if regions else []
        # output region r: link region_links[r] against obstacle region_obstacles[r]
        self.region_obstacles = tuple(r // len(self.links) for r in order)
        self.region_links = tuple(self.links[r % len(self.links)] for r in order)
        self.link_a = torch.tensor([arm.link_index(n) for n in self.region_links], dtype=torch.long)
        self.link_b = torch.full((self.num_regions,), -1, dtype=torch.long)
        self.region_names = tuple(
            f"{n}|{self.obstacles[o].name or f'obstacle[{o}]'}"
            for n, o in zip(self.region_links, self.region_obstacles, strict=True)
        )
