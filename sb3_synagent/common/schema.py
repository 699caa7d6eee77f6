"""Configuration values checked against their declared types, once, by pydantic.

Configs are typed dataclasses (or constructor signatures, for SB3's algorithms and policies):
the types are the schema. :func:`check_fields` validates a mapping of plain values (YAML,
``--env-kwargs``) field by field against those types with pydantic's ``TypeAdapter``: numbers
written as strings (PyYAML reads ``1e-3`` as one) become numbers, ``Literal`` fields accept only
their choices, ``Annotated`` bounds hold, nested dataclasses are checked the same way, and an
unknown key is an error. Every error names the source (file), the field's dotted path, the value
and what was expected.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import sys
import types
import typing
from collections.abc import Callable, Mapping
from typing import Any

from annotated_types import Ge, Gt, Le
from pydantic import TypeAdapter, ValidationError


class ConfigValueError(ValueError):
    """A configuration value that does not fit its field (names file, field and value)."""


@functools.cache
def _adapter(tp: Any) -> TypeAdapter:
    return TypeAdapter(tp)


def _strip(tp: Any) -> Any:
    return typing.get_args(tp)[0] if typing.get_origin(tp) is typing.Annotated else tp


_BOUNDS = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}


def describe_type(tp: Any) -> str:
    """A type as a user reads it: ``int > 0``, ``one of 'a', 'b'``, ``list of float``."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is typing.Annotated:
        bounds = [
            f"{sign} {getattr(m, k)}"
            for m in args[1:]
            for k, sign in _BOUNDS.items()
            if hasattr(m, k)
        ]
        return " ".join([describe_type(args[0]), *bounds]) if bounds else describe_type(args[0])
    if origin is typing.Literal:
        return "one of " + ", ".join(repr(a) for a in args)
    if origin in (typing.Union, types.UnionType):
        return " or ".join(describe_type(a) for a in args)
    if tp is type(None):
        return "null"
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {describe_type(args[0])}"
        return f"a list of {len(args)} ({', '.join(describe_type(a) for a in args)})"
    if origin is not None:
        return getattr(origin, "__name__", str(origin))
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def check_value(tp: Any, value: Any, source: str, path: str) -> Any:
    """``value`` validated (and converted) against type ``tp``, or a :class:`ConfigValueError`
    naming ``source``, the field ``path``, the value and the expected type or choices."""
    try:
        return _adapter(tp).validate_python(value)
    except ValidationError as exc:
        errors = exc.errors()
        if len(errors) > 1 and typing.get_origin(_strip(tp)) in (typing.Union, types.UnionType):
            raise ConfigValueError(
                f"{source}: field '{path}' = {value!r}: expected {describe_type(tp)}"
            ) from None
        err = errors[0]
        where = path + "".join(
            f"[{p}]" if isinstance(p, int) else f".{p}"
            for p in err["loc"]
            if not str(p).startswith("function-")
        )
        raise ConfigValueError(
            f"{source}: field '{where}' = {value!r}: {err['msg']} (expected {describe_type(tp)})"
        ) from None
    except TypeError as exc:  # a type pydantic cannot build a schema for
        raise ConfigValueError(f"{source}: field '{path}' = {value!r}: {exc}") from None


def field_types(cls: type) -> dict[str, Any]:
    """A dataclass's field name -> resolved type (``Annotated`` bounds kept)."""
    hints = typing.get_type_hints(cls, include_extras=True)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls) if f.init}


def _is_dataclass_type(tp: Any) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def _nested_dataclass(tp: Any) -> type | None:
    """The dataclass of a field typed ``X`` or ``X | None`` (None for any other type)."""
    if _is_dataclass_type(tp):
        return tp
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        members = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(members) == 1 and _is_dataclass_type(members[0]):
            return members[0]
    return None


