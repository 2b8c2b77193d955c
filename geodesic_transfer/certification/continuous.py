"""Continuous certification of a joint-space curve: proven free between samples, or not.

Joint limits are checked exactly on the curve (its extrema, :mod:`.curves`). For every
region r (a body pair or a link against an obstacle, :mod:`.regions`) and every interval
[u, v] between consecutive samples, the distance can shrink by at most

    delta_r(u, v) = sum_k reach_rk * TV_k(u, v)        (:mod:`.reach`),

and TV is additive, so with d(u) = d_u and d(v) = d_v, for every t in [u, v]

    d(t) >= max(d_u - delta_r(u, t), d_v - delta_r(t, v)) >= (d_u + d_v - delta_r(u, v)) / 2 =: B.

B > 0 proves the interval free for r, with clearance >= B (an interval with B below half of
min(d_u, d_v) is halved up to ``TIGHTEN_DEPTH`` times more, for a tighter bound). Otherwise the interval is cut at
its midpoint m and d(m) evaluated: d(m) <= 0 is a real violation (a configuration on the
curve inside the region, named with the sample interval it lies in); else both halves are
tried again, down to ``max_depth`` halvings (an interval still unproven there is reported as
``unproven``: a grazing contact the bound cannot separate from zero). In the mesh geometry
a model distance that bounds the mesh distance from below (:attr:`Regions.lower_bound`) is
used first; an interval it cannot prove gets the coal mesh distances at its ends, and its
halves are evaluated on the meshes.

A certificate is ``proven`` when no joint leaves its limits and no checked region has a
violation or an unproven interval. The smallest proven clearance per kind is the minimum of
the bounds B (m; for joint limits the exact smallest margin, rad).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np
import torch

from geodesic_transfer.certification.curves import PiecewiseCubic
from geodesic_transfer.certification.regions import Regions

MAX_DEPTH = 30  # halvings of a sample interval (2^-30 of it) before "unproven"
MAX_EVALUATIONS = 200_000  # midpoint evaluations in all; beyond them the rest is "unproven"
TIGHTEN_DEPTH = 6  # halvings of a proven interval whose bound is loose (see certify_curve)


@dataclass(frozen=True)
class Finding:
    """One failure: ``status`` "violation" (distance <= 0 at ``time``; joint limits: beyond a
    limit) or "unproven"; ``interval`` the sample indices (i, i + 1) and ``times`` their times;
    ``distance`` (m, or rad beyond the limit for joints) at ``time`` (unproven: the bound B)."""

    status: str
    kind: str
    name: str
    role: str
    interval: tuple[int, int]
    times: tuple[float, float]
    time: float
    distance: float

    def describe(self) -> str:
        what = "inside the region" if self.status == "violation" else "not proven free"
        unit = "rad" if self.kind == "joint_limits" else "m"
        return (
            f"{self.kind} {self.name} ({self.role}): {what} at t = {self.time:.6g} "
            f"(distance {self.distance:.4g} {unit}) in the interval between samples {self.interval[0]} and "
            f"{self.interval[1]} (t = {self.times[0]:.6g} .. {self.times[1]:.6g})"
        )


@dataclass(frozen=True)
class Certificate:
    geometry: str
    proven: bool
    clearance: dict[str, float]  # kind -> smallest proven clearance (lower bound; m, rad)
    sample_clearance: dict[str, float]  # kind -> smallest distance at the samples
    findings: tuple[Finding, ...]
    excluded_close: tuple[dict, ...]  # excluded pairs within the margin at some sample
    samples: int
    regions: int
    checked_regions: int
    midpoints: int  # bisection evaluations
    mesh_evaluations: int
    seconds: float
    notes: tuple[str, ...] = field(default_factory=tuple)

    def to_json(self) -> dict:
        out = asdict(self)
        out["findings"] = [asdict(f) for f in self.findings]
        return out

    def summary(self) -> list[str]:
        head = "proven free between samples" if self.proven else "NOT certified"
        lines = [
            f"{head} ({self.geometry} geometry, {self.samples} samples, {self.checked_regions} of "
            f"{self.regions} regions checked, {self.midpoints} subdivisions, {self.seconds:.2f} s)"
        ]
        for kind, value in self.clearance.items():
            unit = "rad" if kind == "joint_limits" else "m"
            lines.append(f"  smallest proven clearance {kind}: {value:.4g} {unit}")
        lines += [f"  {f.describe()}" for f in self.findings]
        for e in self.excluded_close:
            lines.append(
                f"  excluded pair {e['name']} ({e['role']}) within {e['margin_m']:g} m: "
                f"{e['min_distance_m']:.4g} m at t = {e['time']:.6g}"
            )
        lines += [f"  note: {n}" for n in self.notes]
        return lines


def _interval_of(times: np.ndarray, t: float) -> tuple[int, int]:
    i = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2))
    return i, i + 1


def joint_limit_findings(curve: PiecewiseCubic, times, lower, upper, joint_names) -> tuple[float, list[Finding]]:
    """Exact smallest margin (rad) to the limits over the curve, and a finding per joint beyond one."""
    lo, tlo, hi, thi = curve.extrema()
    lower, upper = np.asarray(lower, dtype=np.float64), np.asarray(upper, dtype=np.float64)
    margins = np.minimum(lo - lower, upper - hi)
    findings = []
    for j in np.nonzero(margins < 0)[0].tolist():
        below = lo[j] - lower[j] <= upper[j] - hi[j]
        t = float(tlo[j] if below else thi[j])
        i = _interval_of(times, t)
        findings.append(
            Finding(
                "violation",
                "joint_limits",
                joint_names[j],
                "lower limit" if below else "upper limit",
                i,
                (float(times[i[0]]), float(times[i[1]])),
                t,
                float(margins[j]),
            )
        )
    return float(margins.min()), findings


def certify_curve(
    curve: PiecewiseCubic,
    regions: Regions,
    lower,
    upper,
    joint_names,
    times=None,
    *,
    margin: float = 0.05,
    max_depth: int = MAX_DEPTH,
    max_evaluations: int = MAX_EVALUATIONS,
) -> Certificate:
    """Certify ``curve`` against the joint limits and ``regions`` (see the module docstring);
    ``times`` (M,) the samples (default: the curve's breaks); ``margin`` (m) for reporting
    excluded pairs that come close."""
    started = time.perf_counter()
    times = np.asarray(curve.breaks if times is None else times, dtype=np.float64)
    jl_clearance, findings = joint_limit_findings(curve, times, lower, upper, joint_names)
    q = curve.positions(times)
    R, M = len(regions), len(times)
    mesh = regions.exact is not None
    with torch.no_grad():
        V = regions.model_distances(torch.from_numpy(q)).numpy().copy() if R else np.zeros((M, 0))
    exact = np.full((M, R), not mesh)
    cache: dict[tuple[float, int], float] = {}
    mesh_calls = [0]

    def exact_at(t: np.ndarray, r: np.ndarray) -> np.ndarray:
        keys = list(zip(t.tolist(), r.tolist(), strict=True))
        todo = [k for k in dict.fromkeys(keys) if k not in cache]
        if todo:
            assert regions.exact is not None  # called in the mesh geometry only
            tt, rr = np.array([k[0] for k in todo]), np.array([k[1] for k in todo])
            values = regions.exact(torch.from_numpy(curve.positions(tt)), torch.from_numpy(rr))
            mesh_calls[0] += len(todo)
            cache.update(zip(todo, values.tolist(), strict=True))
        return np.array([cache[k] for k in keys])

    checked = regions.checked
    r: np.ndarray  # region indices: of the mesh samples, then of the work list
    if mesh:  # the mesh distance at every sample of a region the model cannot vouch for
        i, r = np.nonzero(np.broadcast_to(~regions.lower_bound[None, :], V.shape))
        if len(i):
            V[i, r] = exact_at(times[i], r)
            exact[i, r] = True
    sample_min = V.min(0) if M else np.zeros(R)
    bound = np.full(R, np.inf)
    violated = np.zeros(R, dtype=bool)

    def fail(status, r, t, value):
        if violated[r]:
            return
        violated[r] = True
        iv = _interval_of(times, t)
        findings.append(
            Finding(
                status,
                regions.kinds[r],
                regions.names[r],
                regions.roles[r],
                iv,
                (float(times[iv[0]]), float(times[iv[1]])),
                float(t),
                float(value),
            )
        )

    for i, r in zip(*np.nonzero((V <= 0) & exact & checked[None, :]), strict=True):
        fail("violation", int(r), times[i], V[i, r])
    # the work list: one item per (interval, checked region)
    j, r = np.nonzero(np.ones((M - 1, R), dtype=bool) & checked[None, :])
    t0, t1 = times[j], times[j + 1]
    v0, v1, e0, e1 = V[j, r], V[j + 1, r], exact[j, r], exact[j + 1, r]
    if mesh and len(r):
        # intervals the model bound proves are done; consecutive ones it cannot prove are merged
        # per region into one interval, whose ends get mesh distances and which is then halved
        # on the meshes (the mesh distance is usually far larger than the model's there)
        B = 0.5 * (v0 + v1 - (curve.variation(t0, t1) * regions.reach[r]).sum(-1))
        ok = B > 0
        np.minimum.at(bound, r[ok], np.minimum(B[ok], np.minimum(v0[ok], v1[ok])))
        lone = ~ok & e0 & e1
        run = ~ok & ~lone
        order = np.lexsort((j[run], r[run]))
        jr, rr = j[run][order], r[run][order]
        first = np.ones(len(jr), dtype=bool)
        first[1:] = (rr[1:] != rr[:-1]) | (jr[1:] != jr[:-1] + 1)
        starts = np.nonzero(first)[0]
        ends = np.append(starts[1:], len(jr)) - 1
        t0 = np.concatenate([t0[lone], times[jr[starts]]])
        t1 = np.concatenate([t1[lone], times[jr[ends] + 1]])
        v0 = np.concatenate([v0[lone], V[jr[starts], rr[starts]]])
        v1 = np.concatenate([v1[lone], V[jr[ends] + 1, rr[starts]]])
        e0 = np.concatenate([e0[lone], exact[jr[starts], rr[starts]]])
        e1 = np.concatenate([e1[lone], exact[jr[ends] + 1, rr[starts]]])
        r = np.concatenate([r[lone], rr[starts]])
    depth: np.ndarray = np.zeros(len(r), dtype=np.int64)
    midpoints = 0
    while len(r):
        keep = ~violated[r]
        t0, t1, r, v0, v1, e0, e1, depth = (x[keep] for x in (t0, t1, r, v0, v1, e0, e1, depth))
        if not len(r):
            break
        delta = (curve.variation(t0, t1) * regions.reach[r]).sum(-1)
        B = 0.5 * (v0 + v1 - delta)
        # proven; a bound below half the end distances is halved a few more times (a tighter
        # smallest clearance; on exact end values only, and within the evaluation budget)
        loose = (B < 0.5 * np.minimum(v0, v1)) & (depth < TIGHTEN_DEPTH) & e0 & e1 & (midpoints < max_evaluations)
        ok = (B > 0) & ~loose
        np.minimum.at(bound, r[ok], np.minimum(B[ok], np.minimum(v0[ok], v1[ok])))
        t0, t1, r, v0, v1, e0, e1, depth = (x[~ok] for x in (t0, t1, r, v0, v1, e0, e1, depth))
        if not len(r):
            break
        if mesh:  # an interval the model bound cannot prove: the mesh distances at its ends
            up = ~(e0 & e1)
            if up.any():
                for v, e, t in ((v0, e0, t0), (v1, e1, t1)):
                    need = np.nonzero(up & ~e)[0]
                    if len(need):
                        v[need] = exact_at(t[need], r[need])
                        e[need] = True
                        for kk in need[v[need] <= 0].tolist():
                            fail("violation", int(r[kk]), t[kk], v[kk])
                continue  # the same intervals once more, now on the meshes
        deep = (depth >= max_depth) | (midpoints >= max_evaluations)
        for k in np.nonzero(deep)[0].tolist():
            fail("unproven", int(r[k]), 0.5 * (t0[k] + t1[k]), B[k])
        t0, t1, r, v0, v1, e0, e1, depth = (x[~deep] for x in (t0, t1, r, v0, v1, e0, e1, depth))
        if not len(r):
            break
        tm = 0.5 * (t0 + t1)
        midpoints += len(r)
        if mesh:
            vm = exact_at(tm, r)
        else:
            with torch.no_grad():
                all_m = regions.model_distances(torch.from_numpy(curve.positions(tm))).numpy()
            vm = all_m[np.arange(len(r)), r]
        for k in np.nonzero(vm <= 0)[0].tolist():
            fail("violation", int(r[k]), tm[k], vm[k])
        em = np.ones(len(r), dtype=bool)
        t0, t1 = np.concatenate([t0, tm]), np.concatenate([tm, t1])
        v0, v1 = np.concatenate([v0, vm]), np.concatenate([vm, v1])
        e0, e1 = np.concatenate([e0, em]), np.concatenate([em, e1])
        r, depth = np.concatenate([r, r]), np.concatenate([depth + 1, depth + 1])
    clearance = {"joint_limits": jl_clearance}
    samples = {"joint_limits": float(np.min(np.minimum(q - np.asarray(lower), np.asarray(upper) - q)))}
    for kind in dict.fromkeys(regions.kinds):
        sel = np.array([k == kind for k in regions.kinds]) & checked
        if sel.any():
            samples[kind] = float(sample_min[sel].min())
            good = sel & ~violated
            clearance[kind] = float(bound[good].min()) if good.any() else float("nan")
    # the report of excluded pairs: the smallest sample distance, or in the mesh geometry the
    # smallest mesh distance computed (where the model bound did not prove the pair)
    best = {k: (float(V[:, k].min()), float(times[int(np.argmin(V[:, k]))])) for k in range(R)} if M else {}
    if mesh:
        on_mesh: dict[int, tuple[float, float]] = {}
        for (t, k), value in cache.items():
            if k not in on_mesh or value < on_mesh[k][0]:
                on_mesh[k] = (value, t)
        best.update(on_mesh)
    close = []
    for k in range(R):
        by_design = regions.roles[k] == "always_touching" and not checked[k]  # overlap by construction
        if regions.roles[k] not in ("kept", "obstacle") and not by_design and M and best[k][0] <= margin:
            close.append(
                {
                    "name": regions.names[k],
                    "role": regions.roles[k],
                    "checked": bool(checked[k]),
                    "min_distance_m": best[k][0],
                    "time": best[k][1],
                    "margin_m": margin,
                }
            )
    notes: tuple[str, ...] = ()
    touching = sum(role == "always_touching" and not c for role, c in zip(regions.roles, checked, strict=True))
    if touching:
        notes += (f"{touching} always_touching pairs are in contact in this geometry by construction: not checked",)
    if mesh:
        notes += (
            "clearances are lower bounds: model distances where the model body encloses the mesh, "
            "mesh distances elsewhere",
        )
    return Certificate(
        regions.geometry,
        not findings,
        clearance,
        samples,
        tuple(findings),
        tuple(close),
        M,
        R,
        int(checked.sum()),
        midpoints,
        mesh_calls[0],
        time.perf_counter() - started,
        notes,
    )
