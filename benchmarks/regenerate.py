"""``python -m benchmarks.regenerate [--skip STEP ...]``: every generated document, in one run.

Steps, in order (each in a fresh interpreter, as when run alone):

* ``benchmarks``: ``python -m benchmarks`` writes ``docs/benchmarks.md`` — load and FK against the peers,
  start-up time against ``import numpy``, IK against ikpy, footskate cleanup, balance and the COM Jacobian
  against pinocchio (the machine and the date in its header, each section's date and run time below it);
* ``inbetween``: ``python -m benchmarks.inbetween`` writes ``docs/evaluation.md`` — LaFAN1's protocol;
* ``balance_eval``: ``python -m benchmarks.balance_eval`` writes its section "Balance";
* ``gallery``: ``python -m benchmarks.gallery`` writes ``docs/gallery.md`` and ``docs/images/gallery/``;
* ``plots``: ``python -m benchmarks.plots`` draws ``docs/images/plots/`` from the tables just written and the
  section "Plots" of ``docs/evaluation.md``;
* ``docs``: ``python -m tools.gen_docs`` writes ``docs/cli.md`` and ``docs/api.md``.

``--skip STEP`` leaves a step's documents as they are; ``--skip load`` (or any other section name of
``python -m benchmarks``) runs the other benchmark sections and keeps that one. A section whose peers (the
``bench`` extra) are not installed would lose their columns, so the run refuses to start (exit code 2, naming
the missing distributions and the sections) unless those sections are skipped. Stops at the first step that
fails; each step prints how long it took (``benchmarks/README.md`` says how long a whole run takes, the fuzz
section about 35 minutes of it).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

from benchmarks import REPO
from benchmarks.__main__ import discover, missing_peers

STEPS = {
    "benchmarks": ["-m", "benchmarks"],
    "inbetween": ["-m", "benchmarks.inbetween"],
    "balance_eval": ["-m", "benchmarks.balance_eval"],
    "gallery": ["-m", "benchmarks.gallery"],
    "plots": ["-m", "benchmarks.plots"],
    "docs": ["-m", "tools.gen_docs"],
}


def commands(skip: list[str]) -> list[tuple[str, list[str]]]:
    """``(step, arguments of the interpreter)`` of every step not skipped."""
    sections = discover()
    unknown = [name for name in skip if name not in STEPS and name not in sections]
    if unknown:
        raise SystemExit(f"unknown step {', '.join(unknown)} (steps: {', '.join(STEPS)}; sections: {', '.join(sections)})")
    chosen = []
    for step, arguments in STEPS.items():
        if step in skip:
            continue
        if step == "benchmarks" and any(name in sections for name in skip):
            kept = [name for name in sections if name not in skip]
            if not kept:
                continue
            arguments = arguments + kept
        chosen.append((step, arguments))
    return chosen


def benchmark_sections(chosen: list[tuple[str, list[str]]]) -> list[str]:
    """The sections of ``python -m benchmarks`` that the ``benchmarks`` step among ``chosen`` runs."""
    for step, arguments in chosen:
        if step == "benchmarks":
            return arguments[len(STEPS["benchmarks"]) :] or discover()
    return []


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.regenerate", description=__doc__.split("\n\n")[0])
    parser.add_argument("--skip", action="append", default=[], metavar="STEP",
                        help=f"a step ({', '.join(STEPS)}) or a benchmark section to keep as it is")
    args = parser.parse_args(argv)
    chosen = commands(args.skip)
    missing = missing_peers(benchmark_sections(chosen))
    if missing:
        needed = "; ".join(f"section {name} needs {', '.join(absent)}" for name, absent in missing.items())
        skips = " ".join(f"--skip {name}" for name in missing)
        print(f"the bench extra is not installed in {sys.executable} ({needed}): pip install '.[bench]', or keep "
              f"what docs/benchmarks.md has for them: {skips}", file=sys.stderr)
        return 2
    for step, arguments in chosen:
        begin = time.perf_counter()
        print(f"[{step}] python {' '.join(arguments)}", file=sys.stderr, flush=True)
        done = subprocess.run([sys.executable, *arguments], cwd=REPO, check=False)
        print(f"[{step}] {time.perf_counter() - begin:.0f} s", file=sys.stderr, flush=True)
        if done.returncode:
            print(f"[{step}] failed (exit code {done.returncode})", file=sys.stderr)
            return done.returncode
    return 0


if __name__ == "__main__":
    sys.exit(main())
