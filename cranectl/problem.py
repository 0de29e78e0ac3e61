"""Problem files: the typed, validated statement of one crane and what to do with it.

This is the only module that reads YAML. A problem file is a mapping of sections; each
section is a frozen dataclass below, in SI units (radians, seconds, metres, newtons). The
loader walks the dataclasses, so the schema lives in one place: unknown keys are rejected
with a "did you mean", missing keys, wrong types and non-finite numbers are named by their
dotted path, and physically impossible values are refused before anything is built.
``--set`` overrides are applied to the raw mapping and go through the same validation.
Cross-field rules that need no model are in :func:`_check_physics`; the one rule that does
(an initial state 'static' or 'steady' must exist as an equilibrium of the model, inside its
domain) is :func:`_check_initial_state`, still part of loading.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import reprlib
import types
import typing
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from .errors import ProblemError

_YAML12_FLOAT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")

# ---------------------------------------------------------------------------------------
# Field constraints. `check` metadata names one of these; the loader applies it.


def _positive(v: float) -> str | None:
    return None if v > 0 else "must be > 0"


def _nonneg(v: float) -> str | None:
    return None if v >= 0 else "must be >= 0"


def _fraction(v: float) -> str | None:
    return None if 0 < v <= 1 else "must be in (0, 1]"


def _positive_int(v: float) -> str | None:
    return None if v >= 1 and float(v).is_integer() else "must be a positive integer"


def _pos(unit: str, doc: str, check=_positive, default: Any = dataclasses.MISSING) -> Any:
    """A numeric field with its unit, meaning and constraint."""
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
    b1: float = _pos("N m s/rad", "slewing transmission damping", _nonneg)
    b2: float = _pos("N s/m", "hoist rope damping", _nonneg)
    b: float = _pos("N m s/rad", "load-suspension (sway) damping", _nonneg)
    m: float = _pos("kg", "load mass with gripper and tackle")
    z: float = _pos("m", "outreach: radius of the boom tip (rope suspension point)")
    r: float = _pos("m", "hoist drum radius")
    n: float = _pos("-", "tackle multiplicity", _positive_int)
    g: float = _pos("m/s^2", "gravitational acceleration")
    M0: float = _pos("N m", "resistance torque in the slewing part at the column axis", _nonneg)


@dataclass(frozen=True)
class ModelOptions:
    """Structural choices of the model (they change the equations, not just numbers)."""

    sway_damping: Literal["smooth", "paper"] = field(
        default="smooth",
        metadata={
            "doc": "'paper': R = b nu_dot^2/2 (regularised); 'smooth': b (nu_r'^2+nu_t'^2)/2"
        },
    )
    sway_regularisation: float = _pos(
        "rad", "eps in nu_eps = sqrt(nu^2 + eps^2) for the paper's damping form", default=1e-5
    )
    resistance: Literal["constant", "smooth_sign"] = field(
        default="constant",
        metadata={"doc": "'constant': -M0 always (paper); 'smooth_sign': -M0 tanh(phi_dot/w)"},
    )
    resistance_speed_scale: float = _pos(
        "rad/s", "w in M0 tanh(phi_dot / w) for 'smooth_sign'", default=1e-3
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
    eta: float = _pos("-", "gear efficiency", _fraction)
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

    @property
    def lam(self) -> float:
        """Overload ratio used in the critical slip."""
        if self.critical_slip_from == "overload" and self.overload is not None:
            return self.overload
        return self.M_cr / self.M_n

    @property
    def s_n(self) -> float:
        """Nominal slip ``(omega_0 - omega_n) / omega_0``."""
        return (self.omega_0 - self.omega_n) / self.omega_0

    @property
    def s_cr(self) -> float:
        """Critical slip ``s_n (lambda + sqrt(lambda^2 - 1))``."""
        lam = self.lam
        return self.s_n * (lam + math.sqrt(lam * lam - 1.0))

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
    degree: int | float = _pos("-", "collocation polynomial degree", _positive_int, default=3)
    intervals: int | float = _pos("-", "number of intervals N", _positive_int, default=100)


@dataclass(frozen=True)
class Limits:
    """Path constraints an engineer would demand (all symmetric, +-value)."""

    slip_margin: float = _pos(
        "-",
        "|slip speed| <= margin * critical slip speed (stable Kloss branch)",
        _fraction,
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

    sway_rate: float = _pos("-", "(nu_r'^2 + nu_t'^2) / (0.01 rad/s)^2", _nonneg, default=1.0)
    elastic: float = _pos(
        "-", "transmission oscillation ((alpha'-phi')/0.01 rad/s)^2", _nonneg, default=1.0
    )
    peak_torque: float = _pos(
        "-",
        "peak |M_el1| / 10 kN m (min-max: the largest elastic torque itself)",
        _nonneg,
        default=1.0,
    )
    torque: float = _pos(
        "-", "elastic-torque excess ((M_el1 - M_el1_end) / 10 kN m)^2", _nonneg, default=0.0
    )
    smoothness: float = _pos("-", "sum (f_i' / 1 Hz/s)^2 of the references", _nonneg, default=0.01)
    time: float = _pos(
        "1/s", "weight of T itself when the final time is free", _nonneg, default=1.0
    )


@dataclass(frozen=True)
class Target:
    """Where the manoeuvre ends (braking and cycle)."""

    slew_angle: float | None = _pos("rad", "column angle at the end, from phi(0) = 0", default=None)
    lowering: float | None = _pos("m", "rope paid out during the manoeuvre", _nonneg, default=None)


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
        "rad", "bound on the terminal sway deviation (free final time)", default=1e-4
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

    @property
    def pendulum_period(self) -> float:
        """Small-sway period of the load at the initial rope length, ``2π √(u0/g)`` [s]."""
        return 2 * math.pi * math.sqrt(self.initial.u0 / self.crane.g)

    def replace(self, **changes: Any) -> Problem:
        """A copy with whole sections replaced (see :func:`with_overrides` for dotted keys)."""
        return dataclasses.replace(self, **changes)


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
            "extends", f"is {_describe(base)} in {path}; expected the name of a problem file"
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
        raise ProblemError("", f"{source} must be a mapping of sections, got {_describe(raw)}")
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
    _check_physics(problem)
    _check_initial_state(problem)
    return problem


def problem_to_dict(problem: Problem) -> dict:
    """The problem as plain data (for reports and JSON)."""
    return dataclasses.asdict(problem)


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
        raise ProblemError(path, f"must be a mapping, got {_describe(data)}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in data:
        if key not in fields:
            close = difflib.get_close_matches(str(key), list(fields), n=1)
            hint = (
                f"; did you mean '{close[0]}'?" if close else f"; expected one of {sorted(fields)}"
            )
            raise ProblemError(_join(path, str(key)), f"unknown key{hint}")
    values = {}
    for name, f in fields.items():
        key_path = _join(path, name)
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ProblemError(key_path, f"missing ({_expected(f, hints[name])})")
            continue
        values[name] = _convert(data[name], hints[name], f, key_path)
    return cls(**values)


def _convert(value: Any, hint: Any, f: dataclasses.Field, path: str) -> Any:
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (typing.Union, types.UnionType) and type(None) in args:
        if value is None:
            return None
        (hint,) = [a for a in args if a is not type(None)]
        origin, args = typing.get_origin(hint), typing.get_args(hint)
    if dataclasses.is_dataclass(hint):
        return _build(hint, value, path)
    if hint == (int | float):  # an integer count, checked by the field's constraint
        hint = float
    if hint is bool:
        if not isinstance(value, bool):
            raise ProblemError(path, f"is {_describe(value)}; expected true or false")
        return value
    if origin is Literal:
        if isinstance(value, bool) or value not in args:
            close = difflib.get_close_matches(str(value), [str(a) for a in args], n=1)
            hint = f" (did you mean '{close[0]}'?)" if close and close[0] != str(value) else ""
            raise ProblemError(path, f"is {_describe(value)}; expected one of {list(args)}{hint}")
        return value
    if hint is float:
        if isinstance(value, str) and _YAML12_FLOAT.fullmatch(value.strip()):
            # YAML 1.1 (PyYAML) reads 1e5 or 2.1e+5 without a dot as text; YAML 1.2 and
            # every engineer read it as a number.
            value = float(value)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ProblemError(
                path, f"is {_describe(value)}; expected a number ({_expected(f, hint)})"
            )
        try:
            value = float(value)
        except OverflowError:
            value = math.inf
        if not math.isfinite(value):
            raise ProblemError(path, f"is {value}; expected a finite number")
        check = f.metadata.get("check")
        problem = check(value) if check else None
        if problem:
            raise ProblemError(path, f"is {value:g}; {problem} ({_expected(f, hint)})")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ProblemError(path, f"is {_describe(value)}; expected text")
        return value
    if origin is dict or hint is dict:
        if not isinstance(value, dict):
            raise ProblemError(path, f"must be a mapping, got {_describe(value)}")
        return value
    raise TypeError(f"unsupported schema type {hint!r} at {path}")  # a bug in the schema


def _check_physics(p: Problem) -> None:
    """Cross-field conditions no single field can express (no model needed)."""
    for name in ("slew", "hoist"):
        _check_motor(p.motors, name)
    c, u0 = p.crane, p.initial.u0
    # The rope's unstretched length beta r = n u - m g/(n C2) must stay positive once it
    # carries the load: the static stretch has to be shorter than the rope.
    stretch = c.m * c.g / (c.n * c.C2)
    if stretch >= c.n * u0:
        raise ProblemError(
            "initial.u0",
            f"is {u0:g} m; the rope (n u0 = {c.n * u0:.4g} m of it) is not longer than its "
            f"static stretch m g/(n C2) = {stretch:.4g} m (crane.m, crane.n, crane.C2): "
            "expected a longer rope or a stiffer one",
        )
    s = p.simulation
    if s.dt > s.t_end:
        raise ProblemError("simulation.dt", f"is {s.dt:g} s; must not exceed t_end = {s.t_end:g} s")
    if s.rtol >= 1:
        raise ProblemError("simulation.rtol", f"is {s.rtol:g}; expected a relative tolerance < 1")
    if p.initial.state == "steady":
        _check_steady_possible(p)
    if p.optimal is not None:
        _check_optimal(p, p.optimal)


def _check_motor(motors: Motors, name: str) -> None:
    m: Motor = getattr(motors, name)
    key = f"motors.{name}"
    if m.omega_n >= m.omega_0:
        raise ProblemError(
            f"{key}.omega_n",
            f"is {m.omega_n:g} rad/s; must be below omega_0 = {m.omega_0:g} rad/s "
            "(an induction motor runs below synchronous speed)",
        )
    if m.M_cr <= m.M_n:
        raise ProblemError(
            f"{key}.M_cr",
            f"is {m.M_cr:g} N m; must exceed M_n = {m.M_n:g} N m (overload ratio "
            "lambda = M_cr/M_n > 1)",
        )
    if m.overload is not None:
        if m.overload <= 1:
            raise ProblemError(
                f"{key}.overload", f"is {m.overload:g}; the overload ratio lambda must be > 1"
            )
        ratio = m.M_cr / m.M_n
        if abs(m.overload - ratio) > 0.01 * ratio:
            used = "overload" if m.critical_slip_from == "overload" else "M_cr/M_n"
            warnings.warn(
                f"{key}: overload = {m.overload:g} but M_cr/M_n = {ratio:.3g}; "
                f"the critical slip uses {used} ({key}.critical_slip_from)",
                stacklevel=4,
            )
    elif m.critical_slip_from == "overload":
        raise ProblemError(
            f"{key}.overload", "missing (critical_slip_from is 'overload'; expected lambda > 1)"
        )


def _check_steady_possible(p: Problem) -> None:
    """Necessary conditions for steady slewing with steady lowering (no model needed)."""
    c, slew, hoist = p.crane, p.motors.slew, p.motors.hoist
    if c.M0 >= slew.torque_limit_axis:
        raise ProblemError(
            "crane.M0",
            f"is {c.M0:g} N m; initial.state 'steady' needs the slewing motor to overcome it, "
            f"but it delivers at most i eta M_cr = {slew.torque_limit_axis:.4g} N m at the "
            "column axis: no steady slewing exists",
        )
    hold = c.m * c.g * c.r / c.n
    if hold >= hoist.torque_limit_axis:
        raise ProblemError(
            "crane.m",
            f"is {c.m:g} kg; its static drum torque m g r/n = {hold:.4g} N m exceeds the hoist "
            f"motor's largest torque i eta M_cr = {hoist.torque_limit_axis:.4g} N m: the load "
            "runs away, no steady lowering exists for initial.state 'steady'",
        )


def _check_optimal(p: Problem, opt: Optimal) -> None:
    """The optimal control section against the rest of the file (no model needed)."""
    period = p.pendulum_period
    if opt.hold is not None and opt.hold < 2 * period:
        raise ProblemError(
            "optimal.hold",
            f"is {opt.hold:g} s; must cover at least two pendulum periods "
            f"(2 x 2 pi sqrt(u0/g) = {2 * period:.4g} s)",
        )
    if opt.free_final_time and opt.min_final_time >= opt.final_time:
        raise ProblemError(
            "optimal.min_final_time",
            f"is {opt.min_final_time:g} s; must be below final_time = {opt.final_time:g} s",
        )
    if opt.kind in ("braking", "cycle") and opt.target.slew_angle is None:
        raise ProblemError(
            "optimal.target.slew_angle", f"missing (needed for kind '{opt.kind}') [rad]"
        )
    if opt.kind == "cycle" and p.initial.state == "steady":
        raise ProblemError(
            "initial.state", "is 'steady'; a rest-to-rest cycle (optimal.kind) starts at rest"
        )
    if opt.kind == "braking" and p.initial.state != "steady":
        raise ProblemError(
            "initial.state",
            f"is {p.initial.state!r}; braking (optimal.kind) starts from 'steady'",
        )
    if opt.kind == "braking" and p.model.resistance == "constant":
        raise ProblemError(
            "model.resistance",
            "is 'constant'; a crane braked to rest (optimal.kind 'braking') needs "
            "'smooth_sign' (a constant -M0 would keep turning the column backwards at rest)",
        )
    if opt.kind in ("startup", "braking"):
        for name in ("slew", "hoist"):
            f_n = getattr(p.motors, name).f_n
            if opt.limits.frequency_max < f_n:
                raise ProblemError(
                    "optimal.limits.frequency_max",
                    f"is {opt.limits.frequency_max:g} Hz; kind '{opt.kind}' runs at the rated "
                    f"frequency motors.{name}.f_n = {f_n:g} Hz, so it must be >= that",
                )
    if opt.collocation.degree > 9:
        raise ProblemError(
            "optimal.collocation.degree",
            f"is {opt.collocation.degree:g}; CasADi's collocation points exist for degrees 1 to 9",
        )
    for key, value in opt.ipopt.items():
        where = f"optimal.ipopt.{key}"
        if not isinstance(key, str):
            raise ProblemError(where, "an IPOPT option name must be text")
        if isinstance(value, float) and not math.isfinite(value):
            raise ProblemError(where, f"is {value}; expected a finite number")
        if not isinstance(value, (str, int, float)):
            raise ProblemError(where, f"is {_describe(value)}; expected text or a number")


def _check_initial_state(p: Problem) -> None:
    """The initial state must exist and lie in the model's domain.

    'paper' is explicit (checked by :func:`_check_physics`). 'static' and 'steady' are
    equilibria the model must have: they are found by Newton's method on the model's own
    accelerations (CasADi, built once per process and cached).
    """
    if p.initial.state == "paper":
        return
    import numpy as np

    from . import equilibrium
    from .model import build_model, parameter_vector

    model = build_model(p.model)
    params = parameter_vector(p)
    u0 = p.initial.u0
    if p.initial.state == "static":
        try:
            st = equilibrium.rest(model, params, u0)
        except (ProblemError, RuntimeError) as exc:
            raise ProblemError(
                "initial.state", f"is 'static', but this crane has no rest state: {exc}"
            ) from None
        if not np.all(np.isfinite(st.x)):
            raise ProblemError("initial.state", "is 'static'; the rest state is not finite")
        return
    slew, hoist, c = p.motors.slew, p.motors.hoist, p.crane
    what = (
        "is 'steady', but no steady slewing with steady lowering at the rated frequencies was "
        "found for this crane"
    )
    try:
        st = equilibrium.steady_motion(model, params, u0, [slew.f_n, hoist.f_n])
    except (ProblemError, RuntimeError) as exc:
        raise ProblemError("initial.state", f"{what}: {_last_line(str(exc))}") from None
    x = st.x
    if not np.all(np.isfinite(x)):
        raise ProblemError("initial.state", f"{what} (Newton's method gave a non-finite state)")
    if x[4] <= 0:
        raise ProblemError(
            "initial.state",
            f"{what}: the only solution found has the load radius x = {x[4]:.4g} m <= 0 "
            f"(crane.z = {c.z:g} m)",
        )
    for k, (name, m, speed) in enumerate(
        (("slew", slew, st.slew_speed), ("hoist", hoist, c.n * st.lowering_speed / c.r))
    ):
        slip = m.omega_0 - m.i * speed
        crit = m.s_cr * m.omega_0
        if not abs(slip) < crit:
            raise ProblemError(
                "initial.state",
                f"{what}: the solution found runs motor {k + 1} (motors.{name}) at slip speed "
                f"{slip:.4g} rad/s, beyond its critical slip speed {crit:.4g} rad/s (the "
                "unstable branch of the Kloss curve)",
            )


def _last_line(text: str) -> str:
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    return lines[-1] if lines else text


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = 60
_REPR.maxlevel = 3


def _describe(value: Any) -> str:
    return "empty" if value is None else f"{_REPR.repr(value)} ({type(value).__name__})"


def _expected(f: dataclasses.Field, hint: Any) -> str:
    unit = f.metadata.get("unit")
    doc = f.metadata.get("doc", "")
    if unit:
        return f"{doc} [{unit}]"
    if dataclasses.is_dataclass(hint):
        return "a section"
    return doc or "a value"
