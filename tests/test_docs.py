"""README.md and docs/: rendered from the committed reports, every link resolves, every
command shown exists."""

import importlib.util
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from quadtrav.cli import app
from quadtrav.docs.blocks import render_page
from quadtrav.docs.render import BLOCKS, pages, render
from quadtrav.errors import QuadtravError

from .conftest import ROOT

PAGES = pages(ROOT)
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^```(?:bash)?\n(.*?)^```", re.DOTALL | re.MULTILINE)


def test_committed_pages_are_what_the_renderer_makes_of_the_committed_reports():
    made = render(ROOT)
    stale = [str(page.relative_to(ROOT)) for page, text in made.items()
             if page.read_text() != text]
    assert not stale, f"run `quadtrav docs`: {stale} differ from what reports/ renders"


def test_every_block_name_is_known_and_rendered_somewhere():
    used = {name for page in PAGES for name in re.findall(r"<!-- reports:([a-z0-9-]+) -->",
                                                          page.read_text())}
    assert used <= set(BLOCKS)
    assert {"glance", "repro-time", "stage-times"} <= used


def test_a_block_is_filled_and_the_text_around_it_kept():
    page = "before\n<!-- reports:x -->\nold\n<!-- /reports -->\nafter\n"
    assert render_page(page, lambda name: f"new {name}", "page.md") == \
        "before\n<!-- reports:x -->\nnew x\n<!-- /reports -->\nafter\n"


def test_the_repro_time_names_the_stages_it_did_not_time(tmp_path):
    import json

    from quadtrav.docs.render import Reports, repro_time

    (tmp_path / "dvc.yaml").write_text("stages:\n  terrain: {cmd: a}\n  train: {cmd: b}\n"
                                       "  study: {cmd: c}\n")
    (tmp_path / "reports").mkdir()
    row = {"busy_ms": 60_000, "started_ms": 0, "ended_ms": 60_000, "runs": 1}
    stages = [{**row, "stage": "terrain"}, {**row, "stage": "train@improved"}]
    (tmp_path / "reports/stage_times.json").write_text(
        json.dumps({"commit": "abcdef0", "stages": stages}))
    text = repro_time(Reports(tmp_path / "reports"))
    assert text.endswith("That time has none of the stages study (no run of theirs in the "
                         "measurement).")


def test_a_paused_runs_time_is_its_stages_summed_with_the_span_beside(tmp_path):
    import json

    from quadtrav.docs.render import Reports, repro_time

    (tmp_path / "reports").mkdir()
    stages = [{"stage": "terrain", "busy_ms": 60_000, "started_ms": 0, "ended_ms": 60_000,
               "runs": 1},  # then an hour's pause before the next stage
              {"stage": "ceiling", "busy_ms": 120_000, "started_ms": 3_660_000,
               "ended_ms": 3_780_000, "runs": 1}]
    (tmp_path / "reports/stage_times.json").write_text(
        json.dumps({"commit": "abcdef0", "stages": stages}))
    text = repro_time(Reports(tmp_path / "reports"))
    assert text.startswith("`make repro`'s stages took **3.0 min** one after another at "
                           "abcdef0")
    assert "2.0 min of it the label-ceiling probe (first start to last end 63.0 min, with " \
        "the pause)." in text
    stages[1].update(started_ms=60_000, ended_ms=180_000)  # no pause: the span
    (tmp_path / "reports/stage_times.json").write_text(
        json.dumps({"commit": "abcdef0", "stages": stages}))
    assert repro_time(Reports(tmp_path / "reports")).startswith(
        "`make repro` took **3.0 min** at abcdef0")


def test_the_architecture_gap_is_the_lead_with_its_standard_error_per_size():
    from quadtrav.docs.render import architecture_gap

    def point(maps, accuracy, sd, auc):
        return {"maps": maps, "seeds": 4, "accuracy": {"mean": accuracy, "std": sd},
                "auc": {"mean": auc, "std": 0.0}}

    report = {"series": {
        "baseline": {"points": [point(12, 0.80, 0.02, 0.88), point(60, 0.82, 0.0, 0.89)]},
        "improved": {"points": [point(12, 0.81, 0.02, 0.88), point(60, 0.85, 0.0, 0.90),
                                point(240, 0.86, 0.0, 0.91)]}}}
    rows = architecture_gap(report).splitlines()[2:]
    # 12 maps: +1.0 points, SE sqrt(2 * 2^2 / 4) = 1.4: within two; 240: baseline has none
    assert rows == ["| 12 | +1.0 ± 1.4 | +0.000 ± 0.000 | neither |",
                    "| 60 | +3.0 ± 0.0 | +0.010 ± 0.000 | accuracy, AUC |"]


def test_the_scaling_profile_block_names_its_run_and_draws_its_kept_report(tmp_path):
    import json

    from quadtrav.docs.render import Reports, scaling_profile

    def point(maps, accuracy):
        return {"maps": maps, "cell": f"c{maps}", "seeds": 3,
                "accuracy": {"mean": accuracy, "std": 0.01}, "auc": {"mean": 0.9, "std": 0.0},
                "fpr": {"mean": 0.25, "std": 0.0}, "best_val_acc": {"mean": 0.84, "std": 0.0}}

    kept = tmp_path / "scaling_profile"
    kept.mkdir()
    (kept / "scaling.json").write_text(json.dumps({"series": {
        "baseline": {"points": [point(12, 0.80), point(240, 0.84)]},
        "improved": {"points": [point(12, 0.81), point(240, 0.86)]}}}))
    row = {"runs": 1, "busy_ms": 1}
    (kept / "stage_times.json").write_text(json.dumps({"commit": "abcdef0123", "note": "n",
        "stages": [{**row, "stage": "rollouts", "started_ms": 0, "ended_ms": 60_000},
                   {**row, "stage": "scaling", "started_ms": 90_000, "ended_ms": 5_400_000}]}))
    text = scaling_profile(Reports(tmp_path))
    assert text.startswith("Run at abcdef0 (n); its stages took 90.0 min")
    assert "| improved | 240 | `c240` | 86.0% ± 1.0 | 0.900 | 25.0% | 84.0% |" in text
    assert "| 240 | +2.0 ± 0.8 | +0.000 ± 0.000 | accuracy |" in text


