"""Transitions: what one transition at a given cut costs, stage by stage, at clip lengths of 200 to 20,000 frames.

The clips are CMU 01_01 (bundled, 120 fps, 31 joints) tiled to 200, 2,000 and 20,000 frames; ``b`` is the same
tiling started 700 frames later (another part of the take). The transition leaves ``a`` at its middle frame and
joins ``b`` 40 frames after that, with 30 new frames (:data:`NEW_FRAMES`). The character is built once per clip
length (``Character.of(a)``), as an application transitioning between its clips does; the per-clip analyses a
transition reads a few frames of (the facing, the heading tracks, ``b``'s floor, the clips' contacts) are then
found by the first transition between the clips and kept with the character (*first call* below). Every time is
a ratio to ``np.loadtxt`` on the MOTION rows of CMU 01_01 (from a ``BytesIO``), timed in the same interleaved
rounds.

``run()`` returns the markdown section of ``docs/benchmarks.md`` (``python -m benchmarks transitions``) and
draws ``docs/images/benchmarks/transitions.png``.
"""

from __future__ import annotations

import io
import warnings

import numpy as np

from benchmarks import REPO, compare, markdown_table, milliseconds, quick
from segue.character.character import Character
from segue.data import bundled_path
from segue.io.bvh import read_bvh
from segue.model.motion import Motion
from segue.synthesis.cut import find_cut
from segue.synthesis.placement import find_facing
from segue.synthesis.seams import Side, fill_gap
from segue.synthesis.transition import transition

ORDER = 60
CLIP = "cmu-cgspeed__01_01"
LENGTHS = (200, 2000, 20000)
NEW_FRAMES = 30
#: frames ``b`` starts later in the take than ``a``, and frames after ``a``'s cut that ``b`` is joined.
B_LATER, JOIN_AFTER = 700, 40
REFERENCE = "np.loadtxt (MOTION rows of CMU 01_01)"
#: the issue's goals, as ratios to the reference (about 2 ms, 10 ms and 33 ms on its machine).
GOALS = {"inertialize, no support": 0.15, "inertialize, support feet": 10 / 13,
         "inertialize, support feet, balance (the default)": 2.5}
NO_SUPPORT, ASSEMBLY, BLEND = ("inertialize, no support", "result assembly (np.concatenate of its frames)",
                              "blend (inertialize, 30 frames)")
#: stages timed as the difference of two rows: (with the stage, without it).
DIFFERENCES = {
    "support feet (difference)": ("inertialize, support feet", "inertialize, no support"),
    "balance (difference)": ("inertialize, support feet, balance (the default)", "inertialize, support feet"),
}
PLOT = REPO / "docs" / "images" / "benchmarks" / "transitions.png"


def tiled(motion: Motion, frames: int, first: int = 0) -> Motion:
    """``frames`` frames of ``motion`` repeated end to end, from its frame ``first``."""
    index = (first + np.arange(frames)) % motion.num_frames
    return Motion(motion.skeleton, motion.rotations[index], motion.translations[index], motion.fps)


def fresh(motion: Motion) -> Motion:
    """The same arrays in a new Motion: a clip the character has not analysed."""
    return Motion(motion.skeleton, motion.rotations, motion.translations, motion.fps)


def _cases(clip: Motion, frames: int, balance: bool):
    """The timed callables of one clip length, and what they share."""
    a, b = tiled(clip, frames), tiled(clip, frames, B_LATER)
    character = Character.of(a)
    cut = frames // 2, frames // 2 + JOIN_AFTER, NEW_FRAMES
    facing = find_facing(a, character)
    before, after = Side.ending_at(a, cut[0], 3), Side.starting_at(b, cut[1], 3)
    result = transition(a, b, *cut, character=character, support=False, balance=False)
    kept = (a.rotations[: cut[0] + 1], result.motion.rotations[cut[0] + 1 : cut[0] + NEW_FRAMES + 1],
            b.rotations[cut[1]:])
    kept_translations = (a.translations[: cut[0] + 1], result.motion.translations[cut[0] + 1 : cut[0] + NEW_FRAMES + 1],
                         b.translations[cut[1]:])
    cases = {
        NO_SUPPORT: lambda: transition(a, b, *cut, character=character, support=False, balance=False),
        "inertialize, no support, first call": lambda: transition(fresh(a), fresh(b), *cut, character=character,
                                                                  support=False, balance=False),
        "inertialize, support feet": lambda: transition(a, b, *cut, character=character, balance=False),
        "inertialize, support feet, first call": lambda: transition(fresh(a), fresh(b), *cut, character=character,
                                                                    balance=False),
        "contacts of the result (read after)": lambda: transition(a, b, *cut, character=character,
                                                                  balance=False).contacts,
        "cut search (from and to)": lambda: find_cut(a, b, length=NEW_FRAMES, facing=facing, character=character),
        BLEND: lambda: fill_gap(before, after, NEW_FRAMES, a.fps, "inertialize"),
        ASSEMBLY: lambda: (np.concatenate(kept), np.concatenate(kept_translations)),
    }
    if balance:
        cases["inertialize, support feet, balance (the default)"] = lambda: transition(a, b, *cut,
                                                                                     character=character)
    return cases


