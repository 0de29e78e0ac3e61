"""The one parser of the command line's value ranges: ``START:STOP:COUNT``, a value, a list.

``--final-time 6:20:8`` (sweep), ``--rope-error -0.3:0.3:13`` (robustness) and ``--grid
crane.m=500:4000:8`` (library) all mean ``numpy.linspace(START, STOP, COUNT)``: COUNT values
evenly spaced from START to STOP, both ends included. The values must increase strictly
(``COUNT = 1`` needs ``START = STOP``), so no point is computed twice.
"""

from __future__ import annotations

import numpy as np

from ..errors import ProblemError


def parse_values(
    text: str,
    option: str,
    *,
    above: float | None = None,
    lists: bool = False,
    shown: str | None = None,
) -> np.ndarray:
    """``START:STOP:COUNT`` (or, with ``lists``, one value or ``a,b,c``) -> increasing values.

    Parameters
    ----------
    text
        The range as typed.
    option
        The option it came from (the key of the error message), e.g. ``--final-time``.
    above
        Every value must be greater than this (``0`` for times, ``-1`` for relative errors).
    lists
        Also accept one value or a comma-separated list.
    shown
        How the message quotes the input (default ``is 'TEXT'``).

    Raises
    ------
    ProblemError
        Key ``option``: not numbers, not increasing, or at or below ``above``.
    """
    shown = f"is {text!r}" if shown is None else shown
    try:
        if text.count(":") == 2:
            start, stop, count = text.split(":")
            a, b, n = float(start), float(stop), int(count)
            if n < 1 or (n == 1 and a != b) or (n > 1 and not a < b):
                need = "need START < STOP and COUNT >= 2 (or COUNT = 1 and START = STOP)"
                raise ProblemError(option, f"{shown}; {need}")
            values = np.linspace(a, b, n)
        elif lists:
            values = np.array([float(v) for v in text.split(",")])
        else:
            raise ValueError(text)
    except ValueError:
        expected = "START:STOP:COUNT" + (", a value or a list a,b,c of numbers" if lists else "")
        raise ProblemError(option, f"{shown}; expected {expected}") from None
    if not np.all(np.isfinite(values)) or np.any(np.diff(values) <= 0):
        raise ProblemError(option, f"{shown}; values must be finite and strictly increasing")
    if above is not None and np.any(values <= above):
        raise ProblemError(option, f"{shown}; every value must be > {above:g}")
    return values
