"""The problem-file schema: one frozen dataclass per section, in SI units.

A problem file is a mapping of sections; each section is a dataclass below (radians,
seconds, metres, newtons). Each numeric field carries its unit, meaning and the name of
its constraint (:data:`CHECKS`) in its metadata: :mod:`cranectl.problem.loader` walks
these dataclasses, so the schema lives here and nowhere else.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

from ..model import drives
from ..model.options import ModelOptions
from .mpc_schema import Mpc, Plant
from .robust_schema import Robust

__all__ = [
    "CHECKS",
    "CollocationSettings",
    "Crane",
    "Initial",
    "Limits",
    "ModelOptions",
    "Motor",
    "Motors",
    "Optimal",
    "Problem",
    "Simulation",
    "Target",
    "Weights",
    "problem_to_dict",
]

#: Field constraints by name: value -> None if fine, else what is wrong.
CHECKS: dict[str, Callable[[float], str | None]] = {
    "positive": lambda v: None if v > 0 else "must be > 0",
    "nonneg": lambda v: None if v >= 0 else "must be >= 0",
    "fraction": lambda v: None if 0 < v <= 1 else "must be in (0, 1]",
    "unit_interval": lambda v: None if 0 <= v <= 1 else "must be in [0, 1]",
    "positive_int": lambda v: (
        None if v >= 1 and float(v).is_integer() else "must be a positive integer"
    ),
}


def _pos(unit: str, doc: str, check: str = "positive", default: Any = dataclasses.MISSING) -> Any:
    """A numeric field with its unit, meaning and constraint (a key of :data:`CHECKS`)."""
    return field(default=default, metadata={"unit": unit, "doc": doc, "check": check})


# ---------------------------------------------------------------------------------------
# Sections


@dataclass(frozen=True)
class Crane:
    """Mechanical parameters (paper, section "initial data")."""

    I1: float = _pos("kg m^2", "slewing drive inertia reduced to the column axis")
    I2: float = _pos("kg m^2", "hoist drive inertia reduced to the drum axis")
    I3: float = _pos("kg m^2", "inertia of the slewing part about its axis")
    C1: float = _pos("N m/rad", "slewing transmission stiffness at the column axis")
    C2: float = _pos("N/m", "hoist rope stiffness, P = C2 (n u - beta r)^2 / 2")
    b1: float = _pos("N m s/rad", "slewing transmission damping", "nonneg")
    b2: float = _pos("N s/m", "hoist rope damping", "nonneg")
    b: float = _pos("N m s/rad", "load-suspension (sway) damping", "nonneg")
    m: float = _pos("kg", "load mass with gripper and tackle")
    z: float = _pos("m", "outreach: radius of the boom tip (rope suspension point)")
    r: float = _pos("m", "hoist drum radius")
    n: float = _pos("-", "tackle multiplicity", "positive_int")
    g: float = _pos("m/s^2", "gravitational acceleration")
    M0: float = _pos("N m", "resistance torque in the slewing part at the column axis", "nonneg")
    tip_height: float | None = _pos(
        "m",
        "height of the boom tip above the ground; the rope must stay shorter at the start and "
        "the end of the run (not given: not checked, a warning where the rope reaches crane.z)",
        default=None,
    )


@dataclass(frozen=True)
class Motor:
    """Asynchronous motor following the Kloss formula, and its gearing to the mechanism axis.

    The torque at the mechanism axis is ``i * eta * M(s)`` with
    ``M(s) = 2 M_cr s s_cr / (s^2 + s_cr^2)``, ``s = (omega_0 - i omega) / omega_0`` and
    ``s_cr = s_n (lambda + sqrt(lambda^2 - 1))``, ``s_n = (omega_0 - omega_n) / omega_0``.
    """

    M_cr: float = _pos("N m", "breakdown (critical) torque at the motor shaft")
    M_n: float = _pos("N m", "nominal torque at the motor shaft")
    i: float = _pos("-", "gear ratio motor -> mechanism axis")
    eta: float = _pos("-", "gear efficiency", "fraction")
    omega_0: float = _pos("rad/s", "synchronous speed at the rated supply frequency")
    omega_n: float = _pos("rad/s", "nominal speed")
    f_n: float = _pos("Hz", "rated supply frequency", default=50.0)
    overload: float | None = _pos(
        "-",
        "printed overload ratio lambda (used only if critical_slip_from = 'overload')",
        default=None,
    )
    critical_slip_from: Literal["torque_ratio", "overload"] = field(
        default="torque_ratio",
        metadata={"doc": "lambda in s_cr: 'torque_ratio' = M_cr/M_n, 'overload' = the key above"},
    )
    slip_compensation: float = _pos(
        "-",
        "converter slip compensation gain K in [0, 1] (0: off; 1: the rated slip fully)",
        "unit_interval",
        default=0.0,
    )
    slip_compensation_time: float = _pos(
        "s", "filter time constant of the slip compensation's torque estimate", default=0.1
    )
    control: Literal["vf", "speed"] = field(default="vf", metadata={"doc": (
        "'vf': constant V/f, the reference a supply frequency; 'speed': a vector drive's "
        "PI speed loop, the reference a speed in Hz (omega_0 f/f_n at the motor)")})  # fmt: skip
    speed_bandwidth: float = _pos(
        "rad/s",
        "speed loop: closed-loop natural frequency omega_c on the drive inertia (rule: well "
        "above the transmission's elastic mode, 9.7 rad/s for the paper's slewing gear)",
        default=40.0,
    )
    speed_damping: float = _pos("-", "speed loop: damping ratio zeta_c", default=0.7)
    torque_limit: float = _pos(
        "-", "speed loop: torque limit as a multiple of M_n (below M_cr/M_n)", default=2.0
    )
    current_lag: float = _pos(
        "s", "speed loop: the current loop as a first-order lag tau_c", default=0.002
    )

    @property
    def lam(self) -> float:
        """Overload ratio used in the critical slip."""
        if self.critical_slip_from == "overload" and self.overload is not None:
            return self.overload
        return self.M_cr / self.M_n

    @property
    def s_n(self) -> float:
        """Nominal slip ``(omega_0 - omega_n) / omega_0``."""
        return drives.nominal_slip(self.omega_0, self.omega_n)

    @property
    def s_cr(self) -> float:
        """Critical slip ``s_n (lambda + sqrt(lambda^2 - 1))``."""
        return drives.critical_slip(self.s_n, self.lam)

    def compensation(self, gain: float | None = None) -> drives.SlipCompensation | None:
        """The converter's slip compensation (``gain`` overrides the file's; None if off)."""
        gain = self.slip_compensation if gain is None else gain
        if gain == 0:
            return None
        return drives.SlipCompensation(
            gain, self.slip_compensation_time, self.s_n * self.f_n, self.i * self.eta * self.M_n
        )

    def with_slip_error(self, error: float) -> Motor:
        """The motor with its rotor resistance off by the fraction ``error``: the slip at any
        torque (``s_n``, ``s_cr``) scales by ``1 + e``, the breakdown torque and ``λ`` stay;
        the knob is ``ω_n' = ω₀ − (1 + e)(ω₀ − ω_n)`` (scaling ``λ`` would move ``M_cr``)."""
        omega_n = self.omega_0 - (1.0 + error) * (self.omega_0 - self.omega_n)
        if not error > -1 or omega_n <= 0:
            raise ValueError(f"a slip error of {error:+g} leaves no motor (omega_n = {omega_n:g})")
        return dataclasses.replace(self, omega_n=omega_n)

    @property
    def torque_limit_axis(self) -> float:
        """Largest torque the motor can deliver at the mechanism axis, ``i eta M_cr`` [N m]."""
        return self.i * self.eta * self.M_cr


