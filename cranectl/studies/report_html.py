"""``report.html``: the comparison report as one self-contained page.

A sidebar of sections (it folds above the content on a narrow screen), the verdict first,
the results table scrolling sideways inside its own box, figures in a responsive grid and
the parameters grouped. Figures are embedded as data URIs: the file needs nothing else.
"""

from __future__ import annotations

import base64
import html
import re
from datetime import date

from ..problem import Problem
from ..simulation import strategies as registry
from . import report_content as rc
from . import verdict as vd
from .compare import DEFINITIONS, LABELS, Comparison

_MIME = {"png": "image/png", "gif": "image/gif", "svg": "image/svg+xml"}

STYLE = """
*{box-sizing:border-box}
body{margin:0;font:15px/1.5 system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;
 color:#1d2330;background:#f4f5f7}
.layout{display:grid;grid-template-columns:15rem minmax(0,1fr);min-height:100vh}
nav{position:sticky;top:0;height:100vh;overflow:auto;background:#1f2a37;color:#e8edf3;
 padding:1.25rem 1rem}
nav .brand{font-weight:700;font-size:1.05rem;margin-bottom:1rem}
nav a{display:block;color:#c9d4e0;text-decoration:none;padding:.2rem .4rem;border-radius:4px}
nav a:hover{background:#2f3d4e;color:#fff} nav .sub{padding-left:1rem;font-size:.85rem}
main{max-width:80rem;min-width:0;padding:1.5rem 2rem 3rem}
h1{font-size:1.6rem;margin:.2rem 0 1rem} h2{margin-top:2.2rem;border-bottom:1px solid #d5dae1;
 padding-bottom:.3rem} h3{margin:.2rem 0 .5rem;font-size:1rem}
.card{background:#fff;border-radius:8px;box-shadow:0 1px 3px rgba(0,0,0,.08);padding:1rem 1.25rem}
.verdict{border-left:5px solid #2e8b57;font-size:1.02rem}
.setup li{margin:.25rem 0}
.scroll{overflow-x:auto} table{border-collapse:collapse;background:#fff;font-size:.9rem}
th,td{padding:.35rem .6rem;border-bottom:1px solid #e3e6ea;white-space:nowrap}
th{background:#eef1f5;text-align:right;white-space:normal;min-width:4.5rem;vertical-align:bottom}
.results td:first-child,.results th:first-child{position:sticky;left:0;background:#fff;z-index:1}
.results th:first-child{background:#eef1f5}
.results td.opt,.results th.opt{background:#f3faf5} .results td.best.opt{background:#e2f3e8}
th:first-child,td:first-child{text-align:left;white-space:normal;min-width:14rem}
td{text-align:right;font-variant-numeric:tabular-nums} td.unit{text-align:left;color:#5b6573}
td.best{font-weight:700;background:#e2f3e8;color:#14532d}
details{margin-top:.8rem} dt{font-weight:600;margin-top:.4rem} dd{margin-left:1rem}
.figs{display:grid;grid-template-columns:repeat(auto-fill,minmax(28rem,1fr));gap:1rem}
figure{margin:0} figure.wide{grid-column:1/-1}
figure img{width:100%;height:auto;display:block;border-radius:4px}
figcaption{font-size:.88rem;color:#3b4350;margin-top:.4rem}
.params{display:grid;grid-template-columns:repeat(auto-fit,minmax(26rem,1fr));gap:1rem}
.params table{width:100%}
.params td{white-space:normal;overflow-wrap:normal;word-break:normal;hyphens:manual}
.params td:first-child{min-width:0;width:38%}
.params td:nth-child(2){text-align:right;white-space:nowrap}
.params td:nth-child(3){white-space:nowrap}
.muted{color:#5b6573;font-size:.85rem}
@media (max-width:900px){.layout{grid-template-columns:minmax(0,1fr)}
 nav{position:static;height:auto} nav a{display:inline-block} nav .sub{display:none}
 main{padding:1rem} .figs,.params{grid-template-columns:minmax(0,1fr)}}
"""


def _breakable(key: str) -> str:
    """A dotted key that may break only after its dots and underscores, never mid-word."""
    return html.escape(key).replace(".", ".<wbr>").replace("_", "_<wbr>")


def _inline(text: str) -> str:
    """Escaped text with ``**bold**`` and ```code``` as HTML."""
    out = html.escape(text)
    out = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", out)
    return re.sub(r"`(.+?)`", r"<code>\1</code>", out)


def _figure(k: int, name: str, caption: str, data: bytes) -> str:
    mime = _MIME.get(name.rsplit(".", 1)[-1], "application/octet-stream")
    uri = f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"
    wide = " class='card wide'" if k == 1 else " class='card'"
    return (
        f"<figure id='figure-{k}'{wide}><img alt='{html.escape(caption)}' src='{uri}'>"
        f"<figcaption>{_inline(caption)}</figcaption></figure>"
    )


