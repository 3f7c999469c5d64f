"""Dynamic balance of a 30-frame transition: the time of balancing its new frames, against ``np.loadtxt`` of
CMU 01_01's MOTION rows timed in the same run.

The transition: the bundled GAMES-105 walk into the idle at a given cut (from frame 60, to frame 120, 30 new
frames at 60 fps), support feet held, not balanced; then its new frames are balanced by
:func:`segue.synthesis.balancing.balance_gaps` with the default target (``'zmp'``: ZMP reference, COM path,
root displacement, limb IK; :mod:`segue.balance.dynamic`), the segment masses built once. The reference is
``np.loadtxt`` of the bundled CMU 01_01's MOTION rows from an in-memory ``BytesIO`` (the reference of issue 15,
about 13 ms where its goals were set). Goal: within 20 ms, about 1.5 × that reference.

``run()`` returns the markdown section of ``docs/benchmarks.md`` (``python -m benchmarks dynamic``; the same as
``python -m benchmarks.bench_dynamic``).
"""

from __future__ import annotations

import io

import numpy as np

from benchmarks import compare, machine_summary
from segue import read_bvh
from segue.character.character import Character
from segue.data import bundled_path
from segue.synthesis.balancing import balance_gaps
from segue.synthesis.transition import transition

ORDER = 55
#: the goal, milliseconds, and the same as a ratio to the reference (13 ms where the goal was set).
GOAL_MS = 20.0
GOAL_RATIO = GOAL_MS / 13.0
CUT = (60, 120, 30)


def cases() -> dict:
    """The timed cases: balancing the new frames, and the reference."""
    raw = bundled_path("cmu-cgspeed__01_01").read_bytes()
    rows = raw.split(b"Frame Time", 1)[1].split(b"\n", 1)[1]
    walk, idle = read_bvh(bundled_path("games105__walk60")), read_bvh(bundled_path("games105__idle"))
    plain = transition(walk, idle, *CUT, balance=False)
    character = Character.of(plain.motion)
    gap = [plain.seams]
    return {
        "balance of the 30 new frames": lambda: balance_gaps(plain.motion, gap, plain.contacts, character),
        "np.loadtxt (CMU 01_01 rows, BytesIO)": lambda: np.loadtxt(io.BytesIO(rows)),
    }


def run() -> str:
    """Time both cases and return the markdown section."""
    timings = compare(cases(), rounds=30)
    balance, reference = timings["balance of the 30 new frames"], timings["np.loadtxt (CMU 01_01 rows, BytesIO)"]
    ratio = balance.best / reference.best
    lines = [
        "## Dynamic balance of a 30-frame transition",
        "",
        (f"On {machine_summary()}. The bundled GAMES-105 walk into the idle (from frame {CUT[0]}, to frame "
         f"{CUT[1]}, {CUT[2]} new frames at 60 fps, support feet held), its new frames balanced by the default "
         "(`balance_gaps`, target `zmp`: ZMP reference, COM path, root displacement, limb IK); the reference is "
         "`np.loadtxt` of CMU 01_01's MOTION rows, interleaved in the same run. Ratios are of the minima."),
        "",
        "| case | ms: min / median (runs) | ÷ np.loadtxt |",
        "|---|---:|---:|",
    ]
    for name, timing in timings.items():
        lines.append(f"| {name} | {timing.best * 1e3:.1f} / {timing.median * 1e3:.1f} ({timing.runs}) | "
                     f"{timing.best / reference.best:.2f} |")
    verdict = "met" if ratio <= GOAL_RATIO else "**not met**"
    goal = (f"Goal: within {GOAL_MS:g} ms, {GOAL_RATIO:.2f} × the reference (13 ms where it was set): "
            f"{ratio:.2f} ×, {verdict}.")
    lines += ["", goal]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(run())
