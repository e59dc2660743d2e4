"""Exceptions raised by :mod:`lmi_design`: one base class, specific subclasses carrying data."""

from __future__ import annotations


class LmiDesignError(Exception):
    """Base class of every error raised by :mod:`lmi_design`."""


class PartitionError(LmiDesignError, ValueError):
    """The generalized plant cannot be split with the given ``nmeas`` / ``ncon``.

    Attributes
    ----------
    argument : str
        Which argument is wrong (``"nmeas"``, ``"ncon"``, ``"P"``, ...).
    expected : str
        What was expected, in words.
    received : object
        What came in.
    """

    def __init__(self, argument: str, expected: str, received: object) -> None:
        self.argument = argument
        self.expected = expected
        self.received = received
        super().__init__(f"{argument}: expected {expected}; got {received!r}")


class NonFiniteData(LmiDesignError, ValueError):
    """A matrix handed to the synthesis has NaN or infinite entries.

    Attributes
    ----------
    name : str
        Name of the offending matrix (``"A"``, ``"B1"``, ...).
    """

    def __init__(self, name: str) -> None:
        self.name = name
        super().__init__(f"matrix {name} has non-finite (NaN or inf) entries")


class NotStabilizable(LmiDesignError):
    """``(A, B2)`` is not stabilizable or ``(C2, A)`` is not detectable: no controller exists.

    Attributes
    ----------
    pair : str
        ``"(A, B2)"`` (stabilizability) or ``"(C2, A)"`` (detectability).
    modes : list of complex
        The eigenvalues of ``A`` that fail the PBH rank test (continuous: ``Re λ ≥ 0``;
        discrete: ``|λ| ≥ 1``).
    """

    def __init__(self, pair: str, modes: list[complex]) -> None:
        self.pair = pair
        self.modes = list(modes)
        what = "stabilizable" if pair == "(A, B2)" else "detectable"
        super().__init__(
            f"{pair} is not {what}: unstable modes {[complex(m) for m in self.modes]} fail the "
            "PBH rank test, so no stabilizing controller exists"
        )


class AssumptionViolation(LmiDesignError):
    """A standing assumption of the Riccati (Glover–Doyle) method does not hold.

    Attributes
    ----------
    assumption : str
        Which assumption failed, e.g. ``"D12 full column rank"``,
        ``"no imaginary-axis zeros of (A, B2, C1, D12)"``, ``"D11 = 0"``.
    detail : str
        The numbers behind the verdict (ranks, offending zeros).
    """

    def __init__(self, assumption: str, detail: str) -> None:
        self.assumption = assumption
        self.detail = detail
        super().__init__(
            f"Riccati H∞/H2 assumption violated: {assumption} ({detail}); "
            "method='lmi' handles this case"
        )


class InfeasibleLMI(LmiDesignError):
    """The LMIs have no solution at the requested level.

    Raised for a level proven out of reach (the backend's infeasibility verdict, or a requested
    level below a computed optimum); a backend that fails without a verdict raises
    :class:`SolverFailed` instead (``proven_infeasible`` stays for callers that constructed
    this error with a failure status themselves).

    Attributes
    ----------
    gamma : float or None
        The performance level that was tried (``None`` when it was a decision variable).
    solver_status : str
        The raw status the backend reported (e.g. cvxpy's ``"infeasible"``).
    solver : str
        The backend name.
    optimal_level : float or None
        The optimal level, when it was computed and lies above ``gamma``.
    proven_infeasible : bool
        True when the backend reported infeasibility (``"infeasible"``,
        ``"infeasible_inaccurate"``) or our Riccati γ-test failed (inferred when not given);
        False when the backend failed without a verdict (e.g. ``"solver_error"``): then
        nothing is proven about the level, and the message says so.
    """

    def __init__(
        self,
        gamma: float | None,
        solver_status: str,
        solver: str = "",
        optimal_level: float | None = None,
        proven_infeasible: bool | None = None,
    ) -> None:
        self.gamma = gamma
        self.solver_status = solver_status
        self.solver = solver
        self.optimal_level = optimal_level
        if proven_infeasible is None:  # the backend's verdict; our Riccati tests are exact
            proven_infeasible = solver == "riccati" or solver_status.startswith("infeasible")
        self.proven_infeasible = proven_infeasible
        level = "the optimal level" if gamma is None else f"gamma = {gamma:.6g}"
        why = f"{solver or 'solver'} status {solver_status!r}"
        if optimal_level is not None:
            why += f"; the optimal level is {optimal_level:.9g}"
        verdict = (
            "LMIs infeasible" if self.proven_infeasible else "no solution found (solver failed)"
        )
        super().__init__(f"{verdict} at {level}: {why}")


