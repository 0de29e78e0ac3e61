r"""What slewing and hoisting can do against a gust: the best command with the gust known.

    python -m benchmarks.sidewind_authority [problems/mpc_sidewind.yaml] [--act-from T]
        [--hoist free|fixed] [--speed-tol 0.01] [--oracle | --model-check] [--set KEY=VALUE ...]

**Bound.** The converter references ``f(t)`` that minimise the largest sway about the
plant's steady motion over the metric's window (the run's last third, references held
there), knowing the plant's wind in advance (perfect preview): on the control model
(multiple shooting, RK4, the sample time as interval), the references' rates bounded by
``limits.frequency_rate`` and frozen before ``--act-from`` (e.g. the gust's end: what is
left to do about the swing the gust left), the hoist's too with ``--hoist fixed``; the final
steady motion's column speed within ``--speed-tol`` of the one asked,

.. math:: \min_{f}\ \max_{t \ge t_h} \|(\nu_r, \nu_t)(t) - (\nu_r, \nu_t)_{ss}(f(t_{end}))\|.

The optimum ``f(t)`` is then re-simulated on the full plant (:func:`cranectl.studies.mpc.
open_loop`) and measured as ``cranectl mpc`` measures (``plant_steady``, the window's
largest tangential / radial / total deviation).

**Oracle** (``--oracle``): the scenario's real-time closed loop with the true current
wind force in place of the estimate (held over the horizon as the estimate is): the part
of the residual that the estimator's lag costs, against the part that not knowing the
gust's future costs.

**Model check** (``--model-check``): the references held, the control model's sway response
to the wind (its own start subtracted) against the full plant's (about its steady motion):
a reduction error in the radial coupling would make the MPC blind to it.
"""

from __future__ import annotations

import argparse
import dataclasses
import warnings

import casadi as ca
import numpy as np

from cranectl.analysis.metrics import sway_components
from cranectl.control import rti_mpc
from cranectl.control.loop import make_plant, run_closed_loop
from cranectl.control.reference import hold_reference
from cranectl.model.reduced import build_reduced_model
from cranectl.problem import bind, load_problem
from cranectl.simulation.plant import plant_problem, steady_wind, wind_disturbance
from cranectl.studies.mpc import open_loop, plant_steady


def window_sway(tr, hold_from: float) -> tuple[float, float, float]:
    """Largest tangential, radial and total deviation [rad] from ``tr.steady`` for t ≥ hold_from."""
    dr, dt = sway_components(tr)
    h = tr.t >= hold_from - 1e-9
    return (
        float(np.max(np.abs(dt[h]))),
        float(np.max(np.abs(dr[h]))),
        float(np.max(np.hypot(dr, dt)[h])),
    )


def control_plant(problem):
    """The control model on the plant's crane from the plant's settled start, one sample
    ``(x, f, w, d) -> (x⁺, f⁺)`` (RK4, two steps, the wind at the stages' times)."""
    settings, true = problem.mpc, bind(plant_problem(problem))
    m = build_reduced_model(problem.model)
    p, f0 = np.asarray(true.p, float), np.asarray(true.f0, float)
    _, x_full0 = make_plant(problem, int(settings.substeps), true)
    x0 = np.array(m.from_full(x_full0, p)).ravel()
    wind = wind_disturbance(problem.plant.wind)
    h, ns = settings.sample_time, 2
    X, F, W = ca.SX.sym("x", m.nx), ca.SX.sym("f", 2), ca.SX.sym("w", 2)
    D = ca.SX.sym("d", m.nd, 2 * ns + 1)
    x, f, dt = X, F, h / ns
    for j in range(ns):
        k1 = m.f_disturbed(x, f, p, D[:, 2 * j])
        k2 = m.f_disturbed(x + dt / 2 * k1, f + dt / 2 * W, p, D[:, 2 * j + 1])
        k3 = m.f_disturbed(x + dt / 2 * k2, f + dt / 2 * W, p, D[:, 2 * j + 1])
        k4 = m.f_disturbed(x + dt * k3, f + dt * W, p, D[:, 2 * j + 2])
        x, f = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), f + dt * W
    step = ca.Function("step", [X, F, W, D], [x, f])

    def d_of(k):
        return np.column_stack([wind(k * h + i * dt / 2)[:, 0] for i in range(2 * ns + 1)])

    return m, p, x0, f0, step, d_of


