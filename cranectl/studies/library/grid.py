"""The library's grid: ``--grid KEY=SPEC`` axes over problem keys, and a point's overrides.

SPEC is read by the one range parser (:func:`cranectl.studies.ranges.parse_values`):
``START:STOP:COUNT``, one value, or a list ``a,b,c``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ...errors import ProblemError
from ..ranges import parse_values


@dataclass(frozen=True)
class GridAxis:
    """One axis of the library: a dotted problem key and its increasing values."""

    key: str
    values: tuple[float, ...]

    @property
    def name(self) -> str:
        """The dimension name: the key's last part (``crane.m`` -> ``m``)."""
        return self.key.rsplit(".", 1)[-1]


def parse_grid(items: Sequence[str]) -> tuple[GridAxis, ...]:
    """``KEY=SPEC`` strings -> axes. SPEC is ``START:STOP:COUNT`` (evenly spaced, both ends
    included), one value, or a list ``a,b,c`` (strictly increasing).

    Raises
    ------
    ProblemError
        Key ``--grid``, naming the offending item and what was expected.
    """
    axes: list[GridAxis] = []
    for item in items:
        key, sep, spec = (s.strip() for s in item.partition("="))
        if not sep or not key or not all(key.split(".")):
            raise ProblemError("--grid", f"{item!r}: expected KEY=SPEC, e.g. crane.m=500:4000:8")
        axis = GridAxis(key, _grid_values(item, spec))
        if any(a.key == key for a in axes):
            raise ProblemError("--grid", f"{item!r}: {key} is given twice")
        if any(a.name == axis.name for a in axes):
            raise ProblemError("--grid", f"{item!r}: two axes would be named {axis.name!r}")
        axes.append(axis)
    if not axes:
        raise ProblemError("--grid", "missing: give at least one axis, e.g. crane.m=500:4000:8")
    return tuple(axes)


def _grid_values(item: str, spec: str) -> tuple[float, ...]:
    values = parse_values(spec, "--grid", lists=True, shown=repr(item))
    return tuple(float(v) for v in values)


def point_overrides(axes: Sequence[GridAxis], values: Sequence[float]) -> tuple[str, ...]:
    """``--set`` strings of one grid point (``repr``: the exact float)."""
    return tuple(f"{a.key}={float(v)!r}" for a, v in zip(axes, values, strict=True))
