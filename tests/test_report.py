"""The comparison report as an engineer hands it on: verdict, table, set-up, figures, HTML.

One comparison of the paper's start-up on a coarse grid (module fixture) feeds every test;
the HTML page is opened in a real headless browser where one is installed.
"""

from __future__ import annotations

import base64
import dataclasses
import io
import re
import shutil
import subprocess

import numpy as np
import pytest
from conftest import paper_problem
from PIL import Image

from cranectl.analysis.plots import build_figures
from cranectl.studies import report_content as rc
from cranectl.studies import verdict as vd
from cranectl.studies.compare import LABELS, TABLE_METRICS, compare
from cranectl.studies.report import comparison_json, comparison_outputs

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def problem():
    return paper_problem("optimal.collocation.intervals=50")


@pytest.fixture(scope="module")
def comp(problem):
    return compare(problem)


@pytest.fixture(scope="module")
def files(problem, comp):
    return comparison_outputs(problem, comp)


def test_every_metric_has_a_plain_label_and_an_engineering_unit(comp):
    assert sorted(r.metric for r in rc.ROWS) == sorted(TABLE_METRICS)
    assert {r.unit for r in rc.ROWS} >= {"mrad", "s", "kN·m", "kW", "kJ"}
    for row, cells in rc.table(comp):
        assert "_" not in row.label  # no code names
        for key, cell in zip(comp.strategies, cells, strict=True):
            value = comp.table()[row.metric][key]
            assert cell.text == rc.engineering(None if value is None else value * row.scale)
            assert "e+" not in cell.text


def test_best_value_is_marked_per_row(comp):
    table = {row.metric: cells for row, cells in rc.table(comp)}
    keys = list(comp.strategies)
    marked = {m: [keys[k] for k, c in enumerate(cells) if c.best] for m, cells in table.items()}
    metrics = comp.table()
    assert marked["residual_sway_rad"] == ["optimal"]
    low = min(keys, key=lambda k: metrics["peak_elastic_torque_slew_Nm"][k])
    assert marked["peak_elastic_torque_slew_Nm"] == [low]
    assert not marked["steady_elastic_torque_slew_Nm"]  # not a figure of merit
    assert not marked["peak_elastic_torque_hoist_Nm"]  # every strategy prints the same


def test_verdict_names_the_winner_the_margin_and_the_cost(comp):
    text = " ".join(vd.verdict(comp))
    m = comp.table()
    sway = m["residual_sway_rad"]
    ok = [k for k in comp.baselines if comp.commandability[k]["commandable"]]
    best = min(ok, key=lambda k: sway[k])
    assert comp.best_baseline == best != "dol"  # direct-on-line is not commandable
    assert "optimal start-up is the one that ends calm" in text
    if sway["optimal"] < vd.SWAY_RESOLUTION:  # no ratio against a sway at the tolerance
        assert "× less" not in text and "(effectively none: below 0.0100 mrad)" in text
    else:
        assert f"{sway[best] / sway['optimal']:.0f}× less" in text
    assert LABELS[best] in text
    assert "not a command a converter can give: direct-on-line" in text  # named, not the bar
    torque = m["peak_elastic_torque_slew_Nm"]
    assert rc.engineering(torque["optimal"] / 1e3) in text
    if torque["ramp"] < torque["optimal"]:  # honest where a baseline wins
        assert "linear ramp has the lowest elastic peak" in text
    peak = m["peak_sway_rad"]
    if min(peak[k] for k in ok) < peak["optimal"]:  # the peak-sway trade-off is stated
        assert "swings least on the way" in text
    advice = vd.recommendation(comp)
    assert "commands.csv" in advice and LABELS[best] in advice


def test_verdict_says_so_when_a_baseline_leaves_less_sway(comp):
    metrics = {k: dict(v) for k, v in comp.metrics.items()}
    metrics["optimal"]["residual_sway_rad"] = 1.0
    worse = dataclasses.replace(comp, metrics=metrics)
    text = " ".join(vd.verdict(worse))
    assert text.startswith("**A commandable baseline leaves less residual sway than the")


def test_set_up_states_manoeuvre_hold_crane_and_shaper_design(problem, comp):
    text = " ".join(rc.setup_lines(problem, comp))
    hold = comp.trajectories["optimal"].t[-1] - comp.final_time
    assert f"in {comp.final_time:g} s" in text and f"hold of {hold:.1f} s" in text
    assert "2000 kg on 20 m of rope" in text and "outreach 40 m" in text
    assert f"{comp.design_rope_length:.2f} m" in text


def test_figures_are_numbered_with_captions_and_commands_come_first(files):
    images = [n for n in files if n.endswith((".png", ".gif"))]
    caps = rc.captions(images)
    assert [c.split(".")[0] for _, c in caps] == [f"Figure {k}" for k in range(1, len(caps) + 1)]
    assert caps[0][0] == "commands.png" and caps[1][0] == "load_motion.gif"
    assert all(len(c.split(": ", 1)) == 2 and len(c) > 40 for _, c in caps)  # says what to see
    md = files["report.md"].decode()
    assert md.index("](commands.png)") < md.index("](fig7_torques.png)")


