"""Marked blocks in Markdown pages, filled from the reports.

A page holds a rendered block as::

    <!-- reports:NAME -->
    ...what the renderer made of the reports...
    <!-- /reports -->

:func:`render_page` replaces each block's body with what :data:`quadtrav.docs.render.BLOCKS`
makes of NAME; everything outside the markers is the page's own text.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from pathlib import Path

from quadtrav.errors import QuadtravError

BLOCK = re.compile(r"(?P<open><!-- reports:(?P<name>[a-z0-9-]+) -->\n)(?P<body>.*?)"
                   r"(?P<close><!-- /reports -->)", re.DOTALL)
OPENING = re.compile(r"<!-- reports:(?P<name>[^ ]*) -->")


def block_names(text: str) -> Iterator[str]:
    """The names of the blocks in a page, in order."""
    for match in BLOCK.finditer(text):
        yield match.group("name")


def render_page(text: str, render: Callable[[str], str], where: str | Path) -> str:
    """``text`` with every block's body replaced by ``render(name)``; a block opened and
    never closed, or one of an unknown name, is one error naming the page."""
    if len(OPENING.findall(text)) != len(BLOCK.findall(text)):
        raise QuadtravError(where, "a `<!-- reports:NAME -->` block without its "
                                   "`<!-- /reports -->`")

    def fill(match: re.Match[str]) -> str:
        body = render(match.group("name")).rstrip("\n")
        return f"{match.group('open')}{body}\n{match.group('close')}"

    return BLOCK.sub(fill, text)