def check_fields(
    types: Mapping[str, Any], values: Mapping[str, Any], source: str, prefix: str = ""
) -> dict[str, Any]:
    """Every entry of ``values`` validated against ``types`` (name -> type); returns the
    converted values. A nested dataclass given as a mapping is checked field by field and
    built; an unknown name is an error listing the known ones."""
    if not isinstance(values, Mapping):
        raise ConfigValueError(
            f"{source}: field '{prefix.rstrip('.') or '<top>'}' = {values!r}: expected a mapping"
        )
    out: dict[str, Any] = {}
    for name, value in values.items():
        path = f"{prefix}{name}"
        if name not in types:
            raise ConfigValueError(
                f"{source}: field '{path}' is unknown (known: {', '.join(sorted(types))})"
            )
        tp = types[name]
        nested = _nested_dataclass(tp)
        if nested is not None and isinstance(value, Mapping):
            out[name] = build_dataclass(nested, value, source, f"{path}.")
        else:
            out[name] = check_value(tp, value, source, path)
    return out


def build_dataclass(cls: type, values: Mapping[str, Any], source: str, prefix: str = ""):
    """``cls(**values)`` after :func:`check_fields`; errors raised by the dataclass itself
    (``__post_init__`` checks) are given the source and path too."""
    checked = check_fields(field_types(cls), values, source, prefix)
    missing = [
        f.name
        for f in dataclasses.fields(cls)
        if f.init
        and f.name not in checked
        and f.default is dataclasses.MISSING
        and f.default_factory is dataclasses.MISSING
    ]
    if missing:
        raise ConfigValueError(f"{source}: field '{prefix}{missing[0]}' is required")
    try:
        return cls(**checked)
    except ConfigValueError:
        raise
    except (TypeError, ValueError, KeyError) as exc:
        msg = str(exc.args[0] if exc.args else exc)
        if msg.startswith("field '"):  # the dataclass's own check names the field: add the path
            msg = "field '" + prefix + msg[len("field '") :]
        else:
            msg = f"{prefix.rstrip('.') or cls.__name__}: {msg}"
        raise ConfigValueError(f"{source}: {msg}") from None


def signature_types(
    *callables: Callable, skip: frozenset[str] | set[str] = frozenset()
) -> dict[str, Any]:
    """Parameter name -> type over ``callables`` (the first that names a parameter wins).

    Annotations are resolved in each function's module; one that cannot be resolved there
    (imported only for type checkers) or a missing one falls back to the type of the
    parameter's default (``Any`` without one)."""
    out: dict[str, Any] = {}
    for fn in callables:
        module = sys.modules.get(getattr(fn, "__module__", ""), None)
        namespace = dict(vars(module)) if module else {}
        for p in inspect.signature(fn).parameters.values():
            if (
                p.name in out
                or p.name in skip
                or p.kind not in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
            ):
                continue
            ann = p.annotation
            if isinstance(ann, str):
                try:
                    ann = eval(ann, namespace)  # noqa: S307 - our own annotation strings only
                except Exception:  # noqa: BLE001 - any unresolvable annotation falls back
                    ann = inspect.Parameter.empty
            if ann is inspect.Parameter.empty:
                default = p.default
                ann = (
                    Any
                    if default is inspect.Parameter.empty or default is None
                    else float
                    if isinstance(default, float)
                    else type(default)
                )
            out[p.name] = ann
    return out


#: Bounded number types for config fields (plain ``int`` / ``float`` to type checkers).
PositiveInt = typing.Annotated[int, Gt(0)]
NonNegativeInt = typing.Annotated[int, Ge(0)]
PositiveFloat = typing.Annotated[float, Gt(0)]
NonNegativeFloat = typing.Annotated[float, Ge(0)]
Probability = typing.Annotated[float, Ge(0), Le(1)]


def added_parameters(cls: type) -> tuple[str, ...]:
    """The named parameters of ``cls.__init__`` that its base class's ``__init__`` does not
    take: a subclass's own options (a cVAE policy's over its parent's, DAgger's over PPO's)."""

    def named(c: type) -> list[str]:
        params = inspect.signature(c.__init__).parameters.items()  # type: ignore[misc]
        skip = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)
        return [n for n, p in params if n != "self" and p.kind not in skip]

    base = set(named(cls.__mro__[1]))
    return tuple(n for n in named(cls) if n not in base)