def test_parameters_are_grouped_with_units_and_integers_print_as_integers(problem):
    groups = dict(rc.parameter_tables(problem))
    assert list(groups) == ["Crane", "Motors and converters", "Optimal control problem",
                            "Model and simulation"]  # fmt: skip
    rows = {k: (v, u) for table in groups.values() for k, v, u, _ in table}
    assert rows["optimal.collocation.intervals"][0] == "50"
    assert rows["crane.n"][0] == "4" and rows["crane.m"] == ("2000", "kg")
    assert rows["crane.I1"][1] == "kg·m²" and rows["crane.C1"][1] == "N·m/rad"
    assert not any(v.endswith(".0") for v, _ in rows.values())


def test_comparison_json_keeps_si_numbers_and_adds_the_verdict(problem, comp):
    data = comparison_json(problem, comp)
    assert data["metrics"] == comp.table()
    assert "ends calm" in data["verdict"] and "**" not in data["verdict"]


def test_animation_of_the_three_main_strategies_is_a_small_gif(files):
    gif = files["load_motion.gif"]
    assert len(gif) <= 2_000_000
    image = Image.open(io.BytesIO(gif))
    assert image.format == "GIF" and image.n_frames >= 50
    assert image.info["duration"] == 100  # 10 frames per second


def test_hoist_panels_are_not_flattened_by_the_direct_on_line_spike(comp):
    group = {LABELS[k]: comp.trajectories[k] for k in ("dol", "ramp", "optimal")}
    fig = build_figures(group, hold_start=comp.final_time, names=["commands"])["commands"]
    m2 = fig.axes[3]  # hoisting drive torque
    lo, hi = m2.get_ylim()
    ramp = comp.trajectories["ramp"]["M2"] / 1e3
    dol_peak = np.max(np.abs(comp.trajectories["dol"]["M2"])) / 1e3
    assert hi - lo < 0.2 * dol_peak and lo <= ramp.min() and ramp.max() <= hi
    assert "direct-on-line: off scale" in m2.get_title(loc="right")  # above, not under the legend


def test_html_is_one_self_contained_file_with_a_responsive_layout(files):
    page = files["report.html"].decode()
    assert "<nav>" in page and "@media (max-width:900px)" in page and "viewport" in page
    refs = re.findall(r"(?:src|href)='([^']*)'|(?:src|href)=\"([^\"]*)\"", page)
    assert all((a or b).startswith(("data:", "#")) for a, b in refs), refs
    uris = re.findall(r"src='data:image/(png|gif);base64,([^']+)'", page)
    assert len(uris) == sum(n.endswith((".png", ".gif")) for n in files)
    for _, data in uris:
        Image.open(io.BytesIO(base64.b64decode(data))).verify()
    assert "<td class='best'>" in page
    assert "right:0" not in page  # no sticky column covering the ones scrolled under it
    assert "overflow-wrap:anywhere" not in page and ".<wbr>" in page  # keys break at dots
    assert "overflow-wrap:break-word" not in page  # no word broken mid-word ("overloa d")
    assert "\\|" not in page  # the reference's Markdown escapes stay in Markdown
    head = re.search(r"<table class='results'><tr>(.*?)</tr>", page).group(1)
    assert re.findall(r"<th[^>]*>([^<]*)</th>", head)[2] == "optimal"  # first after the unit


def _chromium() -> str | None:
    return next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome")
                 if shutil.which(n)), None)  # fmt: skip


@pytest.mark.skipif(_chromium() is None, reason="no headless chromium installed")
@pytest.mark.parametrize("width", [1400, 700])
def test_html_renders_in_a_real_browser_without_broken_images(files, tmp_path, width):
    browser = _chromium()
    page = tmp_path / "report.html"
    page.write_bytes(files["report.html"])
    flags = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars"]
    shot = tmp_path / "shot.png"
    done = subprocess.run(
        [*flags, f"--window-size={width},1600", f"--screenshot={shot}", page.as_uri()],
        capture_output=True, timeout=180,
    )  # fmt: skip
    assert shot.exists(), done.stderr
    image = Image.open(shot).convert("L")
    assert image.size == (width, 1600)
    lo, hi = image.getextrema()
    assert hi - lo > 100 and len(image.histogram()) == 256  # something drawn, not blank
    assert sum(1 for n in image.histogram() if n) > 20
    # A copy of the page reports broken images and horizontal overflow in its title.
    probe = tmp_path / "probe.html"
    check = (
        "<script>addEventListener('load',()=>{const b=[...document.images].filter("
        "i=>!i.complete||i.naturalWidth===0).length;const o=document.documentElement."
        "scrollWidth>innerWidth+1;const c=document.querySelector('.results').parentNode."
        "getBoundingClientRect();const v=[...document.querySelectorAll('.results .opt')]."
        "every(e=>{const r=e.getBoundingClientRect();return r.left>=c.left-1&&"
        "r.right<=Math.min(c.right,innerWidth)+1});"
        "document.title='broken='+b+' overflow='+o+' optimal='+v})</script>"
    )
    probe.write_text(page.read_text().replace("</body>", check + "</body>"))
    dom = subprocess.run(
        [*flags, f"--window-size={width},1600", "--virtual-time-budget=10000", "--dump-dom",
         probe.as_uri()], capture_output=True, text=True, timeout=180,
    )  # fmt: skip
    # ... and whether every cell of the optimal column lies inside the table's visible box.
    assert "<title>broken=0 overflow=false optimal=true</title>" in dom.stdout, dom.stdout[:300]
