"""The project's own error types and the exit codes the command line maps them to.

Every failure a user can cause or meet ends in one of these, never in a bare traceback.
"""

from __future__ import annotations

#: Exit codes of the ``cranectl`` command (documented in the README).
EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_INTEGRATION_FAILED = 3
EXIT_OCP_FAILED = 4
EXIT_OUT_OF_TOLERANCE = 5
#: ``cranectl mpc``: the closed loop did not do its job (too many fallbacks, the commanded
#: motion not reached); its outputs are written.
EXIT_CONTROL_FAILED = 6
EXIT_INTERRUPTED = 130
EXIT_INTERNAL = 70


class CraneError(Exception):
    """Base class of every error cranectl raises on purpose."""

    exit_code = EXIT_INTERNAL


class ProblemError(CraneError):
    """A problem file (or a ``--set`` override) is malformed or physically impossible.

    Parameters
    ----------
    key
        Dotted path of the offending key, e.g. ``crane.m``; empty for the whole file.
    message
        What is wrong and what was expected.
    """

    exit_code = EXIT_BAD_INPUT

    def __init__(self, key: str, message: str):
        self.key = key
        super().__init__(f"{key}: {message}" if key else message)


class IntegrationError(CraneError):
    """The integrator failed (step-size collapse, non-finite state)."""

    exit_code = EXIT_INTEGRATION_FAILED


class OCPError(CraneError):
    """The optimal control problem is infeasible or IPOPT did not converge.

    ``status``: the solver's own outcome where one ran (e.g. IPOPT's
    ``Infeasible_Problem_Detected``, ``Maximum_Iterations_Exceeded``); ``shown_infeasible``
    tells a problem the solver showed infeasible from a solve that merely failed.
    """

    exit_code = EXIT_OCP_FAILED
    #: Solver outcomes that show (local) infeasibility rather than a failure to converge.
    INFEASIBLE_STATUSES = frozenset({"Infeasible_Problem_Detected"})

    def __init__(self, message: str, status: str = ""):
        self.status = status
        super().__init__(message)

    @property
    def shown_infeasible(self) -> bool:
        return self.status in self.INFEASIBLE_STATUSES


class ToleranceError(CraneError):
    """A reproduced quantity is outside the tolerance stated for it (``cranectl reproduce``)."""

    exit_code = EXIT_OUT_OF_TOLERANCE
