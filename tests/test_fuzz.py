"""The readers of users' files fuzzed (issue 17): every mutated real file parses or raises the declared error
(``BVHError``, ``ContactFileError``, ``SupportPointFileError``, ``LimitFileError``, ``MappingFileError``) naming the
file and its line, quickly; the CLI says so in one line.

Short runs of the harness in ``benchmarks/fuzzing.py`` with fixed seeds, and hypothesis driving the same
mutations (so that a failure shrinks to a small one). The long run (10⁵ inputs per kind) is
``python -m benchmarks fuzz``; its numbers are in docs/benchmarks.md.
"""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from benchmarks import fuzzing
from segue.cli import app

from .conftest import SHARED

#: inputs of the short run of each kind (a BVH input is read twice, by read_bvh and by parse_bvh).
SHORT = {"bvh": 600, "contacts-json": 1000, "contacts-csv": 700, "support-points": 1000, "limits": 700, "mapping": 1000}
#: CPU seconds over which a read fails here: a hang on any machine. The rule that no read takes a second is
#: the long run's (``python -m benchmarks fuzz``), measured, not a timed test on a shared machine.
STUCK = 10.0
SEED = 17
SRC = Path(__file__).resolve().parents[1] / "src"


def failures_text(failures) -> str:
    return "\n".join(f"input {i}: {outcome.status}: {outcome.message} — {made[:300]}" for i, made, outcome in failures[:8])


@pytest.fixture(scope="module")
def short_runs() -> dict[str, fuzzing.Tally]:
    return {kind: fuzzing.run(kind, count, SEED, slow=STUCK) for kind, count in SHORT.items()}


@pytest.mark.parametrize("kind", fuzzing.KINDS)
def test_the_seeds_are_real_files_that_read_cleanly(kind, tmp_path):
    seeds, source = fuzzing.seeds(kind)
    if not SHARED.is_dir():
        warnings.warn(f"fuzzing seeded from {source}", UserWarning)
    assert "bundled" in source or str(SHARED) in source
    assert len(seeds) >= 5
    outcomes = [fuzzing.check(seed, seed.data, tmp_path, STUCK) for seed in seeds]
    assert not [o for o in outcomes if o.failed], [o.message for o in outcomes if o.failed]
    parsed = sum(o.status == "parsed" for o in outcomes)
    assert parsed >= len(seeds) - 1  # all of them but the corpus's one malformed file


@pytest.mark.parametrize("kind", fuzzing.KINDS)
def test_a_short_fuzz_run_finds_no_failure(kind, short_runs):
    tally = short_runs[kind]
    assert tally.inputs == SHORT[kind]
    assert not tally.failures, failures_text(tally.failures)
    # the mutations do break files, and the errors name their line
    assert tally.counts["rejected-line"] > 0.6 * tally.inputs
    assert tally.counts["parsed"] > 0


def test_inputs_are_the_same_on_every_run():
    first = [fuzzing.fuzzed_input("bvh", SEED, index)[1] for index in range(20)]
    assert first == [fuzzing.fuzzed_input("bvh", SEED, index)[1] for index in range(20)]
    assert len(set(first)) == len(first)


