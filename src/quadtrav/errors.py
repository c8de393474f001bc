"""One error type for bad input, and the one place that turns it into a message.

Every stage and command raises :class:`QuadtravError` for input it cannot use (a
malformed heightmap, a config typo, an unreadable file). Entry points catch it and print a
single line ``error: <where>: <what>`` with a non-zero exit code, instead of a traceback.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

EXIT_BAD_INPUT = 2


class QuadtravError(Exception):
    """Bad input: ``where`` names the file or config key, ``problem`` says what is wrong."""

    def __init__(self, where: str | Path, problem: str):
        self.where = str(where)
        self.problem = problem
        super().__init__(f"{self.where}: {problem}")


def fail(error: QuadtravError) -> NoReturn:
    """Print ``error`` as one line on stderr and exit with :data:`EXIT_BAD_INPUT`."""
    print(f"error: {error}", file=sys.stderr)
    raise SystemExit(EXIT_BAD_INPUT)


def run_main(main: Callable[[], object]) -> None:
    """Run an entry point, turning :class:`QuadtravError` into one line and an exit code."""
    try:
        main()
    except QuadtravError as error:
        fail(error)