def model_check(problem) -> float:
    """Largest difference [rad] between the control model's and the full plant's sway
    response (about their start) to the wind, references held."""
    m, p, x, f0, step, d_of = control_plant(problem)
    N = int(round(problem.mpc.t_end / problem.mpc.sample_time))
    sway = []
    for k in range(N + 1):
        out = m.output(m.outputs(x, f0, p))
        sway.append([float(out.nu_r), float(out.nu_t)])
        x = np.array(step(x, f0, np.zeros(2), d_of(k))[0]).ravel()
    sway = np.array(sway) - sway[0]
    tr = plant_steady(open_loop(problem, lambda t: np.tile(f0[:, None], (1, np.size(t)))),
                      problem, bind(plant_problem(problem)))  # fmt: skip
    t = np.arange(N + 1) * problem.mpc.sample_time
    full = np.column_stack([np.interp(t, tr.t, c) for c in sway_components(tr)])
    return float(np.max(np.abs(sway - full)))


def bound(problem, act_from: float, hoist: str, speed_tol: float):
    """``(t, f)``: the optimal references of the module docstring on the sample grid."""
    m, p, x0, f0, step, d_of = control_plant(problem)
    settings = problem.mpc
    h, N = settings.sample_time, int(round(settings.t_end / settings.sample_time))
    hold_from, w_max = 2 * settings.t_end / 3, problem.optimal.limits.frequency_rate
    opti = ca.Opti()
    Xs, Fs, Ws = opti.variable(m.nx, N + 1), opti.variable(2, N + 1), opti.variable(2, N)
    opti.subject_to(Xs[:, 0] == x0)
    opti.subject_to(Fs[:, 0] == f0)
    guess = x0.copy()
    for k in range(N):
        dk = d_of(k)
        x_next, f_next = step(Xs[:, k], Fs[:, k], Ws[:, k], dk)
        opti.subject_to(Xs[:, k + 1] == x_next)
        opti.subject_to(Fs[:, k + 1] == f_next)
        if k * h < act_from - 1e-9 or k * h >= hold_from - 1e-9:
            opti.subject_to(Ws[:, k] == 0)
        elif hoist == "fixed":
            opti.subject_to(Ws[1, k] == 0)
        opti.set_initial(Xs[:, k], guess)
        guess = np.array(step(guess, f0, np.zeros(2), dk)[0]).ravel()
    opti.set_initial(Xs[:, N], guess)
    opti.set_initial(Fs, np.tile(f0[:, None], (1, N + 1)))
    opti.subject_to(opti.bounded(-w_max, ca.vec(Ws), w_max))
    opti.subject_to(opti.bounded(0, ca.vec(Fs), problem.optimal.limits.frequency_max))
    # The steady motion at the final references under the steady wind: (α−φ, ψ−φ, x, Ω).
    s = opti.variable(4)
    xs = m.states.vertcat({"alpha": s[0], "phi": 0, "psi": s[1], "x": s[2], "u": Xs[4, N],
                           "phi_dot": s[3], "psi_dot": s[3], "x_dot": 0})  # fmt: skip
    xd = m.state(m.f_disturbed(xs, Fs[:, N], p, steady_wind(problem.plant.wind)))
    opti.subject_to(ca.vertcat(xd.alpha - s[3], xd.phi_dot, xd.psi_dot, xd.x_dot) == 0)
    setup = bind(problem)
    asked = float(hold_reference(setup.model, setup.X_init).values[0, 0])
    opti.subject_to(opti.bounded(asked * (1 - speed_tol), s[3], asked * (1 + speed_tol)))
    ps = m.params(p)
    opti.set_initial(s, [float(ps.M0 / ps.C1), 0.0, float(m.state(x0).x), asked])
    ys = m.output(m.outputs(xs, Fs[:, N], p))
    z, J = opti.variable(), 0
    for k in range(N + 1):
        if k * h >= hold_from - 1e-9:
            yk = m.output(m.outputs(Xs[:, k], Fs[:, k], p))
            e2 = (yk.nu_r - ys.nu_r) ** 2 + (yk.nu_t - ys.nu_t) ** 2
            opti.subject_to(e2 <= z)
            J += e2
    opti.minimize(1e6 * z + 1e4 * J / N + 1e-6 * ca.sumsqr(Ws))
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "max_iter": 3000, "tol": 1e-10})
    sol = opti.solve()
    return np.arange(N + 1) * h, np.atleast_2d(sol.value(Fs)), sol.stats()["return_status"]


