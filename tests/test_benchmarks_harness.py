"""The benchmark harness: section discovery, the document's sections kept across partial runs, interleaving,
regeneration refusing to drop the peers' columns.

Nothing here is timed (speed is measured by ``python -m benchmarks`` itself).
"""

from __future__ import annotations

import re
from importlib import import_module
from types import SimpleNamespace

import pytest

import benchmarks
from benchmarks import __main__ as harness
from benchmarks import regenerate
from benchmarks.__main__ import discover, parse_sections, render
from segue.io.bvh import read_bvh


def test_sections_are_found_by_module_name_load_first():
    names = discover()
    assert names[0] == "load"
    assert all((benchmarks.REPO / "benchmarks" / f"bench_{name}.py").is_file() for name in names)


def test_a_partial_run_keeps_the_other_sections():
    sections = {"load": "## Load\n\nold table\n", "ik": "## IK\n\nik table\n"}
    document = render(["load", "ik"], sections)
    assert document.startswith("# Benchmarks\n") and "## Machine" in document
    assert parse_sections(document) == sections
    updated = parse_sections(document) | {"ik": "## IK\n\nnew table\n"}
    again = parse_sections(render(["load", "ik"], updated))
    assert again == {"load": "## Load\n\nold table\n", "ik": "## IK\n\nnew table\n"}


def test_compare_interleaves_rounds_and_stops_slow_cases_after_their_budget():
    calls: list[str] = []
    cases = {name: (lambda name=name: calls.append(name)) for name in ("a", "b", "c")}
    timings = benchmarks.compare(cases, rounds=4, budget=float("inf"))
    assert calls[:3] == ["a", "b", "c"]  # the untimed first call of each
    assert calls[3:] == ["a", "b", "c", "b", "c", "a", "c", "a", "b", "a", "b", "c"]
    assert all(timing.runs == 4 for timing in timings.values())
    calls.clear()
    timings = benchmarks.compare(cases, rounds=10, budget=0.0, min_runs=3)
    assert all(timing.runs == 3 for timing in timings.values()) and len(calls) == 3 + 9


def test_running_one_section_rewrites_only_that_section(tmp_path, monkeypatch):
    document = tmp_path / "benchmarks.md"
    document.write_text(render(["load", "ik"], {"load": "## Load\n\nold\n", "ik": "## IK\n\nkept\n"}))
    monkeypatch.setattr(harness, "run_section", lambda name: (f"## {name}\n\nnew\n", True))
    machine = harness.parse_machine(document.read_text())
    document.write_text(document.read_text().replace(machine, "|  |  |\n| :--- | :--- |\n| CPU | the earlier one |"))
    assert harness.main(["load", "-o", str(document)]) == 0
    assert parse_sections(document.read_text()) == {"load": "## load\n\nnew\n", "ik": "## IK\n\nkept\n"}
    assert "| CPU | the earlier one |" in harness.parse_machine(document.read_text())  # the header is kept too
    monkeypatch.setattr(harness, "run_section", lambda name: (f"## {name}\n\nbroken\n", False))
    assert harness.main(["load", "-o", str(document)]) == 1


def test_the_sections_peers_are_the_bench_extra():
    tomllib = pytest.importorskip("tomllib")
    extra = tomllib.loads((benchmarks.REPO / "pyproject.toml").read_text())["project"]["optional-dependencies"]["bench"]
    wanted = {re.split(r"[<>=~!\[; ]", requirement, maxsplit=1)[0] for requirement in extra}
    declared = {peer for name in discover() for peer in getattr(import_module(f"benchmarks.bench_{name}"), "PEERS", ())}
    assert declared == wanted


def test_regenerate_refuses_without_the_bench_extra_unless_its_sections_are_skipped(monkeypatch, capsys):
    monkeypatch.setattr(benchmarks, "version", lambda distribution: None if distribution == "bvhio" else "1")
    ran: list[list[str]] = []
    monkeypatch.setattr(regenerate.subprocess, "run", lambda command, **_: ran.append(command) or SimpleNamespace(returncode=0))
    assert regenerate.main([]) == 2 and ran == []
    assert "section load needs bvhio" in capsys.readouterr().err
    assert regenerate.main(["--skip", "load"]) == 0
    assert ran[0][1:3] == ["-m", "benchmarks"] and "load" not in ran[0] and "ik" in ran[0]
    ran.clear()
    assert regenerate.main(["--skip", "benchmarks"]) == 0 and all(command[2] != "benchmarks" for command in ran)
    ran.clear()
    everything = ["--skip", "load"] + [word for name in discover() if name != "load" for word in ("--skip", name)]
    assert regenerate.main(everything) == 0 and all(command[2] != "benchmarks" for command in ran)


def test_a_marked_section_of_the_evaluation_is_replaced_in_place_or_appended(tmp_path):
    from benchmarks.inbetween import KEPT_SECTION, put_section

    path = tmp_path / "evaluation.md"
    put_section(path, "plots", "## Plots\n\nfirst\n")
    assert path.read_text() == "<!-- plots -->\n## Plots\n\nfirst\n<!-- end plots -->\n"
    path.write_text("# Evaluation\n\n" + path.read_text() + "\n## After\n")
    put_section(path, "balance_eval", "## Balance\n\nB\n")
    put_section(path, "plots", "## Plots\n\nsecond\n")
    assert path.read_text() == (
        "# Evaluation\n\n<!-- plots -->\n## Plots\n\nsecond\n<!-- end plots -->\n\n## After\n\n"
        "<!-- balance_eval -->\n## Balance\n\nB\n<!-- end balance_eval -->\n"
    )
    assert [match.group(1) for match in KEPT_SECTION.finditer(path.read_text())] == ["plots", "balance_eval"]


def test_the_start_up_section_reads_importtime_per_package(tmp_path):
    from benchmarks.bench_import import INBETWEEN_FRAMES, INBETWEEN_FPS, commands, package_times, profile_rows

    output = "\n".join([
        "import time: self [us] | cumulative | imported package",
        "import time:       100 |        100 |   numpy.core",
        "import time:       400 |        500 | numpy",
        "import time:      2000 |       2000 |     segue.model",
        "import time:      1000 |       3500 | segue",
        "import time:        50 |         50 | json",
    ])
    times = package_times(output)
    assert times == pytest.approx({"numpy": 500e-6, "segue": 3000e-6, "json": 50e-6})
    rows = profile_rows(times, shown=2)
    assert [name for name, _ in rows] == ["`numpy`", "`segue`", "everything else (1 packages, the standard library among them)", "**all**"]
    assert rows[-1][1] == benchmarks.milliseconds(3550e-6)
    timed = commands(tmp_path)
    assert {"python -c 'import numpy'", "python -c 'import segue'", "segue --version", "segue inbetween"} <= set(timed)
    assert any(name.startswith("segue info ") for name in timed)
    clip = read_bvh(tmp_path / "walk65.bvh")
    assert (clip.num_frames, clip.fps) == (INBETWEEN_FRAMES, INBETWEEN_FPS)
    assert str(tmp_path / "walk65.bvh") in timed["segue inbetween"]
