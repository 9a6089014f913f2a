"""Configuration dataclasses ⇄ JSON text, losslessly.

Used for the run metadata every log carries (the system configuration that ran) and for
anything else that stores a frozen configuration: :func:`config_to_json` writes a nested
dataclass, :func:`dataclass_from_json` rebuilds it through each dataclass's own validation
(so a stored configuration is checked exactly like a constructed one).
"""

from __future__ import annotations

import dataclasses
import json
import math
import types
import typing
from collections.abc import Mapping
from enum import Enum
from typing import Any, TypeVar

import numpy as np

from intelligent_lead.errors import ConfigurationError, IntelligentLeadError

__all__ = ["config_to_json", "dataclass_from_json"]

T = TypeVar("T")


def config_to_json(config: object) -> str:
    """A configuration dataclass (nested) as JSON text.

    Enums are written by value, tuples/frozensets as lists, mappings as objects (keys by
    value), NumPy arrays as nested lists, non-finite floats as the strings ``"nan"``,
    ``"inf"`` and ``"-inf"`` (standard JSON has none). Fields with ``init=False``
    (derived caches) are left out. Floats are written with ``repr`` precision, so
    :func:`dataclass_from_json` gives back the same bits.
    """
    return json.dumps(_encode(config), sort_keys=True, allow_nan=False)


def dataclass_from_json(text: str, cls: type[T]) -> T:
    """Rebuild a configuration dataclass of class ``cls`` from :func:`config_to_json` text.

    Fields the text lacks keep their defaults (a log written by an older version still
    loads); the values go through each dataclass's own validation.

    Raises:
        ConfigurationError: invalid JSON, an unknown field, or a value of the wrong type.
    """
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigurationError(f"configuration is not valid JSON: {exc}") from exc
    return typing.cast(T, _decode(data, cls, cls.__name__))


def _encode(value: object) -> Any:
    if isinstance(value, Enum):
        return _encode(value.value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {
            f.name: _encode(getattr(value, f.name)) for f in dataclasses.fields(value) if f.init
        }
    if isinstance(value, bool | int | str) or value is None:
        return value
    if isinstance(value, float | np.floating):
        v = float(value)
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return v
    if isinstance(value, np.integer | np.bool_):
        return value.item()
    if isinstance(value, np.ndarray):
        return [_encode(v) for v in value.tolist()] if value.ndim else _encode(value.item())
    if isinstance(value, Mapping):
        return {str(_encode(k)): _encode(v) for k, v in value.items()}
    if isinstance(value, frozenset | set):
        return sorted((_encode(v) for v in value), key=repr)
    if isinstance(value, tuple | list):
        return [_encode(v) for v in value]
    raise ConfigurationError(f"cannot store a {type(value).__name__} in a configuration")


def _decode(data: Any, hint: Any, where: str) -> Any:
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if hint is Any:
        return data
    if origin in (typing.Union, types.UnionType):
        if data is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _decode(data, arg, where)
            except (ConfigurationError, ValueError, TypeError) as exc:
                errors.append(str(exc))
        raise ConfigurationError(f"{where}: no alternative of {hint} fits ({'; '.join(errors)})")
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        if not isinstance(data, dict):
            raise ConfigurationError(f"{where}: expected an object for {hint.__name__}")
        hints = typing.get_type_hints(hint)
        known = {f.name: f for f in dataclasses.fields(hint) if f.init}
        unknown = set(data) - set(known)
        if unknown:
            raise ConfigurationError(f"{where}: unknown fields {sorted(unknown)}")
        kwargs = {
            name: _decode(v, hints[name], f"{where}.{name}")
            for name, v in data.items()
            if name in known
        }
        try:
            return hint(**kwargs)
        except IntelligentLeadError:
            raise
        except (TypeError, ValueError) as exc:
            raise ConfigurationError(f"{where}: {exc}") from exc
    if isinstance(hint, type) and issubclass(hint, Enum):
        try:
            return hint(data)
        except ValueError as exc:
            raise ConfigurationError(f"{where}: {data!r} is not a {hint.__name__}") from exc
    if hint is float:
        return _float(data, where)
    if hint is bool:
        if not isinstance(data, bool):
            raise ConfigurationError(f"{where}: expected true/false, got {data!r}")
        return data
    if hint is int:
        if isinstance(data, bool) or not isinstance(data, int):
            raise ConfigurationError(f"{where}: expected an integer, got {data!r}")
        return data
    if hint is str:
        if not isinstance(data, str):
            raise ConfigurationError(f"{where}: expected a string, got {data!r}")
        return data
    if origin is np.ndarray or hint is np.ndarray:
        dtype = _array_dtype(args)
        if dtype == np.float64:
            return np.asarray(_floats(data, where), dtype=np.float64)
        return np.asarray(data, dtype=dtype)
    if origin in (tuple, list, frozenset, set) or hint in (tuple, list, frozenset, set):
        if not isinstance(data, list):
            raise ConfigurationError(f"{where}: expected a list, got {data!r}")
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(args) != len(data):
                raise ConfigurationError(f"{where}: expected {len(args)} items, got {len(data)}")
            return tuple(
                _decode(v, a, f"{where}[{i}]")
                for i, (v, a) in enumerate(zip(data, args, strict=True))
            )
        item = args[0] if args else Any
        items = [_decode(v, item, f"{where}[{i}]") for i, v in enumerate(data)]
        container = origin or hint
        if container is frozenset or container is set:
            return frozenset(items)
        return tuple(items) if container is tuple else items
    if origin in (dict, Mapping) or origin is typing.get_origin(Mapping[str, int]):
        if not isinstance(data, dict):
            raise ConfigurationError(f"{where}: expected an object, got {data!r}")
        key_hint, value_hint = args if args else (Any, Any)
        return {
            _decode(_key(k, key_hint), key_hint, f"{where}.{k}"): _decode(
                v, value_hint, f"{where}.{k}"
            )
            for k, v in data.items()
        }
    raise ConfigurationError(f"{where}: cannot read a value of type {hint}")


def _key(key: str, hint: Any) -> Any:
    if hint is int:
        return int(key)
    if hint is float:
        return float(key)
    return key


def _float(data: Any, where: str) -> float:
    if isinstance(data, str) and data in ("nan", "inf", "-inf"):
        return float(data)
    if isinstance(data, bool) or not isinstance(data, int | float):
        raise ConfigurationError(f"{where}: expected a number, got {data!r}")
    return float(data)


def _floats(data: Any, where: str) -> Any:
    if isinstance(data, list):
        return [_floats(v, where) for v in data]
    return _float(data, where)


def _array_dtype(args: tuple[Any, ...]) -> Any:
    if len(args) == 2:
        (inner,) = typing.get_args(args[1]) or (np.float64,)
        return inner
    return np.float64
