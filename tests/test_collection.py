"""The suite's own order: the files that declare the longest time-out are collected first, so
that side by side (``make test``: pytest-xdist, one file per worker in collection order) the
end-to-end pipeline test starts at once rather than last (tests/conftest.py)."""

from __future__ import annotations

from .conftest import ROOT, declared_timeout


def test_files_declaring_the_longest_time_out_come_first_each_file_whole(request):
    items = request.session.items
    files = [item.path for item in items]
    runs = [path for i, path in enumerate(files) if i == 0 or files[i - 1] != path]
    assert len(runs) == len(set(runs)), "a file's tests are split by another file's"
    longest = {path: max(declared_timeout(item) for item in items if item.path == path)
               for path in runs}
    assert [longest[path] for path in runs] == sorted(longest.values(), reverse=True)
    if any(path == ROOT / "tests" / "test_pipeline.py" for path in runs):
        assert runs[0] == ROOT / "tests" / "test_pipeline.py"  # the longest one declared
