"""Replay a recorded transfer: open it in the Rerun viewer, or summarise it headless.

``replay(path)`` takes a run directory (``DIR/recording.rrd``) or an ``.rrd`` file. It reads
the file back through the SDK (``rerun.chunk.RrdReader(path).stream()``: one ``Chunk`` per
entity batch, with ``entity_path``, ``num_rows``, ``is_static``, ``timeline_names`` and
``to_record_batch()``), so a bad file fails here with a clear :class:`RecordingError`:
missing file, not a Rerun file, or written by an incompatible Rerun version (read from the
file header ``RRF2`` + version bytes major, minor, patch).

With a display (``DISPLAY`` or ``WAYLAND_DISPLAY`` set) the ``rerun`` viewer binary of this
environment is started on the file; without one a summary is printed: timelines with their
time ranges, the variants (``robot/{variant}``), one line per entity group (``full``: per
entity, with row/frame counts) and how to view the file elsewhere.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from geodesic_transfer.errors import RecordingError
from geodesic_transfer.visualization.entities import RECORDING_FILENAME

PROPERTIES_ENTITY = "__properties"
_ROW_ID = "rerun.controls.RowId"


@dataclass
class TimelineInfo:
    """One timeline; ``kind``: "duration" (s), "sequence" or "timestamp" (s since epoch)."""

    name: str
    kind: str
    start: float
    end: float
    num_steps: int  # distinct time values over all entities


@dataclass
class EntityInfo:
    """What a recording holds at one entity path (without the leading '/')."""

    path: str
    static_rows: int = 0
    rows: dict[str, int] = field(default_factory=dict)  # timeline -> rows (over all archetypes)
    frames: dict[str, int] = field(default_factory=dict)  # timeline -> distinct time values
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)  # timeline -> (min, max)
    components: set[str] = field(default_factory=set)  # e.g. "Transform3D:translation"

    @property
    def archetypes(self) -> list[str]:
        return sorted({c.split(":")[0] for c in self.components})

    def component_rows(self, component: str, timeline: str | None = None) -> int:
        """Rows holding ``component`` (e.g. "Transform3D:translation") on ``timeline``
        (None: static rows)."""
        return self._component_rows.get((component, timeline), 0)

    _component_rows: dict[tuple[str, str | None], int] = field(default_factory=dict, repr=False)


@dataclass
class RecordingSummary:
    path: Path
    size_bytes: int
    writer_version: str | None
    installed_version: str
    application_id: str | None
    recording_id: str | None
    entities: dict[str, EntityInfo]
    timelines: dict[str, TimelineInfo]
    notes: list[str] = field(default_factory=list)
    entity_order: list[str] = field(default_factory=list)  # entity paths as first logged

    @property
    def variants(self) -> list[str]:
        """Variants found under ``robot/{variant}`` (then ``metric/`` and ``solver/``), in the
        order they were logged (the run's order)."""
        found: list[str] = []
        for prefix in ("robot", "metric", "solver"):
            for path in self.entity_order or self.entities:
                parts = path.split("/")
                if len(parts) >= 2 and parts[0] == prefix and parts[1] not in found:
                    found.append(parts[1])
        return found


def resolve_recording_path(path: str | os.PathLike) -> Path:
    """``DIR`` -> ``DIR/recording.rrd``; a file is taken as it is. Raises if missing."""
    p = Path(path).expanduser()
    if p.is_dir():
        candidate = p / RECORDING_FILENAME
        if not candidate.is_file():
            others = sorted(x.name for x in p.glob("*.rrd"))
            runs = sorted(str(x.parent) for x in p.glob(f"*/{RECORDING_FILENAME}"))  # demo, --arm both
            if others:
                hint = f" It holds {', '.join(others)}; pass one of them."
            elif runs:
                hint = f" Its sub-directories hold runs; pass one of: {', '.join(runs)}."
            else:
                hint = (
                    " Runs write it unless --no-record is given; run the transfer or experiment"
                    " into this directory again without that flag."
                )
            raise RecordingError(f"no recording found: '{candidate}' does not exist.{hint}")
        return candidate
    if not p.exists():
        raise RecordingError(
            f"no recording found: '{p}' does not exist; pass a run directory holding "
            f"{RECORDING_FILENAME} or an .rrd file."
        )
    if not p.is_file():
        raise RecordingError(f"'{p}' is not a file or directory holding {RECORDING_FILENAME}.")
    return p


def read_header(path: Path) -> tuple[bytes, str]:
    """(magic, writer version 'major.minor.patch') of an .rrd file; raises if not Rerun."""
    with open(path, "rb") as f:
        head = f.read(12)
    if not head:
        raise RecordingError(f"'{path}' is not a Rerun recording: the file is empty.")
    magic = head[:4]
    if len(head) < 8 or not magic.startswith(b"RRF"):
        raise RecordingError(
            f"'{path}' is not a Rerun recording: it does not start with the Rerun file header "
            f"'RRF2' (it starts with {head[:8]!r})."
        )
    major, minor, patch = head[4], head[5], head[6]  # len(head) >= 8, checked above
    return magic, f"{major}.{minor}.{patch}"


def _version_tuple(text: str | None) -> tuple[int, ...] | None:
    if not text:
        return None
    try:
        return tuple(int(x) for x in text.split(".")[:3])
    except ValueError:
        return None


def _time_values(column, kind: str) -> np.ndarray:
    values = column.to_numpy(zero_copy_only=False)
    if kind == "sequence":
        return values.astype(np.int64).astype(np.float64)
    return values.astype("int64").astype(np.float64) / 1e9  # duration/timestamp ns -> s


def _timeline_kind(arrow_type) -> str:
    import pyarrow as pa

    if pa.types.is_duration(arrow_type):
        return "duration"
    if pa.types.is_timestamp(arrow_type):
        return "timestamp"
    return "sequence"


def read_recording(path: str | os.PathLike) -> RecordingSummary:
    """Read a recording back through the Rerun SDK and summarise it (see module docstring)."""
    import rerun as rr
    from rerun.chunk import RrdReader

    file = resolve_recording_path(path)
    magic, writer = read_header(file)
    installed = rr.__version__
    wv, iv = _version_tuple(writer), _version_tuple(installed)
    incompatible_hint = (
        f"Open it with that version (pip install rerun-sdk=={writer}) or convert it with 'rerun rrd migrate {file}'."
    )
    if magic != b"RRF2":
        raise RecordingError(
            f"'{file}' was written by an incompatible Rerun version ({writer}, "
            f"file format {magic.decode(errors='replace')}); the installed rerun-sdk {installed} "
            f"reads format RRF2. {incompatible_hint}"
        )
    notes: list[str] = []
    entities: dict[str, EntityInfo] = {}
    times: dict[str, list[np.ndarray]] = {}
    per_entity_times: dict[tuple[str, str], list[np.ndarray]] = {}
    kinds: dict[str, str] = {}
    app_id = rec_id = None
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            reader = RrdReader(file)
            recordings = reader.recordings()
            if not recordings:
                raise RecordingError(f"'{file}' holds no recording (only blueprints or nothing).")
            app_id, rec_id = recordings[0].application_id, recordings[0].recording_id
            for chunk in reader.stream(store=recordings[0]):
                path_ = chunk.entity_path.lstrip("/")
                if path_ == PROPERTIES_ENTITY or path_.startswith(PROPERTIES_ENTITY + "/"):
                    continue
                info = entities.setdefault(path_, EntityInfo(path_ or "/"))
                batch = chunk.to_record_batch()
                tl_names = list(chunk.timeline_names)
                comps = [n for n in batch.schema.names if n != _ROW_ID and n not in tl_names]
                info.components.update(comps)
                n = chunk.num_rows
                if chunk.is_static or not tl_names:
                    info.static_rows += n
                    for c in comps:
                        key: tuple[str, str | None] = (c, None)
                        info._component_rows[key] = info._component_rows.get(key, 0) + n
                    continue
                for tl in tl_names:
                    column = batch.column(tl)
                    kinds[tl] = _timeline_kind(column.type)
                    values = _time_values(column, kinds[tl])
                    info.rows[tl] = info.rows.get(tl, 0) + n
                    times.setdefault(tl, []).append(values)
                    per_entity_times.setdefault((path_, tl), []).append(values)
                    for c in comps:
                        key = (c, tl)
                        info._component_rows[key] = info._component_rows.get(key, 0) + n
        for w in caught:
            text = str(w.message)
            if "no footer" in text:
                notes.append(
                    "the file has no footer (an older format, or a run that was killed before it finished writing)."
                )
    except RecordingError:
        raise
    except Exception as error:
        text = str(error)
        if "incompatible" in text.lower() or (wv and iv and wv[:2] != iv[:2]):
            raise RecordingError(
                f"'{file}' was written by Rerun {writer}, which is incompatible with the "
                f"installed rerun-sdk {installed} ({text}). {incompatible_hint}"
            ) from error
        raise RecordingError(
            f"could not read the Rerun recording '{file}' (written by Rerun {writer}, installed "
            f"{installed}): {text}. The file may be truncated or corrupt; record the run again."
        ) from error
    if wv and iv and wv > iv:
        notes.append(
            f"written by Rerun {writer}, newer than the installed {installed}: "
            f"some data may not be shown; consider upgrading rerun-sdk."
        )
    for (path_, tl), chunks in per_entity_times.items():
        values = np.concatenate(chunks)
        info = entities[path_]
        info.frames[tl] = int(len(np.unique(values)))
        info.ranges[tl] = (float(values.min()), float(values.max()))
    timelines = {}
    for tl, chunks in times.items():
        values = np.concatenate(chunks)
        timelines[tl] = TimelineInfo(
            tl, kinds[tl], float(values.min()), float(values.max()), int(len(np.unique(values)))
        )
    return RecordingSummary(
        path=file,
        size_bytes=file.stat().st_size,
        writer_version=writer,
        installed_version=installed,
        application_id=app_id,
        recording_id=rec_id,
        entities=dict(sorted(entities.items())),
        timelines=timelines,
        notes=notes,
        entity_order=list(entities),
    )


def _fmt_time(value: float, kind: str) -> str:
    return f"{value:.3f} s" if kind == "duration" else (f"{int(value)}" if kind == "sequence" else f"{value:.3f}")


def format_summary(summary: RecordingSummary, *, full: bool = False) -> str:
    """A plain-text summary: file, timelines with ranges, variants, then the entities: one
    line per top-level group (count, variants beneath, frames, archetypes) or, ``full``,
    one line per entity; last, how to view the file elsewhere."""
    lines = [
        f"Rerun recording {summary.path} ({summary.size_bytes / 1e6:.2f} MB, written by Rerun "
        f"{summary.writer_version}, installed {summary.installed_version}, application "
        f"'{summary.application_id}')"
    ]
    lines += [f"note: {n}" for n in summary.notes]
    lines.append(f"timelines ({len(summary.timelines)}):")
    for tl in summary.timelines.values():
        lines.append(
            f"  {tl.name:<12} {tl.kind:<9} {_fmt_time(tl.start, tl.kind)} .. "
            f"{_fmt_time(tl.end, tl.kind)}  ({tl.num_steps} steps)"
        )
    variants = summary.variants
    lines.append(f"variants ({len(variants)}): {', '.join(variants) if variants else '(none)'}")
    lines += _entity_lines(summary) if full else _group_lines(summary)
    lines += viewing_hint(summary.path, summary.installed_version)
    return "\n".join(lines)


def viewing_hint(path: Path, rerun_version: str) -> list[str]:
    """How to open the recording where this machine shows no viewer."""
    return [
        "to view it:",
        f"  rerun {path}    (the desktop viewer of pip install rerun-sdk=={rerun_version})",
        f"  rerun --web-viewer {path}    (in a browser)",
        "  or copy the .rrd file to a machine with a display and open it there",
    ]


def _entity_lines(summary: RecordingSummary) -> list[str]:
    width = max((len(p) for p in summary.entities), default=10) + 2
    lines = [f"entities ({len(summary.entities)}):"]
    for path, info in summary.entities.items():
        parts = []
        if info.static_rows:
            parts.append("static")
        for tl, frames in info.frames.items():
            kind = summary.timelines[tl].kind
            lo, hi = info.ranges[tl]
            rows = info.rows[tl]
            extra = f", {rows} rows" if rows != frames else ""
            parts.append(f"{tl}: {frames} frames{extra} [{_fmt_time(lo, kind)} .. {_fmt_time(hi, kind)}]")
        lines.append(f"  /{path:<{width}}{'; '.join(parts):<60}  {', '.join(info.archetypes)}")
    return lines


def _group_lines(summary: RecordingSummary) -> list[str]:
    """One line per top-level entity group (``/robot``, ``/metric``, ...)."""
    groups: dict[str, list[EntityInfo]] = {}
    for path, info in summary.entities.items():
        groups.setdefault(path.split("/")[0], []).append(info)
    variants = summary.variants
    width = max((len(g) for g in groups), default=4) + 2
    lines = [f"entities ({len(summary.entities)}, in {len(groups)} groups; --full lists each):"]
    for group, infos in groups.items():
        under = [v for v in variants if any(i.path.split("/")[1:2] == [v] for i in infos)]
        frames: dict[str, int] = {}
        for info in infos:
            for tl, n in info.frames.items():
                frames[tl] = max(frames.get(tl, 0), n)
        parts = [f"{len(infos)} entit{'y' if len(infos) == 1 else 'ies'}"]
        if under:
            parts.append(f"per variant ({len(under)})")
        parts += [f"{tl}: up to {n} frames" for tl, n in frames.items()]
        archetypes = sorted({a for info in infos for a in info.archetypes})
        shown = ", ".join(archetypes[:4]) + (f", +{len(archetypes) - 4}" if len(archetypes) > 4 else "")
        lines.append(f"  /{group:<{width}}{'; '.join(parts):<58}  {shown}")
    return lines


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def viewer_binary() -> str | None:
    """The ``rerun`` viewer of this environment (next to the Python executable), else PATH."""
    local = Path(sys.executable).parent / "rerun"
    if local.is_file() and os.access(local, os.X_OK):
        return str(local)
    return shutil.which("rerun")


def replay(path: str | os.PathLike, *, spawn_viewer: bool = True, wait: bool = False, full: bool = False) -> int:
    """Open a recording in the Rerun viewer (with a display) or print its summary.

    Args:
        path: a run directory (``DIR/recording.rrd``) or an ``.rrd`` file.
        spawn_viewer: start the viewer when a display is available; False: summary only.
        wait: block until the viewer is closed and return its exit code.
        full: the summary lists every entity (else one line per entity group).

    Returns:
        0 on success, the viewer's exit code if it fails (or 1 if it cannot be found).

    Raises:
        RecordingError: missing file, not a Rerun recording, incompatible Rerun version.
    """
    summary = read_recording(path)
    if spawn_viewer and has_display():
        viewer = viewer_binary()
        if viewer is None:
            print("the Rerun viewer binary 'rerun' was not found (pip install rerun-sdk); summary instead:")
            print(format_summary(summary, full=full))
            return 1
        process = subprocess.Popen([viewer, str(summary.path)], start_new_session=not wait)
        try:
            code = process.wait(timeout=None if wait else 2.0)
        except subprocess.TimeoutExpired:
            print(f"opened {summary.path} in the Rerun viewer (pid {process.pid}).")
            return 0
        if code != 0:
            print(f"the Rerun viewer exited with code {code}; summary of the recording:")
            print(format_summary(summary, full=full))
        return code
    if spawn_viewer:
        print(
            "no display (neither DISPLAY nor WAYLAND_DISPLAY is set): not starting the Rerun "
            "viewer; summary of the recording:"
        )
    print(format_summary(summary, full=full))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Replay a geodesic-transfer Rerun recording.")
    parser.add_argument("path", help="run directory (holding recording.rrd) or .rrd file")
    parser.add_argument("--summary", action="store_true", help="print the summary, no viewer")
    parser.add_argument("--full", action="store_true", help="the summary lists every entity")
    parser.add_argument("--wait", action="store_true", help="wait for the viewer to close")
    args = parser.parse_args(argv)
    try:
        return replay(args.path, spawn_viewer=not args.summary, wait=args.wait, full=args.full)
    except RecordingError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