def run() -> str:
    clip = read_bvh(bundled_path(CLIP))
    raw = bundled_path(CLIP).read_bytes()
    start = raw.index(b"Frame Time")
    rows = raw[raw.index(b"\n", start) + 1 :]
    lengths = LENGTHS[:2] if quick() else LENGTHS
    measured: dict[int, dict[str, float]] = {}
    best_ms: dict[int, dict[str, float]] = {}
    for frames in lengths:
        cases = {REFERENCE: lambda: np.loadtxt(io.BytesIO(rows)), **_cases(clip, frames, balance=True)}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            timings = compare(cases, rounds=15, budget=15.0)
        reference = timings[REFERENCE].best
        measured[frames] = {name: t.best / reference for name, t in timings.items()}
        measured[frames]["reference ms"] = reference * 1e3
        best_ms[frames] = {name: t.best * 1e3 for name, t in timings.items()}
    for frames in lengths:
        for stage, (with_it, without) in DIFFERENCES.items():
            best_ms[frames][stage] = best_ms[frames][with_it] - best_ms[frames][without]
            measured[frames][stage] = measured[frames][with_it] - measured[frames][without]
    names = [name for name in next(iter(best_ms.values())) if name != REFERENCE]
    headers = ["case", *(f"{frames:,} frames: ms (÷ ref)" for frames in lengths)]
    table = [[REFERENCE, *(f"{best_ms[f][REFERENCE]:.3g} (1.00)" for f in lengths)]]
    for name in names:
        table.append([name, *(f"{milliseconds(best_ms[f][name] / 1e3)} ({measured[f][name]:.3f})" for f in lengths)])
    goal_rows = []
    for name, goal in GOALS.items():
        ratios = [measured[f][name] for f in lengths]
        goal_rows.append([name, f"≤ {goal:.2f}", *(f"{r:.3f}" for r in ratios),
                          "met" if max(ratios) <= goal else f"not met at {', '.join(f'{f:,}' for f, r in zip(lengths, ratios) if r > goal)} frames"])
    longest = lengths[-1]
    plot = _plot(lengths, best_ms, [name for name in names if name not in DIFFERENCES])
    text = (
        "## Transitions\n\n"
        f"One transition at a given cut of the API (`segue.synthesis.transition`), {NEW_FRAMES} new frames, CMU 01_01 "
        f"(120 fps, {clip.skeleton.num_joints} joints) tiled to each clip length (`b` the same tiling {B_LATER} "
        f"frames later); the cut at `a`'s middle frame, `b` joined {JOIN_AFTER} frames after it. The character is "
        "built once per clip length (`Character.of(a)`); a transition between clips it has analysed reads the "
        "per-clip analyses (facing, heading tracks, `b`'s floor, the clips' contacts) from it, and the *first "
        "call* between new clips finds them. The result's contacts (detection over the whole result) are found "
        "when first read, so they are a row of their own. Stages: *cut search* is `find_cut` with `from` and `to` "
        "searched between analysed clips (their window clouds and root speeds kept with the character, so the "
        "grid of pose distances is what is left); *blend* the `inertialize` kernel alone; *result assembly* the copy of the kept frames into the "
        "result (`np.concatenate`), which grows with the clips as any result holding them does; *support feet* is "
        "the difference of the rows with and without them, *balance* that of the balance row and the support row. "
        f"Best of the interleaved runs; ÷ ref is the ratio to `{REFERENCE}` timed in the same rounds.\n\n"
        + markdown_table(headers, table)
        + "\n\n"
        + markdown_table(["goal (issue 15)", "÷ ref", *(f"{f:,} frames" for f in lengths), ""], goal_rows)
        + "\n\n"
        + f"At {longest:,} frames a transition without support takes {best_ms[longest][NO_SUPPORT]:.3g} ms, of which "
        f"{best_ms[longest][ASSEMBLY]:.3g} ms copy the kept frames of the clips into the result (*result assembly*); "
        f"the blend alone takes {', '.join(f'{best_ms[f][BLEND]:.3g}' for f in lengths)} ms at "
        f"{', '.join(f'{f:,}' for f in lengths)} frames. What else grows with the clips: a result is fresh "
        "memory (about 35 MB at 20,000 frames), and writing it the first time costs more than the *result "
        "assembly* row shows, which copies into memory just freed; with support feet the frames are copied once "
        "more (the support feet return a new motion, the method's frames staying in the result's `blend`), and the "
        "balance works on its window (the new frames and the frames the ZMP's filter reads around them, "
        "`segue.balance.dynamic.balance_span`) and writes its frames into that copy. With balance, the result's contacts are detected over the whole result "
        "(the balance reads them on its window): a point's resting height is a percentile over the whole clip "
        "and a contact runs as far as its hysteresis reaches, so detection on a window would change them; it "
        "computes the forward kinematics of the legs only (`segue.kinematics.forward.point_positions`, the same "
        "values). The *first call* rows add the analyses of each new clip, done once per clip: its contacts, "
        "facing, heading track and floor.\n\n"
        f"![Transition cost against clip length]({plot})\n"
    )
    return text


def _plot(lengths, times: dict[int, dict[str, float]], names: list[str]) -> str:
    """The cost of each row against the clip length (log-log), saved as :data:`PLOT`; its path for markdown."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10, 4.5), dpi=110)
    FigureCanvasAgg(figure)
    axes = figure.add_subplot()
    for name in [REFERENCE, *names]:
        axes.plot(lengths, [times[f][name] for f in lengths], marker="o", label=name,
                  linewidth=2.5 if name == REFERENCE else 1.2, color="black" if name == REFERENCE else None)
    axes.set_xscale("log")
    axes.set_yscale("log")
    axes.set_xlabel("clip length (frames)")
    axes.set_ylabel("ms (best run)")
    axes.set_title(f"One transition, {NEW_FRAMES} new frames, against clip length")
    axes.grid(True, which="both", alpha=0.3)
    axes.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5))
    figure.tight_layout()
    PLOT.parent.mkdir(parents=True, exist_ok=True)
    from segue.io.files import atomic_write

    with atomic_write(PLOT, "wb") as handle:
        figure.savefig(handle, format="png")
    return PLOT.relative_to(REPO / "docs").as_posix()


def main() -> None:
    print(run())


if __name__ == "__main__":
    main()
