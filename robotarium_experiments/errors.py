"""The error of a file the application cannot use: one message per problem.

Scenario files (`ScenarioError`) and sweep files (`SweepError`) report every problem at once,
each message reading ``path: what is wrong``; the CLI prints them one per line after the file
name and exits 2.
"""

from __future__ import annotations

from collections.abc import Sequence


class ProblemsError(ValueError):
    """A file that cannot be used; ``problems`` holds one message per problem."""

    def __init__(self, problems: Sequence[str]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))
