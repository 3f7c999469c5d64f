"""The readers of users' files fuzzed (issue 17): 10⁵ mutated real files of each kind, read in-process.

:func:`benchmarks.fuzzing.run` with a fixed seed for each of :data:`benchmarks.fuzzing.KINDS` (a BVH file read by
``read_bvh`` and by ``parse_bvh``, a contacts file in JSON and in CSV, support-point, joint-limit and mapping
files); :data:`LARGE_SHARE` of the BVH inputs are mutations of whole large files rather than of excerpts. The
section counts the outcomes: rejected with the declared error naming a line, rejected without one, parsed, and
the failures, which must all be 0 (other
exceptions or warnings, ill-formed messages, non-finite motions, read_bvh and parse_bvh disagreeing, reads
over a second of CPU time, hangs). Every failure is listed with the input that made it, which
``python -m benchmarks.fuzzing KIND SEED INDEX -o FILE`` writes out again.

Not a timing: the slowest rejection is in CPU seconds (the machine is shared) and only says that none is slow.
Under ``--quick`` each kind has :data:`QUICK_INPUTS` inputs. ``python -m benchmarks.bench_fuzz --kinds KIND ...``
runs only those kinds (the environment variable :data:`KINDS_ENV` says which) and keeps the rows of the others
as the document has them, with their run times; ``--inputs N`` (:data:`INPUTS_ENV`) reads N inputs per kind
instead of :data:`INPUTS` (the table's inputs column says how many each kind had).
"""

from __future__ import annotations

import argparse
import os
import re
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
KINDS_ENV = "SEGUE_FUZZ_KINDS"  # comma-separated kinds to run; the others' rows are kept
INPUTS_ENV = "SEGUE_FUZZ_INPUTS"  # inputs per kind, instead of INPUTS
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


def chosen_kinds() -> tuple[str, ...]:
    """The kinds to run: those of :data:`KINDS_ENV`, else all."""
    named = [kind for kind in os.environ.get(KINDS_ENV, "").split(",") if kind]
    unknown = [kind for kind in named if kind not in fuzzing.KINDS]
    if unknown:
        raise ValueError(f"{KINDS_ENV}: no fuzz kind {', '.join(unknown)} (have: {', '.join(fuzzing.KINDS)})")
    return tuple(named) or fuzzing.KINDS


def kept_lines(kinds: tuple[str, ...]) -> dict[str, dict[str, list[str]]]:
    """The committed section's lines of each kind not in ``kinds``: its table ``row``, its ``notes`` (the
    slowest rejection, the reasons without a line) and its listed ``failures``."""
    from benchmarks.__main__ import DOCUMENT, parse_sections

    text = parse_sections(DOCUMENT.read_text(encoding="utf-8")).get("fuzz", "") if DOCUMENT.exists() else ""
    kept: dict[str, dict[str, list[str]]] = {}
    kind = None
    for line in text.splitlines():
        row = re.match(r"\| `([\w-]+)` \|", line)
        note = re.match(r"\* `([\w-]+)`: ", line)
        failure = re.match(r"\* `python -m benchmarks\.fuzzing ([\w-]+) ", line)
        if row or note or failure:
            kind = (row or note or failure).group(1)
            part = "row" if row else "notes" if note else "failures"
        elif not (line.startswith("  ") and kind is not None and part == "notes"):
            kind = None
        if kind is not None and kind not in kinds:
            kept.setdefault(kind, {"row": [], "notes": [], "failures": []})[part].append(line)
    return kept


