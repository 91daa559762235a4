"""User-facing errors: bad input is reported as one clear line per problem, exit status 2."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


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


def kind_of(v: Any) -> str:
    """What a document value is, for messages: 'a string ('abc')', 'a list of 3 items', ..."""
    if v is None:
        return "nothing (null)"
    if isinstance(v, bool):
        return f"a boolean ({v})"
    if isinstance(v, str):
        return f"a string ({v[:30]!r})"
    if isinstance(v, int) and abs(v) > 10**20:
        return f"a number ({len(str(abs(v)))} digits)"
    if isinstance(v, (int, float)):
        return f"a number ({v})"
    if isinstance(v, dict):
        return "a mapping"
    if isinstance(v, list):
        return f"a list of {len(v)} items"
    return type(v).__name__
