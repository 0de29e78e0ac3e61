"""The real-time iteration against acados' SQP_RTI on the same OCP, step by step.

    python -m benchmarks.acados_peer --acados DIR [problems/mpc_rti_gust.yaml] [--set K=V]

``DIR`` is a folder that the optional peer was installed into on its own (it ships its own
CasADi, which must not replace the project's)::

    pip install --no-deps --target DIR comma-deps-acados

Two processes, one run:

1. this one (the project's CasADi) runs the scenario's closed loop with the project's RTI
   (``realtime`` off) and records, per sample, the controller's parameters and the estimate
   it fed back from, the RTI's feedback time (the QP) and preparation time (shift and
   linearisation);
2. a second one, started with only ``DIR/acados`` on the path (a folder holding a link to
   it), acados' environment variables set and its libraries on ``LD_LIBRARY_PATH`` (never in
   the process whose CasADi loads its own HPIPM: the two libhpipm collide), builds the same
   OCP for acados from the project's own statement (:func:`cranectl.optimal.receding.
   build_horizon_ocp`, the real-time MPC's: the control model, the horizon, the weights;
   scaled as the project scales it; the same RK4 step as the dynamics, the same RK4-quadrature
   least-squares residuals, the same soft path rows and bounds, HPIPM in robust mode at the
   same tolerances without condensing) and replays the recorded sequence: per sample the
   shift, the parameters and the preparation phase (untimed for the ratio), then the feedback
   phase from the recorded estimate, timed.

It prints both distributions side by side and ``RTI/acados median step ratio X`` (feedback
phases: the step the controller waits for). acados generates and compiles C code into a
scratch folder (deleted afterwards); nothing of it enters the repository. The machine is
shared: the ratio, measured in one run, is the result, not the absolute times.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = "problems/mpc_rti_gust.yaml"


def _record(problem_path: str, sets: list[str], out: Path) -> dict:
    """Run the project's RTI closed loop; save what acados must replay (``out``, npz)."""
    from cranectl.control import loop as closed
    from cranectl.control.reference import hold_reference, operator_reference
    from cranectl.problem import bind, load_problem

    problem = load_problem(problem_path, ["mpc.solver=rti", *sets])
    if problem.mpc.track == "optimal":
        raise SystemExit("acados_peer: use a hold or operator scenario (no open-loop solve)")
    setup = bind(problem)
    captured, rec = {}, {"P": [], "X": [], "prep": []}
    build = closed.build_controller

    def recording(*args, **kwargs):
        ctrl = build(*args, **kwargs)
        parameters = ctrl.parameters

        def recorded(t, est):
            P = parameters(t, est)
            rec["P"].append(P)
            return P

        ctrl.parameters = recorded
        step = ctrl.step

        def stepped(t, est):
            if not rec["X"]:  # the iterate the first feedback starts from
                rec["w0"] = ctrl.rti.w.copy()
            rec["X"].append(np.append(est.X, 0.0))
            return step(t, est)

        ctrl.step = stepped
        captured["ctrl"] = ctrl
        return ctrl

    closed.build_controller = recording
    try:
        ref = (
            operator_reference(problem.mpc.operator, problem.mpc.t_end)
            if problem.mpc.track == "operator"
            else hold_reference(setup.model, setup.X_init)
        )
        loop = closed.run_closed_loop(setup, ref, realtime=False)
    finally:
        closed.build_controller = build
    ctrl = captured["ctrl"]
    # The parameters of each feedback are those of the preparation before it.
    P_fb = np.array(rec["P"][-(len(rec["X"]) + 1) : -1])
    feedback = np.array([r.solve_time_s for r in loop.steps])
    np.savez(out, P=P_fb, X=np.array(rec["X"]), w0=rec["w0"], feedback=feedback,
             prep=loop.preparation_s)  # fmt: skip
    return {"problem": problem.name, "N": ctrl.layout.N, "steps": len(loop.steps),
            "fallbacks": sum(r.fallback for r in loop.steps)}  # fmt: skip


def _acados_env(target: Path, scratch: Path) -> dict:
    """Environment of the acados process: only ``acados/`` on the path, its variables."""
    only = scratch / "path"
    only.mkdir()
    (only / "acados").symlink_to(target / "acados")
    install = target / "acados" / "install"
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), str(only)])
    env["ACADOS_SOURCE_DIR"] = str(install)
    env["ACADOS_PYTHON_INTERFACE_PATH"] = str(target / "acados" / "acados_template")
    env["TERA_PATH"] = str(install / "bin" / "t_renderer")
    env["LD_LIBRARY_PATH"] = os.pathsep.join([str(install / "lib"), env.get("LD_LIBRARY_PATH", "")])
    return env


