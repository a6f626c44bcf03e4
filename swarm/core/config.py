"""Config layering: dataclass defaults, then a YAML file, then flags, then ``KEY=VALUE`` overrides.

Each daemon's config is a (nested) frozen dataclass whose fields are declared as swarm.core.fields
says (type and bounds in the annotation, the default as the dataclass default). ``layer_config``
applies each layer in turn and validates as it goes: an unknown key, a wrong type, a value out of
its bounds or a non-finite number raises ConfigError naming where it came from, the key, the value
and what is allowed (``override 'drive.v_max=-1': drive.v_max: must be positive, got -1.0``). Keys are dotted paths into
the dataclass (``drive.v_max``); override values are parsed as YAML scalars (``0.1``, ``true``,
``[1.5, 1.5, 0.5]``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import msgspec
import yaml

from swarm.core.errors import ConfigError
from swarm.core.fields import FieldError, convert

C = TypeVar("C")


def apply_mapping(cfg: C, mapping: Mapping[str, Any], source: str) -> C:
    """Return ``cfg`` with the values of a nested ``mapping`` applied; ConfigError if invalid.

    The result is validated whole against the config's declarations (swarm.core.fields), so its
    errors say ``SOURCE: PATH: REASON, got VALUE``; a rule across fields (``__post_init__``) says its own.
    """
    if not isinstance(mapping, Mapping):
        raise ConfigError(f"{source}: config must be a map, got {mapping!r}")
    merged = _merge(msgspec.to_builtins(cfg), mapping)
    try:
        out: C = convert(merged, type(cfg), numbers_as_str=True)
    except FieldError as exc:
        raise ConfigError(exc.problem.message(source)) from None
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    return out


def checked(cfg: C, source: str = "config") -> C:
    """``cfg`` itself, once validated against its declarations: a config built in code (a test, a
    bench, an embedding program) is held to the same bounds as one read from a file or flags."""
    apply_mapping(cfg, {}, source)
    return cfg


def _merge(base: Any, mapping: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in mapping.items():
        current = out.get(key)
        out[key] = _merge(current, value) if isinstance(current, dict) and isinstance(value, Mapping) else value
    return out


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