@dataclass(frozen=True)
class Motors:
    slew: Motor
    hoist: Motor


@dataclass(frozen=True)
class Initial:
    """Initial state.

    ``state``: 'paper' is eq. (36) as printed (at rest, transmission preloaded by M0,
    rope unstretched: beta = n u0 / r); 'static' is at rest with the rope carrying the load
    statically; 'steady' is steady slewing and lowering at the rated supply frequency.
    """

    u0: float = _pos("m", "initial rope length (vertical distance boom tip -> load)")
    state: Literal["paper", "static", "steady"] = field(
        default="paper", metadata={"doc": "'paper' | 'static' | 'steady'"}
    )


@dataclass(frozen=True)
class Simulation:
    """Open-loop simulation settings."""

    t_end: float = _pos("s", "end time", default=30.0)
    dt: float = _pos("s", "output grid spacing", default=0.01)
    method: Literal["idas", "cvodes"] = field(default="idas", metadata={"doc": "integrator"})
    rtol: float = _pos("-", "relative tolerance", default=1e-8)
    atol: float = _pos("-", "absolute tolerance", default=1e-10)


@dataclass(frozen=True)
class CollocationSettings:
    """Transcription of the optimal control problem."""

    scheme: Literal["radau", "legendre"] = field(
        default="radau", metadata={"doc": "Radau IIA (stiffly accurate) or Gauss-Legendre"}
    )
    degree: int | float = _pos("-", "collocation polynomial degree", "positive_int", default=3)
    intervals: int | float = _pos("-", "number of intervals N", "positive_int", default=100)


