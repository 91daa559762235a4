"""User-facing errors: bad input is reported as one clear line per problem, exit status 2."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Problem:
    """One thing wrong with an input: where (file, path into the document), what, and a fix."""

    file: str
    where: str
    what: str
    fix: str | None = None

    def __str__(self) -> str:
        loc = f"{self.file}: {self.where}: " if self.where else f"{self.file}: "
        return loc + self.what + (f" (fix: {self.fix})" if self.fix else "")


class UserError(Exception):
    """Bad input. Carries every problem found; the CLI prints each on its own line, exits 2."""

    def __init__(self, problems: list[Problem] | Problem | str):
        if isinstance(problems, (Problem, str)):
            problems = [problems]
        self.problems = [p if isinstance(p, Problem) else Problem("", "", p) for p in problems]
        super().__init__("\n".join(str(p).lstrip(": ") for p in self.problems))
