"""OCP parameter vectors ``P``, by name.

``P`` holds everything that may change between solves without a rebuild: the crane's model
parameters ``p``, the initial state, the targets and the end equilibrium (open loop), or the
disturbance estimate and the reference knots (the MPC). A :class:`Fields` writes its layout
once; statements and optimisers read and write ``P`` by name. :func:`open_loop_fields` is
the open-loop OCP's.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence

import numpy as np


class Fields:
    """The layout of a parameter vector: ``(name, length)`` of each part, in order."""

    def __init__(self, fields: Sequence[tuple[str, int]]):
        self.fields = tuple((str(n), int(k)) for n, k in fields)
        self.names = tuple(n for n, _ in self.fields)
        self._slices, start = {}, 0
        for name, size in self.fields:
            self._slices[name] = slice(start, start + size)
            start += size
        self.size = start

    def slice(self, name: str) -> slice:
        """Where ``name`` lies in ``P``."""
        try:
            return self._slices[name]
        except KeyError:
            raise KeyError(f"{name!r} is not an OCP parameter; known: {self.names}") from None

    def pack(self, values: Mapping[str, np.ndarray | float]) -> np.ndarray:
        """``P`` from every field by name."""
        missing = [name for name in self.names if name not in values]
        if missing:
            raise KeyError(f"OCP parameters missing: {missing}")
        P = np.zeros(self.size)
        for name, size in self.fields:
            value = np.asarray(values[name], dtype=float).ravel()
            if value.size != size:
                raise ValueError(f"OCP parameter {name} has {value.size} entries, expected {size}")
            P[self._slices[name]] = value
        return P

    def get(self, P, name: str):
        """The part ``name`` of ``P`` (numeric or symbolic); a length-1 field as a scalar."""
        s = self.slice(name)
        part = P[s]
        return part[0] if s.stop - s.start == 1 else part

    def unpack(self, P) -> dict:
        """Every part of a numeric ``P`` by name (copies)."""
        return {name: np.array(self.get(P, name), dtype=float) for name in self.names}

    def replaced(self, P, **values) -> np.ndarray:
        """A copy of numeric ``P`` with some parts replaced."""
        return self.pack({**self.unpack(P), **values})


#: The end velocities in ``P`` (``end_qd``): the full model's rates, whatever model the OCP
#: is stated on (the end motion is the full model's, :func:`cranectl.optimal.terminal.end_targets`).
END_SPEEDS = ("alpha_dot", "beta_dot", "phi_dot", "psi_dot", "x_dot", "u_dot")


@functools.lru_cache(maxsize=8)
def _open_loop(n_p: int, n_X: int) -> Fields:
    return Fields(
        (
            ("p", n_p),
            ("X_init", n_X),  # initial state (the OCP model's layout) with the references
            ("phi_T", 1),  # target column angle [rad]
            ("u_T", 1),  # target rope length [m]
            ("M_ref", 1),  # the elastic torque the manoeuvre ends with [N m]
            ("end_pos", 4),  # relative positions of the end equilibrium at rope length end_u
            ("end_slope", 4),  # their slope with the rope length [per m]
            ("end_qd", len(END_SPEEDS)),  # end velocities
            ("end_f", 2),  # end converter references [Hz]
            ("end_u", 1),  # rope length at which end_pos holds [m]
        )
    )


def open_loop_fields(model) -> Fields:
    """The open-loop OCP's ``P`` on ``model``: its parameters, its state with the converter
    references, the targets and the end equilibrium."""
    return _open_loop(model.n_p, model.nx + model.nu)


#: The end-equilibrium fields, in the order :func:`cranectl.optimal.terminal.end_targets`
#: returns them.
END_FIELDS = ("end_pos", "end_slope", "end_qd", "end_f", "end_u")
