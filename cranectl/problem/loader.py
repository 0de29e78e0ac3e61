"""Reading problem files: YAML, ``extends``, ``--set`` overrides, typed conversion.

This is the only module that reads YAML. Unknown keys are rejected with a "did you mean",
missing keys, wrong types and non-finite numbers are named by their dotted path, and each
field's constraint (:data:`cranectl.problem.schema.CHECKS`) is applied. ``--set`` overrides
are applied to the raw mapping and go through the same validation. Then
:func:`~cranectl.problem.validation.check_physics` applies the cross-field rules and
:func:`~cranectl.problem.model_checks.check_initial_state` the one rule that needs the
model.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import operator
import re
import types
import typing
from pathlib import Path
from typing import Any, Literal

import yaml

from ..errors import ProblemError
from .messages import describe, expected, join
from .model_checks import check_initial_state
from .schema import CHECKS, Problem
from .validation import check_physics

_YAML12_FLOAT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")

# ---------------------------------------------------------------------------------------
# Loading and validation


def load_problem(path: str | Path, overrides: typing.Sequence[str] = ()) -> Problem:
    """Read, override and validate a problem file.

    Parameters
    ----------
    path
        YAML file.
    overrides
        ``KEY=VALUE`` strings; KEY is a dotted path into the file, VALUE is parsed as YAML.

    Raises
    ------
    ProblemError
        For anything wrong with the file or the overrides; the message names the key.
    """
    raw = _read_raw(Path(path), ())
    return _validate(raw, overrides)


def parse_problem(
    text: str, overrides: typing.Sequence[str] = (), source: str = "<text>"
) -> Problem:
    """Parse YAML text into a validated :class:`Problem` (see :func:`load_problem`)."""
    raw = _parse_raw(text, source)
    if "extends" in raw:
        raise ProblemError(
            "extends", "only a problem file read with load_problem can extend another"
        )
    return _validate(raw, overrides)


def _read_raw(path: Path, chain: tuple[Path, ...]) -> dict:
    """The file's mapping, merged onto the file it ``extends`` (a path relative to it)."""
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ProblemError("", f"problem file {path} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ProblemError("", f"cannot read problem file {path}: {exc}") from None
    raw = _parse_raw(text, str(path))
    base = raw.pop("extends", None)
    if base is None:
        return raw
    if not isinstance(base, str) or not base.strip():
        raise ProblemError(
            "extends", f"is {describe(base)} in {path}; expected the name of a problem file"
        )
    here = path.resolve()
    base_path = (path.parent / base).resolve()
    if base_path == here or base_path in chain:
        cycle = " -> ".join(str(p) for p in (*chain, here, base_path))
        raise ProblemError("extends", f"is {base!r} in {path}: a cycle ({cycle})")
    if not base_path.is_file():
        what = "is not a file" if base_path.exists() else "does not exist"
        raise ProblemError(
            "extends", f"is {base!r} in {path}, but {base_path} {what} (relative to {path.parent})"
        )
    return _merge(_read_raw(base_path, (*chain, here)), raw)


def _merge(base: dict, top: dict) -> dict:
    out = dict(base)
    for key, value in top.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _parse_raw(text: str, source: str) -> dict:
    raw = _yaml_load(text, source)
    if not isinstance(raw, dict):
        raise ProblemError("", f"{source} must be a mapping of sections, got {describe(raw)}")
    return raw


def _yaml_load(text: str, what: str, key: str = "") -> Any:
    """``yaml.safe_load``, every failure of which is bad input (PyYAML also raises ValueError
    for impossible dates such as 2001-13-45, and RecursionError for absurd nesting)."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ProblemError(key, f"{what} is not valid YAML: {exc}") from None
    except (ValueError, TypeError, OverflowError, RecursionError) as exc:
        raise ProblemError(key, f"{what} is not valid YAML: {type(exc).__name__}: {exc}") from None


def _validate(raw: dict, overrides: typing.Sequence[str]) -> Problem:
    for item in overrides:
        _apply_override(raw, item)
    problem = _build(Problem, raw, "")
    try:
        check_physics(problem)
        check_initial_state(problem)
    except ProblemError as exc:
        raise _blame_override(exc, overrides) from None
    return problem


def _blame_override(exc: ProblemError, overrides: typing.Sequence[str]) -> ProblemError:
    """A cross-field rule broken by an override is reported against the overridden key
    (``--set crane.m=1e9`` breaks the rope-stretch rule filed under ``initial.u0``)."""
    keys = {item.partition("=")[0].strip(): item.partition("=")[2] for item in overrides}
    if exc.key in keys:
        return exc
    for key, value in reversed(keys.items()):
        if re.search(rf"(?<![\w.]){re.escape(key)}(?![\w])", str(exc)):
            return ProblemError(key, f"is {value.strip()} (--set), which breaks this rule: {exc}")
    return exc


def _apply_override(raw: dict, item: str) -> None:
    key, sep, value = item.partition("=")
    key = key.strip()
    parts = [part.strip() for part in key.split(".")]
    if not sep or not key or not all(parts):
        raise ProblemError(
            f"--set {item}", "an override must look like KEY=VALUE, e.g. crane.m=3000"
        )
    parsed = _yaml_load(value, f"the value {value!r}", key)
    node = raw
    for depth, part in enumerate(parts[:-1]):
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            raise ProblemError(".".join(parts[: depth + 1]), "is a value, not a section")
        node = child
    node[parts[-1]] = parsed


def _build(cls: type, data: Any, path: str) -> Any:
    """Build dataclass ``cls`` from mapping ``data`` found at dotted ``path``."""
    if not isinstance(data, dict):
        raise ProblemError(path, f"must be a mapping, got {describe(data)}")
    hints = typing.get_type_hints(cls)
    # A field derived from another section (its metadata says which) is not a file key.
    fields = {f.name: f for f in dataclasses.fields(cls) if "derived" not in f.metadata}
    for key in data:
        if key not in fields:
            close = difflib.get_close_matches(str(key), list(fields), n=1)
            hint = (
                f"; did you mean '{close[0]}'?" if close else f"; expected one of {sorted(fields)}"
            )
            raise ProblemError(join(path, str(key)), f"unknown key{hint}")
    values = {}
    for name, f in fields.items():
        key_path = join(path, name)
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ProblemError(key_path, f"missing ({expected(f, hints[name])})")
            continue
        values[name] = _convert(data[name], hints[name], f, key_path)
    return cls(**values)


def _convert(value: Any, hint: Any, f: dataclasses.Field, path: str) -> Any:
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (typing.Union, types.UnionType) and type(None) in args:
        if value is None:
            return None
        rest = [a for a in args if a is not type(None)]
        hint = functools.reduce(operator.or_, rest)  # int | float | None -> int | float
        origin, args = typing.get_origin(hint), typing.get_args(hint)
    if dataclasses.is_dataclass(hint):
        return _build(hint, value, path)
    if hint == (int | float):  # an integer count, checked by the field's constraint
        hint = float
    if hint is bool:
        if not isinstance(value, bool):
            raise ProblemError(path, f"is {describe(value)}; expected true or false")
        return value
    if origin is Literal:
        if isinstance(value, bool) or value not in args:
            close = difflib.get_close_matches(str(value), [str(a) for a in args], n=1)
            hint = f" (did you mean '{close[0]}'?)" if close and close[0] != str(value) else ""
            raise ProblemError(path, f"is {describe(value)}; expected one of {list(args)}{hint}")
        return value
    if hint is float:
        if isinstance(value, str) and _YAML12_FLOAT.fullmatch(value.strip()):
            # YAML 1.1 (PyYAML) reads 1e5 or 2.1e+5 without a dot as text; YAML 1.2 and
            # every engineer read it as a number.
            value = float(value)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ProblemError(
                path, f"is {describe(value)}; expected a number ({expected(f, hint)})"
            )
        try:
            value = float(value)
        except OverflowError:
            value = math.inf
        if not math.isfinite(value):
            raise ProblemError(path, f"is {value}; expected a finite number")
        check = f.metadata.get("check")
        problem = CHECKS[check](value) if check else None
        if problem:
            raise ProblemError(path, f"is {value:g}; {problem} ({expected(f, hint)})")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ProblemError(path, f"is {describe(value)}; expected text")
        return value
    if origin is tuple:  # a fixed-length list of numbers, e.g. an interval [lo, hi]
        return _convert_interval(value, args, hint, f, path)
    if origin is dict or hint is dict:
        if not isinstance(value, dict):
            raise ProblemError(path, f"must be a mapping, got {describe(value)}")
        return value
    raise TypeError(f"unsupported schema type {hint!r} at {path}")  # a bug in the schema


def _convert_interval(value: Any, args: tuple, hint: Any, f: dataclasses.Field, path: str):
    """A list of ``len(args)`` increasing numbers, e.g. an interval ``[low, high]``."""
    if not isinstance(value, (list, tuple)) or len(value) != len(args):
        raise ProblemError(
            path,
            f"is {describe(value)}; expected a list of {len(args)} numbers ({expected(f, hint)})",
        )
    items = [_convert(v, float, f, f"{path}[{k}]") for k, v in enumerate(value)]
    if items != sorted(items):
        raise ProblemError(path, f"is {value}; expected increasing values [low, high]")
    return tuple(items)
