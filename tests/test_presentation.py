"""Words the tools print, computed from the numbers (not fixed sentences)."""

from cranectl.cli.mpc import _seconds
from cranectl.studies import report_content as rc
from cranectl.studies.robustness import robustness_markdown
from cranectl.studies.sweep import dominance_words


def test_robustness_table_takes_its_window_from_the_errors_run():
    curve = {"error": [-0.3, 0.0, 0.3], "residual_sway_rad": [4e-3, 1e-4, 6e-3]}
    text = robustness_markdown({"rope_length": {"optimal": curve}})
    row = next(line for line in text.splitlines() if line.startswith("| optimal "))
    assert "-30% … +30% (3)" in row
    assert "| 6 |" in row  # the worst of the errors run, at +30 %, not the nominal 0.1


def test_a_failed_dominance_says_which_point_and_by_how_much():
    check = {
        "holds": False,
        "checked": 4,
        "uncovered": [
            {
                "strategy": "ramp",
                "point": {"final_time_s": 22.0},
                "best_margin": {"calm_time_s": 0.0, "peak_elastic_torque_slew_Nm": 0.051},
            }
        ],
    }
    words = dominance_words(check)
    assert words.startswith("does not hold: 1 of 4")
    assert "linear ramp at T = 22 s" in words and "peak_elastic_torque_slew_Nm +5.1 %" in words
    assert "calm_time_s" not in words  # not where it falls short
    assert dominance_words({"holds": True, "checked": 9}).startswith("holds (9")


def test_times_print_rounded_and_a_never_reached_time_says_so():
    assert _seconds(26.69999999999994) == "26.7 s" and _seconds(None) == "never"


def test_a_family_figure_caption_does_not_name_direct_on_line():
    (main, family) = rc.captions(["fig7_torques.png", "shapers_fig7_torques.png"])
    assert "irect-on-line" in main[1] and "irect-on-line" not in family[1]
    assert family[1].endswith(".")


def test_the_sweep_eta_counts_from_the_start_not_from_the_first_point():
    import io
    import time

    from cranectl.cli.console import bar_callback

    stream = io.StringIO()
    show = bar_callback(False, lambda e: False, lambda e: "", stream)
    time.sleep(0.3)  # the first point takes a while to come back
    show({"total": 3})
    eta = stream.getvalue().split("ETA ")[1].split()[0]
    assert eta != "0s", stream.getvalue()  # about 0.6 s left: rounds to 1s


def test_the_fronts_legend_sits_beside_the_points_not_over_them():
    from cranectl.analysis.plots import build_front_figure, render_png

    pt = {"calm_time_s": 25.0, "peak_elastic_torque_slew_Nm": 8e4, "final_time_s": 20.0}
    names = {"optimal": "optimal", "ramp": "ramp"}
    fig = build_front_figure({"optimal": [pt], "ramp": [pt]}, names)
    render_png(fig)  # lays the figure out
    ax = fig.axes[0]
    legend = ax.get_legend().get_window_extent()
    assert legend.x0 >= ax.get_window_extent().x1


def test_the_binding_limits_are_named_in_engineering_words_with_their_share():
    from types import SimpleNamespace

    import numpy as np
    from conftest import paper_problem

    from cranectl.optimal.feasibility import binding_limits
    from cranectl.simulation import Trajectory

    problem = paper_problem()
    t = np.linspace(0.0, 10.0, 1001)
    f1 = np.minimum(20.0 * t, 50.0)  # at the 20 Hz/s limit until 2.5 s: a quarter of [0, T]
    zero = np.zeros_like(t)
    signals = {name: zero for name in ("f2", "M1", "M2", "beta_dot", "nu", "phi_dot", "M_el1")}
    signals["alpha_dot"] = f1 / 50.0 * 104.67 / 1355.2  # synchronous speed: no slip
    tr = Trajectory(t, {**signals, "f1": f1})
    words = binding_limits(SimpleNamespace(trajectory=tr, final_time=10.0), problem)
    assert words[0].startswith("the converters' frequency rate (20 Hz/s")
    assert "for 25% of it" in words[0] or "for 24% of it" in words[0]
    assert not [w for w in words if "torque rate" in w]
