"""Every shipped experiment's scores against stored values (``stored_scores/<name>.json``).

Each experiment runs as ``geodesic-transfer -q experiment <name> --no-record``
(the synthetic one as ``transfer synthetic_reach.xml``), and its ``scores.json`` is
compared with the stored one: the same keys, every number equal to 1e-9 (relative and
absolute), every other value (names, flags, null) equal. The timing fields, which vary from
run to run, are left out by name: :data:`TIMING_FIELDS`.

table and arms_crossing are quick; the motion experiments and the synthetic transfer are
``slow`` (the motion experiments also ``realdata``: they read the KIT recordings).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from geodesic_transfer.cli import main

STORED = Path(__file__).resolve().parent / "stored_scores"
TIMING_FIELDS = frozenset({"solve_seconds", "retime_seconds"})  # wall-clock seconds of the solve and the retiming
TOLERANCE = 1e-9


def _without_timing(value):
    if isinstance(value, dict):
        return {k: _without_timing(v) for k, v in value.items() if k not in TIMING_FIELDS}
    if isinstance(value, list):
        return [_without_timing(v) for v in value]
    return value


def _differences(got, want, path: str = "") -> list[str]:
    """Where ``got`` differs from ``want``: numbers beyond TOLERANCE, other values unequal."""
    if isinstance(want, dict):
        if not isinstance(got, dict):
            return [f"{path}: {got!r} is not a mapping"]
        out = [f"{path}/{k}: missing" for k in want if k not in got]
        out += [f"{path}/{k}: not stored" for k in got if k not in want]
        for k in want:
            if k in got:
                out += _differences(got[k], want[k], f"{path}/{k}")
        return out
    if isinstance(want, list):
        if not isinstance(got, list) or len(got) != len(want):
            return [f"{path}: {got!r} != {want!r}"]
        return [d for i, (g, w) in enumerate(zip(got, want, strict=True)) for d in _differences(g, w, f"{path}[{i}]")]
    numbers = (int, float)
    if isinstance(want, numbers) and not isinstance(want, bool):
        if isinstance(got, bool) or not isinstance(got, numbers):
            return [f"{path}: {got!r} != {want!r}"]
        if math.isnan(want) and math.isnan(got):
            return []
        return [] if abs(got - want) <= TOLERANCE + TOLERANCE * abs(want) else [f"{path}: {got!r} != {want!r}"]
    return [] if got == want and type(got) is type(want) else [f"{path}: {got!r} != {want!r}"]


def _check(out: Path, name: str) -> None:
    got = _without_timing(json.loads((out / "scores.json").read_text()))
    want = json.loads((STORED / f"{name}.json").read_text())
    differences = _differences(got, want)
    assert not differences, f"{name}: {len(differences)} score(s) differ:\n" + "\n".join(differences[:40])


def _run_experiment(name: str, out: Path, *extra: str) -> None:
    code = main(["-q", "experiment", name, "--out", str(out), "--no-record", *extra])
    assert code == 0, f"{name}: exit code {code}"
    _check(out, name)


@pytest.mark.parametrize("name", ["table", "arms_crossing"])
def test_quick_scores_unchanged(name, tmp_path):
    _run_experiment(name, tmp_path / name)


@pytest.mark.slow
@pytest.mark.realdata
@pytest.mark.parametrize("name", ["reaching", "waving_short", "waving_long", "waving_long_obstacle", "hand_to_mouth"])
def test_motion_scores_unchanged(name, tmp_path, shared_data):
    _run_experiment(name, tmp_path / name, "--data-dir", str(shared_data))


@pytest.mark.slow
def test_synthetic_transfer_scores_unchanged(tmp_path):
    out = tmp_path / "synthetic"
    code = main(["-q", "transfer", "synthetic_reach.xml", "--out", str(out), "--no-record"])
    assert code == 0, f"synthetic transfer: exit code {code}"
    _check(out, "synthetic")


def test_differences_finds_a_changed_score():
    want = {"variants": {"inv": {"length_kinetic": 2.5, "certified": True, "hand_path_deviation_m": None}}}
    assert _differences(json.loads(json.dumps(want)), want) == []
    changed = {"variants": {"inv": {"length_kinetic": 2.5 + 1e-6, "certified": True, "hand_path_deviation_m": None}}}
    assert _differences(changed, want) == ["/variants/inv/length_kinetic: 2.500001 != 2.5"]
    assert _differences({"variants": {"inv": {}}}, want)[0] == "/variants/inv/length_kinetic: missing"