def test_the_symmetry_pairs_are_grouped_by_where_the_robot_stands(tmp_path):
    import json

    from quadtrav.docs.render import Reports, symmetry

    def row(value, passed, mirrored, differ, spread):
        return {"value": value, "seeds": 4, "passed": passed, "passed_mirrored": mirrored,
                "outcomes_differ": differ, "max_distance_difference_m": spread}

    rows = [row(0.1, 4, 4, 0, 0.01), row(0.2, 2, 3, 1, 2.0), row(0.3, 0, 0, 2, 0.05)]
    (tmp_path / "robot").mkdir()
    (tmp_path / "robot/symmetry.json").write_text(json.dumps({
        "config": {"seeds": 4}, "sweeps": {"step": {"unit": "m", "rows": rows}},
        "totals": {"runs": 12, "passed": 6, "passed_mirrored": 7, "outcomes_differ": 3}}))
    text = symmetry(Reports(tmp_path))
    assert "| step (m) | 0.1: 4 / 4, 0.2: 2 / 3 (1), 0.3: 0 / 0 (2) |" in text
    assert ("Where every seed passed both ways (1 sizes), 0 of 4 pairs ended differently, "
            "the distances within 0.01 m; where none passed (1 sizes), 2 of 4 pairs") in text
    assert text.endswith("at the edge between (1 sizes), 1 of 4 pairs ended differently.")


def test_an_unclosed_block_names_the_page():
    with pytest.raises(QuadtravError, match=r"page\.md: a `<!-- reports:NAME -->` block"):
        render_page("<!-- reports:x -->\nno end\n", lambda name: "", "page.md")


def test_readme_is_a_page_a_newcomer_reads_in_five_minutes():
    assert len((ROOT / "README.md").read_text()) <= 12_000


def slug(heading: str) -> str:
    """GitHub's anchor of a heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower().replace("`", ""))
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    text = FENCE.sub("", page.read_text())
    return {slug(line.lstrip("#")) for line in text.splitlines() if line.startswith("#")}


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_link_resolves_to_a_file_and_heading_of_the_repo(page):
    broken = []
    for target in LINK.findall(FENCE.sub("", page.read_text())):
        if re.match(r"[a-z]+:", target):
            continue  # https:, mailto:
        path, _, anchor = target.partition("#")
        where = (page.parent / path).resolve() if path else page
        if not where.exists():
            broken.append(f"{target} (no file)")
        elif anchor and where.suffix == ".md" and anchor not in anchors(where):
            broken.append(f"{target} (no heading)")
    assert not broken, f"{page.relative_to(ROOT)}: {broken}"


def commands() -> list[list[str]]:
    found = []
    for block in FENCE.findall((ROOT / "README.md").read_text()):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split("#", 1)[0].strip()
            for part in filter(None, (p.strip() for p in line.split("&&"))):
                words = shlex.split(part)
                while words and "=" in words[0]:  # VAR=value before the command
                    words = words[1:]
                if words and words[0] in {"make", "quadtrav", "python", "dvc", "dask"}:
                    found.append(words)
    return found


def test_every_command_in_the_readme_is_real():
    made_targets = set(re.findall(r"^([a-z][\w-]*):", (ROOT / "Makefile").read_text(),
                                  re.MULTILINE))
    quadtrav = {command.name or command.callback.__name__.replace("_", "-")
                for command in app.registered_commands}
    checked = set()
    for words in commands():
        tool, sub = words[0], words[1]
        if tool == "make":
            assert sub in made_targets, f"no make target {sub!r}"
        elif tool == "quadtrav":
            assert sub in quadtrav, f"no quadtrav command {sub!r}"
            assert CliRunner().invoke(app, [sub, "--help"]).exit_code == 0
        elif tool == "python":
            assert sub == "-m" and importlib.util.find_spec(words[2]), words
        elif (tool, sub) not in checked:  # dvc, dask: the subcommand exists
            checked.add((tool, sub))
            executable = Path(sys.executable).parent / tool
            result = subprocess.run([str(executable), sub, "--help"], capture_output=True)
            assert result.returncode == 0, f"`{tool} {sub}` is not a command"
    assert len(commands()) >= 10


def test_every_quadtrav_command_has_help_with_an_example():
    for command in app.registered_commands:
        name = command.name or command.callback.__name__.replace("_", "-")
        result = CliRunner().invoke(app, [name, "--help"], terminal_width=200)
        assert result.exit_code == 0, (name, result.output)
        assert "Example: quadtrav" in " ".join(result.output.split()), name


def test_the_robot_comparisons_cost_says_when_its_run_resumed_robots():
    from quadtrav.docs.render import robots_cost

    walked = {"terrains_walked_this_run": 16}
    kept = {"terrains_walked_this_run": 0}
    assert robots_cost({"wall_s": 1236.0, "robots": [walked, walked]}) == "20.6 min"
    assert robots_cost({"wall_s": 526.7, "robots": [kept, walked]}) == "8.8 min for 1 of 2 robots"
