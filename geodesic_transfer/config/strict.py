"""Strict YAML -> frozen dataclass parsing: unknown keys, wrong types and impossible values
are refused before any work starts, each error naming the YAML path of the field.

Supported field types: bool, int, float, str, ``Literal[...]``, ``list[float]``,
``tuple[float, ...]``, ``dict[str, X]``, ``X | None`` and nested dataclasses. Validation
beyond types lives in each dataclass's ``validate(path)`` method.
"""

from __future__ import annotations

import dataclasses
import re
import types
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

import yaml

from geodesic_transfer.errors import ConfigFileError


def _type_name(tp) -> str:
    origin = get_origin(tp)
    if origin is Literal:
        return " | ".join(repr(a) for a in get_args(tp))
    if origin in (Union, types.UnionType):
        return " or ".join(_type_name(a) for a in get_args(tp))
    if origin in (list, tuple):
        return f"a list of {_type_name(get_args(tp)[0])}"
    if origin is dict:
        return f"a mapping of {_type_name(get_args(tp)[1])}"
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        return f"a mapping ({tp.__name__})"
    return getattr(tp, "__name__", str(tp))


def parse(tp, value: Any, path: str):
    """Convert ``value`` (from yaml.safe_load) to type ``tp``; raise with ``path`` on error."""
    origin = get_origin(tp)
    if tp is Any:
        return value
    if origin in (Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        options = [arg for arg in args if arg is not type(None)]
        if len(options) == 1:  # X | None: X's own error names the key, rule or element
            return parse(options[0], value, path)
        for arg in options:
            try:
                return parse(arg, value, path)
            except ConfigFileError:
                continue
        raise ConfigFileError(f"{path}: expected {_type_name(tp)}, got {value!r}.")
    if origin is Literal:
        if value not in get_args(tp):
            raise ConfigFileError(f"{path}: {value!r} is not allowed; choose one of {_type_name(tp)}.")
        return value
    if dataclasses.is_dataclass(tp):
        return parse_dataclass(tp, value, path)
    if origin in (list, tuple):
        if not isinstance(value, list):
            raise ConfigFileError(f"{path}: expected {_type_name(tp)}, got {value!r}.")
        item = get_args(tp)[0]
        items = [parse(item, v, f"{path}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigFileError(f"{path}: expected {_type_name(tp)}, got {value!r}.")
        for k in value:
            if not isinstance(k, str):  # YAML 1.1 reads yes/no/on/off and numbers as non-strings
                raise ConfigFileError(
                    f"{path}: a key is read as the {type(k).__name__} {k!r}, not as a name (YAML reads "
                    'yes, no, on, off, true, false and numbers so); quote it, e.g. "yes": ..., or '
                    "choose another name."
                )
        val_t = get_args(tp)[1]
        return {k: parse(val_t, v, f"{path}.{k}") for k, v in value.items()}
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigFileError(f"{path}: expected true or false, got {value!r}.")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigFileError(f"{path}: expected an integer, got {value!r}.")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigFileError(f"{path}: expected a number, got {value!r}.")
        try:
            return float(value)
        except OverflowError:  # an integer beyond the float range
            raise ConfigFileError(f"{path}: {value} is too large for a number (beyond 1.8e308).") from None
    if tp is str:
        if not isinstance(value, str):
            raise ConfigFileError(f"{path}: expected a string, got {value!r}.")
        return value
    raise TypeError(f"unsupported config type {tp!r} at {path}")


def parse_dataclass(cls, data: Any, path: str = ""):
    """Build dataclass ``cls`` from a mapping; every key must be a field of ``cls``."""
    where = path or "<top level>"
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigFileError(f"{where}: expected a mapping ({cls.__name__}), got {data!r}.")
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = [k for k in data if k not in fields]
    if unknown:
        raise ConfigFileError(
            f"{where}: unknown key(s) {', '.join(map(str, unknown))}; allowed keys are: {', '.join(fields)}."
        )
    kwargs = {}
    for name, field in fields.items():
        sub = f"{path}.{name}" if path else name
        if name in data:
            kwargs[name] = parse(hints[name], data[name], sub)
        elif field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING:
            raise ConfigFileError(f"{where}: missing required key '{name}' ({_type_name(hints[name])}).")
    obj = cls(**kwargs)
    validate = getattr(obj, "validate", None)
    if validate is not None:
        validate(path)
    return obj


class _UniqueKeyLoader(yaml.SafeLoader):
    """yaml's safe loader, refusing a key given twice in one mapping (plain yaml keeps the
    last one silently, so a second ``variants:`` block would replace the first), and reading
    numbers in scientific notation without a dot or an exponent sign (``1e-4``, ``5E3``) as
    numbers, as YAML 1.2 does (YAML 1.1, PyYAML's, reads them as text)."""

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                hash(key)
            except TypeError:  # an unhashable key: the parent loader reports it
                continue
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping",
                    node.start_mark,
                    f"found the key {key!r} twice (first {seen[key]}); give each key once",
                    key_node.start_mark,
                )
            seen[key] = f"line {key_node.start_mark.line + 1}"
        return super().construct_mapping(node, deep=deep)


# YAML 1.2's float syntax (1e-4, 1E+3, .5, 2.): PyYAML's YAML 1.1 resolver wants a dot and a
# signed exponent, so a plain 1e-4 would be a string; the special values keep 1.1's spelling
_FLOAT_1_2 = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)
_UniqueKeyLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:float"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_UniqueKeyLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_1_2, list("-+0123456789."))


class _Dumper(yaml.SafeDumper):
    """yaml's safe dumper with the loader's number syntax: a string that the loader would
    read as a number (``'1e3'``) is written quoted, so a run's config.yaml loads again."""


_Dumper.yaml_implicit_resolvers = _UniqueKeyLoader.yaml_implicit_resolvers


def dump_yaml(data: Any) -> str:
    """``data`` as YAML text that :func:`load_yaml` reads back to ``data`` (keys in order)."""
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False)


def load_yaml(path: str | Path) -> Any:
    """A YAML file's content; a missing, empty or non-UTF-8 file, invalid YAML or a duplicated
    key is refused."""
    path = Path(path)
    if path.is_dir():
        raise ConfigFileError(
            f"config '{path}' is a directory; give a YAML file (`geodesic-transfer configs` lists the shipped ones)."
        )
    if not path.is_file():
        raise ConfigFileError(
            f"config file '{path}' does not exist (`geodesic-transfer configs` lists the shipped ones, "
            "which run by name)."
        )
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as error:
        raise ConfigFileError(
            f"config file '{path}' is not UTF-8 text (byte {error.start}: {error.reason}); save it as UTF-8."
        ) from None
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader
    except yaml.YAMLError as error:
        raise ConfigFileError(
            f"{path} is not valid YAML: {str(error).replace('<unicode string>', str(path))}"
        ) from None
    if data is None:
        raise ConfigFileError(
            f"config file '{path}' is empty (no YAML content); `geodesic-transfer configs --copy DIR` writes examples."
        )
    return data


def to_plain(obj: Any) -> Any:
    """Dataclasses -> plain dicts/lists (for writing the resolved config)."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {k: to_plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_plain(v) for v in obj]
    return obj


__all__ = ["dump_yaml", "load_yaml", "parse", "parse_dataclass", "to_plain"]