@dataclass(frozen=True)
class Limits:
    """Path constraints an engineer would demand (all symmetric, +-value)."""

    slip_margin: float = _pos(
        "-",
        "|slip speed| <= margin * critical slip speed (stable Kloss branch)",
        "fraction",
        default=0.8,
    )
    torque_rate_slew: float = _pos("N m/s", "|dM1/dt| at the column axis", default=2.0e5)
    torque_rate_hoist: float = _pos("N m/s", "|dM2/dt| at the drum axis", default=2.0e5)
    frequency_rate: float = _pos("Hz/s", "|df/dt| of both converter references", default=20.0)
    frequency_max: float = _pos("Hz", "|f| of both converter references", default=60.0)
    sway: float = _pos("rad", "rope deviation nu", default=0.05)
    elastic_torque_slew: float | None = _pos(
        "N m", "|M_el1| in the slewing transmission (none: unbounded)", default=None
    )
    slew_speed: float = _pos("rad/s", "|phi_dot| of the column", default=0.1)


@dataclass(frozen=True)
class Weights:
    """Cost: integral over the manoeuvre of the weighted, normalised terms (see optimal.py)."""

    sway_rate: float = _pos("-", "(nu_r'^2 + nu_t'^2) / (0.01 rad/s)^2", "nonneg", default=1.0)
    elastic: float = _pos(
        "-", "transmission oscillation ((alpha'-phi')/0.01 rad/s)^2", "nonneg", default=1.0
    )
    peak_torque: float = _pos(
        "-",
        "peak |M_el1| / 10 kN m (min-max: the largest elastic torque itself)",
        "nonneg",
        default=1.0,
    )
    torque: float = _pos(
        "-", "elastic-torque excess ((M_el1 - M_el1_end) / 10 kN m)^2", "nonneg", default=0.0
    )
    smoothness: float = _pos("-", "sum (f_i' / 1 Hz/s)^2 of the references", "nonneg", default=0.01)
    time: float = _pos(
        "1/s", "weight of T itself when the final time is free", "nonneg", default=1.0
    )


@dataclass(frozen=True)
class Target:
    """Where the manoeuvre ends (braking and cycle)."""

    slew_angle: float | None = _pos("rad", "column angle at the end, from phi(0) = 0", default=None)
    lowering: float | None = _pos("m", "rope paid out during the manoeuvre", "nonneg", default=None)


