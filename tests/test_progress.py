"""A bar whose work passes its total grows with it: no warning, no lost total, no error."""

from __future__ import annotations

import io
import warnings

from tqdm import TqdmWarning

from quadtrav.progress import GrowingBar


def test_a_bar_past_its_total_grows_to_the_count_and_draws_every_step():
    out = io.StringIO()
    with warnings.catch_warnings():
        warnings.simplefilter("error", TqdmWarning)
        with GrowingBar(total=1.0, file=out, mininterval=0, miniters=1,
                        bar_format="{n:.1f}/{total:.1f}") as bar:
            for _ in range(4):
                bar.update(0.7)  # 2.8 of 1.0: far past where tqdm drops the total
    drawn = [line.strip() for line in out.getvalue().replace("\r", "\n").splitlines()
             if line.strip()]
    assert bar.total == bar.n == 0.7 * 4
    assert drawn[-1] == "2.8/2.8" and "1.4/1.4" in drawn


def test_a_bar_within_its_total_keeps_it():
    with GrowingBar(total=10, file=io.StringIO()) as bar:
        bar.update(3)
        bar.update()
    assert (bar.n, bar.total) == (4, 10)
