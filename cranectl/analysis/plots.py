"""Report figures in the layout of the paper's Figs. 2-8, plus a start-up-time trade-off plot.

Figures are built with :class:`matplotlib.figure.Figure` on a
:class:`~matplotlib.backends.backend_agg.FigureCanvasAgg` directly, never through
``pyplot``: importing this module selects no backend and touches no global state, and it
works without a display.

Every figure is declared in :data:`FIGURES` (file name, title, panels); :func:`build_figures`
turns the table into Figure objects and :func:`render_png` renders them as 150 dpi PNGs
(the CLI publishes them atomically with the other outputs).
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..simulation.strategies import colours as strategy_colours
from ..simulation.trajectory import Trajectory

#: Resolution of the written PNGs.
DPI = 150

#: Registered strategies have their registry's colour (:mod:`cranectl.simulation.strategies`),
#: the same in every figure of every run; other labels take :data:`_FALLBACK_COLOURS` in order.
_FALLBACK_COLOURS = (
    "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray",
)  # fmt: skip
_SINGLE_COLOUR = "black"

_KILO = 1e-3  # N m -> kN m, W -> kW


class Panel(NamedTuple):
    """One axes of a figure: a signal of a :class:`Trajectory` against time.

    Attributes
    ----------
    signal : str
        Name in :attr:`Trajectory.signals`.
    title : str
        What the panel shows (printed after the panel letter).
    ylabel : str
        Axis label, with the unit of the *plotted* values.
    scale : float
        Factor from the SI signal to the plotted values (``1e-3`` for kN m or kW).
    """

    signal: str
    title: str
    ylabel: str
    scale: float = 1.0


class FigureSpec(NamedTuple):
    """One figure: its file name (without ``.png``), title, panels and grid columns."""

    name: str
    title: str
    panels: tuple[Panel, ...]
    ncols: int = 1


#: The figures of :func:`build_figures`, in order.
FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec("fig2_drive_speeds", "Angular speeds of the drives", (
        Panel("alpha_dot", "slewing drive", r"$\dot\alpha$ [rad/s]"),
        Panel("beta_dot", "hoisting drum", r"$\dot\beta$ [rad/s]"),
    )),
    FigureSpec("fig3_drive_accelerations", "Angular accelerations of the drives", (
        Panel("alpha_ddot", "slewing drive", r"$\ddot\alpha$ [rad/s$^2$]"),
        Panel("beta_ddot", "hoisting drum", r"$\ddot\beta$ [rad/s$^2$]"),
    )),
    FigureSpec("fig4_column", "Slewing column (crane's slewing part)", (
        Panel("phi_dot", "angular speed", r"$\dot\varphi$ [rad/s]"),
        Panel("phi_ddot", "angular acceleration", r"$\ddot\varphi$ [rad/s$^2$]"),
    )),
    FigureSpec("fig5_load_radial", "Radial motion of the load", (
        Panel("x_dot", "radial velocity", r"$\dot x$ [m/s]"),
        Panel("x_ddot", "radial acceleration", r"$\ddot x$ [m/s$^2$]"),
    )),
    FigureSpec("fig6_rope_deviation", "Deviation of the rope from the vertical", (
        Panel("nu", "deviation angle", r"$\nu$ [rad]"),
        Panel("nu_dot", "angular speed", r"$\dot\nu$ [rad/s]"),
        Panel("nu_ddot", "angular acceleration", r"$\ddot\nu$ [rad/s$^2$]"),
    )),
    FigureSpec("fig7_torques", "Torques in the slewing mechanism", (
        Panel("M1", "driving torque at the slewing axis", r"$M_1$ [kN$\cdot$m]", _KILO),
        Panel(
            "M_el1", r"elastic torque $C_1(\varphi-\alpha)$ on the drive",
            r"$M_{el1}$ [kN$\cdot$m]", _KILO,
        ),
    )),
    FigureSpec("fig8_power", "Power of the slewing drive", (
        Panel("P1", "slewing drive power", r"$P_1$ [kW]", _KILO),
    )),
    FigureSpec("commands", "Drive commands: supply frequencies and drive torques", (
        Panel("f1", "slewing supply frequency", r"$f_1$ [Hz]"),
        Panel("f2", "hoisting supply frequency", r"$f_2$ [Hz]"),
        Panel("M1", "slewing drive torque (column axis)", r"$M_1$ [kN$\cdot$m]", _KILO),
        Panel("M2", "hoisting drive torque (drum axis)", r"$M_2$ [kN$\cdot$m]", _KILO),
    ), ncols=2),
)  # fmt: skip


def label_colours(labels: Sequence[str]) -> dict[str, str]:
    """Colour for each label: fixed for known strategies, fallback palette in order otherwise.

    Parameters
    ----------
    labels
        Curve labels in plotting order.

    Returns
    -------
    dict
        ``label -> matplotlib colour``.
    """
    colours, registered = {}, strategy_colours()
    fallback = iter(_FALLBACK_COLOURS * (len(labels) // len(_FALLBACK_COLOURS) + 1))
    for label in labels:
        colours[label] = registered.get(label) or next(fallback)
    return colours


def _as_mapping(trajectories: Mapping[str, Trajectory] | Trajectory) -> dict[str, Trajectory]:
    if isinstance(trajectories, Trajectory):
        return {"": trajectories}
    if not trajectories:
        raise ValueError("no trajectories to plot")
    for label, tr in trajectories.items():
        if not isinstance(tr, Trajectory):
            raise TypeError(f"trajectory {label!r} is a {type(tr).__name__}, not a Trajectory")
    return dict(trajectories)


def _new_figure(nrows: int, ncols: int, height: float | None = None) -> tuple[Figure, np.ndarray]:
    fig = Figure(figsize=(6.4 * ncols, height or 1.0 + 2.4 * nrows))
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, sharex=True, squeeze=False)
    return fig, axes


def _mark_hold(ax, hold_start: float, t_end: float) -> None:
    ax.axvspan(hold_start, max(t_end, hold_start), color="0.92", zorder=0, label="_hold phase")
    ax.axvline(hold_start, color="0.3", linestyle="--", linewidth=1.0, label="_hold start")


#: A curve whose peak exceeds the others' by this factor is left off the y scale.
OFF_SCALE = 5.0


def _keep_others_legible(ax, ys: dict[str, np.ndarray], ylabel: str) -> None:
    """Scale the y axis to the other curves when one spikes far above them (the
    direct-on-line start's hoist torque and drum acceleration), and say so in the panel."""
    peaks = {label: float(np.nanmax(np.abs(y))) for label, y in ys.items()}
    if len(peaks) < 2:
        return
    top = max(peaks, key=peaks.get)
    rest = [y for label, y in ys.items() if label != top]
    others = max(peaks[label] for label in peaks if label != top)
    if not others > 0 or peaks[top] < OFF_SCALE * others:
        return
    lo, hi = min(float(np.nanmin(y)) for y in rest), max(float(np.nanmax(y)) for y in rest)
    margin = 0.15 * (hi - lo or abs(hi) or 1.0)
    ax.set_ylim(lo - margin, hi + margin)
    unit = ylabel[ylabel.rfind("[") + 1 : ylabel.rfind("]")] if "[" in ylabel else ""
    # Above the frame, right (the panel's title is left): never under the legend.
    note = f"{top}: off scale, peak {peaks[top]:.3g} {unit}"
    ax.set_title(note, loc="right", fontsize="x-small", color="0.3")


def _build_one(
    spec: FigureSpec,
    curves: dict[str, Trajectory],
    colours: dict[str, str],
    legend: bool,
    hold_start: float | None,
) -> Figure:
    nrows = -(-len(spec.panels) // spec.ncols)
    fig, axes = _new_figure(nrows, spec.ncols)
    t_start = min(float(tr.t[0]) for tr in curves.values())
    t_end = max(float(tr.t[-1]) for tr in curves.values())
    lettered = len(spec.panels) > 1
    for k, ax in enumerate(axes.flat):
        if k >= len(spec.panels):
            ax.set_visible(False)
            continue
        panel = spec.panels[k]
        if hold_start is not None:
            _mark_hold(ax, hold_start, t_end)
        ys = {}
        for label, tr in curves.items():
            if panel.signal not in tr.signals:
                raise KeyError(f"trajectory {label!r} has no signal {panel.signal!r}")
            ys[label] = y = np.asarray(tr[panel.signal], dtype=float) * panel.scale
            ax.plot(tr.t, y, color=colours[label], linewidth=1.2, label=label or "_nolegend_")
        _keep_others_legible(ax, ys, panel.ylabel)
        letter = f"({chr(ord('a') + k)}) " if lettered else ""
        ax.set_title(letter + panel.title, loc="left", fontsize="medium")
        ax.set_ylabel(panel.ylabel)
        ax.grid(True, linewidth=0.5, alpha=0.6)
        ax.set_xlim(t_start, t_end)
        # The last visible axes of each column carries the time label.
        if k + spec.ncols >= len(spec.panels):
            ax.set_xlabel("time $t$ [s]")
            ax.xaxis.set_tick_params(labelbottom=True)
    if legend:
        first = axes.flat[0]
        handles, labels = first.get_legend_handles_labels()
        if hold_start is not None:
            handles.append(first.patches[0])
            labels.append(f"hold from t = {hold_start:g} s")
        first.legend(handles, labels, loc="best", fontsize="small")
    fig.suptitle(spec.title)
    fig.tight_layout()
    return fig


def build_figures(
    trajectories: Mapping[str, Trajectory] | Trajectory,
    *,
    hold_start: float | None = None,
    names: Sequence[str] | None = None,
) -> dict[str, Figure]:
    """Build the figures of :data:`FIGURES` (or those in ``names``) without writing anything.

    Parameters
    ----------
    trajectories
        One trajectory (single black curves, no legend) or ``label -> trajectory`` (one
        curve per label, overlaid, with a legend in the first panel of each figure).
    hold_start
        Time [s] the hold phase starts; marked by a dashed line and a shaded band to the
        end of the plot. ``None``: no marking.

    Returns
    -------
    dict
        ``figure name -> Figure`` in the order of :data:`FIGURES`.

    Raises
    ------
    ValueError
        For an empty mapping.
    KeyError
        If a trajectory lacks a plotted signal.
    """
    curves = _as_mapping(trajectories)
    legend = not isinstance(trajectories, Trajectory)
    colours = label_colours(list(curves)) if legend else {"": _SINGLE_COLOUR}
    specs = [spec for spec in FIGURES if names is None or spec.name in names]
    return {spec.name: _build_one(spec, curves, colours, legend, hold_start) for spec in specs}


def render_png(fig: Figure) -> bytes:
    """The figure as PNG bytes at :data:`DPI`."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


def build_trade_off_figure(points: Sequence[Mapping]) -> Figure:
    """Plot peak elastic torque and residual sway against the start-up time, per strategy.

    Parameters
    ----------
    points
        One mapping per swept case with keys ``final_time_s`` [s], ``strategy`` (e.g.
        ``"optimal"``, ``"linear ramp"``), ``peak_elastic_torque_slew_Nm`` [N m] and
        ``residual_sway_rad`` [rad]. Order does not matter; points are sorted by time.

    Returns
    -------
    Figure

    Notes
    -----
    The sway axis is logarithmic: a residual sway of exactly 0 cannot be shown and is
    left out of the line.
    """
    if not points:
        raise ValueError("no sweep points to plot")
    strategies = list(dict.fromkeys(str(p["strategy"]) for p in points))
    colours = label_colours(strategies)
    fig, axes = _new_figure(1, 2, height=4.5)
    ax_torque, ax_sway = axes.flat
    for strategy in strategies:
        mine = sorted(
            (p for p in points if str(p["strategy"]) == strategy),
            key=lambda p: float(p["final_time_s"]),
        )
        t = np.array([float(p["final_time_s"]) for p in mine])
        torque = np.array([float(p["peak_elastic_torque_slew_Nm"]) for p in mine]) * _KILO
        sway = np.array([float(p["residual_sway_rad"]) for p in mine])
        style = dict(color=colours[strategy], marker="o", linewidth=1.2, label=strategy)
        ax_torque.plot(t, torque, **style)
        ax_sway.plot(t, np.where(sway > 0, sway, np.nan), **style)
    ax_torque.set_title(
        "(a) peak elastic torque in the slewing drive", loc="left", fontsize="medium"
    )
    ax_torque.set_ylabel(r"$\max|M_{el1}|$ [kN$\cdot$m]")
    ax_sway.set_title("(b) residual load sway", loc="left", fontsize="medium")
    ax_sway.set_ylabel("residual sway [rad]")
    ax_sway.set_yscale("log")
    for ax in axes.flat:
        ax.set_xlabel("start-up time $T$ [s]")
        ax.grid(True, linewidth=0.5, alpha=0.6)
        ax.xaxis.set_tick_params(labelbottom=True)
    ax_torque.legend(fontsize="small")
    fig.suptitle("Start-up time trade-off: transmission load vs. residual sway")
    fig.tight_layout()
    return fig


def build_front_figure(
    fronts: Mapping[str, Sequence[Mapping]], labels: Mapping[str, str]
) -> Figure:
    """Calm time (x) against peak slewing elastic torque (y), one curve per strategy.

    Parameters
    ----------
    fronts
        Strategy key -> points with ``calm_time_s`` [s], ``peak_elastic_torque_slew_Nm``
        [N m] and ``final_time_s`` [s] (a point that never calms is left out).
    labels
        Strategy key -> legend label.
    """
    fig, axes = _new_figure(1, 1, height=5.0)
    ax = axes[0, 0]
    colours = label_colours([labels[k] for k in fronts])
    for key, points in fronts.items():
        pts = sorted(
            (p for p in points if p.get("calm_time_s") is not None),
            key=lambda p: p["final_time_s"],
        )
        if not pts:
            continue
        x = [p["calm_time_s"] for p in pts]
        y = [p["peak_elastic_torque_slew_Nm"] * _KILO for p in pts]
        style = "-" if key == "optimal" else "--" if key.endswith("+sc") else ":"
        ax.plot(x, y, style, marker="o", color=colours[labels[key]], label=labels[key])
    ax.set_xlabel("calm time [s] (sway <= 1 mrad and speed settled from here on)")
    ax.set_ylabel("peak slewing elastic torque [kN m]")
    ax.set_title("Pareto fronts: lower left is better (one point per manoeuvre time)")
    ax.grid(True, alpha=0.3)
    # beside the axes, not over them: inside, the legend covered a point of a front
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    fig.set_size_inches(fig.get_size_inches()[0] + 3.0, fig.get_size_inches()[1])
    fig.tight_layout()
    return fig


def build_robustness_figure(data: Mapping[str, Mapping], labels: Mapping[str, str]) -> Figure:
    """The insensitivity plot: residual sway (log) against the parameter error, per strategy.

    ``data`` is ``robustness.json``: parameter -> strategy key -> curve with ``error``
    (fraction of the nominal value) and ``residual_sway_rad`` (None where not measured).
    """
    params = [p for p in ("rope_length", "mass", "critical_slip", "resistance") if p in data]
    fig = Figure(figsize=(6.4 * max(len(params), 1), 5.0))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, max(len(params), 1), squeeze=False)[0]
    for ax, param in zip(axes, params, strict=False):
        curves = data[param]
        colours = label_colours([labels[k] for k in curves])
        for key, curve in curves.items():
            x = [
                100 * e
                for e, v in zip(curve["error"], curve["residual_sway_rad"], strict=True)
                if v
            ]
            y = [v for v in curve["residual_sway_rad"] if v]
            style = "-" if "optimal" in key else "--" if key.endswith("+sc") else ":"
            ax.semilogy(x, y, style, marker=".", color=colours[labels[key]], label=labels[key])
        ax.axhline(1e-3, color="grey", lw=0.8)
        ax.set_xlabel(f"{param.replace('_', ' ')} error [% of nominal]")
        ax.set_ylabel("residual sway [rad]")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize="small", ncol=2)
    fig.suptitle("Commands designed on the nominal crane, run on cranes that differ")
    fig.tight_layout()
    return fig