@dataclass(frozen=True)
class Optimal:
    """The optimal control problem of ``cranectl optimize``.

    ``kind``: 'startup' ends on the steady-motion manifold at the rated frequencies;
    'braking' and 'cycle' end at rest (cycle: at ``target.slew_angle`` with
    ``target.lowering`` paid out; braking: at ``target.slew_angle``).
    """

    kind: Literal["startup", "braking", "cycle"] = field(metadata={"doc": "manoeuvre"})
    final_time: float = _pos("s", "duration of the manoeuvre (the upper bound if free)")
    free_final_time: bool = field(
        default=False, metadata={"doc": "minimise time subject to the residual-sway bound"}
    )
    min_final_time: float = _pos("s", "lower bound of a free final time", default=1.0)
    residual_sway: float = _pos(
        "rad",
        "bound on the terminal sway deviation (free final time); default 1 mrad, the "
        "reports' calm criterion",
        default=1e-3,
    )
    hold: float | None = _pos(
        "s",
        "hold phase re-simulated after the manoeuvre (default: 2.5 pendulum periods)",
        default=None,
    )
    collocation: CollocationSettings = field(default_factory=CollocationSettings)
    limits: Limits = field(default_factory=Limits)
    weights: Weights = field(default_factory=Weights)
    target: Target = field(default_factory=Target)
    ipopt: dict = field(default_factory=dict, metadata={"doc": "extra IPOPT options"})
    solver: Literal["ipopt", "fatrop", "sqp"] | None = field(
        default=None,
        metadata={
            "doc": "NLP solver: IPOPT (MUMPS), Fatrop, or SQP with HPIPM (stage order; on "
            "multiple shooting the Gauss-Newton SQP with a merit line search, which needs the "
            "control model's least-squares cost); default sqp on the control model's multiple "
            "shooting (the fast path), ipopt otherwise"
        },
    )
    model: Literal["full", "control"] = field(
        default="full",
        metadata={
            "doc": "model the OCP is solved on: 'full' (elastic 6 DOF) or 'control' (8 states, "
            "fast modes eliminated); the optimum is re-simulated on the full model either way"
        },
    )
    transcription: Literal["collocation", "multiple_shooting"] = field(
        default="collocation",
        metadata={"doc": "collocation (the accurate reference) or multiple shooting (RK4)"},
    )
    shooting_substeps: int | float | None = _pos(
        "-",
        "RK4 steps per interval of multiple shooting (default: 8 on the full model; on the "
        "control model the fewest with max|lambda| step <= half RK4's stability limit)",
        "positive_int",
        default=None,
    )
    solver_options: dict = field(
        default_factory=dict,
        metadata={
            "doc": "options of the fatrop or sqp backend (on multiple shooting the Gauss-Newton "
            "SQP's: max_iter, tol_step, tol_pr, tol_du, armijo, min_alpha, qp_solver, "
            "qp_options, compile; sqpmethod's on collocation)"
        },
    )
    robust: Robust | None = field(
        default=None, metadata={"doc": "scenario cranes of a robust start-up (none: nominal)"}
    )


@dataclass(frozen=True)
class Problem:
    """One crane and what to do with it; the single source of parameters."""

    name: str
    crane: Crane
    model: ModelOptions
    motors: Motors
    initial: Initial
    simulation: Simulation
    description: str = ""
    optimal: Optimal | None = None
    plant: Plant | None = None  # the true crane of a closed-loop run (mpc_schema.py)
    mpc: Mpc | None = None  # the closed loop of ``cranectl mpc`` (mpc_schema.py)

    @property
    def pendulum_period(self) -> float:
        """Small-sway period of the load at the initial rope length, ``2π √(u0/g)`` [s]."""
        return 2 * math.pi * math.sqrt(self.initial.u0 / self.crane.g)

    def __post_init__(self):
        # One owner: the model's drive layout follows motors.<drive>.control.
        control = (self.motors.slew.control, self.motors.hoist.control)
        if self.model.drive_control != control:
            object.__setattr__(
                self, "model", dataclasses.replace(self.model, drive_control=control)
            )

    def replace(self, **changes: Any) -> Problem:
        """A copy with whole sections replaced (dotted keys, ``crane.m=3000``, are
        :func:`~cranectl.problem.load_problem`'s ``overrides``, checked by the schema)."""
        return dataclasses.replace(self, **changes)


def problem_to_dict(problem: Problem) -> dict:
    """The problem as plain data (reports, JSON, a file's text; derived fields left out)."""
    data = dataclasses.asdict(problem)
    for f in dataclasses.fields(ModelOptions):
        if "derived" in f.metadata:
            data["model"].pop(f.name)
    return data
