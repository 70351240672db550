"""Errors that a user can act on.

Every error the user can fix is a :class:`PhysvalError` subclass whose message is a single line;
the CLI prints it and exits with status 2. A traceback reaching the user is a bug.
"""

from __future__ import annotations

from dataclasses import dataclass


class PhysvalError(Exception):
    """Base class of every error physval reports to the user."""

    exit_status = 2


@dataclass(frozen=True)
class Problem:
    """One problem found in an input file.

    Attributes
    ----------
    file : str
        The file's name (as given by the user).
    row : int or None
        The row as a spreadsheet shows it (header is row 1), or None for a file-level problem.
    column : str or None
        The column's header, or None.
    reason : str
        What is wrong, in a few words.
    """

    file: str
    row: int | None
    column: str | None
    reason: str

    def __str__(self) -> str:
        where = self.file
        if self.row is not None:
            where += f", row {self.row}"
        if self.column is not None:
            where += f", column '{self.column}'"
        return f"{where}: {self.reason}"


class CampaignError(PhysvalError):
    """A campaign has one or more problems; all of them are listed."""

    def __init__(self, problems: list[Problem]):
        self.problems = list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))


class StoreError(PhysvalError):
    """The store cannot do what was asked (unknown id, corrupted file, lock held...)."""


class UnknownSolverError(PhysvalError):
    """No solver of that name is registered, or a variant value is not allowed."""


class ConvergenceError(PhysvalError):
    """A solver or reference computation did not converge.

    Raised instead of returning a plausible-looking wrong answer.
    """
