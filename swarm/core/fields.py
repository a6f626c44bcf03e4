"""Field declarations and the one engine that validates against them: messages, configs, deployment files,
camera options and the files of conventions.md (camera_info, keys, homography, colour classifier).

A field is declared once, on a dataclass: its type and bounds in the annotation, its doc in the
same ``Meta``, its default as the dataclass default::

    v_max: Annotated[float, positive("m/s")] = 0.12
    q: Annotated[float, within(0.0, 1.0, "fix quality")]

msgspec validates against these declarations (it reads ``Annotated[T, msgspec.Meta(...)]`` on
dataclasses directly, in C): ``MsgpackDecoder(cls)`` for msgpack bytes (messages: unknown keys
ignored, every float must declare bounds so NaN and infinity never pass), ``convert(data, cls)``
for plain maps (YAML files, flags, overrides, camera options: unknown keys are errors, floats must
be finite).

Every failure becomes a ``Problem``: the field's path (``robots[2].serial``), the value and the
reason, said in the declaration's own terms; ``Problem.message(source)`` is the one format of
every validation error: ``lab.yaml: robots[2].serial: expected a string, got 5``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import re
import sys
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Annotated, Any, Generic, TypeVar, Union, get_args, get_origin

import msgspec
from msgspec import Meta

from swarm.core.errors import FieldError

__all__ = ["FINITE", "MISSING", "FieldError", "Meta", "MsgpackDecoder", "Problem", "at_least", "convert", "length",
           "positive", "within"]

T = TypeVar("T")
FLOAT_MAX = sys.float_info.max
FINITE = Meta(ge=-FLOAT_MAX, le=FLOAT_MAX)  # a float with no tighter bounds: anything but NaN and infinity
MISSING: Any = type("Missing", (), {"__repr__": lambda self: "<missing>"})()
_AT = re.compile(r"^(?P<text>.*?)(?: - at `\$(?P<path>[^`]*)`)?$", re.DOTALL)
_STEP = re.compile(r"\.([^.\[]+)|\[(\d+|\.\.\.)\]")


def within(lo: float, hi: float, doc: str | None = None) -> Meta:
    """Bounds [lo, hi], both included."""
    return Meta(ge=lo, le=hi, description=doc)


def positive(doc: str | None = None) -> Meta:
    """Greater than zero."""
    return Meta(gt=0, description=doc)


def at_least(lo: float, doc: str | None = None) -> Meta:
    """``lo`` or more."""
    return Meta(ge=lo, description=doc)


def length(n: int, doc: str | None = None) -> Meta:
    """At most ``n`` items (a list or map), characters (a string) or bytes."""
    return Meta(max_length=n, description=doc)


@dataclass(frozen=True)
class Problem:
    """Why a value failed its declaration: the field's ``path``, the ``value`` (MISSING if absent), the ``reason``."""

    path: str
    value: Any
    reason: str

    def message(self, source: str) -> str:
        """The one format: ``SOURCE: PATH: REASON, got VALUE`` (no ``got`` for a missing field)."""
        where = f"{source}: {self.path}: " if self.path else f"{source}: "
        return where + self.reason + ("" if self.value is MISSING else f", got {show(self.value)}")


