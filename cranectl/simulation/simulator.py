"""Open-loop simulation with CasADi's IDAS or CVODES.

The integrated state is the model state extended by the two supply frequencies,
``X = (x, f₁, f₂)``, whose rates ``ḟ`` are the input, piecewise constant on the output
grid. So a direct-on-line start is ``f(0) = f_n, ḟ = 0``, a linear converter ramp is a
constant ``ḟ`` until the ramp ends, and an optimal reference (piecewise linear in time) is
reproduced exactly when its breakpoints lie on the output grid.

The simulator knows a model and a grid, never a problem file.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from ..compiled import JIT_OPTIONS, compiled
from ..errors import IntegrationError, ProblemError
from ..model import CraneModel, Names
from ..model.drives import SlipCompensation
from .programs import SupplyProgram, TorqueProgram
from .trajectory import Trajectory

INTEGRATORS = ("idas", "cvodes")


def integrated_names(model: CraneModel, drive: str = "converter", compensated: bool = False):
    """The layout of the integrated state ``X``: the model state, then (converter drive)
    the references ``f1_ref, f2_ref`` and, with slip compensation, ``df1, df2``."""
    refs = tuple(f"{n}_ref" for n in model.input_names) if drive == "converter" else ()
    comp = tuple(f"d{n}" for n in model.input_names) if compensated else ()
    return Names((*model.state_names, *refs, *comp), model.state_groups, "integrated state")


def supply_of(model: CraneModel, names: Names, X):
    """The supply frequencies ``f_ref + Δf`` of an integrated state (numpy or CasADi)."""
    refs = [f"{n}_ref" for n in model.input_names]
    comp = [f"d{n}" for n in model.input_names]
    supply = names.take(X, refs)
    return supply + names.take(X, comp) if comp[0] in names else supply


class Simulator:
    """An integrator built once for a model, method, grid and tolerances; call it many times.

    Parameters
    ----------
    model
        The crane model.
    t_grid
        Output times, starting at 0.
    method
        ``"idas"`` or ``"cvodes"``.
    rtol, atol
        Integrator tolerances.
    drive
        ``"converter"``: Kloss motors fed with a :class:`SupplyProgram`; ``"torque"``: ideal
        torque sources following a :class:`TorqueProgram`.
    compile
        JIT-compile the integrator's right-hand side and Jacobian to C (~2 s at
        construction; the 30 s start-up with IDAS integrates about 3x faster,
        benchmarks/README.md); implies ``compile_outputs``.
    compile_outputs
        Evaluate the output signals by compiled code, from the disk cache of
        :mod:`cranectl.compiled` (the first construction for a model compiles, a few
        seconds; later ones load the library). On CasADi's virtual machine the 37 signals
        on the 12001 output times of the 30 s start-up cost about as much as the
        integration itself (benchmarks/README.md).
    compensation
        Slip compensation of the (slewing, hoist) converters, ``None`` where off
        (:class:`cranectl.model.drives.SlipCompensation`). With any on, the state carries
        the two compensation frequencies ``Δf``, zero at t = 0 (the filter starts empty
        when the converter is enabled); the trajectory's ``f1, f2`` are the supply frequencies the
        motors see, ``f1_ref, f2_ref`` the references of the program.
    """

    def __init__(
        self,
        model: CraneModel,
        t_grid: np.ndarray,
        method: str,
        rtol: float,
        atol: float,
        drive: str = "converter",
        compile: bool = False,
        compensation: tuple[SlipCompensation | None, SlipCompensation | None] = (None, None),
        compile_outputs: bool = False,
    ):
        if method not in INTEGRATORS:
            raise ProblemError("simulation.method", f"is {method!r}; expected one of {INTEGRATORS}")
        self.model, self.t_grid, self.method = model, np.asarray(t_grid, float), method
        self.drive = drive
        self.compensation = tuple(compensation)
        self.compensated = drive == "converter" and any(c is not None for c in compensation)
        if drive not in ("converter", "torque"):
            raise ValueError(f"unknown drive {drive!r}")
        p, w = ca.SX.sym("p", model.n_p), ca.SX.sym("w", model.nu)
        self.names = names = integrated_names(model, drive, self.compensated)
        X = ca.SX.sym("X", len(names))
        x = names.take(X, model.state_names)
        if drive == "torque":
            ode = model.f_torque(X, w, p)
        else:
            supply = supply_of(model, names, X)
            ode = [model.f(x, supply, p), w]
            if self.compensated:  # Δf of each converter follows its slip estimate
                tau = ca.vertsplit(model.drive_torques(x, supply, p))
                comp = ca.vertsplit(names.take(X, [f"d{n}" for n in model.input_names]))
                ode += [
                    0 if c is None else c.rate(dk, tk)
                    for c, dk, tk in zip(compensation, comp, tau, strict=True)
                ]  # noqa: E501
            ode = ca.vertcat(*ode)
        # Time-normalised copy (one interval of length h as [0, 1]) for locating failures.
        h = ca.SX.sym("h")
        self._unit_dae = {"x": X, "u": w, "p": ca.vertcat(p, h), "ode": h * ode}
        # Steps between two outputs; the whole 30 s start-up takes ~3500.
        self._opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 10000}
        t0 = float(self.t_grid[0])
        self._integrator = ca.integrator(
            "sim",
            method,
            {"x": X, "u": w, "p": p, "ode": ode},
            t0,
            list(self.t_grid[1:]),
            {**self._opts, **(JIT_OPTIONS if compile else {})},
        )
        signals = signals_function(model, X, p, drive, self.compensated)
        if compile or compile_outputs:
            (signals,), _ = compiled("signals", signals.serialize(), lambda: [signals], ["signals"])
        # One mapped call over the whole grid; p (input 2) is shared, not repeated.
        n = len(self.t_grid)
        self._signals = signals.map("signals_on_grid", "serial", n, [2], [])

    def run(
        self,
        x0: np.ndarray,
        p: np.ndarray,
        program: SupplyProgram | TorqueProgram,
        compensation0: np.ndarray | None = None,
    ) -> Trajectory:
        """Integrate from ``x0`` under ``program`` and evaluate every model output.

        ``compensation0``: the slip compensations ``Δf`` at t = 0 [Hz] (default zero: the
        converter starts uncompensated; a run from a steady motion starts at its ``Δf_ss``).
        The trajectory carries no steady reference (``steady`` is empty): that is analysis,
        added by :func:`cranectl.simulation.run.with_steady` where metrics need it.
        """
        converter = self.drive == "converter"
        X0 = np.concatenate([x0, program.f0]) if converter else np.asarray(x0, float)
        if self.compensated:
            df0 = np.zeros(2) if compensation0 is None else np.asarray(compensation0, float)
            X0 = np.concatenate([X0, df0])
        integrator_stats: dict = {}
        start = time.perf_counter()
        try:
            args = {"x0": X0, "p": p, "u": program.inputs}
            (xf,) = call_with_arrays(self._integrator, args, ["xf"], integrator_stats)
        except RuntimeError as exc:
            raise self._locate_failure(X0, p, program.inputs, str(exc)) from None
        wall = time.perf_counter() - start
        X = np.hstack([X0[:, None], xf])
        self._check_domain(X)
        n = X.shape[1]
        # Ideal torque sources: the program's torques (held at the last output time).
        tau = np.zeros((2, n)) if converter else np.hstack([program.tau, program.tau[:, -1:]])
        (y,) = call_with_arrays(self._signals, [X, tau, p], [0])
        signals = dict(zip(self.model.output_names, y, strict=True))
        for name in self.model.drive_state_names:  # the speed loops' states, by name
            signals[name] = self.names.take(X, name)
        if converter:
            refs = [f"{n}_ref" for n in self.model.input_names]
            supply = supply_of(self.model, self.names, X)
            signals.update(zip(self.model.input_names, supply, strict=True))
            signals.update(zip(refs, self.names.take(X, refs), strict=True))
        else:
            signals["f1"], signals["f2"] = np.full((2, n), np.nan)
        stats = {"wall_time_s": wall, **integrator_stats}
        return Trajectory(self.t_grid.copy(), signals, {}, self.method, stats)

    def _check_domain(self, X: np.ndarray) -> None:
        """Finite state, positive rope length and load radius at every output time."""
        s = self.model.state(X)
        bad = ~np.all(np.isfinite(X), axis=0) | (s.u <= 0) | (s.x <= 0)
        if bad.any():
            k = int(np.argmax(bad))
            what = "the state became non-finite"
            if np.isfinite(s.u[k]) and s.u[k] <= 0:
                what = "the rope length u reached zero (the load hit the boom tip)"
            elif np.isfinite(s.x[k]) and s.x[k] <= 0:
                what = "the load radius x reached zero (the load passed the slewing axis)"
            last = self.names.take(X[:, max(k - 1, 0)], self.model.state_names)
            raise IntegrationError(
                f"{what} at t = {self.t_grid[k]:.4g} s; last valid state at "
                f"t = {self.t_grid[max(k - 1, 0)]:.4g} s: {_state_text(self.model, last)}. "
                "Check the initial rope length (initial.u0), the commanded hoisting and the "
                "run time"
            )

    def _locate_failure(self, X0, p, inputs, text: str) -> IntegrationError:
        """March interval by interval to find where the integrator gave up (failure path only)."""
        X = np.asarray(X0, float)
        step = ca.integrator("step", self.method, self._unit_dae, 0.0, 1.0, self._opts)
        for k in range(len(self.t_grid) - 1):
            t0, t1 = float(self.t_grid[k]), float(self.t_grid[k + 1])
            try:
                X = np.array(step(x0=X, p=np.append(p, t1 - t0), u=inputs[:, k])["xf"]).ravel()
            except RuntimeError:
                return IntegrationError(
                    f"{self.method.upper()} failed between t = {t0:.4g} s and {t1:.4g} s "
                    f"({_last_line(text)}); state at t = {t0:.4g} s: "
                    f"{_state_text(self.model, self.names.take(X, self.model.state_names))}. "
                    "Look at simulation.rtol/atol (too tight for the state scale?), the initial "
                    "state, and the stiffnesses C1, C2 and dampings b1, b2 (a very stiff, "
                    "undamped link needs tiny steps)"
                )
        return IntegrationError(f"{self.method.upper()} failed: {_last_line(text)}")


def signals_function(model: CraneModel, X, p, drive: str, compensated: bool) -> ca.Function:
    r"""``(X, tau, p) -> y``: every model output (the drive torques among them) at one time.

    Either model: the reduced (control) model's outputs are functions of its state and the
    supply (its drives are quasi-static), the full model's of its state and the torques.

    For the converter drive :math:`\tau = \tau_{Kloss}(x, f_s, p)` with the supply
    :math:`f_s = f_{ref} + \Delta f` (``tau`` input unused); for ideal torque sources
    ``tau`` is the program's. The torques and :attr:`CraneModel.outputs` are one SX
    expression with common subexpressions eliminated (1743 -> about 1400 instructions
    for the paper's model), so the grid costs one mapped call instead of two.
    """
    tau_in = ca.SX.sym("tau", len(model.torque_names))
    names = integrated_names(model, drive, compensated)
    x = names.take(X, model.state_names)
    if model.kind == "control":  # the reduced model's outputs read the supply, not torques
        y = ca.cse(model.outputs(x, supply_of(model, names, X), p))
        return ca.Function("signals", [X, tau_in, p], [y], ["X", "tau", "p"], ["y"])
    tau = model.drive_torques(x, supply_of(model, names, X), p) if drive == "converter" else tau_in
    y = ca.cse(model.outputs(x, tau, p))
    return ca.Function("signals", [X, tau_in, p], [y], ["X", "tau", "p"], ["y"])


def call_with_arrays(
    fun: ca.Function, args, outputs: list, stats: dict | None = None
) -> list[np.ndarray]:
    """Evaluate ``fun`` on numpy arrays through CasADi's buffer interface.

    ``args`` maps input names (or positions, as a list) to arrays; ``outputs`` names the
    outputs wanted, returned as dense arrays of their shapes; ``stats``, if given, receives
    the call's statistics (``fun.stats()`` does not see a buffer call). Unlike a call with DM
    arguments, nothing is converted element by element (for the 14 x 12001 states of the
    30 s start-up that conversion alone took 10-18 ms). Raises ``RuntimeError`` as a
    call would.
    """
    items = args.items() if isinstance(args, dict) else enumerate(args)
    buffer, trigger = fun.buffer()
    keep = []
    for key, value in items:
        i = fun.index_in(key) if isinstance(key, str) else key
        flat = np.ascontiguousarray(np.asarray(value, dtype=float).ravel(order="F"))
        if flat.size != fun.nnz_in(i):
            raise ValueError(f"input {key!r} has {flat.size} values, expected {fun.nnz_in(i)}")
        keep.append(flat)
        buffer.set_arg(i, memoryview(flat))
    results = []
    for key in outputs:
        i = fun.index_out(key) if isinstance(key, str) else key
        out = np.zeros(fun.nnz_out(i))
        buffer.set_res(i, memoryview(out))
        results.append(out)
    trigger()
    if stats is not None:
        stats.update(_scalar_stats(buffer.stats()))
    shapes = [fun.size_out(fun.index_out(k) if isinstance(k, str) else k) for k in outputs]
    return [r.reshape(shape, order="F") for r, shape in zip(results, shapes, strict=True)]


def _scalar_stats(st: dict) -> dict:
    return {k: v for k, v in st.items() if isinstance(v, (int, float, bool, str))}


def _last_line(text: str) -> str:
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    return lines[-1] if lines else "no message"


def _state_text(model: CraneModel, x: np.ndarray) -> str:
    q = model.state(x).q
    names = [model.state_names[k] for k in model.indices(["q"])]
    return ", ".join(f"{n}={v:.4g}" for n, v in zip(names, q, strict=True))
