"""The errors of a file the application cannot use: one message per problem.

Scenario files (`ScenarioError`) and sweep files (``sweep.schema.SweepError``) report every
problem at once, each message reading ``path: what is wrong``; the CLI prints them one per line
after the file name and exits 2. Inside a pydantic validator, problems are raised as
`FieldProblems` (paths relative to the model validated), which the error formatting turns into
those messages, one each.
"""

from __future__ import annotations

from collections.abc import Sequence

#: A location in a file: keys and list indices, ``("robots", "speeds", 3)``.
Location = tuple[str | int, ...]


class ProblemsError(ValueError):
    """A file that cannot be used; ``problems`` holds one message per problem."""

    def __init__(self, problems: Sequence[str]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class ScenarioError(ProblemsError):
    """A scenario that cannot be run; ``problems`` holds one message per problem.

    Each message reads ``path: what is wrong``, the path dotted with list indices in
    brackets (``robots.speeds[3]: must be > 0``).
    """


class FieldProblems(ValueError):
    """Raised inside a model validator: ``(location, message)`` pairs, the locations relative
    to the model validated (pydantic passes the exception on; `format_validation_error` puts
    each pair on a line of its own)."""

    def __init__(self, problems: Sequence[tuple[Location, str]]) -> None:
        self.problems = list(problems)
        super().__init__("; ".join(message for _, message in self.problems))


def raise_problems(problems: Sequence[tuple[Location, str]]) -> None:
    """Raise `FieldProblems` if there are any."""
    if problems:
        raise FieldProblems(problems)
