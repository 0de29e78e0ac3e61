"""Report figures: every file is written, overlays are labelled, writes are atomic."""

from __future__ import annotations

import os
import shutil
import warnings
from pathlib import Path

import pytest

from cranectl import io as cio
from cranectl.analysis import plots
from cranectl.problem import load_problem
from cranectl.simulation import Trajectory, simulate
from cranectl.simulation.strategies import colours as strategy_colours

PROBLEM = Path(__file__).resolve().parents[1] / "problems" / "paper_startup.yaml"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
EXPECTED_NAMES = [
    "fig2_drive_speeds",
    "fig3_drive_accelerations",
    "fig4_column",
    "fig5_load_radial",
    "fig6_rope_deviation",
    "fig7_torques",
    "fig8_power",
    "commands",
]


def _short(*overrides):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the paper's motor-data mismatch
        problem = load_problem(
            PROBLEM, overrides=["simulation.t_end=2", "simulation.dt=0.01", *overrides]
        )
    return simulate(problem)


def save_figures(trajectories, out_dir, *, prefix="", hold_start=None):
    """What the CLI does with the figures: render each, publish it atomically."""
    out_dir = Path(out_dir)
    figs = plots.build_figures(trajectories, hold_start=hold_start)
    return [
        cio.atomic_write_bytes(out_dir / f"{prefix}{name}.png", plots.render_png(fig))
        for name, fig in figs.items()
    ]


def trade_off_figure(points, out_path):
    """Render the trade-off figure and publish it atomically."""
    return cio.atomic_write_bytes(out_path, plots.render_png(plots.build_trade_off_figure(points)))


@pytest.fixture(scope="module")
def dol():
    return _short()


@pytest.fixture(scope="module")
def heavy():
    return _short("crane.m=4000")


@pytest.fixture(scope="module")
def single_figs(dol):
    return plots.build_figures(dol)


@pytest.fixture(scope="module")
def overlay_figs(dol, heavy):
    return plots.build_figures({"direct-on-line": dol, "optimal": heavy})


@pytest.fixture(scope="module")
def hold_figs(dol, heavy):
    return plots.build_figures({"linear ramp": dol, "optimal": heavy}, hold_start=1.25)


@pytest.fixture(scope="module")
def saved(dol, tmp_path_factory):
    """The figures of ``dol`` written once; tests that modify files work on copies."""
    out = tmp_path_factory.mktemp("saved") / "figs"  # created by save_figures
    return out, save_figures(dol, out)


@pytest.fixture
def earlier(saved, tmp_path, monkeypatch):
    """A folder holding earlier PNGs (path -> bytes); the next save builds two figures only.

    The failure tests do not depend on how many figures there are; fewer keep them fast.
    """
    monkeypatch.setattr(plots, "FIGURES", plots.FIGURES[2:4])
    src, written = saved
    dst = tmp_path / "out"
    shutil.copytree(src, dst)
    return dst, {dst / p.name: p.read_bytes() for p in written}


def _data_lines(ax):
    """Curves of trajectories (the hold marker's line has a '_'-label)."""
    return [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]


def _visible_axes(fig):
    return [ax for ax in fig.axes if ax.get_visible()]


def _assert_png(path: Path):
    data = path.read_bytes()
    assert len(data) > len(PNG_SIGNATURE)
    assert data.startswith(PNG_SIGNATURE)


def test_every_promised_file_is_a_png(saved):
    out, written = saved
    assert [p.name for p in written] == [f"{n}.png" for n in EXPECTED_NAMES]
    for path in written:
        assert path.parent == out
        _assert_png(path)
    assert sorted(os.listdir(out)) == sorted(f"{n}.png" for n in EXPECTED_NAMES)


def test_prefix_is_prepended(dol, tmp_path, monkeypatch):
    monkeypatch.setattr(plots, "render_png", lambda fig: PNG_SIGNATURE + b"stub")
    written = save_figures(dol, tmp_path, prefix="run1_")
    assert [p.name for p in written] == [f"run1_{n}.png" for n in EXPECTED_NAMES]
    assert all(p.read_bytes() == PNG_SIGNATURE + b"stub" for p in written)


