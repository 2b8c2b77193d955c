"""Check that the imports of ``geodesic_transfer`` run one way.

Reads every module of the package with :mod:`ast` (module-level and function-local imports,
without importing anything) and fails on:

(a) a cycle between units (a unit is a subpackage, e.g. ``collision``, or a top-level module,
    e.g. ``errors``);
(b) an import against :data:`LAYERS`: a unit may import units of lower layers, and units of
    its own layer only while that makes no cycle;
(c) an import of an offline tool (:data:`OFFLINE`) from another unit than the command line;
(d) a function-local import (an import inside a ``def``), unless :data:`LAZY_ALLOWED` names
    it: lazy imports are kept for optional or heavy third-party dependencies only, and for
    ``cli`` so that ``--help`` answers without importing torch.

Each offence is printed as ``file:line: message``; the exit status is 1 when there is any.

Usage: ``python scripts/check_imports.py [package_dir]``.
"""

from __future__ import annotations

import ast
import sys
from dataclasses import dataclass
from pathlib import Path

PACKAGE = "geodesic_transfer"

#: The layer order, lowest first. A unit may import any unit of a lower layer; imports within
#: one layer are allowed while they make no cycle. ``geodesic_transfer`` is the package's own
#: ``__init__`` (the public API), which gathers from the layers below it.
LAYERS: tuple[tuple[str, ...], ...] = (
    # Ground: error types, file helpers, rotation maths, process settings, progress lines, the
    # package's shipped configs and data files.
    ("errors", "files", "rotations", "runtime", "progress", "resources"),
    # Robot models and kinematics; human motion recordings.
    ("robot", "motion"),
    # The human arm model; Riemannian metrics on the robot's joint space.
    ("human", "metrics"),
    # Collision geometry and distance providers; motion segmentation; geodesic solvers; time
    # parametrisation of solved paths within velocity, acceleration and torque limits; the
    # Scene that carries one experiment's arm, keys, obstacles and providers to the stages above.
    ("collision", "segmentation", "geodesics", "timing", "scene"),
    # Key poses and IK; scores, plots and their styles; the baselines compared against; the
    # offline builder of the collision model (see OFFLINE).
    ("retarget", "evaluation", "baselines", "collision_fitting"),
    # The experiment-config schema: its sections validate names against the
    # obstacles, barriers, robots and scores below it; ``config.strict`` is its YAML reader.
    ("config",),
    # Certification of trajectories against the collision geometry (a trajectory file is
    # certified in the scene of its experiment config); visualization: Rerun logging, replay
    # and renders of plain data (meshes, poses, arrays). Visualization reads results and never
    # builds scenes: ``pipeline`` builds them and drives it.
    ("certification", "visualization"),
    # Experiments, transfers, batches, run directories, recordings and renders of runs.
    ("pipeline",),
    # Micro-benchmarks of the stages and of the pipeline; the one-command demo; the pipeline's
    # entry points as library functions (``api.transfer_motion``).
    ("benchmarks", "demo", "api"),
    # The public API (the package's ``__init__``).
    (PACKAGE,),
    # The command line.
    ("cli",),
)

#: Offline tools inside the package: driven by scripts and commands, imported by no other unit
#: than the command line (:data:`OFFLINE_USERS`), so they stay outside the runtime import graph.
OFFLINE: tuple[str, ...] = ("collision_fitting",)
OFFLINE_USERS: tuple[str, ...] = ("cli",)

#: Function-local imports that are allowed: ``(unit, imported top-level name) -> reason``.
#: ``imported`` is the first component of the imported module (``rerun``, ``matplotlib``) or
#: ``PACKAGE`` for the package's own modules.
LAZY_ALLOWED: dict[tuple[str, str], str] = {
    ("cli", PACKAGE): "the command line imports its commands lazily, so `--help` answers without torch",
    ("cli", "torch"): "the command line imports torch only for commands that compute, so `--help` is quick",
    ("*", "rerun"): "rerun is an optional viewer dependency (`pip install .[viz]`)",
    ("*", "matplotlib"): "matplotlib is heavy and only needed for plots",
    ("*", "mpl_toolkits"): "matplotlib's 3-D toolkit, as heavy as matplotlib",
    ("*", "pyarrow"): "pyarrow comes with rerun and is only needed to replay recordings",
    ("*", "armar"): "armar (the ARMAR-6 description) is read only when ARMAR-6 is asked for",
    ("*", "coal"): "coal (hpp-fcl) is an optional exact-distance oracle",
    ("*", "hppfcl"): "hpp-fcl is an optional exact-distance oracle",
    ("*", "pinocchio"): "pinocchio is an optional kinematics oracle",
    ("*", "ray"): "ray is an optional cluster backend for batches",
    ("*", "toppra"): "toppra is an optional time-parametrisation reference",
    ("*", "trimesh"): "trimesh is only needed to read meshes in offline tools",
    ("*", "scipy"): "scipy is only needed by offline fitting and reference tools",
    ("*", "ezc3d"): "ezc3d is an optional C3D marker reader",
    ("*", "PIL"): "Pillow is only needed to write rendered images",
    ("*", "pyrender"): "pyrender is an optional offscreen renderer",
}


@dataclass(frozen=True)
class Import:
    """One import statement's target, as found in a source file."""

    path: Path
    line: int
    source_unit: str
    target: str  # dotted module name, absolute
    local: bool  # inside a function


def unit_of(module: str) -> str | None:
    """The unit of a dotted module name inside the package, or None outside it."""
    parts = module.split(".")
    if parts[0] != PACKAGE:
        return None
    return parts[1] if len(parts) > 1 else PACKAGE