def run() -> str:
    count = QUICK_INPUTS if benchmarks.quick() else int(os.environ.get(INPUTS_ENV) or INPUTS)
    kinds = chosen_kinds()
    kept = kept_lines(kinds) if kinds != fuzzing.KINDS else {}
    tallies = []
    for kind in kinds:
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
        f"{fuzzing.seeds('contacts-json')[1]} of at most {fuzzing.CONTACT_FRAMES} frames; support-point, "
        "joint-limit and mapping files made of the same clips (their hands' support while the feet are down and "
        "a fixed point, their ranges widened by 10°, their body map). An input is 1 to 3 "
        "mutations: bits flipped, bytes set, tokens inserted or replaced (keywords, separators, control and "
        "non-UTF-8 bytes, `nan`, `1e400`, `³`, `٣`, 5000 digits, nothing), counts replaced, lines duplicated, "
        "dropped, swapped or repeated up to 10,000 times, the file cut, a chunk spliced in, deep nesting (up to "
        f"{fuzzing.BVH_DEPTH:,} BVH joints, 100,000 JSON lists), line ends and encodings changed, a field of up "
        "to 512 KiB. The declared errors are `BVHError` (and `BVHWarning`), "
        f"{', '.join(sorted({f'`{error.__name__}`' for error in fuzzing.DECLARED.values()} - {'`BVHError`'}))}; "
        "the failure columns must be 0."
    )
    if kept:
        description += (
            f" This run read {', '.join(f'`{kind}`' for kind in kinds)}; the rows of "
            f"{', '.join(f'`{kind}`' for kind in kept)} are kept from the run before (`--kinds`)."
        )
    rows = {tally.kind: "| " + " | ".join(map(str, _row(tally, seconds))) + " |" for tally, seconds in tallies}
    rows.update({kind: lines["row"][0] for kind, lines in kept.items() if lines["row"]})
    table = benchmarks.markdown_table(headers, [])
    lines = [
        "## Fuzzing the file readers",
        "",
        description,
        "",
        table.rstrip("\n"),
        *(rows[kind] for kind in fuzzing.KINDS if kind in rows),
        "",
    ]
    notes = {}
    for tally, _ in tallies:
        block = []
        seconds, index, made = tally.slowest_rejection
        block.append(f"* `{tally.kind}`: slowest rejection input {index} ({seconds * 1000:.0f} ms CPU): {made[:160]}.")
        if tally.reasons_without_line:
            reasons = "; ".join(f"{reason!r} ×{n:,}" for reason, n in tally.reasons_without_line.most_common(4))
            block.append(f"  Rejected without a line (a file with no line to name): {reasons}.")
        notes[tally.kind] = block
    notes.update({kind: kept_kind["notes"] for kind, kept_kind in kept.items()})
    lines += [line for kind in fuzzing.KINDS for line in notes.get(kind, [])]
    failures = {tally.kind: [] for tally, _ in tallies}
    for tally, _ in tallies:
        for index, made, outcome in tally.failures:
            share = f" --large-share {LARGE_SHARE}" if tally.kind == "bvh" else ""
            failures[tally.kind].append(
                f"* `python -m benchmarks.fuzzing {tally.kind} {tally.seed} {index}{share}`: {outcome.status}: "
                f"{outcome.message[:160]} — {made[:160]}"
            )
    failures.update({kind: kept_kind["failures"] for kind, kept_kind in kept.items()})
    listed = [line for kind in fuzzing.KINDS for line in failures.get(kind, [])]
    if listed:
        heading = f"the first {LISTED_FAILURES}, each with the command that replays it"
        lines += ["", f"Failures ({len(listed)}; {heading}):", "", *listed[:LISTED_FAILURES]]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    """``python -m benchmarks.bench_fuzz [--kinds KIND ...] [--inputs N] [--quick]``: this section of
    ``docs/benchmarks.md`` (``python -m benchmarks fuzz``), for some kinds only if given."""
    from benchmarks.__main__ import main as run_sections

    parser = argparse.ArgumentParser(prog="python -m benchmarks.bench_fuzz", description=main.__doc__.split("\n\n")[0])
    parser.add_argument("--kinds", nargs="+", choices=fuzzing.KINDS, help="run these kinds; keep the others' rows")
    parser.add_argument("--inputs", type=int, help=f"inputs per kind (default {INPUTS:,})")
    parser.add_argument("--quick", action="store_true", help=f"{QUICK_INPUTS} inputs per kind")
    args = parser.parse_args(argv)
    if args.kinds:
        os.environ[KINDS_ENV] = ",".join(args.kinds)
    if args.inputs:
        os.environ[INPUTS_ENV] = str(args.inputs)
    raise SystemExit(run_sections(["fuzz"] + (["--quick"] if args.quick else [])))


if __name__ == "__main__":
    main()