def test_figures_follow_the_table(dol, single_figs):
    assert list(single_figs) == EXPECTED_NAMES
    for spec in plots.FIGURES:
        fig = single_figs[spec.name]
        axes = _visible_axes(fig)
        assert len(axes) == len(spec.panels)
        assert fig.get_suptitle()
        for k, (ax, panel) in enumerate(zip(axes, spec.panels, strict=True)):
            assert ax.get_ylabel() == panel.ylabel and "[" in panel.ylabel  # unit shown
            if len(spec.panels) > 1:
                assert ax.get_title(loc="left").startswith(f"({'abcd'[k]}) ")
            (line,) = ax.get_lines()
            assert line.get_ydata() == pytest.approx(dol[panel.signal] * panel.scale)
            assert ax.xaxis.get_gridlines()[0].get_visible()
        assert any(ax.get_xlabel().startswith("time") for ax in axes)


def test_torques_and_power_are_in_kilo_units(dol, single_figs):
    m1 = single_figs["fig7_torques"].axes[0].get_lines()[0].get_ydata()
    p1 = single_figs["fig8_power"].axes[0].get_lines()[0].get_ydata()
    assert m1 == pytest.approx(dol["M1"] / 1e3)
    assert p1 == pytest.approx(dol["P1"] / 1e3)
    assert "kN" in single_figs["fig7_torques"].axes[1].get_ylabel()
    assert "kW" in single_figs["fig8_power"].axes[0].get_ylabel()


def test_single_trajectory_has_no_legend(single_figs):
    for fig in single_figs.values():
        assert all(ax.get_legend() is None for ax in fig.axes)


def test_overlay_two_lines_per_panel_with_consistent_colours(overlay_figs, dol, heavy):
    labels = ["direct-on-line", "optimal"]
    colour_of = {}
    for name, fig in overlay_figs.items():
        visible = _visible_axes(fig)
        for ax in visible:
            lines = ax.get_lines()
            assert [ln.get_label() for ln in lines] == labels, name
            for ln in lines:
                assert colour_of.setdefault(ln.get_label(), ln.get_color()) == ln.get_color()
        legend = visible[0].get_legend()
        assert legend is not None
        assert [t.get_text() for t in legend.get_texts()] == labels
    assert colour_of["direct-on-line"] != colour_of["optimal"]
    m1 = overlay_figs["fig7_torques"].axes[0].get_lines()
    assert m1[0].get_ydata() == pytest.approx(dol["M1"] / 1e3)
    assert m1[1].get_ydata() == pytest.approx(heavy["M1"] / 1e3)


def test_colours_are_fixed_per_strategy_across_calls(overlay_figs, hold_figs):
    def colours(figs):
        return {ln.get_label(): ln.get_color() for ln in _data_lines(figs["fig4_column"].axes[0])}

    assert colours(overlay_figs)["optimal"] == colours(hold_figs)["optimal"]
    a = plots.label_colours(["run A", "optimal", "run B"])
    b = plots.label_colours(["optimal", "run A", "run B", "linear ramp"])
    assert a["optimal"] == b["optimal"] == strategy_colours()["optimal"]  # the registry's
    assert len(set(b.values())) == 4
    many = plots.label_colours([f"case {k}" for k in range(20)])
    assert len(many) == 20


def test_hold_start_is_marked_on_every_panel(hold_figs):
    for fig in hold_figs.values():
        for ax in _visible_axes(fig):
            assert len(_data_lines(ax)) == 2
            markers = [ln for ln in ax.get_lines() if ln.get_label() == "_hold start"]
            assert len(markers) == 1
            assert list(markers[0].get_xdata()) == [1.25, 1.25]
            assert markers[0].get_linestyle() == "--"
            assert len(ax.patches) == 1  # the shaded band
        texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
        assert texts[:2] == ["linear ramp", "optimal"]
        assert any("hold" in t for t in texts[2:])