def module_name(path: Path, root: Path) -> str:
    rel = path.relative_to(root.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _resolve(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _is_module(dotted: str, root: Path) -> bool:
    """Whether ``dotted`` names a module or package of the package at ``root``."""
    parts = dotted.split(".")
    if parts[0] != PACKAGE or len(parts) < 2:
        return False
    rel = Path(*parts[1:])
    return (root / rel).with_suffix(".py").is_file() or (root / rel / "__init__.py").is_file()


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def imports_of(path: Path, root: Path) -> list[Import]:
    """Every import of one file, with whether it sits inside a function."""
    module = module_name(path, root)
    is_package = path.name == "__init__.py"
    source_unit = unit_of(module) or module
    if module == PACKAGE:
        source_unit = PACKAGE
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found: list[Import] = []

    def visit(node: ast.AST, local: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                # Type-only imports are neither run nor lazy, but they still state a dependency.
                visit(child, local)
                continue
            inner = local or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, ast.Import):
                for alias in child.names:
                    found.append(Import(path, child.lineno, source_unit, alias.name, local))
            elif isinstance(child, ast.ImportFrom):
                target = _resolve(child, module, is_package)
                for alias in child.names:
                    # ``from geodesic_transfer.human import mmm_tables`` imports the submodule.
                    submodule = f"{target}.{alias.name}"
                    named = submodule if _is_module(submodule, root) else target
                    found.append(Import(path, child.lineno, source_unit, named, local))
            visit(child, inner)

    visit(tree, False)
    return found


def layer_index() -> dict[str, int]:
    index: dict[str, int] = {}
    for i, layer in enumerate(LAYERS):
        for unit in layer:
            if unit in index:
                raise ValueError(f"unit {unit!r} appears in two layers")
            index[unit] = i
    return index


def _lazy_reason(unit: str, target: str) -> str | None:
    top = target.split(".")[0]
    return LAZY_ALLOWED.get((unit, top)) or LAZY_ALLOWED.get(("*", top))


def find_cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one unit (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []
    counter = [0]

    def strongconnect(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                strongconnect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            strongconnect(v)
    return components


def check(root: Path) -> list[str]:
    """All offences of the package at ``root`` (the ``geodesic_transfer`` directory)."""
    layers = layer_index()
    offences: list[str] = []
    all_imports: list[Import] = []
    for path in sorted(root.rglob("*.py")):
        all_imports.extend(imports_of(path, root))
    all_imports = list(dict.fromkeys(all_imports))  # one entry per statement and target module

    edges: dict[str, set[str]] = {}
    witnesses: dict[tuple[str, str], Import] = {}
    for imp in all_imports:
        rel = imp.path.relative_to(root.parent)
        target_unit = unit_of(imp.target)
        if imp.local and not _lazy_reason(imp.source_unit, imp.target if target_unit is None else PACKAGE):
            offences.append(f"{rel}:{imp.line}: function-local import of {imp.target} (move it to the module's top)")
        if target_unit is None or target_unit == imp.source_unit:
            continue
        if imp.source_unit not in layers:
            offences.append(f"{rel}:{imp.line}: unit {imp.source_unit!r} is not placed in LAYERS")
            continue
        if target_unit not in layers:
            offences.append(f"{rel}:{imp.line}: imported unit {target_unit!r} is not placed in LAYERS")
            continue
        if target_unit in OFFLINE and imp.source_unit not in OFFLINE_USERS:
            offences.append(f"{rel}:{imp.line}: {imp.source_unit} imports the offline tool {imp.target}")
        edges.setdefault(imp.source_unit, set()).add(target_unit)
        witnesses.setdefault((imp.source_unit, target_unit), imp)
        if layers[target_unit] > layers[imp.source_unit]:
            offences.append(
                f"{rel}:{imp.line}: {imp.source_unit} (layer {layers[imp.source_unit]}) imports "
                f"{imp.target} (layer {layers[target_unit]}), against the layer order"
            )

    for component in find_cycles(edges):
        members = set(component)
        offences.append(f"cycle between units: {' <-> '.join(component)}")
        for (src, dst), imp in sorted(witnesses.items()):
            if src in members and dst in members:
                offences.append(f"  {imp.path.relative_to(root.parent)}:{imp.line}: {src} imports {imp.target}")

    # Cycles between the modules of one unit are as hard to read as cycles between units.
    module_edges: dict[str, set[str]] = {}
    for imp in all_imports:
        if unit_of(imp.target) is not None:
            source = module_name(imp.path, root)
            module_edges.setdefault(source, set()).add(_module_file(imp.target, root))
    for component in find_cycles(module_edges):
        offences.append(f"cycle between modules: {' <-> '.join(component)}")
    return offences


def _module_file(target: str, root: Path) -> str:
    """The module a dotted target names: ``a.b.name`` is module ``a.b`` when ``name`` is not a file."""
    parts = target.split(".")
    while len(parts) > 1 and not _is_module(".".join(parts), root):
        parts = parts[:-1]
    return ".".join(parts)


def main(argv: list[str]) -> int:
    root = Path(argv[1]) if len(argv) > 1 else Path(__file__).resolve().parents[1] / PACKAGE
    offences = check(root)
    for line in offences:
        print(line)
    if offences:
        print(f"check_imports: {sum(not o.startswith('  ') for o in offences)} offence(s)", file=sys.stderr)
        return 1
    print("check_imports: imports run one way")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