class SolverFailed(LmiDesignError):
    """The conic solver failed without a verdict: nothing is proven about the level.

    Distinct from :class:`InfeasibleLMI` (a level the LMIs are proven not to reach): the
    backend stopped on a numerical error, so the problem may well be feasible, and another
    method or backend may solve it.

    Attributes
    ----------
    gamma : float or None
        The performance level that was tried (``None`` when it was a decision variable).
    solver_status : str
        The raw status the backend reported (e.g. cvxpy's ``"solver_error"``).
    solver : str
        The backend name.
    what : str
        Which solve failed (e.g. ``"H∞ optimal-level solve"``).
    hint : str
        What to try instead.
    """

    def __init__(
        self,
        gamma: float | None,
        solver_status: str,
        solver: str = "",
        what: str = "LMI solve",
        hint: str = "try method='riccati' (regular plants) or another solver (solver='SCS', 'MOSEK')",
    ) -> None:
        self.gamma = gamma
        self.solver_status = solver_status
        self.solver = solver
        self.what = what
        self.hint = hint
        self.proven_infeasible = False
        level = "the optimal level" if gamma is None else f"gamma = {gamma:.6g}"
        super().__init__(
            f"{what} at {level}: {solver or 'solver'} failed with status {solver_status!r} "
            f"(nothing is proven about feasibility); {hint}"
        )


class RiccatiInfeasible(InfeasibleLMI):
    """The Riccati (Glover–Doyle) γ-test fails at the requested level: no controller reaches it.

    Raised by ``hinfsyn(..., method="riccati", gamma=g)`` for ``g`` at or below the optimal
    level.  The test is exact up to rounding (no conic solver is involved), so
    ``proven_infeasible`` is True.

    Attributes
    ----------
    gamma : float
        The level that was tested.
    condition : str
        Which condition of the test failed, with its numbers (``γ`` not above the ``D11`` bound,
        no stabilising ``X∞``/``Y∞``, ``X∞``/``Y∞`` not positive semidefinite, or
        ``ρ(X∞Y∞) ≥ γ²``).
    optimal_level : float or None
        The optimal level of the plant (Riccati bisection), when it could be computed.
    """

    def __init__(self, gamma: float, condition: str, optimal_level: float | None = None) -> None:
        self.condition = condition
        super().__init__(gamma, condition, "riccati", optimal_level, proven_infeasible=True)
        why = f"; the optimal level is {optimal_level:.9g}" if optimal_level is not None else ""
        self.args = (
            f"Riccati γ-test failed at gamma = {gamma:.6g}: {condition}, so no controller "
            f"reaches ‖lft(P, K)‖∞ < gamma{why}",
        )


class SolverUnavailable(LmiDesignError):
    """The requested conic solver is not installed.

    Attributes
    ----------
    solver : str
        Requested solver name.
    install_hint : str
        What to ``pip install``.
    """

    def __init__(self, solver: str, install_hint: str) -> None:
        self.solver = solver
        self.install_hint = install_hint
        super().__init__(f"solver {solver!r} is not installed; {install_hint}")


class CertificateFailed(LmiDesignError):
    """No reconstructed controller passed the closed-loop certificate.

    Attributes
    ----------
    gamma_target : float
        The level the last rebuilt controller was meant to achieve.
    gamma_achieved : float
        Its recomputed closed-loop ``‖lft(P, K)‖∞`` (``inf`` when the loop is unstable).
    attempts : int
        How many back-off levels were tried.
    """

    def __init__(self, gamma_target: float, gamma_achieved: float, attempts: int) -> None:
        self.gamma_target = gamma_target
        self.gamma_achieved = gamma_achieved
        self.attempts = attempts
        super().__init__(
            f"no certified controller after {attempts} back-off levels: last target "
            f"{gamma_target:.6g}, achieved closed-loop norm {gamma_achieved:.6g}"
        )


class RegionError(LmiDesignError, ValueError):
    """An LMI region was specified with invalid geometry.

    Attributes
    ----------
    argument : str
        The offending parameter.
    received : float
        Its value.
    """

    def __init__(self, argument: str, expected: str, received: float) -> None:
        self.argument = argument
        self.received = received
        super().__init__(f"{argument}: expected {expected}; got {received!r}")


def solve_failure(
    gamma: float | None, solver_status: str, solver: str, what: str = "LMI solve"
) -> InfeasibleLMI | SolverFailed:
    """The error for a conic solve that returned no solution: :class:`InfeasibleLMI` when the
    backend's status is an infeasibility verdict (``"infeasible"``,
    ``"infeasible_inaccurate"``), :class:`SolverFailed` otherwise (``"solver_error"``,
    ``"iteration_limit"``, ``"unbounded"``, ...: nothing proven)."""
    if solver_status.startswith("infeasible"):
        return InfeasibleLMI(gamma, solver_status, solver)
    return SolverFailed(gamma, solver_status, solver, what)