def show(value: Any) -> str:
    """A value as an error message shows it: its repr, cut at 60 characters."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


# --- reading declarations ---------------------------------------------------------------------------


def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls, include_extras=True)


def _unwrap(tp: Any) -> tuple[Any, list[Meta], bool]:
    """(bare type, its Metas, whether None is allowed) of a declared type."""
    metas: list[Meta] = []
    optional = False
    while True:
        origin = get_origin(tp)
        if origin is Annotated:
            metas += [m for m in tp.__metadata__ if isinstance(m, Meta)]
            tp = tp.__origin__
        elif origin is Union or origin is types.UnionType:
            args = [a for a in get_args(tp) if a is not type(None)]
            if len(args) == len(get_args(tp)) or len(args) != 1:
                optional = optional or len(args) != len(get_args(tp))
                return tp, metas, optional
            optional = True
            tp = args[0]
        else:
            return tp, metas, optional


def _bound(metas: list[Meta], name: str) -> Any:
    return next((getattr(m, name) for m in metas if getattr(m, name) is not None), None)


def _children(tp: Any) -> list[Any]:
    bare, _, _ = _unwrap(tp)
    origin = get_origin(bare)
    if dataclasses.is_dataclass(bare):
        return list(_hints(bare).values())  # type: ignore[arg-type]
    if origin in (list, tuple, dict) or origin is Union or origin is types.UnionType:
        return [a for a in get_args(bare) if a is not Ellipsis]
    return []


def unbounded_floats(tp: Any, path: str = "", seen: set[Any] | None = None) -> list[str]:
    """Paths of the float fields not bounded on both sides (which would let NaN or infinity through)."""
    seen = set() if seen is None else seen
    bare, metas, _ = _unwrap(tp)
    if bare is float:  # NaN fails any bound, infinity only the bound on its side
        lower = _bound(metas, "ge") is not None or _bound(metas, "gt") is not None
        upper = _bound(metas, "le") is not None or _bound(metas, "lt") is not None
        return [] if lower and upper else [path or "<value>"]
    if dataclasses.is_dataclass(bare):
        if bare in seen:
            return []
        seen.add(bare)
        out: list[str] = []
        for name, hint in _hints(bare).items():  # type: ignore[arg-type]
            out += unbounded_floats(hint, f"{path}.{name}" if path else name, seen)
        return out
    return [p for child in _children(bare) for p in unbounded_floats(child, f"{path}[]", seen)]


def _resolve(data: Any, tp: Any, path: str) -> tuple[str, Any, Any]:
    """(path as the errors write it, the value there or MISSING, its declared type or None) of a msgspec path.

    msgspec writes a map's entry as ``[...]``: the entry that fails the map's value type is named instead.
    """
    plain = ""
    for name, index in _STEP.findall(path):
        bare = _unwrap(tp)[0] if tp is not None else None
        origin = get_origin(bare)
        if name:
            tp = _hints(bare).get(name) if dataclasses.is_dataclass(bare) else None  # type: ignore[arg-type]
            data = data.get(name, MISSING) if isinstance(data, Mapping) else MISSING
            plain = f"{plain}.{name}" if plain else name
            continue
        if origin is dict:
            tp = get_args(bare)[1]
            key = next((k for k, v in data.items() if not _valid(v, tp)), None) if isinstance(data, Mapping) else None
            data = MISSING if key is None else data[key]
            plain = f"{plain}.{key}" if plain else str(key)
            continue
        if origin is list or (origin is tuple and get_args(bare)[-1:] == (Ellipsis,)):
            tp = get_args(bare)[0]
        elif origin is tuple:
            args = get_args(bare)
            tp = args[int(index)] if index.isdigit() and int(index) < len(args) else None
        else:
            tp = None
        ok = index.isdigit() and isinstance(data, (list, tuple)) and int(index) < len(data)
        data = data[int(index)] if ok else MISSING
        plain = f"{plain}[{index}]"
    return plain, data, tp


def _valid(value: Any, tp: Any) -> bool:
    try:
        msgspec.convert(value, tp, strict=True)
    except msgspec.ValidationError:
        return False
    return True


# --- explaining a failure in the declaration's terms ------------------------------------------------


def _numbers(value: Any, bare: Any, metas: list[Meta]) -> str | None:
    kind = "a number" if bare is float else "an integer"
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (bare is int and isinstance(value, float)):
        return f"expected {kind}"
    if isinstance(value, float) and not math.isfinite(value):
        return "expected a finite number"
    lo, hi = _bound(metas, "ge"), _bound(metas, "le")
    gt, lt = _bound(metas, "gt"), _bound(metas, "lt")
    if hi == FLOAT_MAX:
        hi = None
    if lo == -FLOAT_MAX:
        lo = None
    bad = (lo is not None and value < lo) or (hi is not None and value > hi) or (gt is not None and value <= gt) \
        or (lt is not None and value >= lt)
    if not bad:
        return None
    if gt == 0 and lo is None and hi is None and lt is None:
        return "must be positive"
    if lo is not None and hi is not None:
        return f"must be within [{lo}, {hi}]"
    parts = [f">= {lo}" if lo is not None else "", f"> {gt}" if gt is not None else "",
             f"<= {hi}" if hi is not None else "", f"< {lt}" if lt is not None else ""]
    return "must be " + " and ".join(p for p in parts if p)


def explain(value: Any, tp: Any, fallback: str) -> tuple[str, Any]:
    """(reason, value as shown) of ``value`` failing the declared type ``tp``."""
    if value is MISSING:
        return "missing (required)", MISSING
    bare, metas, optional = _unwrap(tp)
    origin = get_origin(bare)
    if value is None and not optional and bare is not Any:
        return "must not be nil", value
    if origin is Union or origin is types.UnionType:
        kinds = [_kind(a) for a in get_args(bare) if a is not type(None)]
        if all(kinds):
            return "expected " + " or ".join(kinds), value
    max_len = _bound(metas, "max_length")
    pattern = _bound(metas, "pattern")
    if bare is float or bare is int:
        reason = _numbers(value, bare, metas)
        shown = float(value) if bare is float and isinstance(value, int) and not isinstance(value, bool) else value
        return reason or fallback, shown
    if bare is bool:
        return "expected true or false", value
    if bare is str:
        if not isinstance(value, str):
            return "expected a string", value
        if max_len is not None and len(value) > max_len:
            return f"longer than {max_len} characters", value
        if pattern is not None and not re.search(pattern, value):
            doc = _bound(metas, "description")
            return (f"expected {doc}" if doc else f"does not match {pattern}"), value
        min_len = _bound(metas, "min_length")
        if min_len is not None and len(value) < min_len:
            return "must not be empty" if min_len == 1 else f"shorter than {min_len} characters", value
    if bare is bytes:
        if not isinstance(value, (bytes, bytearray)):
            return "expected binary", value
        if max_len is not None and len(value) > max_len:
            return f"longer than {max_len} bytes", f"<{len(value)} bytes>"
    if origin is typing.Literal:
        return f"expected one of {', '.join(str(a) for a in get_args(bare))}", value
    if origin in (list, tuple):
        if not isinstance(value, (list, tuple)):
            return "expected a list", value
        args = get_args(bare)
        if origin is tuple and Ellipsis not in args and len(value) != len(args):
            return f"expected a list of {len(args)} values", value
        if max_len is not None and len(value) > max_len:
            return f"more than {max_len} items", f"<{len(value)} items>"
        min_len = _bound(metas, "min_length")
        if min_len is not None and len(value) < min_len:
            return "must not be empty" if min_len == 1 else f"fewer than {min_len} items", value
    if origin is dict or dataclasses.is_dataclass(bare):
        if not isinstance(value, Mapping):
            return "expected a map", value
        if max_len is not None and len(value) > max_len:
            return f"more than {max_len} entries", f"<{len(value)} entries>"
    return fallback, value


def _kind(tp: Any) -> str:
    """What a value of ``tp`` is, in words ("" if there are none)."""
    bare = _unwrap(tp)[0]
    if get_origin(bare) is typing.Literal:
        return " or ".join(str(a) for a in get_args(bare))
    return {float: "a number", int: "an integer", str: "a string", bool: "true or false"}.get(bare, "")


def problem_of(exc: msgspec.ValidationError, data: Any, tp: Any, *, from_strings: bool = False) -> Problem:
    """The ``Problem`` of a msgspec failure on ``data`` against ``tp``: path, value, reason."""
    m = _AT.match(str(exc))
    text, path = (m.group("text"), m.group("path") or "") if m else (str(exc), "")
    missing = re.fullmatch(r"Object missing required field `([^`]+)`", text)
    if missing:
        path = f"{path}.{missing.group(1)}"
    fallback = text[:1].lower() + text[1:]
    plain, value, declared = _resolve(data, tp, path)
    if from_strings and isinstance(value, str) and declared is not None and _unwrap(declared)[0] in (int, float):
        with contextlib.suppress(msgspec.ValidationError):  # "-3": the number it stands for is what failed
            value = msgspec.convert(value, _unwrap(declared)[0], strict=False)
    reason, shown = explain(value, declared, fallback) if declared is not None else (fallback, value)
    return Problem(plain, shown, reason)


# --- the engine -------------------------------------------------------------------------------------


def _prepare(data: Any, tp: Any, path: str, numbers_as_str: bool) -> Any:
    """Unknown keys -> FieldError; numbers for strings -> strings; non-finite floats -> FieldError."""
    bare, _, _ = _unwrap(tp)
    origin = get_origin(bare)
    if data is None:
        return data
    if dataclasses.is_dataclass(bare) and isinstance(data, Mapping):
        hints = _hints(bare)  # type: ignore[arg-type]
        out = {}
        for key, value in data.items():
            where = f"{path}.{key}" if path else str(key)
            if key not in hints:
                raise FieldError(Problem(where, MISSING, f"unknown field (allowed here: {', '.join(sorted(hints))})"))
            out[key] = _prepare(value, hints[key], where, numbers_as_str)
        return out
    if bare is str and numbers_as_str and isinstance(data, (int, float)) and not isinstance(data, bool):
        return str(data)
    if isinstance(data, float) and not math.isfinite(data) and bare is not Any:
        raise FieldError(Problem(path, data, "expected a finite number"))
    if origin in (list, tuple) and isinstance(data, (list, tuple)):
        args = get_args(bare)
        items = [args[0]] * len(data) if (origin is list or args[-1:] == (Ellipsis,)) else list(args)
        return [_prepare(v, t, f"{path}[{i}]", numbers_as_str) for i, (v, t) in enumerate(zip(data, items))] + \
            list(data[len(items):])
    if origin is dict and isinstance(data, Mapping):
        val_tp = get_args(bare)[1]
        return {k: _prepare(v, val_tp, f"{path}.{k}", numbers_as_str) for k, v in data.items()}
    return data


def convert(data: Any, cls: type[T] | Any, *, numbers_as_str: bool = False, from_strings: bool = False,
            dec_hook: Callable[[type, Any], Any] | None = None) -> T:
    """``data`` (plain maps, lists, scalars) validated as ``cls``; ``FieldError`` naming the field if it fails.

    Unknown keys are errors; every float must be finite. With ``numbers_as_str`` a number given for a
    string field becomes that string (an override ``id=7``, where YAML decides the value's type).
    ``dec_hook(type, value)`` builds the types msgspec does not know (a path relative to a file, an
    endpoint) and raises ValueError, naming what is wrong, for a bad value. With ``from_strings``
    strings stand for numbers and booleans (``"640"``, ``"0"``, ``"true"``): options written as text.
    """
    prepared = _prepare(data, cls, "", numbers_as_str)
    try:
        out: T = msgspec.convert(prepared, cls, dec_hook=dec_hook, strict=not from_strings)
    except msgspec.ValidationError as exc:
        raise FieldError(problem_of(exc, prepared, cls, from_strings=from_strings)) from None
    return out


class MsgpackDecoder(Generic[T]):
    """Decodes and validates msgpack bytes as ``cls`` (unknown keys ignored); ``FieldError`` if they fail.

    Every float of the declaration must have bounds (``FINITE`` at least): msgspec itself lets NaN
    and infinity through a bare ``float``, and a message with either is never valid.
    """

    def __init__(self, cls: type[T]) -> None:
        loose = unbounded_floats(cls)
        if loose:
            raise TypeError(f"{cls.__name__}: float fields without bounds ({', '.join(loose)}): declare them "
                            "Annotated[float, FINITE] at least, so NaN and infinity cannot pass")
        self.cls = cls
        self._decoder = msgspec.msgpack.Decoder(cls)

    def decode(self, payload: bytes) -> T:
        try:
            out: T = self._decoder.decode(payload)
        except msgspec.ValidationError as exc:
            data = msgspec.msgpack.decode(payload)
            raise FieldError(problem_of(exc, data, self.cls)) from None
        return out
