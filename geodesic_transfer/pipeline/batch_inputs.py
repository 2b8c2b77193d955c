"""The motions of ``geodesic-transfer batch INPUT...``: each INPUT is an MMM file, a directory
(searched recursively for ``*.xml``), a YAML manifest (``.yaml``/``.yml``) or a plain list
(any other file: one path per line, ``#`` comments). Paths resolve as given, else against the
data directory; a manifest's entries first against the manifest's own directory.

A YAML manifest is a list of entries (or ``{motions: [...]}``); an entry is a path or a
mapping that overrides the command line's options for that motion::

    motions:
      - kit/Trial_75.xml
      - {file: kit/wave_left01.xml, arm: left}
      - {file: kit/Trial_76.xml, arm: both, tolerance: 0.2, variants: [kinetic, inv], out: trial76_both}
      - {file: kit/Trial_76.xml, config: my_transfer.yaml, out: trial76_mine}

Each motion is written to ``DIR/<out>/``; ``out`` defaults to the path relative to the
directory that was searched, or as given, without its ``.xml`` suffix.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path, PurePosixPath

from geodesic_transfer.config.data_dir import data_root
from geodesic_transfer.config.strict import load_yaml
from geodesic_transfer.config.transfer import ARMS
from geodesic_transfer.errors import ConfigFileError

MANIFEST_KEYS = ("file", "arm", "config", "tolerance", "variants", "out")
YAML_SUFFIXES = (".yaml", ".yml")


@dataclass(frozen=True)
class BatchItem:
    """One motion of a batch: its file, its output directory below DIR (``out``, POSIX
    relative), and its options (None: the command line's)."""

    motion: Path
    out: str
    arm: str | None = None
    config: Path | None = None
    tolerance: float | None = None  # rad
    variants: tuple[str, ...] | None = None


def collect_items(inputs: list[str], data_dir: str | Path | None = None) -> list[BatchItem]:
    """Every motion of ``inputs``, in order; the same output twice is refused (bad input)."""
    root = data_root(data_dir)
    items: list[BatchItem] = []
    for given in inputs:
        bases = [Path.cwd()] if root is None else [Path.cwd(), root]
        items.extend(_expand(given, _resolve(given, bases, "input"), root or Path.cwd()))
    if not items:
        raise ConfigFileError(
            f"batch: no MMM .xml motion found in {', '.join(inputs)}; give motion files, directories "
            "holding them, or a manifest."
        )
    return _unique(items)


def _resolve(given: str, bases: list[Path], what: str) -> Path:
    path = Path(given).expanduser()
    searched = [path] if path.is_absolute() else [base / path for base in bases]
    for candidate in searched:
        if candidate.exists():
            return candidate
    raise ConfigFileError(
        f"{what} '{given}' not found (searched {' and '.join(str(c) for c in searched)}); give an existing "
        "file or directory, or pass --data-dir pointing at your KIT download."
    )


def _out_name(given: str, path: Path) -> str:
    """The output directory of a motion given as ``given``: the path as given without its
    suffix where it stays inside DIR (relative, no '..'), else the file's stem."""
    posix = PurePosixPath(Path(given).as_posix())
    if posix.is_absolute() or ".." in posix.parts:
        return path.stem
    return str(posix.with_suffix("")) if posix.suffix.lower() == ".xml" else str(posix)


def _expand(given: str, path: Path, root: Path) -> list[BatchItem]:
    if path.is_dir():
        found = sorted(p for p in path.rglob("*") if p.suffix.lower() == ".xml" and p.is_file())
        return [BatchItem(p.resolve(), str(p.relative_to(path).with_suffix("").as_posix())) for p in found]
    suffix = path.suffix.lower()
    if suffix == ".xml":
        return [BatchItem(path.resolve(), _out_name(given, path))]
    if suffix in YAML_SUFFIXES:
        return _yaml_manifest(path, root)
    return _list_manifest(path, root)


def _list_manifest(path: Path, root: Path) -> list[BatchItem]:
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as error:
        raise ConfigFileError(
            f"{path}: cannot read it as a list of motions ({error}); give MMM .xml files, directories, "
            "a YAML manifest (.yaml) or a text file with one path per line."
        ) from None
    items = []
    for number, line in enumerate(lines, 1):
        entry = line.split("#", 1)[0].strip()
        if entry:
            found = _resolve(entry, [path.parent, root], f"{path}:{number}: motion")
            items.extend(_expand_entry(entry, found, f"{path}:{number}"))
    return items


def _expand_entry(given: str, found: Path, where: str) -> list[BatchItem]:
    if found.is_dir():
        return _expand(given, found, found)
    if found.suffix.lower() != ".xml":
        raise ConfigFileError(f"{where}: '{given}' is not an MMM .xml file or a directory (no nested manifests).")
    return [BatchItem(found.resolve(), _out_name(given, found))]


def _yaml_manifest(path: Path, root: Path) -> list[BatchItem]:
    data = load_yaml(path)
    if isinstance(data, dict):
        if set(data) != {"motions"}:
            raise ConfigFileError(f"{path}: a manifest mapping has one key, 'motions' (a list); got {sorted(data)}.")
        data = data["motions"]
    if not isinstance(data, list):
        raise ConfigFileError(f"{path}: a manifest is a list of motions (paths or mappings with 'file').")
    items: list[BatchItem] = []
    for i, entry in enumerate(data):
        where = f"{path}: motions[{i}]"
        spec = {"file": entry} if isinstance(entry, str) else entry
        if not isinstance(spec, dict) or not isinstance(spec.get("file"), str):
            raise ConfigFileError(f"{where}: give a path, or a mapping with 'file' (a path) and overrides.")
        unknown = sorted(set(spec) - set(MANIFEST_KEYS))
        if unknown:
            raise ConfigFileError(f"{where}: unknown key(s) {unknown}; allowed: {', '.join(MANIFEST_KEYS)}.")
        found = _resolve(spec["file"], [path.parent, root], f"{where}.file")
        expanded = _expand_entry(spec["file"], found, where)
        items.extend(replace(item, **_overrides(spec, path.parent, where, len(expanded))) for item in expanded)
    return items


def _overrides(spec: dict, base: Path, where: str, count: int) -> dict:
    out = {}
    if spec.get("arm") is not None:
        if spec["arm"] not in ARMS:
            raise ConfigFileError(f"{where}.arm: {spec['arm']!r} is not allowed; choose one of {', '.join(ARMS)}.")
        out["arm"] = spec["arm"]
    if spec.get("config") is not None:
        out["config"] = _resolve(str(spec["config"]), [base, Path.cwd()], f"{where}.config").resolve()
    if spec.get("tolerance") is not None:
        value = spec["tolerance"]
        if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value < float("inf"):
            raise ConfigFileError(f"{where}.tolerance: must be a finite number > 0 (rad), got {value!r}.")
        out["tolerance"] = float(value)
    if spec.get("variants") is not None:
        names = spec["variants"]
        names = names.split(",") if isinstance(names, str) else names
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise ConfigFileError(f"{where}.variants: give a list of variant names (or one comma-separated string).")
        out["variants"] = tuple(n.strip() for n in names if n.strip())
    if spec.get("out") is not None:
        name = PurePosixPath(str(spec["out"]))
        if count != 1 or name.is_absolute() or ".." in name.parts or not name.parts:
            raise ConfigFileError(
                f"{where}.out: {spec['out']!r} must be a relative path inside DIR (no '..'), for a single file."
            )
        out["out"] = str(name)
    return out


def _unique(items: list[BatchItem]) -> list[BatchItem]:
    """Drop repeats of the same motion with the same options; refuse two motions (or one with
    different options) that would write the same output directory."""
    seen: dict[str, BatchItem] = {}
    for item in items:
        earlier = seen.setdefault(item.out, item)
        if earlier != item:
            raise ConfigFileError(
                f"batch: '{earlier.motion}' and '{item.motion}' would both write DIR/{item.out}/; give one "
                "of them its own 'out' in a YAML manifest."
            )
    return list(seen.values())
