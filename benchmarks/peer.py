"""The start-up OCP written with rockit (PyPI ``rockit-meco``), on cranectl's own Functions.

Everything the NLP is made of comes from :func:`cranectl.optimal.build_crane_ocp`: the
dynamics, stage and terminal cost, path constraints, bounds, initial and terminal
conditions, scale factors, the parameter vector ``P`` and the initial guess. rockit only
does the transcription (its ``DirectCollocation``, Radau IIA, ``M = 1``) on the same grid.

What is the same
    * the state ``X = (x, f1, f2, peak)`` (15) with the time-invariant min-max variable
      ``peak`` as a state with zero derivative, the control ``w`` (2) piecewise constant
      (rockit's default ``order=0``);
    * collocation defects scaled like cranectl's, ``h (f - dx/dt) / x_scale`` (rockit's
      ``set_der(..., scale=x_scale / h)``), continuity rows scaled by ``x_scale``;
    * path constraints at every interval start and every collocation point (rockit
      ``grid='control', include_last=False`` plus ``grid='integrator_roots'``); the same
      for the finite state bounds; control bounds once per interval;
    * the cost integral with the collocation quadrature (rockit's ``integral``, grid 'inf',
      weights ``B_j``) plus the terminal cost; ``P`` is an NLP parameter in both;
    * the same starting point: states interpolated linearly from the guess on the grid
      (a linear interpolant of ``ocp.t``), controls per interval;
    * the same IPOPT options (cranectl's ``DEFAULT_IPOPT_OPTIONS``: ``mu_init 1e-3``,
      MUMPS with AMD ordering and without its own scaling; ``tol 1e-8``, ``max_iter
      1000``, silent).

What differs
    * simple bounds: cranectl passes the state and control bounds to IPOPT as variable
      bounds; rockit states them as constraint rows. ``detect_simple_bounds`` (a CasADi
      ``nlpsol`` option) turns them back into bounds; it is on by default here
      (``simple_bounds=False`` to see rockit's own formulation).
    * rockit builds its NLP from MX expressions with ``Opti`` (one graph per interval);
      cranectl maps one SX interval Function over the grid. rockit is run with
      ``expand=True`` (its MX graph expanded to SX before IPOPT): without it the IPOPT
      solve at N = 25 took 23 s instead of ~1.3 s, so the default would be unfair to it.
    * dynamics: rockit's ``set_der`` needs ``Ẋ`` explicitly, so rockit gets the explicit
      statement ``build_crane_ocp(problem, implicit=False)`` (``Ẋ = model.f``, the
      symbolic ``M⁻¹``), while cranectl's default is the mass-matrix form ``E Ẋ = F``
      with its own defect scaling. Same problem, same optimum, different NLP rows; the
      path and terminal Functions' ``Ẋ`` input receives ``model.f`` everywhere in rockit,
      the collocation polynomial's slope at the collocation points in cranectl (equal at
      any feasible point).
    * continuity: rockit keeps each interval's last collocation state as a variable tied
      to the next grid state by continuity rows; cranectl's Radau transcription uses the
      grid state itself there (the same NLP with those substituted out).
    * path rows: rockit enforces every path row at every interval start; cranectl's
      Radau transcription repeats there only the rows that depend on the control or
      ``Ẋ`` (the others hold already at the previous interval's last point, the same
      state). Same feasible set, rockit has about 5 more rows per interval.
"""

from __future__ import annotations

import inspect
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from cranectl.optimal import CraneOCP, build_crane_ocp
from cranectl.problem import Problem, bind
from cranectl.transcription import DEFAULT_IPOPT_OPTIONS


@dataclass
class RockitResult:
    """Outcome of one cold rockit solve."""

    build_time_s: float  # statement + transcription + nlpsol construction
    solve_time_s: float  # IPOPT wall time (t_wall_total)
    total_time_s: float  # wall time from the problem to the solution
    iterations: int
    cost: float
    success: bool
    t_grid: np.ndarray
    x_grid: np.ndarray  # (15, N + 1)
    u: np.ndarray  # (2, N)


def available() -> bool:
    try:
        import rockit  # noqa: F401
    except ImportError:
        return False
    return True


