"""Config layering: dataclass defaults, then a YAML file, then flags, then ``KEY=VALUE`` overrides.

Each daemon's config is a (nested) frozen dataclass. ``layer_config`` applies each layer in turn
and validates as it goes: an unknown key, a wrong type or a non-finite number raises ConfigError
naming the key, the value, where it came from and what is allowed. Keys are dotted paths into
the dataclass (``drive.v_max``); override values are parsed as YAML scalars (``0.1``, ``true``,
``[1.5, 1.5, 0.5]``).
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar, Union, get_args, get_origin

import yaml

from swarm.core.errors import ConfigError

C = TypeVar("C")


def _coerce(value: Any, tp: Any, where: str) -> Any:
    origin = get_origin(tp)
    if origin is Union or origin is types.UnionType:
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(value, arg, where)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if errors else f"{where}: invalid value {value!r}")
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{where}: expected a finite number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is str:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return str(value)
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    if origin is typing.Literal:
        if value not in get_args(tp):
            raise ConfigError(f"{where}: expected one of {', '.join(map(str, get_args(tp)))}, got {value!r}")
        return value
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{where}: expected a list of {len(args)} values, got {value!r}")
        return tuple(_coerce(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    if tp is Any:
        return value
    raise TypeError(f"config type {tp!r} at {where} is not supported")


def apply_mapping(cfg: C, mapping: Mapping[str, Any], source: str, path: str = "") -> C:
    """Return ``cfg`` with the values of a nested ``mapping`` applied; ConfigError if invalid."""
    if not isinstance(mapping, Mapping):
        raise ConfigError(f"{source}: {path.rstrip('.') or 'config'} must be a map, got {mapping!r}")
    hints = typing.get_type_hints(type(cfg))
    fields = {f.name: f for f in dataclasses.fields(cfg)}  # type: ignore[arg-type]
    changes: dict[str, Any] = {}
    for key, value in mapping.items():
        dotted = f"{path}{key}"
        if key not in fields:
            known = ", ".join(sorted(fields))
            raise ConfigError(f"{source}: unknown config key {dotted!r} (known here: {known})")
        current = getattr(cfg, key)
        if dataclasses.is_dataclass(current):
            changes[key] = apply_mapping(current, value, source, dotted + ".")
        else:
            changes[key] = _coerce(value, hints[key], f"{source}: {dotted}")
    try:
        return dataclasses.replace(cfg, **changes)  # type: ignore[type-var]
    except (ValueError, ConfigError) as exc:
        raise ConfigError(f"{source}: {exc}") from None


def parse_override(text: str) -> dict[str, Any]:
    """``a.b.c=VALUE`` -> {"a": {"b": {"c": VALUE}}}, VALUE parsed as a YAML scalar or list."""
    key, sep, raw = text.partition("=")
    if not sep or not key or any(not part for part in key.split(".")):
        raise ConfigError(f"override {text!r} must be KEY=VALUE, e.g. drive.v_max=0.1")
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError:
        value = raw
    nested: dict[str, Any] = {}
    _set_dotted(nested, key, value)
    return nested


def read_yaml_map(
    path: str | Path, what: str, *, error: type[ConfigError] = ConfigError, empty_ok: bool = False
) -> dict[str, Any]:
    """Read a YAML file that must hold a map; ``error`` (naming the file and the reason) if it cannot."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise error(f"{path}: cannot read {what} ({exc.strerror})") from None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise error(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if doc is None and empty_ok:
        return {}
    if not isinstance(doc, dict):
        raise error(f"{path}: a {what} must be a YAML map")
    return doc


def load_config_file(path: str | Path) -> dict[str, Any]:
    """Read a YAML config file as a map; ConfigError with the reason if it cannot be used."""
    return read_yaml_map(path, "config file", empty_ok=True)


def layer_config(
    defaults: C,
    *,
    file: str | Path | None = None,
    flags: Mapping[str, Any] | None = None,
    overrides: Iterable[str] = (),
) -> C:
    """defaults < file < flags < KEY=VALUE overrides; each layer validated."""
    cfg = defaults
    if file is not None:
        cfg = apply_mapping(cfg, load_config_file(file), str(file))
    if flags:
        nested: dict[str, Any] = {}
        for dotted, value in flags.items():
            if value is not None:
                _set_dotted(nested, dotted, value)
        cfg = apply_mapping(cfg, nested, "flags")
    for text in overrides:
        cfg = apply_mapping(cfg, parse_override(text), f"override {text!r}")
    return cfg


def _set_dotted(into: dict[str, Any], dotted: str, value: Any) -> None:
    node = into
    parts = dotted.split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
    node[parts[-1]] = value


def to_dict(cfg: Any) -> dict[str, Any]:
    """A config dataclass as plain nested dicts (tuples as lists), for status and logs."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        if dataclasses.is_dataclass(value):
            out[f.name] = to_dict(value)
        elif isinstance(value, tuple):
            out[f.name] = list(value)
        else:
            out[f.name] = value
    return out