def column_order(comp: Comparison) -> list[int]:
    """Indices of :attr:`Comparison.strategies` in the HTML table's order: the optimal
    solutions first (the verdict is about them: in view beside the sticky row labels at any
    width), then the baselines in report order."""
    optimal = [registry.spec(k).family == "optimal" for k in comp.strategies]
    return sorted(range(len(optimal)), key=lambda k: not optimal[k])


def _results(comp: Comparison) -> str:
    """The results table, the optimal solutions' columns first and tinted, the row labels
    sticky on the left when the baselines scroll sideways."""
    order = column_order(comp)
    keys = [comp.strategies[k] for k in order]
    opt = [registry.spec(k).family == "optimal" for k in keys]

    def cls(best: bool, is_opt: bool) -> str:
        names = " ".join(n for n, on in (("best", best), ("opt", is_opt)) if on)
        return f" class='{names}'" if names else ""

    head = "".join(
        f"<th{cls(False, o)}>{html.escape(LABELS[s])}</th>" for s, o in zip(keys, opt, strict=True)
    )
    rows = []
    for row, cells in rc.table(comp):
        cells = [cells[k] for k in order]
        tds = "".join(f"<td{cls(c.best, o)}>{c.text}</td>" for c, o in zip(cells, opt, strict=True))
        rows.append(
            f"<tr><td>{html.escape(row.label)}</td><td class='unit'>{row.unit}</td>{tds}</tr>"
        )
    return (
        "<div class='scroll card'><table class='results'>"
        f"<tr><th>quantity</th><th>unit</th>{head}</tr>{''.join(rows)}</table></div>"
    )


def report_html(problem: Problem, comp: Comparison, figures: dict[str, bytes]) -> str:
    """The HTML report; ``figures`` maps file names (PNG, GIF) to their bytes."""
    esc = html.escape
    caps = rc.captions(list(figures), comp)
    nav_figs = "".join(
        f"<a class='sub' href='#figure-{k}'>{esc(re.split(r' [(,]|:', c)[0])}</a>"
        for k, (_, c) in enumerate(caps, start=1)
    )
    figs = "".join(_figure(k, n, c, figures[n]) for k, (n, c) in enumerate(caps, start=1))
    definitions = "".join(
        f"<dt>{esc(r.label)} <code>{esc(r.metric)}</code></dt><dd>{esc(DEFINITIONS[r.metric])}</dd>"
        for r in rc.ROWS
    )
    params = "".join(
        f"<div class='card'><h3>{esc(title)}</h3><table>"
        + "".join(
            f"<tr><td><code>{_breakable(k)}</code></td><td>{esc(v)}</td>"
            f"<td class='unit'>{esc(u)}</td>"
            f"<td class='muted'>{esc(d.replace(chr(92) + '|', '|'))}</td></tr>"
            for k, v, u, d in rows
        )
        + "</table></div>"
        for title, rows in rc.parameter_tables(problem)
    )
    setup = "".join(f"<li>{_inline(line)}</li>" for line in rc.setup_lines(problem, comp))
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{esc(problem.name)}: optimal {comp.manoeuvre} against the baselines</title>
<style>{STYLE}</style></head><body><div class="layout">
<nav><div class="brand">cranectl report</div>
<a href="#verdict">Verdict</a><a href="#setup">Set-up</a><a href="#results">Results</a>
<a href="#figures">Figures</a>{nav_figs}<a href="#parameters">Parameters</a></nav>
<main>
<h1>{esc(problem.name)}: optimal {comp.manoeuvre} against {len(comp.baselines)} baselines</h1>
<section id="verdict" class="card verdict"><p>{_inline(" ".join(vd.verdict(comp)))}</p>
<p>{_inline(vd.recommendation(comp))}</p></section>
<section id="setup"><h2>Set-up</h2><ul class="setup">{setup}</ul></section>
<section id="results"><h2>Results</h2>
<p class="muted">Best value of each row highlighted (lower is better; rows without a figure of
merit unmarked). Every number comes from a re-simulation.</p>
{_results(comp)}
<details><summary>Definitions</summary><dl>{definitions}</dl></details>
<p class="muted">{esc(rc.solver_line(comp))}</p></section>
<section id="figures"><h2>Figures</h2><div class="figs">{figs}</div></section>
<section id="parameters"><h2>Parameters</h2><div class="params">{params}</div></section>
<p class="muted">Generated by <code>cranectl compare</code> on {date.today().isoformat()};
{esc(rc.footer(problem))}</p>
</main></div></body></html>
"""