def solve_with_rockit(
    problem: Problem,
    *,
    ipopt: dict | None = None,
    simple_bounds: bool = True,
    expand: bool = True,
) -> RockitResult:
    """State ``problem``'s OCP in rockit and solve it cold; times include the statement."""
    import rockit

    start = time.perf_counter()
    cocp = explicit_statement(problem)
    o, meth = cocp.ocp, cocp.method
    numbers = _numbers(cocp, problem)
    if o.free_time:
        raise NotImplementedError("the peer benchmark states the fixed-final-time start-up")
    N, T = meth.N, float(o.T)
    h = T / N
    sx = np.asarray(o.x_scale, float).reshape(-1, 1)
    su = np.asarray(o.u_scale, float).reshape(-1, 1)

    ocp = rockit.Ocp(t0=0.0, T=T)
    X = ocp.state(o.nx, scale=sx)
    w = ocp.control(o.nu, scale=su)
    P = ocp.parameter(o.n_p)
    ocp.set_value(P, numbers.parameters)
    xdot = _state_derivative(o)(X, w, P)
    ocp.set_der(X, xdot, scale=sx / h)

    ocp.add_objective(ocp.integral(o.stage_cost(X, w, P)))
    ocp.add_objective(ocp.at_tf(o.terminal_cost(X, P, T)))

    g = o.path(X, w, P, *_xdot_arg(o.path, xdot))
    g_lb, g_ub = np.asarray(o.path_lb, float), np.asarray(o.path_ub, float)
    for grid, kw in (("control", {"include_last": False}), ("integrator_roots", {})):
        _bounded(ocp, g, g_lb, g_ub, np.ones_like(g_lb), grid, **kw)
        _bounded(ocp, X, np.asarray(o.x_lb, float), np.asarray(o.x_ub, float), sx, grid, **kw)
    _bounded(
        ocp,
        w,
        np.asarray(o.u_lb, float),
        np.asarray(o.u_ub, float),
        su,
        "control",
        include_last=False,
    )

    h0 = o.initial(ocp.at_t0(X), P)
    ocp.subject_to(h0 == 0)
    hf = ocp.at_tf(o.terminal(X, w, P, *_xdot_arg(o.terminal, xdot)))
    t_lb, t_ub = np.asarray(o.terminal_lb, float), np.asarray(o.terminal_ub, float)
    eq = t_lb == t_ub
    if eq.all():
        ocp.subject_to(hf - t_lb == 0)
    else:
        raise NotImplementedError("terminal inequalities are not needed for the start-up")

    guess = numbers.guess
    t_grid = np.linspace(0.0, T, N + 1)
    interp = ca.interpolant("guess_x", "linear", [t_grid], np.asarray(guess.x).T.ravel())
    ocp.set_initial(X, interp(ocp.t))
    ocp.set_initial(w, np.asarray(guess.u, float))

    options = {**DEFAULT_IPOPT_OPTIONS, "max_iter": 1000, "tol": 1e-8, **cocp.settings.ipopt}
    options.update({"print_level": 0, "sb": "yes"})
    solver_opts = {"ipopt": options, "print_time": False, "record_time": True, "expand": expand}
    if simple_bounds:
        solver_opts["detect_simple_bounds"] = True
    ocp.solver("ipopt", solver_opts)
    ocp.method(rockit.DirectCollocation(N=N, M=1, degree=meth.degree, scheme=meth.scheme))

    sol = ocp.solve()
    total = time.perf_counter() - start
    stats = sol.stats
    stats = stats() if callable(stats) else stats
    ipopt_wall = float(stats.get("t_wall_total", np.nan))
    _, x_grid = sol.sample(X, grid="control")
    _, u = sol.sample(w, grid="control")
    cost = float(sol.value(ocp.objective))
    return RockitResult(
        build_time_s=total - ipopt_wall,
        solve_time_s=ipopt_wall,
        total_time_s=total,
        iterations=int(stats.get("iter_count", -1)),
        cost=cost,
        success=bool(stats.get("success", False)),
        t_grid=t_grid,
        x_grid=np.asarray(x_grid, float).T,
        u=np.asarray(u, float).T[:, :N],
    )


def _numbers(cocp: CraneOCP, problem: Problem):
    """The crane's ``P`` and guess: :meth:`CraneOCP.numbers` (older trees bundled them)."""
    if hasattr(cocp, "numbers"):
        return cocp.numbers(bind(problem))
    return cocp


def explicit_statement(problem: Problem) -> CraneOCP:
    """cranectl's statement with explicit dynamics ``Ẋ = F(X, w, P)`` if it can give one.

    rockit's ``set_der`` takes ``Ẋ`` itself; cranectl may state the dynamics in
    mass-matrix form ``E Ẋ = F`` (``build_crane_ocp(problem, implicit=True)``), which rockit
    has no way to express other than as a DAE with extra algebraic variables.
    """
    if "implicit" in inspect.signature(build_crane_ocp).parameters:
        return build_crane_ocp(bind(problem), implicit=False)
    return build_crane_ocp(bind(problem))


def _state_derivative(o) -> ca.Function:
    """``(X, w, P) -> Ẋ``: the dynamics, or ``E⁻¹ F`` (symbolic solve) for a mass matrix."""
    mass = getattr(o, "mass", None)
    if mass is None:
        return o.dynamics
    X, w, P = ca.SX.sym("X", o.nx), ca.SX.sym("w", o.nu), ca.SX.sym("P", o.n_p)
    xdot = ca.solve(mass(X, w, P), o.dynamics(X, w, P))
    return ca.Function("xdot", [X, w, P], [xdot])


def _xdot_arg(fun: ca.Function, xdot) -> list:
    """cranectl's path/terminal Functions may take ``Ẋ`` as a fourth input."""
    return [xdot] if fun.n_in() == 4 else []


def _bounded(ocp, expr, lb, ub, scale, grid, **kw) -> None:
    """``lb <= expr <= ub`` row by row, skipping infinite sides, on ``grid``."""
    for i in range(expr.numel()):
        s = float(np.ravel(scale)[i])
        # Scaled by hand: rockit's scale= on inequalities prints every row (rockit 0.6.7).
        lo, hi, e = lb[i] / s, ub[i] / s, expr[i] / s
        if np.isfinite(lo) and np.isfinite(hi):
            ocp.subject_to((lo <= (e <= hi)), grid=grid, **kw)
        elif np.isfinite(lo):
            ocp.subject_to(e >= lo, grid=grid, **kw)
        elif np.isfinite(hi):
            ocp.subject_to(e <= hi, grid=grid, **kw)
