"""The strategy registry, and the baselines an engineer would set on the converters.

A strategy is registered once, with :func:`register`: its key, label, family, colour, how
to build its converter references, and whether it has a slip-compensated twin (key
``<key>+sc``). The comparison, the figures, the report and the MPC's shaper list all read
this registry; a key that is not registered is an error, never silently dropped.

Every baseline of a start-up or braking of length ``T`` becomes a :class:`SupplyProgram`.
The hoist reference is the same linear ramp over ``T`` in every baseline but direct-on-line;
only the slewing reference differs:

* ``dol``: both references jump to their final values at t = 0 (the paper's baseline);
* ``ramp``: a linear ramp over ``T``;
* ``s_curve``: the converter's S-ramp, rounding time = one damped period of the sway mode
  (at most ``T/2``), so the rounded ramp ends at ``T``;
* ``zv``, ``zvd``, ``ei`` (EI at 5 %): a linear ramp of ``T`` minus the shaper's length,
  convolved with the shaper, so it too ends at ``T``;
* ``+sc``: the same with the converters' slip compensation on, the references rescaled so
  the compensated crane ends at the same steady speeds as the others.

Design of the shapers and the S-ramp (:func:`design_mode`): the load mode identified on the
linearised model (:func:`cranectl.model.modes.sway_mode`: frequency *and* damping, drive
coupling and Coriolis split included) at the rope length and the references the linear ramp
reaches at mid-manoeuvre, ``T/2``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from ..model.modes import SwayMode
from ..problem import Setup
from .programs import SupplyProgram

#: Families of strategies (the figures group by them).
FAMILIES = ("switch", "ramp", "shaper", "optimal")
#: Suffix of a slip-compensated twin's key.
TWIN = "+sc"


@dataclass(frozen=True)
class Design:
    """What a strategy's builder may use.

    Attributes
    ----------
    setup, grid, T
        The bound problem, the output grid [s] and the manoeuvre's length [s].
    linear : ndarray (2, K+1)
        The linear converter ramps over ``T`` on ``grid`` [Hz].
    mode
        The identified sway mode the shapers are designed for.
    """

    setup: Setup
    grid: np.ndarray
    T: float
    linear: np.ndarray
    mode: SwayMode


#: A builder returns both converter references on the grid, (2, K+1) [Hz], or None with
#: nothing to build (e.g. a shaper longer than the manoeuvre), or ``(references, note)`` when
#: it designed them otherwise than documented (the note says how); it raises ``RuntimeError``
#: or ``ValueError`` when no design exists for this crane (the message says why).
Builder = Callable[[Design], "np.ndarray | tuple[np.ndarray, str] | None"]


@dataclass(frozen=True)
class StrategySpec:
    """A registered strategy.

    Attributes
    ----------
    key, label
        Stable machine key and the report's label.
    family
        One of :data:`FAMILIES`.
    colour
        Matplotlib colour, the same in every figure (its twin shares it).
    build
        The builder of its references; ``None`` for strategies a study solves (optimal).
    twin_label
        Label of the slip-compensated twin ``key+sc``; empty: no twin.
    """

    key: str
    label: str
    family: str
    colour: str
    build: Builder | None = None
    twin_label: str = ""


@dataclass(frozen=True)
class Strategy:
    """A baseline's commands (``program`` None: not applicable here, ``reason`` says why;
    ``note``: how it was designed where that differs from the documented design)."""

    key: str
    label: str
    program: SupplyProgram | None
    slip_compensation: bool
    reason: str = ""
    note: str = ""


_REGISTRY: dict[str, StrategySpec] = {}


def register(spec: StrategySpec) -> StrategySpec:
    """Add a strategy (raises ``ValueError`` on a reused key, unknown family or no colour)."""
    keys = set(strategy_keys())
    if spec.key in keys or (spec.twin_label and spec.key + TWIN in keys) or TWIN in spec.key:
        raise ValueError(f"strategy key {spec.key!r} is already registered or reserved")
    if spec.family not in FAMILIES or not spec.colour or not spec.label:
        raise ValueError(f"strategy {spec.key!r}: family in {FAMILIES}, a label and a colour")
    _REGISTRY[spec.key] = spec
    return spec


def unregister(key: str) -> None:
    """Remove a strategy (and its twin) registered by :func:`register`."""
    _REGISTRY.pop(key)


def strategy_keys() -> tuple[str, ...]:
    """Every registered key in report order, each twin after its base."""
    out: list[str] = []
    for key, spec in _REGISTRY.items():
        out += [key, key + TWIN] if spec.twin_label else [key]
    return tuple(out)


def spec(key: str) -> StrategySpec:
    """The registered strategy of ``key`` (a twin answers with its base's spec)."""
    base = key.removesuffix(TWIN)
    found = _REGISTRY.get(base)
    if found is None or (key != base and not found.twin_label):
        raise KeyError(f"strategy {key!r} is not registered (cranectl.simulation.strategies)")
    return found


def label(key: str) -> str:
    """The report's label of a registered key."""
    s = spec(key)
    return s.twin_label if key.endswith(TWIN) else s.label


def is_twin(key: str) -> bool:
    """Whether ``key`` is a slip-compensated twin."""
    spec(key)
    return key.endswith(TWIN)


def colours() -> dict[str, str]:
    """Label -> colour of every registered strategy."""
    return {label(k): spec(k).colour for k in strategy_keys()}


class _Labels(Mapping):
    """Key -> label of every registered strategy, read live from the registry."""

    def __getitem__(self, key: str) -> str:
        return label(key)

    def __iter__(self):
        return iter(strategy_keys())

    def __len__(self) -> int:
        return len(strategy_keys())


#: Key -> label of every registered strategy, in report order (a live view).
LABELS: Mapping[str, str] = _Labels()
