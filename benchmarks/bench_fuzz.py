"""The readers of users' files fuzzed (issue 17): 10⁵ mutated real files of each kind, read in-process.

:func:`benchmarks.fuzzing.run` with a fixed seed for each of :data:`benchmarks.fuzzing.KINDS` (a BVH file read by
``read_bvh`` and by ``parse_bvh``, a contacts file in JSON and in CSV); :data:`LARGE_SHARE` of the BVH inputs are
mutations of whole large files rather than of excerpts. The section counts the outcomes: rejected with the
declared error naming a line, rejected without one, parsed, and the failures, which must all be 0 (other
exceptions or warnings, ill-formed messages, non-finite motions, read_bvh and parse_bvh disagreeing, reads
over a second of CPU time, hangs). Every failure is listed with the input that made it, which
``python -m benchmarks.fuzzing KIND SEED INDEX -o FILE`` writes out again.

Not a timing: the slowest rejection is in CPU seconds (the machine is shared) and only says that none is slow.
Under ``--quick`` each kind has :data:`QUICK_INPUTS` inputs.
"""

from __future__ import annotations

import sys
import time

import benchmarks
from benchmarks import fuzzing

ORDER = 200
INPUTS = 100_000
QUICK_INPUTS = 2_000
SEED = 2026
LARGE_SHARE = 0.005
LISTED_FAILURES = 20
FAILURE_COLUMNS = (
    ("other exceptions", ("exception", "non-finite")),
    ("bad messages", ("message",)),
    ("read_bvh ≠ parse_bvh", ("disagree",)),
    (f"slow (> {fuzzing.SLOW:.0f} s)", ("slow",)),
    ("hangs", ("hang",)),
)


def _row(tally: fuzzing.Tally, seconds: float) -> list[object]:
    counts = tally.counts
    failures = [
        "—" if statuses == ("disagree",) and tally.kind != "bvh" else f"**{n:,}**" if n else "0"
        for _, statuses in FAILURE_COLUMNS
        for n in [sum(counts[status] for status in statuses)]
    ]
    slowest = tally.slowest_rejection[0]
    return [
        f"`{tally.kind}`", f"{tally.inputs:,}", f"{counts['rejected-line']:,}", f"{counts['rejected']:,}",
        f"{counts['parsed']:,}", *failures, f"{slowest * 1000:.0f} ms", f"{seconds / 60:.0f} min",
    ]


def run() -> str:
    count = QUICK_INPUTS if benchmarks.quick() else INPUTS
    tallies = []
    for kind in fuzzing.KINDS:
        begin = time.perf_counter()

        def progress(done: int, kind: str = kind) -> None:
            print(f"  fuzz {kind}: {done:,} of {count:,}", file=sys.stderr, flush=True)

        tally = fuzzing.run(kind, count, SEED, LARGE_SHARE if kind == "bvh" else 0.0, progress=progress)
        tallies.append((tally, time.perf_counter() - begin))
    headers = [
        "kind", "inputs", "rejected, with a line", "rejected, no line", "parsed",
        *(name for name, _ in FAILURE_COLUMNS), "slowest rejection (CPU)", "run time",
    ]
    description = (
        f"Mutated real files read in-process (`benchmarks/fuzzing.py`, issue 17), seed {SEED}: "
        f"{fuzzing.seeds('bvh')[1]}, BVH files over {fuzzing.WHOLE_BELOW // 1024} KiB cut to their hierarchy and "
        f"first {fuzzing.EXCERPT_ROWS} rows ({LARGE_SHARE:.1%} of the BVH inputs mutate them whole); "
        f"{fuzzing.seeds('contacts-json')[1]} of at most {fuzzing.CONTACT_FRAMES} frames. An input is 1 to 3 "
        "mutations: bits flipped, bytes set, tokens inserted or replaced (keywords, separators, control and "
        "non-UTF-8 bytes, `nan`, `1e400`, `³`, `٣`, 5000 digits, nothing), counts replaced, lines duplicated, "
        "dropped, swapped or repeated up to 10,000 times, the file cut, a chunk spliced in, deep nesting (up to "
        f"{fuzzing.BVH_DEPTH:,} BVH joints, 100,000 JSON lists), line ends and encodings changed, a field of up "
        "to 512 KiB. The declared errors are `BVHError` (and `BVHWarning`) and `ContactFileError`; the failure "
        "columns must be 0."
    )
    lines = [
        "## Fuzzing the file readers",
        "",
        description,
        "",
        benchmarks.markdown_table(headers, [_row(tally, seconds) for tally, seconds in tallies]),
        "",
    ]
    for tally, _ in tallies:
        seconds, index, made = tally.slowest_rejection
        lines.append(f"* `{tally.kind}`: slowest rejection input {index} ({seconds * 1000:.0f} ms CPU): {made[:160]}.")
        if tally.reasons_without_line:
            reasons = "; ".join(f"{reason!r} ×{n:,}" for reason, n in tally.reasons_without_line.most_common(4))
            lines.append(f"  Rejected without a line (a file with no line to name): {reasons}.")
    failures = [(tally, failure) for tally, _ in tallies for failure in tally.failures]
    if failures:
        listed = f"the first {LISTED_FAILURES}, each with the command that replays it"
        lines += ["", f"Failures ({len(failures)}; {listed}):", ""]
        for tally, (index, made, outcome) in failures[:LISTED_FAILURES]:
            share = f" --large-share {LARGE_SHARE}" if tally.kind == "bvh" else ""
            lines.append(
                f"* `python -m benchmarks.fuzzing {tally.kind} {tally.seed} {index}{share}`: {outcome.status}: "
                f"{outcome.message[:160]} — {made[:160]}"
            )
    return "\n".join(lines) + "\n"


def main() -> None:
    """``python -m benchmarks.bench_fuzz``: this section of ``docs/benchmarks.md`` (``python -m benchmarks fuzz``)."""
    from benchmarks.__main__ import main as run_sections

    raise SystemExit(run_sections(["fuzz"]))


if __name__ == "__main__":
    main()