def _replay(problem_path: str, sets: list[str], data: Path, scratch: Path) -> None:
    """(In the acados process.) Build the same OCP for acados, replay, print JSON times."""
    import dataclasses

    import casadi as ca
    from acados.acados_template import AcadosModel, AcadosOcp, AcadosOcpSolver

    from cranectl.optimal.horizon import horizon_of
    from cranectl.optimal.receding import build_horizon_ocp
    from cranectl.problem import bind, load_problem
    from cranectl.transcription.layout import Layout
    from cranectl.transcription.nlp import _path_bounds
    from cranectl.transcription.qp import HPIPM_INF
    from cranectl.transcription.statement import takes_xdot

    problem = load_problem(problem_path, ["mpc.solver=rti", *sets])
    lay = build_horizon_ocp(
        bind(problem, model="control"), problem.mpc, horizon_of(problem, problem.mpc), "rti",
        False, sway_reference=True,
    )  # fmt: skip
    # The initial-value embedding, as the RTI controller does: no initial rows.
    ocp, method = dataclasses.replace(lay.ocp, initial=None), lay.method
    lsq = lay.statement.least_squares
    layout = Layout(ocp, method, order="stages")
    nx, nu, N = layout.nx, layout.nu, layout.N
    sx, su = np.asarray(layout.sx), np.asarray(layout.su)
    x, u, p = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("p", lay.fields.size)
    X, U, h = x * sx, u * su, lay.h
    # One RK4 step per interval and the RK4 quadrature of the residuals: the project's
    # stage (transcription/rti_qp.py, stage_function), in the same scaled variables.
    f = ocp.dynamics
    k1 = f(X, U, p)
    k2 = f(X + h / 2 * k1, U, p)
    k3 = f(X + h / 2 * k2, U, p)
    k4 = f(X + h * k3, U, p)
    stages = (X, X + h / 2 * k1, X + h / 2 * k2, X + h * k3)
    weights = (1 / 6, 2 / 6, 2 / 6, 1 / 6)
    pairs = zip(weights, stages, strict=True)
    R = ca.vertcat(*(np.sqrt(c * h) * lsq.stage(s, U, p) for c, s in pairs))
    am = AcadosModel()
    am.name, am.x, am.u, am.p = "crane_rti", x, u, p
    am.disc_dyn_expr = (X + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)) / sx
    am.cost_y_expr, am.cost_y_expr_e = R, lsq.terminal(X, p)
    g_lb, g_ub = _path_bounds(ocp)
    # The path rows with the stage-start derivative where they read one (the torque rates),
    # as the project's stage does.
    xdot = [k1] if takes_xdot(ocp.path) else []
    am.con_h_expr = ocp.path(X, U, p, *xdot)
    ao = AcadosOcp()
    ao.model = am
    ao.dims.N = N
    ny, ny_e = R.numel(), am.cost_y_expr_e.numel()
    ao.cost.cost_type = ao.cost.cost_type_e = "NONLINEAR_LS"
    ao.cost.W, ao.cost.W_e = np.eye(ny), np.eye(ny_e)
    ao.cost.yref, ao.cost.yref_e = np.zeros(ny), np.zeros(ny_e)
    ao.constraints.lh = np.clip(g_lb, -HPIPM_INF, HPIPM_INF)
    ao.constraints.uh = np.clip(g_ub, -HPIPM_INF, HPIPM_INF)
    lbu, ubu = np.asarray(ocp.u_lb, float) / su, np.asarray(ocp.u_ub, float) / su
    ao.constraints.idxbu = np.arange(nu)
    ao.constraints.lbu, ao.constraints.ubu = (np.clip(v, -HPIPM_INF, HPIPM_INF) for v in (lbu, ubu))
    x_lb, x_ub = np.asarray(ocp.x_lb, float) / sx, np.asarray(ocp.x_ub, float) / sx
    bounded = np.nonzero(np.isfinite(x_lb) | np.isfinite(x_ub))[0]
    ao.constraints.idxbx = bounded
    ao.constraints.lbx = np.clip(x_lb[bounded], -HPIPM_INF, HPIPM_INF)
    ao.constraints.ubx = np.clip(x_ub[bounded], -HPIPM_INF, HPIPM_INF)
    ao.constraints.x0 = np.zeros(nx)
    ao.parameter_values = np.zeros(lay.fields.size)
    o = ao.solver_options
    o.tf = lay.horizon
    o.integrator_type = "DISCRETE"
    o.nlp_solver_type = "SQP_RTI"
    o.hessian_approx = "GAUSS_NEWTON"
    o.qp_solver = "PARTIAL_CONDENSING_HPIPM"
    o.qp_solver_cond_N = N  # no condensing: the project's QP has the full stage structure
    o.hpipm_mode = "ROBUST"
    o.qp_solver_iter_max = 100
    o.qp_solver_tol_stat = o.qp_solver_tol_eq = o.qp_solver_tol_ineq = 1e-8
    o.qp_solver_tol_comp = 1e-8
    o.print_level = 0
    ao.code_export_directory = str(scratch / "c_generated_code")
    start = time.perf_counter()
    solver = AcadosOcpSolver(ao, json_file=str(scratch / "acados_ocp.json"), verbose=False)
    build_s = time.perf_counter() - start
    rec = np.load(data)
    w = rec["w0"]
    ns = nx + nu
    Z = w[: ns * N].reshape(N, ns)
    for k in range(N):
        solver.set(k, "x", Z[k, :nx])
        solver.set(k, "u", Z[k, nx:])
    solver.set(N, "x", w[ns * N :])
    feedback, prep, failed = [], [], 0
    for k in range(rec["X"].shape[0]):
        if k:  # the shift: stage k takes stage k + 1's values (the last kept)
            xs = [solver.get(i, "x") for i in range(N + 1)]
            us = [solver.get(i, "u") for i in range(N)]
            for i in range(N):
                solver.set(i, "x", xs[i + 1])
                solver.set(i, "u", us[i + 1] if i + 1 < N else np.zeros(nu))
        for i in range(N + 1):
            solver.set(i, "p", rec["P"][k])
        solver.options_set("rti_phase", 1)
        t0 = time.perf_counter()
        solver.solve()
        prep.append(time.perf_counter() - t0)
        x0 = rec["X"][k] / sx
        solver.set(0, "lbx", x0)
        solver.set(0, "ubx", x0)
        solver.options_set("rti_phase", 2)
        t0 = time.perf_counter()
        status = solver.solve()
        feedback.append(time.perf_counter() - t0)
        failed += int(status not in (0, 2))
    print(json.dumps({"feedback": feedback, "prep": prep, "failed": failed, "build_s": build_s}))


