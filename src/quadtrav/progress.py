"""Progress bars whose work may pass the total they were given.

A bar's total is sometimes an estimate: the rollouts of a heightmap count simulated seconds
against a budget that the trials running when it is met carry past. tqdm drops a total that
its count passes (it becomes None, and a format such as ``{total:.1f}`` then raises), and
clamps the bar's fraction with a warning. :class:`GrowingBar` raises its total to the count
before each update instead, so a bar never ends a run and its last line reads the work done.
"""

from __future__ import annotations

from tqdm import tqdm


class GrowingBar(tqdm):
    """A ``tqdm`` bar whose total grows to its count when the work passes it."""

    def update(self, n: float | None = 1) -> bool | None:
        step = 1 if n is None else n
        if self.total is not None and self.n + step > self.total:
            self.total = self.n + step
        return super().update(n)