def test_empty_mapping_and_missing_signal_are_refused(dol):
    with pytest.raises(ValueError):
        plots.build_figures({})
    partial = Trajectory(dol.t, {k: v for k, v in dol.signals.items() if k != "alpha_dot"})
    with pytest.raises(KeyError, match="alpha_dot"):
        plots.build_figures({"partial": partial})


def test_failed_render_keeps_earlier_pngs(heavy, earlier, monkeypatch):
    out, before = earlier

    def broken(fig):
        raise RuntimeError("renderer crashed")

    monkeypatch.setattr(plots, "render_png", broken)
    with pytest.raises(RuntimeError, match="renderer crashed"):
        save_figures({"optimal": heavy}, out)
    assert {p: p.read_bytes() for p in before} == before
    assert set(os.listdir(out)) == {p.name for p in before}


def test_failure_midway_through_the_write_keeps_earlier_pngs(heavy, earlier, monkeypatch):
    """The temp file is partly written, then the write dies: nothing replaced, no temp left."""
    out, before = earlier
    real_fdopen = os.fdopen

    class DiesAfterHalf:
        def __init__(self, fh):
            self._fh = fh

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self._fh.close()
            return False

        def write(self, data):
            self._fh.write(data[: len(data) // 2])
            self._fh.flush()
            raise OSError("disk full")

    monkeypatch.setattr(cio.os, "fdopen", lambda fd, mode: DiesAfterHalf(real_fdopen(fd, mode)))
    with pytest.raises(OSError, match="disk full"):
        save_figures({"optimal": heavy}, out)
    assert {p: p.read_bytes() for p in before} == before
    assert set(os.listdir(out)) == {p.name for p in before}


def test_failed_rename_leaves_no_temp_file(heavy, earlier, monkeypatch):
    out, before = earlier

    def no_replace(src, dst):
        raise OSError("rename refused")

    monkeypatch.setattr(cio.os, "replace", no_replace)
    with pytest.raises(OSError, match="rename refused"):
        save_figures({"optimal": heavy}, out, hold_start=1.0)
    assert {p: p.read_bytes() for p in before} == before
    assert set(os.listdir(out)) == {p.name for p in before}


def _sweep():
    return [
        {
            "final_time_s": t_f,
            "strategy": strategy,
            "peak_elastic_torque_slew_Nm": 1e5 / t_f * (0.6 if strategy == "optimal" else 1.0),
            "residual_sway_rad": 1e-5 if strategy == "optimal" else 1e-2 / t_f,
        }
        for t_f in (8.0, 2.0, 4.0)  # unsorted on purpose
        for strategy in ("optimal", "linear ramp")
    ]


def test_trade_off_figure(tmp_path, monkeypatch):
    captured = {}
    real_render = plots.render_png

    def spy(fig):
        captured["fig"] = fig
        return real_render(fig)

    monkeypatch.setattr(plots, "render_png", spy)
    out = tmp_path / "sweep" / "trade_off.png"
    assert trade_off_figure(_sweep(), out) == out
    _assert_png(out)

    torque_ax, sway_ax = captured["fig"].axes
    assert sway_ax.get_yscale() == "log"
    assert "kN" in torque_ax.get_ylabel()
    for ax in (torque_ax, sway_ax):
        lines = {ln.get_label(): ln for ln in ax.get_lines()}
        assert set(lines) == {"optimal", "linear ramp"}
        for ln in lines.values():
            assert list(ln.get_xdata()) == [2.0, 4.0, 8.0]  # sorted by time
            assert ln.get_marker() == "o"
    ramp = {ln.get_label(): ln for ln in torque_ax.get_lines()}["linear ramp"]
    assert list(ramp.get_ydata()) == pytest.approx([50.0, 25.0, 12.5])
    with pytest.raises(ValueError):
        trade_off_figure([], tmp_path / "empty.png")


def test_importing_plots_does_not_select_a_pyplot_backend():
    import subprocess
    import sys

    code = "import sys, cranectl.analysis.plots; print('matplotlib.pyplot' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
