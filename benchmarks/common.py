"""Timing, statistics and table helpers shared by the benchmarks."""

from __future__ import annotations

import contextlib
import datetime
import os
import platform
import subprocess
import time
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "problems" / "paper_startup.yaml"


def paper_problem(*overrides: str):
    """The paper's start-up problem with ``--set``-style overrides.

    The loader's warning about the printed overload factor is expected and silenced.
    """
    from cranectl.problem import load_problem

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_problem(PAPER, list(overrides))


@contextlib.contextmanager
def stopwatch() -> Iterator[list[float]]:
    """``with stopwatch() as t: ...`` then ``t[0]`` is the wall time [s]."""
    box = [np.nan]
    start = time.perf_counter()
    try:
        yield box
    finally:
        box[0] = time.perf_counter() - start


def median(values: Sequence[float]) -> float:
    values = [v for v in values if v is not None and np.isfinite(v)]
    return float(np.median(values)) if values else float("nan")


def spread(values: Sequence[float]) -> str:
    """``min–max`` of the repeats, for the tables (how noisy the shared machine was)."""
    values = [v for v in values if v is not None and np.isfinite(v)]
    if not values:
        return "-"
    return f"{fmt_time(min(values))}–{fmt_time(max(values))}"


def fmt_time(seconds: float) -> str:
    if seconds is None or not np.isfinite(seconds):
        return "-"
    if seconds < 1e-3:
        return f"{seconds * 1e6:.0f} µs"
    if seconds < 1.0:
        return f"{seconds * 1e3:.1f} ms"
    return f"{seconds:.2f} s"


def fmt_ratio(r: float) -> str:
    if r is None or not np.isfinite(r):
        return "-"
    return f"{r:.1f}×" if r < 100 else f"{r:.0f}×"


def table(headers: Sequence[str], rows: Sequence[Sequence[object]], title: str = "") -> str:
    """A Markdown pipe table (readable in a terminal, pasteable into the README)."""
    cells = [[str(c) for c in row] for row in rows]
    widths = [len(h) for h in headers]
    for row in cells:
        widths = [max(w, len(c)) for w, c in zip(widths, row, strict=True)]

    def line(items):
        return "| " + " | ".join(s.ljust(w) for s, w in zip(items, widths, strict=True)) + " |"

    out = [f"**{title}**", ""] if title else []
    out += [line(headers), "|" + "|".join("-" * (w + 2) for w in widths) + "|"]
    out += [line(row) for row in cells]
    return "\n".join(out)


def machine() -> dict:
    """CPU model (``lscpu``), cores, date (``date``), library versions."""
    model = platform.processor() or platform.machine()
    try:
        text = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
        for ln in text.splitlines():
            if ln.startswith("Model name:"):
                model = ln.split(":", 1)[1].strip()
    except OSError:
        pass
    try:
        date = subprocess.run(["date"], capture_output=True, text=True, check=False).stdout
    except OSError:
        date = ""
    import casadi
    import scipy

    versions = {"python": platform.python_version(), "casadi": casadi.__version__}
    versions["numpy"] = np.__version__
    versions["scipy"] = scipy.__version__
    try:
        from importlib.metadata import version

        versions["rockit-meco"] = version("rockit-meco")
    except Exception:  # noqa: BLE001 - not installed
        versions["rockit-meco"] = "not installed"
    return {
        "cpu": model,
        "cores": os.cpu_count(),
        "date": date.strip() or datetime.datetime.now().isoformat(timespec="seconds"),
        "versions": versions,
    }


def loglog_slope(n: Sequence[float], t: Sequence[float]) -> float:
    """Least-squares exponent ``a`` of ``t ≈ c n^a`` (log-log fit)."""
    n, t = np.asarray(n, float), np.asarray(t, float)
    ok = np.isfinite(t) & (t > 0)
    if ok.sum() < 2:
        return float("nan")
    a, _ = np.polyfit(np.log(n[ok]), np.log(t[ok]), 1)
    return float(a)


def per_call_ms(stats: dict, name: str) -> float:
    """Wall time per call of nlpsol function ``name`` (e.g. ``nlp_hess_l``) [ms]."""
    return 1e3 * stats[f"t_wall_{name}"] / max(stats.get(f"n_call_{name}", 0), 1)