@pytest.mark.parametrize("kind", fuzzing.KINDS)
@settings(max_examples=40, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_hypothesis_mutations_raise_only_the_declared_error(kind, data, tmp_path_factory):
    origin = data.draw(st.sampled_from(fuzzing.seeds(kind)[0]), label="seed")
    mutated, steps = fuzzing.mutate(origin.data, data.draw(st.randoms(use_true_random=False), label="rng"), kind)
    outcome = fuzzing.check(origin, mutated, tmp_path_factory.mktemp("fuzz"), STUCK)
    assert not outcome.failed, f"{outcome.status}: {outcome.message} — {origin.name}: {'; '.join(steps)}"


def rejected_inputs(kind: str, count: int, folder: Path) -> list[tuple[fuzzing.Seed, bytes, str, fuzzing.Outcome]]:
    """``count`` inputs of the short run of ``kind`` (every fifth) that the reader rejects, with their outcome."""
    found = []
    for index in range(0, SHORT[kind], 5):
        origin, data, steps = fuzzing.fuzzed_input(kind, SEED, index)
        outcome = fuzzing.check(origin, data, folder, STUCK)
        if outcome.status.startswith("rejected"):
            found.append((origin, data, f"input {index}: {'; '.join(steps)}", outcome))
        if len(found) == count:
            return found
    raise AssertionError(f"only {len(found)} rejected inputs")


def cli_command(kind: str, origin: fuzzing.Seed, path: Path, output: Path) -> list[str]:
    """The command that reads a file of ``kind`` made of ``origin``'s clip."""
    if kind == "bvh":
        return ["info", str(path)]
    if kind.startswith("contacts"):
        return ["metrics", str(origin.clip), "--contacts", str(path)]
    if kind == "mapping":
        return ["info", str(origin.clip), "--map", str(path)]
    option = {"support-points": "--support-points", "limits": "--limits"}[kind]
    return ["balance", str(origin.clip), "-o", str(output), option, str(path)]


@pytest.mark.parametrize(
    "kind, count",
    [("bvh", 40), ("contacts-json", 12), ("contacts-csv", 12), ("support-points", 8), ("limits", 8), ("mapping", 12)],
)
def test_the_cli_reports_fuzzed_files_in_one_line_with_exit_code_2(kind, count, tmp_path):
    runner = CliRunner()
    path = tmp_path / fuzzing.FILE_NAMES[kind]
    for origin, data, made, outcome in rejected_inputs(kind, count, tmp_path):
        path.write_bytes(data)
        result = runner.invoke(app, cli_command(kind, origin, path, tmp_path / "out.bvh"))
        assert result.exit_code == 2, f"{made}: exit code {result.exit_code}, {result.exception!r}"
        assert result.stdout == "", made
        error = f"segue: error: {outcome.message}"
        where = f"segue: error: {path}, line " if outcome.status == "rejected-line" else f"segue: error: {path}: "
        assert error.startswith(where), made
        lines = result.stderr.splitlines()
        if kind == "bvh":
            assert lines == [error], made
        else:  # besides warnings about the clip
            assert [line for line in lines if not line.startswith("segue: warning: ")] == [error], made


def test_the_cli_describes_the_fuzzed_files_the_reader_accepts(tmp_path):
    runner = CliRunner()
    path = tmp_path / fuzzing.FILE_NAMES["bvh"]
    described = 0
    for index in range(SHORT["bvh"]):
        origin, data, steps = fuzzing.fuzzed_input("bvh", SEED, index)
        if fuzzing.check(origin, data, tmp_path, STUCK).status != "parsed":
            continue
        path.write_bytes(data)
        result = runner.invoke(app, ["info", "--json", str(path)])
        assert result.exit_code == 0, f"input {index}: {'; '.join(steps)}: {result.stderr} {result.exception!r}"
        assert all(line.startswith("segue: warning: ") for line in result.stderr.splitlines())
        described += 1
        if described == 8:
            break
    assert described == 8


def test_the_superscript_channel_count_of_issue_17_through_the_real_command(tmp_path):
    clip = tmp_path / "clip.bvh"
    clip.write_text(
        "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS ³ Xrotation Yrotation Zrotation\n  End Site\n  {\n"
        "    OFFSET 0 1 0\n  }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n",
        encoding="utf-8",
    )
    done = subprocess.run(
        [sys.executable, "-m", "segue", "info", str(clip)],
        capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=str(SRC)), check=False,
    )
    assert done.returncode == 2
    assert done.stdout == ""
    assert done.stderr == f"segue: error: {clip}, line 5: expected the number of channels of 'Hips', found '³'\n"