def _row(name: str, v: np.ndarray) -> str:
    p50, p99 = np.percentile(v, [50, 99])
    return f"| {name} | {1e3 * p50:.2f} | {1e3 * p99:.2f} | {1e3 * v.max():.2f} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("problem", nargs="?", default=DEFAULT)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--acados", type=Path, help="the folder acados was installed into")
    parser.add_argument("--replay", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--scratch", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    if args.replay:
        _replay(args.problem, args.set, args.replay, args.scratch)
        return
    if args.acados is None or not (args.acados / "acados" / "acados_template").is_dir():
        raise SystemExit("acados_peer: --acados DIR (pip install --no-deps --target DIR "
                         "comma-deps-acados)")  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="acados_peer_") as tmp:
        scratch = Path(tmp)
        data = scratch / "sequence.npz"
        info = _record(args.problem, args.set, data)
        cmd = [sys.executable, "-m", "benchmarks.acados_peer", args.problem, "--replay",
               str(data), "--scratch", str(scratch)] + [f"--set={s}" for s in args.set]  # fmt: skip
        out = subprocess.run(cmd, env=_acados_env(args.acados.resolve(), scratch), cwd=ROOT,
                             capture_output=True, text=True, check=False)  # fmt: skip
        if out.returncode:
            raise SystemExit(f"acados_peer: the acados process failed:\n{out.stderr[-3000:]}")
        peer = json.loads(out.stdout.strip().splitlines()[-1])
        rec = np.load(data)
        ours, theirs = rec["feedback"], np.array(peer["feedback"])
        print(
            f"# {info['problem']}: N = {info['N']}, {info['steps']} samples "
              f"({info['fallbacks']} fallbacks in the RTI run, {peer['failed']} failed acados "
              f"QPs); load {os.getloadavg()[0]:.1f}; acados build {peer['build_s']:.1f} s"
        )  # fmt: skip
        print("| phase [ms] | median | p99 | max |\n|---|---|---|---|")
        print(_row("RTI feedback (HPIPM via CasADi)", ours))
        print(_row("acados SQP_RTI feedback", theirs))
        print(_row("RTI preparation", rec["prep"]))
        print(_row("acados preparation", np.array(peer["prep"])))
        ratio = np.median(ours) / np.median(theirs)
        print(f"RTI/acados median step ratio {ratio:.2f}")


if __name__ == "__main__":
    main()
