"""cranectl compare end to end on a coarse grid; cranectl sweep resumes without recomputing."""

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import PAPER

from cranectl.simulation.strategies import strategy_keys
from cranectl.studies.compare import TABLE_METRICS
from cranectl.studies.ranges import parse_values
from cranectl.studies.report_content import ROWS, engineering
from cranectl.studies.sweep import point_name, run_sweep

COARSE = ["--set", "optimal.collocation.intervals=50"]


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    cmd = [sys.executable, "-m", "cranectl.cli", "compare", str(PAPER), "--out", str(out), *COARSE]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return out


def _md_table(text: str) -> dict[str, list[str]]:
    """Metric -> cells of report.md's results table (rows are labelled in plain words)."""
    by_label = {f"| {row.label} | {row.unit} |": row.metric for row in ROWS}
    rows = {}
    for line in text.splitlines():
        for head, metric in by_label.items():
            if line.startswith(head + " "):
                cells = line[len(head) : -1].split("|")
                rows[metric] = [c.strip().strip("*") for c in cells]
    return rows


def test_report_table_matches_comparison_json(report_dir):
    data = json.loads((report_dir / "comparison.json").read_text())
    md = _md_table((report_dir / "report.md").read_text())
    keys = data["strategies"]
    assert keys == [k for k in strategy_keys() if k in keys]  # report order
    assert {"dol", "ramp", "s_curve", "zv", "zvd", "ei", "zv+sc", "optimal"} <= set(keys)
    assert list(md) == [row.metric for row in ROWS]
    assert sorted(md) == sorted(TABLE_METRICS)
    for row in ROWS:
        expected = [data["metrics"][row.metric][s] for s in keys]
        scaled = [None if v is None else v * row.scale for v in expected]
        assert md[row.metric] == [engineering(v) for v in scaled], row.metric


def test_report_html_is_self_contained_with_every_figure(report_dir):
    html = (report_dir / "report.html").read_text()
    pngs = sorted(p.name for p in report_dir.glob("*.png"))
    assert len(pngs) >= 8
    assert html.count("data:image/png;base64,") == len(pngs)
    assert "src='fig" not in html  # nothing links outside the file


def test_optimal_beats_the_baseline_and_the_ramp_on_residual_sway(report_dir):
    table = json.loads((report_dir / "comparison.json").read_text())["metrics"]
    for key in (
        "peak_sway_rad",
        "residual_sway_rad",
        "peak_elastic_torque_slew_Nm",
        "dynamic_factor_slew",
        "peak_drive_torque_slew_Nm",
    ):
        assert table[key]["optimal"] < table[key]["dol"], key
    assert table["calm_time_s"]["optimal"] < table["calm_time_s"]["dol"]
    assert 5 * table["residual_sway_rad"]["optimal"] <= table["residual_sway_rad"]["ramp"]
    for shaper in ("zv", "zvd", "ei", "zv+sc", "zvd+sc", "ei+sc", "s_curve"):
        assert table["residual_sway_rad"]["optimal"] < table["residual_sway_rad"][shaper]


def test_sweep_resumes_without_recomputing_finished_points(tmp_path):
    times = parse_values("22:26:2", "--final-time", above=0.0)
    overrides = ["optimal.collocation.intervals=40"]
    first = run_sweep(PAPER, overrides, times, tmp_path, jobs=2)
    assert [p["final_time_s"] for p in first] == list(times)
    kept, dropped = (tmp_path / "points" / point_name(T) for T in times)
    kept_bytes = kept.read_bytes()
    dropped.unlink()  # as if the sweep had been interrupted before this point finished
    seen = []
    again = run_sweep(
        PAPER,
        overrides,
        times,
        tmp_path,
        jobs=1,
        progress=lambda p: seen.append((p["final_time_s"], p.get("reused", False))),
    )
    assert kept.read_bytes() == kept_bytes
    assert sorted(seen) == [(times[0], True), (times[1], False)]
    assert dropped.exists()
    assert np.isclose(
        again[1]["optimal"].get("peak_elastic_torque_slew_Nm", 0),
        first[1]["optimal"].get("peak_elastic_torque_slew_Nm", 0),
        rtol=1e-6,
    )


def test_every_strategy_ends_at_the_optimal_speed_and_the_design_is_recorded(report_dir):
    data = json.loads((report_dir / "comparison.json").read_text())
    speed = data["metrics"]["final_speed_slew_rad_s"]
    assert set(speed) == set(data["strategies"])
    for key, value in speed.items():  # the +sc references are rescaled to the same end
        assert value == pytest.approx(speed["optimal"], rel=5e-3), key
    design = data["shaper_design"]
    assert design["rope_length_m"] == data["design_rope_length_m"]
    assert design["pendulum_damping_ratio"] == pytest.approx(0.184, abs=0.005)
    assert design["damping_ratio"] > design["pendulum_damping_ratio"]  # the drive damps too
    best = data["best_baseline"]
    assert best != "dol" and data["commandability"][best]["commandable"]
    assert data["labels"][best] in data["verdict"]


def test_each_shaper_runs_on_its_drives_mode_and_the_slip_is_measured(report_dir):
    """The +sc twins are designed on the compensated mode (ζ ≈ 0.19, the plain V/f mode's
    ≈ 0.48), and the motor's slip moves every strategy's residual sway (measured, not said)."""
    data = json.loads((report_dir / "comparison.json").read_text())
    by_drive = data["shaper_design"]["by_drive"]
    assert by_drive["vf"]["damping_ratio"] == pytest.approx(0.48, abs=0.02)
    assert by_drive["vf+slip_compensation"]["damping_ratio"] == pytest.approx(0.19, abs=0.02)
    assert set(by_drive["vf+slip_compensation"]["strategies"]) == {
        "s_curve+sc", "zv+sc", "zvd+sc", "ei+sc"
    }  # fmt: skip
    sway = data["metrics"]["residual_sway_rad"]
    assert sway["zv+sc"] <= sway["zv"]  # on its own mode the ZV twin is no worse
    slip = data["slip_sensitivity"]["optimal"]
    assert slip["error"] == pytest.approx([-0.2, 0.0, 0.2])
    nominal = slip["residual_sway_rad"][1]
    assert nominal == pytest.approx(sway["optimal"], rel=1e-12)
    assert min(slip["residual_sway_rad"][0], slip["residual_sway_rad"][2]) > 10 * nominal
    assert "slewing motor's slip" in data["verdict"]
