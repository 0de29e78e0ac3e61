"""The ``optimal.robust`` section of the problem-file schema (see :mod:`.schema`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


def _pos(unit: str, doc: str, check: str, default: Any) -> Any:
    """A numeric field with its unit, meaning and constraint (``schema.CHECKS``)."""
    return field(default=default, metadata={"unit": unit, "doc": doc, "check": check})


@dataclass(frozen=True)
class Robust:
    """Scenario cranes of the robust start-up: one set of commands for all of them.

    The nominal crane and ``scenarios`` cranes evenly spaced on the diagonal from (low rope
    length, low mass) to (high rope length, high mass), then (``slip`` given) ``scenarios``
    cranes of nominal rope and mass whose slewing motor's critical slip is evenly spaced
    over ``slip`` (its own axis: a hot motor is no heavier load), the nominal counted once;
    each error is a fraction of the nominal value.
    """

    rope_length: tuple[float, float] = field(
        default=(0.0, 0.0),
        metadata={"unit": "-", "doc": "rope-length errors [low, high] (fractions of u0)"},
    )
    mass: tuple[float, float] = field(
        default=(0.0, 0.0),
        metadata={"unit": "-", "doc": "load-mass errors [low, high] (fractions of m)"},
    )
    slip: tuple[float, float] = field(default=(0.0, 0.0), metadata={"unit": "-", "doc": (
        "slewing motor's critical-slip errors [low, high] (fractions; a rotor resistance "
        "off by that much, Motor.with_slip_error): an axis of its own")})  # fmt: skip
    scenarios: int | float = _pos(
        "-", "number of scenario cranes (>= 2)", "positive_int", default=3
    )
