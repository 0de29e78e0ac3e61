"""The model protocol: what every crane model offers, and the one owner of its layout.

A crane model (the full 6-DOF model of :mod:`.functions`, or a reduced control model) is
an object with the attributes of :class:`CraneModelProtocol`. Its layout, the order of the
entries of its state ``x``, input ``f_s``, model parameter vector ``p`` and disturbance
``d``, is written once, as tuples of names; every layer above reads and writes those
vectors by name through :class:`NamedLayout`:

>>> model.index("phi_dot")               # an int, for numpy or CasADi subscripts
>>> model.state(x).phi_dot               # numpy (first axis = state) or CasADi SX/MX
>>> model.state(X).q                     # a group (the coordinates q, the rates qd)
>>> model.params(p).C1                   # the model parameter C1, numeric or symbolic
>>> model.pack_state(phi_dot=0.1, u=20)  # a numeric vector, zeros elsewhere

A ``(n, T)`` numpy array (a trajectory) gives rows; a CasADi matrix gives rows too.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

import casadi as ca
import numpy as np

from .options import ModelOptions

_SYMBOLIC = (ca.SX, ca.MX, ca.DM)


class Names:
    """An ordered tuple of names with their positions and named groups.

    Parameters
    ----------
    names
        The entries, in order (unique).
    groups
        ``group -> names`` for views that return several entries at once (``q``, ``qd``).
    what
        What the vector is (for messages), e.g. ``"state"``.
    """

    def __init__(
        self, names: Sequence[str], groups: Mapping[str, Sequence[str]] | None = None, what=""
    ):
        self.names = tuple(names)
        self.what = what or "vector"
        self._index = {n: k for k, n in enumerate(self.names)}
        if len(self._index) != len(self.names):
            raise ValueError(f"{self.what} names are not unique: {self.names}")
        self.groups = {g: tuple(members) for g, members in (groups or {}).items()}
        for g, members in self.groups.items():
            if g in self._index:
                raise ValueError(f"{self.what} group {g!r} shadows an entry of that name")
            self.indices(members)  # every member must exist

    def __len__(self) -> int:
        return len(self.names)

    def __contains__(self, name: object) -> bool:
        return name in self._index or name in self.groups

    def index(self, name: str) -> int:
        """Position of ``name``."""
        try:
            return self._index[name]
        except KeyError:
            raise KeyError(f"{name!r} is not a {self.what} entry; known: {self.names}") from None

    def indices(self, names: Iterable[str]) -> list[int]:
        """Positions of ``names`` (a group name expands to its members)."""
        out: list[int] = []
        for name in names:
            members = self.groups.get(name)
            out.extend(self.indices(members) if members else [self.index(name)])
        return out

    def selector(self, name_or_names: str | Iterable[str]) -> int | slice | list[int]:
        """An index for one entry, a slice for a contiguous run, else a list of positions."""
        if isinstance(name_or_names, str) and name_or_names not in self.groups:
            return self.index(name_or_names)
        names = [name_or_names] if isinstance(name_or_names, str) else list(name_or_names)
        idx = self.indices(names)
        if idx and idx == list(range(idx[0], idx[0] + len(idx))):
            return slice(idx[0], idx[0] + len(idx))
        return idx

    def take(self, v, name_or_names: str | Iterable[str]):
        """The entry or entries of ``v`` by name (first axis; CasADi: rows)."""
        sel = self.selector(name_or_names)
        if isinstance(v, _SYMBOLIC):
            return v[sel, :] if v.shape[1] > 1 else v[sel]
        return np.asarray(v)[sel]

    def view(self, v) -> NamedView:
        """A read-only named view of ``v`` (:class:`NamedView`)."""
        return NamedView(v, self)

    def pack(self, values: Mapping[str, Any] | None = None, **named) -> np.ndarray:
        """A numeric vector from entries by name, zeros for the others."""
        out = np.zeros(len(self))
        for name, value in {**(values or {}), **named}.items():
            out[self.selector(name)] = value
        return out

    def vertcat(self, values: Mapping[str, Any]):
        """A CasADi column from every entry by name (all must be given)."""
        missing = [n for n in self.names if n not in values]
        if missing:
            raise KeyError(f"{self.what} entries missing: {missing}")
        return ca.vertcat(*(values[n] for n in self.names))


class NamedView:
    """Read-only access to a vector's entries by name: ``view.phi_dot``, ``view["q"]``.

    Works on numpy arrays (the first axis is the vector's, so a ``(n, T)`` trajectory gives
    rows) and on CasADi SX/MX/DM (rows). :meth:`dict` returns every entry by name.
    """

    __slots__ = ("_names", "_v")

    def __init__(self, v, names: Names):
        object.__setattr__(self, "_v", v)
        object.__setattr__(self, "_names", names)

    def __getattr__(self, name: str):
        names = object.__getattribute__(self, "_names")
        if name.startswith("__") or name not in names:
            raise AttributeError(f"no {names.what} entry or group {name!r}; known: {names.names}")
        return names.take(object.__getattribute__(self, "_v"), name)

    def __getitem__(self, name: str | Iterable[str]):
        return self._names.take(self._v, name)

    def __setattr__(self, name, value):
        raise AttributeError("a named view is read-only; build a new vector with pack()")

    def dict(self) -> dict[str, Any]:
        """Every entry by name."""
        return {n: self._names.take(self._v, n) for n in self._names.names}


class NamedLayout:
    """Named access for a model whose layout is given by the ``*_names`` attributes.

    A model sets ``state_names``, ``input_names``, ``parameter_names``,
    ``disturbance_names``, ``output_names`` and (optionally) ``state_groups``; this mixin
    derives the sizes, :meth:`index`, :meth:`state`, :meth:`params` and the packers.
    """

    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    parameter_names: tuple[str, ...]
    disturbance_names: tuple[str, ...]
    output_names: tuple[str, ...]
    state_groups: Mapping[str, tuple[str, ...]] = {}
    #: Outputs of ``sway`` and ``drive_torques``, in order.
    sway_names: tuple[str, ...] = ("nu_r", "nu_t", "nu_r_dot", "nu_t_dot")
    torque_names: tuple[str, ...] = ("M1", "M2")

    @property
    def states(self) -> Names:
        """The state layout."""
        return _names(type(self), "state", self.state_names, self.state_groups)

    @property
    def inputs(self) -> Names:
        """The input layout (converter supply frequencies)."""
        return _names(type(self), "input", self.input_names, {})

    @property
    def parameters(self) -> Names:
        """The model parameter layout ``p``."""
        return _names(type(self), "model parameter", self.parameter_names, {})

    @property
    def disturbances(self) -> Names:
        """The disturbance layout ``d``."""
        return _names(type(self), "disturbance", self.disturbance_names, {})

    @property
    def signals(self) -> Names:
        """The layout of :attr:`outputs`."""
        return _names(type(self), "output", self.output_names, {})

    nx = property(lambda self: len(self.state_names), doc="Number of states.")
    nu = property(lambda self: len(self.input_names), doc="Number of inputs.")
    n_p = property(lambda self: len(self.parameter_names), doc="Number of model parameters.")
    nd = property(lambda self: len(self.disturbance_names), doc="Number of disturbances.")

    @property
    def state_and_inputs(self) -> Names:
        """The layout of ``(x, f)``: the state followed by the inputs (a plant's or an
        estimator's state with the converter references)."""
        names = (*self.state_names, *self.input_names)
        return _names(type(self), "state or input", names, self.state_groups)

    def split(self, X):
        """``(x, f)`` of a stacked ``(x, f, ...)`` vector or trajectory (first axis/rows)."""
        layout = self.state_and_inputs
        return layout.take(X, self.state_names), layout.take(X, self.input_names)

    def index(self, name: str) -> int:
        """Position of a state ``name`` in ``x``."""
        return self.states.index(name)

    def indices(self, names: Iterable[str]) -> list[int]:
        """Positions of state ``names`` (groups such as ``"q"`` expand)."""
        return self.states.indices(names)

    def state(self, x) -> NamedView:
        """Named view of a state vector or trajectory ``x`` (numpy or CasADi)."""
        return self.states.view(x)

    def params(self, p) -> NamedView:
        """Named view of a model parameter vector ``p`` (numpy or CasADi)."""
        return self.parameters.view(p)

    def input(self, f_s) -> NamedView:
        """Named view of an input vector."""
        return self.inputs.view(f_s)

    def disturbance(self, d) -> NamedView:
        """Named view of a disturbance vector."""
        return self.disturbances.view(d)

    def output(self, y) -> NamedView:
        """Named view of the :attr:`outputs` signal vector."""
        return self.signals.view(y)

    def sway_signals(self, x, p, f_s=None) -> dict:
        """``sway`` by name (:attr:`sway_names`), symbolic or numeric. A model whose sway
        rates need the inputs (a control model with algebraic drive speeds) has
        ``sway(x, f_s, p)``; the full model's is ``sway(x, p)``."""
        y = self.sway(x, p) if self.sway.n_in() == 2 else self.sway(x, f_s, p)
        return dict(zip(self.sway_names, ca.vertsplit(y), strict=True))

    def torques(self, x, f_s, p) -> dict:
        """``drive_torques(x, f_s, p)`` by name (:attr:`torque_names`)."""
        y = self.drive_torques(x, f_s, p)
        return dict(zip(self.torque_names, ca.vertsplit(y), strict=True))

    def pack_state(self, values: Mapping[str, float] | None = None, **named) -> np.ndarray:
        """A numeric state from entries by name (zeros for the others)."""
        return self.states.pack(values, **named)


_CACHE: dict[tuple, Names] = {}


def _names(cls: type, what: str, names, groups) -> Names:
    key = (cls, what, tuple(names))
    if key not in _CACHE:
        _CACHE[key] = Names(names, groups, what)
    return _CACHE[key]


@runtime_checkable
class CraneModelProtocol(Protocol):
    """What a crane model (full or control) offers; see the module docstring.

    Functions (CasADi, built once per :class:`~.options.ModelOptions`):

    - ``f(x, f_s, p) -> ẋ``;
    - ``f_disturbed(x, f_s, p, d) -> ẋ`` with wind by virtual work (:mod:`.wind`);
    - ``mass_rhs(x, f_s, p) -> (E, F)`` and ``mass_rhs_disturbed(x, f_s, p, d)``: the
      implicit form, either the mechanical ``M q̈ = rhs`` (the full model, with state groups
      ``q`` and ``qd``) or full-state ``E ẋ = F`` (``E`` is ``nx × nx``);
    - ``drive_torques(x, f_s, p) -> τ[2]`` at the mechanism axes;
    - ``sway(x, p)`` or ``sway(x, f_s, p) -> (ν_r, ν_t, ν̇_r, ν̇_t)``
      (:meth:`NamedLayout.sway_signals` calls either);
    - ``slip_ratios(x, f_s, p)`` (stable Kloss branch rows) and ``elastic_torques(x, p)``
      (``M_el1`` first), what the OCP's path rows read;
    - ``coordinates(p)``: the coordinates an OCP works in (names, ``to_model``,
      ``from_model``, ``jacobian``, ``scale``, ``defect_scale``);
    - ``outputs(x, τ, p) -> y`` (``output_names``); ``energy(x, p) -> T + P``.
    """

    kind: str
    options: ModelOptions
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    parameter_names: tuple[str, ...]
    disturbance_names: tuple[str, ...]
    output_names: tuple[str, ...]
    f: ca.Function
    f_disturbed: ca.Function
    mass_rhs: ca.Function
    mass_rhs_disturbed: ca.Function
    drive_torques: ca.Function
    sway: ca.Function
    outputs: ca.Function
    energy: ca.Function

    def index(self, name: str) -> int: ...
    def indices(self, names: Iterable[str]) -> list[int]: ...
    def state(self, x) -> NamedView: ...
    def params(self, p) -> NamedView: ...