def oracle(problem) -> tuple[float, float, float]:
    """The closed loop's window sway with the true current wind in place of the estimate."""
    wind = wind_disturbance(problem.plant.wind)
    parameters = rti_mpc.RtiController.parameters

    def told(self, t, est):
        return parameters(self, t, dataclasses.replace(est, d=wind(t)[:, 0]))

    rti_mpc.RtiController.parameters = told
    try:
        setup = bind(problem)
        loop = run_closed_loop(setup, hold_reference(setup.model, setup.X_init), realtime=False)
    finally:
        rti_mpc.RtiController.parameters = parameters
    tr = plant_steady(loop.trajectory, problem, bind(plant_problem(problem)))
    return window_sway(tr, 2 * problem.mpc.t_end / 3)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("problem", nargs="?", default="problems/mpc_sidewind.yaml")
    parser.add_argument("--act-from", type=float, default=0.0, help="controls frozen before [s]")
    parser.add_argument("--hoist", choices=("free", "fixed"), default="free")
    parser.add_argument("--speed-tol", type=float, default=0.01)
    parser.add_argument("--oracle", action="store_true", help="the closed loop told the wind")
    parser.add_argument(
        "--model-check",
        action="store_true",
        help="the control model's sway response to the wind against the plant's",
    )
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    problem = load_problem(args.problem, ["mpc.compile=false", *args.set])
    if args.model_check:
        diff = model_check(problem)
        print(
            f"{problem.name}: references held, the control model's sway response to the "
            f"wind differs from the full plant's by at most {1e3 * diff:.4f} mrad"
        )
        return
    if args.oracle:
        tan, rad, tot = oracle(problem)
        print(f"{problem.name}: closed loop told the true wind: tangential {1e3 * tan:.3f} / "
              f"radial {1e3 * rad:.3f} / total {1e3 * tot:.3f} mrad")  # fmt: skip
        return
    t, f, status = bound(problem, args.act_from, args.hoist, args.speed_tol)
    tr = open_loop(problem, lambda tt: np.vstack([np.interp(tt, t, row) for row in f]))
    tr = plant_steady(tr, problem, bind(plant_problem(problem)))
    tan, rad, tot = window_sway(tr, 2 * problem.mpc.t_end / 3)
    print(f"{problem.name}: best command with the gust known, acting from {args.act_from:g} s, "
          f"hoist {args.hoist} ({status}): f1 {f[0].min():.2f}..{f[0].max():.2f} Hz, "
          f"f2 {f[1].min():.2f}..{f[1].max():.2f} Hz; on the full plant tangential "
          f"{1e3 * tan:.3f} / radial {1e3 * rad:.3f} / total {1e3 * tot:.3f} mrad")  # fmt: skip


if __name__ == "__main__":
    main()
