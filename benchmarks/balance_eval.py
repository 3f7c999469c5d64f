"""Balance in transitions and in-betweening, with and without: ``python -m benchmarks.balance_eval`` writes
the section "Balance" of ``docs/evaluation.md`` (the rest of the document, written by
``python -m benchmarks.inbetween``, is kept).

Every case is made twice, once with ``balance=False`` and once with ``balance=True``, on the same cut, the
same support feet and the same contacts (those the transition used,
:func:`segue.synthesis.support.support_contacts`), and measured on the new frames and their seams only:

* **COM / ZMP > 3 % H**: among the frames with support, the share whose COM ground projection (or zero
  moment point) lies more than the validated tolerance outside the support polygon (:data:`TOLERANCE`,
  ``MeasureSettings.balance_tolerance``); **COM / ZMP outside**: the same at zero tolerance, and the mean
  distance outside over those frames (cm for a 1.7 m person) — :func:`segue.metrics.measure.balance_signals`;
* **skate**: foot skate, the mean horizontal speed (cm/s) of the heels and toes over the steps where they
  are in contact at both ends (:func:`segue.metrics.measure.skate_steps`);
* **jerk**: the joint-averaged third difference of joint positions times fps³ (m/s³ for a 1.7 m person),
  mean over the new frames.

Transitions (shared clips, ``../shared/mocap``): stand → sit from the standing end of Mixamo's Mia
sitToStand into the seated part of standToSit, with a seat — support points fixed at the seated hips and
knees (under the thighs), active on the frames where the pelvis is within ``SEAT_CONTACT`` body heights of its
seated height (the chair is not in the data; the paper's user names it); idle → walk (GAMES-105); walk →
run (Bandai, GAMES-105); stand → kick (Bandai). Each with the cut searched and with fixed lengths.
Stand → sit in-betweening, the paper's Fig. 9 case: the sitting down of Mia's standToSit and of the
mocapbank take regenerated between their standing and seated frames (both fixed in the world), with and
without the seat, and with the seat and the acceptance's jerk bound taken from the captured sitting down
(``BalanceSettings.max_jerk``; static balance, target ``com``); the captured sitting down measured beside them.
In-betweening: the windows of LaFAN1's protocol (``benchmarks.inbetween``: 10 context frames, gaps of 5, 15,
30, 45 frames, the support feet held), pooled over the windows of each data set, three rows each: the truth
(the captured frames, on their own detected contacts), balance off and the default (dynamic balance), with
LaFAN1's L2P. Each window is measured inside its clip, the frames the ZMP's filter reads around it
(:data:`PAD`) taken from the clip and the generated frames spliced in, for the truth and the methods alike; a
fourth row measures the truth on the window's frames alone.

Options: ``--output FILE`` (default ``docs/evaluation.md``), ``--shared DIR`` (default
``$SEGUE_SHARED_MOCAP`` or the first ``shared/mocap`` beside the checkout or a folder above it), ``--print`` (also print the section), ``--quick`` (one
length per data set in the in-betweening part), ``--lengths 15,30,45``, ``--limit N`` (the first ``N`` windows
of each data set), ``--skip-transitions`` (the in-betweening part only).
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
import warnings
from dataclasses import replace
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from benchmarks import inbetween as lafan_benchmark
from segue import read_bvh
from segue.balance.acceptance import window_jerk
from segue.balance.settings import BalanceSettings
from segue.balance.support import SupportPoint
from segue.balance.zmp import filter_reach
from segue.character.bodymap import find_body_map
from segue.character.scene import CM_PER_BODY_HEIGHT, REFERENCE_HEIGHT_M, infer_scene
from segue.kinematics.derivatives import joint_jerk
from segue.kinematics.forward import world_positions
from segue.metrics.measure import balance_signals, prepare, skate_steps
from segue.metrics.settings import MeasureSettings
from segue.model.contacts import Contacts
from segue.model.intervals import intervals
from segue.synthesis.checks import DEFAULT_BALANCE
from segue.synthesis.inbetween import inbetween_result
from segue.synthesis.settings import Settings
from segue.synthesis.transition import transition

lafan = lafan_benchmark.lafan
SECTION = "balance_eval"
#: a seat supports where the pelvis is at most this far above its seated height, body heights (5 cm).
SEAT_CONTACT = 0.03
#: (label, clip A, clip B, fixed cut ``{from_frame, to_frame}`` or searched, seat, lengths in seconds: None
#: searched).
TRANSITIONS = (
    ("stand → sit, seat (Mia: sitToStand's end → standToSit's seat)", "mixamo-mia__sitToStand.bvh",
     "mixamo-mia__standToSit.bvh", {"from_frame": 220, "to_frame": 120}, True, (0.5, 1.0, 1.5)),
    ("idle → walk (GAMES-105)", "games105__idle.bvh", "games105__walk60.bvh", {}, False, (None, 0.5, 1.0)),
    ("walk → run (GAMES-105)", "games105__walk60.bvh", "games105__run_forward.bvh", {}, False, (None, 0.5)),
    ("walk → run (Bandai)", "bandai__dataset-2_walk_normal_001.bvh", "bandai__dataset-2_run_normal_001.bvh", {},
     False, (None, 1.0)),
    ("stand → kick (Bandai)", "bandai__dataset-1_bow_normal_001.bvh", "bandai__dataset-1_kick_normal_001.bvh", {},
     False, (None, 0.5, 1.0)),
)
#: (label, clip, gap, seat, judged): the sitting down of a clip regenerated between its standing and seated
#: frames, both fixed in the world (the paper's Fig. 9 case); judged: the acceptance's jerk bound is the captured
#: sitting down's (``BalanceSettings.max_jerk``: the truth is the reference).
SITTING = (
    ("stand → sit, seat (Mia standToSit)", "mixamo-mia__standToSit.bvh", (15, 55), True, False),
    ("stand → sit, seat, jerk bound by the capture's (Mia standToSit)", "mixamo-mia__standToSit.bvh", (15, 55),
     True, True),
    ("stand → sit, no seat (Mia standToSit)", "mixamo-mia__standToSit.bvh", (15, 55), False, False),
    ("stand → sit, seat (mocapbank)", "mocapbank__test_mocapbank.bvh", (105, 165), True, False),
    ("stand → sit, seat, jerk bound by the capture's (mocapbank)", "mocapbank__test_mocapbank.bvh", (105, 165),
     True, True),
    ("stand → sit, no seat (mocapbank)", "mocapbank__test_mocapbank.bvh", (105, 165), False, False),
)
#: the validated tolerance of the balance measure, body heights (3 % H: its accuracy on clean captures,
#: docs/balance.md "The measure on captured motion"); the goal's columns count the frames beyond it.
TOLERANCE = MeasureSettings().balance_tolerance
METRICS = (f"COM > {100 * TOLERANCE:g} % H", f"ZMP > {100 * TOLERANCE:g} % H", "COM outside", "COM cm", "ZMP outside",
           "ZMP cm", "skate cm/s", "jerk m/s³")
#: frames of the clip measured around each LaFAN1 window: the ZMP filter's reach at the protocol's rate, so that
#: no frame measured reads the filter's edge.
PAD = filter_reach(lafan.FPS)


def seat(motion, body, scene, frame: int) -> list[SupportPoint]:
    """A chair's seat under the thighs of the seated ``frame``: support points fixed at the hips and knees of
    that frame, active where the pelvis is no more than :data:`SEAT_CONTACT` body heights above its seated
    height (the buttocks on the seat)."""
    points = world_positions(motion)
    pelvis = scene.height_of(points[:, body.pelvis])
    on_seat = pelvis <= pelvis[frame] + SEAT_CONTACT * scene.height
    spans = tuple(intervals(on_seat))
    corners = [joint for leg in body.legs for joint in (leg.upper, leg.middle)]
    return [SupportPoint(tuple(float(v) for v in points[frame, joint]), None, spans) for joint in corners]


class Totals:
    """Sums over windows of what the table shows (pooled: frames, not windows, weigh equally)."""

    def __init__(self) -> None:
        self.values = {key: 0.0 for key in ("com_frames", "com_out", "com_beyond", "com_sum", "zmp_frames", "zmp_out",
                                             "zmp_beyond", "zmp_sum", "skate_sum", "skate_pairs", "jerk_sum",
                                             "jerk_frames")}
        self.moved = self.keys = 0
        self.seconds = 0.0

    def add(self, motion, contacts, frames: slice, body, scene, support_points=(), report=None, support=None) -> None:
        """Add the measures of ``frames`` (the new frames and their seams) of ``motion`` (``support``: the sole
        contacts of the support polygons, :func:`segue.metrics.measure.prepare`)."""
        clip = prepare(motion, contacts=contacts, body=body, scene=scene, support_points=support_points,
                       support=support)
        signals = balance_signals(clip)
        v = self.values
        for name in ("com", "zmp"):
            distance = signals.distance[name][frames]
            distance = distance[~np.isnan(distance)]
            v[f"{name}_frames"] += distance.size
            v[f"{name}_out"] += int((distance > 0).sum())
            v[f"{name}_beyond"] += int((distance > TOLERANCE).sum())
            v[f"{name}_sum"] += float(distance[distance > 0].sum())
        steps, in_contact = skate_steps(clip)
        inside = slice(frames.start, frames.stop - 1)  # step k joins frames k and k + 1
        v["skate_sum"] += float(steps[inside][in_contact[inside]].sum()) * motion.fps / scene.height
        v["skate_pairs"] += int(in_contact[inside].sum())
        jerk = joint_jerk(clip.pose.positions, motion.fps) / scene.height
        window = jerk[max(0, frames.start - 3) : frames.stop]  # stencils k..k+3 that touch the frames
        v["jerk_sum"] += float(window.sum())
        v["jerk_frames"] += window.size
        if report is not None:
            dropped = {frame for frame, reason in report.skipped if reason.startswith("dropped")}
            moved = report.displacement is not None
            self.keys += len(report.key_frames)
            self.moved += sum(moved and r.accepted and int(k) not in dropped
                              for k, r in zip(report.key_frames, report.results))

    def row(self) -> list[str]:
        v = self.values

        def share(name, what="out"):
            return f"{v[f'{name}_{what}'] / v[f'{name}_frames']:.0%}" if v[f"{name}_frames"] else "—"

        def mean(name):
            return f"{v[f'{name}_sum'] / v[f'{name}_out'] * CM_PER_BODY_HEIGHT:.1f}" if v[f"{name}_out"] else "0.0"

        skate = v["skate_sum"] / v["skate_pairs"] * CM_PER_BODY_HEIGHT if v["skate_pairs"] else 0.0
        jerk = v["jerk_sum"] / v["jerk_frames"] * REFERENCE_HEIGHT_M if v["jerk_frames"] else 0.0
        return [share("com", "beyond"), share("zmp", "beyond"), share("com"), mean("com"), share("zmp"), mean("zmp"),
                f"{skate:.1f}", f"{jerk:.0f}"]


def _load(shared: Path, name: str):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_bvh(shared / name)


def evaluate_transitions(shared: Path) -> list[list[str]]:
    """Rows ``[case, length, without..., with..., keys, seconds]`` of the transitions."""
    rows = []
    for label, first, second, cut, with_seat, durations in TRANSITIONS:
        if not (shared / first).exists() or not (shared / second).exists():
            continue
        a, b = _load(shared, first), _load(shared, second)
        for duration in durations:
            length = None if duration is None else max(1, round(duration * a.fps))
            plain = transition(a, b, length=length, **cut, balance=False)
            found = plain.cut
            body = find_body_map(plain.motion.skeleton)
            scene = infer_scene(plain.motion, body)
            points = seat(plain.motion, body, scene, plain.seams[1]) if with_seat else []
            begin = time.perf_counter()
            balanced = transition(a, b, found.from_frame, found.to_frame, found.length, balance=True,
                                  support_points=points)
            seconds = time.perf_counter() - begin
            shown = f"{found.length} ({found.length / a.fps:.2f} s{', searched' if duration is None else ''})"
            rows.append([label, shown, *_compare(plain, balanced, slice(plain.seams[0], plain.seams[1] + 1), body,
                                                 scene, points, balanced.balance), f"{seconds:.2f}"])
            print(f"{label}, {shown}: {seconds:.1f} s", file=sys.stderr)
    return rows


def evaluate_sitting(shared: Path) -> list[list[str]]:
    """Rows of the stand → sit in-betweening cases, then per clip the captured sitting down (the truth, with the
    seat, in the "off" columns)."""
    rows, truths = [], {}
    for label, name, gap, with_seat, judged in SITTING:
        if not (shared / name).exists():
            continue
        motion = _load(shared, name)
        plain = inbetween_result(motion, [gap], balance=False)
        body = find_body_map(motion.skeleton)
        scene = infer_scene(motion, body)
        frames = slice(gap[0], gap[1] + 1)
        points = seat(plain.motion, body, scene, gap[1]) if with_seat else []
        bound = BalanceSettings(max_jerk=window_jerk(motion, frames, scene)) if judged else BalanceSettings()
        begin = time.perf_counter()
        balanced = inbetween_result(motion, [gap], balance=True, balance_target="com", support_points=points,
                                    settings=replace(Settings(), balance=bound))
        seconds = time.perf_counter() - begin
        shown = f"{gap[1] - gap[0] - 1} ({(gap[1] - gap[0] - 1) / motion.fps:.2f} s)"
        rows.append([label, shown, *_compare(plain, balanced, frames, body, scene, points, balanced.balance[0]),
                     f"{seconds:.2f}"])
        if with_seat and name not in truths:
            captured = Totals()
            captured.add(motion, plain.contacts, frames, body, scene, points)
            truths[name] = [f"captured sitting down, seat (`{name}`)", shown, *captured.row(),
                            *["—"] * (len(METRICS) + 2)]
        print(f"{label}: {seconds:.1f} s", file=sys.stderr)
    return rows + list(truths.values())


def _compare(plain, balanced, frames: slice, body, scene, points, report) -> list[str]:
    """The cells without and with balance, measured on ``frames`` with the contacts ``plain`` used."""
    without, with_ = Totals(), Totals()
    without.add(plain.motion, plain.contacts, frames, body, scene, points)
    with_.add(balanced.motion, plain.contacts, frames, body, scene, points, report)
    return [*without.row(), *with_.row(), f"{with_.moved}/{with_.keys}"]


def evaluate_inbetweening(shared: Path, lengths=lafan.LENGTHS, limit: int | None = None) -> list[list[str]]:
    """Rows ``[data set, length, row, metrics..., L2P, seconds]`` over LaFAN1's windows: per data set and length
    the truth (its own detected contacts), balance off and the default (dynamic balance), the generated ones on
    the contacts the in-betweening used; and the truth measured on the window's frames alone (the filter's edge
    within the frames measured). Each window is measured in its clip: the generated frames are put into the
    window with :data:`PAD` frames of the clip around it (:func:`segue.metrics.lafan.make_windows`), so truth
    and methods are measured identically and no measured frame reads the filter's edge. ``limit``: the first
    windows of each data set only."""
    rows = []
    for name, files in lafan_benchmark.DATASETS.items():
        if not all((shared / f).exists() for f in files):
            continue
        padded, scene, _ = lafan_benchmark.load(files, shared, pad=PAD)
        protocol = slice(PAD, PAD + lafan.WINDOW)
        windows = replace(padded, rotations=padded.rotations[:, protocol], translations=padded.translations[:, protocol])
        body = find_body_map(windows.skeleton)
        count = len(windows) if limit is None else min(limit, len(windows))
        true_p = lafan.global_transforms(windows.skeleton, windows.rotations, windows.translations)[1]
        stats = lafan.position_stats(true_p)
        for length in lengths:
            totals = {row: Totals() for row in INBETWEEN_ROWS}
            predicted = {row: [] for row in GENERATED_ROWS}
            seconds = {row: 0.0 for row in INBETWEEN_ROWS}
            gap = (lafan.CONTEXT - 1, lafan.CONTEXT + length)
            frames = slice(gap[0], gap[1] + 1)
            measured = slice(PAD + gap[0], PAD + gap[1] + 1)
            for index in range(count):
                motion = windows.motion(index, slice(0, lafan.CONTEXT + length + 1))
                around = padded.motion(index)
                totals[WINDOW_ALONE].add(motion, None, frames, body, scene)
                # the truth on its own contacts, detected on the protocol's window as before (a clip's first
                # window repeats its first frame in the padding, which no detection should read)
                own, clip = (prepare(m, body=body, scene=scene) for m in (windows.motion(index), around))
                detected = _spliced(clip.contacts, own.contacts)
                totals["truth"].add(around, detected, measured, body, scene,
                                    support=_spliced(clip.support_contacts, own.support_contacts))
                used = None
                for row, balance in zip(GENERATED_ROWS, (False, True)):
                    begin = time.perf_counter()
                    result = inbetween_result(motion, [gap], scene=scene, balance=balance)
                    seconds[row] += time.perf_counter() - begin
                    used = result.contacts if used is None else used
                    spliced, contacts = _in_clip(around, detected, result.motion, used)
                    totals[row].add(spliced, contacts, measured, body, scene)
                    predicted[row].append(lafan.global_transforms(windows.skeleton, result.motion.rotations,
                                                                  result.motion.translations)[1])
            new = slice(lafan.CONTEXT, lafan.CONTEXT + length)
            for row in INBETWEEN_ROWS:
                error = f"{_l2p(predicted[row], true_p[:count], new, stats):.3f}" if row in predicted else "0"
                rows.append([f"{name} ({count} windows)", str(length), row, *totals[row].row(), error,
                             f"{seconds[row]:.1f}"])
            print(f"{name}, {length} frames: " + ", ".join(rows[-1 - k][-1] for k in range(2)) + " s",
                  file=sys.stderr)
    return rows


def _in_clip(around, detected, window, contacts):
    """The frames of ``window`` (the first of ``around``'s protocol window on) put into ``around`` (the window with
    :data:`PAD` frames of its clip on either side), and ``contacts`` into the ``detected`` contacts likewise."""
    frames = slice(PAD, PAD + window.num_frames)
    rotations, translations = around.rotations.copy(), around.translations.copy()
    rotations[frames], translations[frames] = window.rotations, window.translations
    return around.with_arrays(rotations=rotations, translations=translations), _spliced(detected, contacts)


def _spliced(around, window):
    """Contacts ``around`` (of a padded window) with ``window``'s from frame :data:`PAD` on."""
    array = around.array.copy()
    array[PAD : PAD + window.num_frames] = window.array
    return Contacts.from_array(array)


#: the rows of the in-betweening table, per data set and length.
WINDOW_ALONE = "truth, window alone"
GENERATED_ROWS = ("off", "default (dynamic)")
INBETWEEN_ROWS = (WINDOW_ALONE, "truth", *GENERATED_ROWS)


def _l2p(positions: list, truth: np.ndarray, new: slice, stats) -> float:
    """L2P (:func:`segue.metrics.lafan.l2p`) of generated windows' world joint positions ``(T, J, 3)`` each."""
    return lafan.l2p(np.array(positions)[:, new], truth[:, new], *stats)


def table(first: str, rows: list[list[str]]) -> list[str]:
    head = [first, "length", *[f"{m} (off)" for m in METRICS], *[f"{m} (on)" for m in METRICS], "keys moved",
            "seconds"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines


def section(transitions: list[list[str]], sitting: list[list[str]], inbetweening: list[list[str]],
            seconds: float, command: str = "python -m benchmarks.balance_eval") -> str:
    lines = [
        "## Balance",
        "",
        (f"Written by `{command}` on {datetime.now(timezone.utc):%Y-%m-%d %H:%M UTC} ({platform.machine()}, "
         f"Python {platform.python_version()}, {seconds:.0f} s); method and cases in the module's docstring, the "
         "method of dynamic balance in [balance.md](balance.md)."),
        "",
        ("Measured on the new frames and their seams with the validated measure "
         "(`segue.metrics.measure.balance_signals`, [balance.md](balance.md#the-measure-on-captured-motion)): "
         f"**COM > {100 * TOLERANCE:g} % H** / **ZMP > {100 * TOLERANCE:g} % H**, the goal's columns, the share of "
         "the supported frames whose COM ground projection (zero moment point) lies more than the validated "
         f"tolerance outside the support polygon ({100 * TOLERANCE:g} % of the body height, "
         "`MeasureSettings.balance_tolerance`: the measure's accuracy on clean captures, which read balanced "
         "there); **COM outside** / **ZMP outside**, the same at zero tolerance, which counts the measure's own "
         "errors as imbalance; **cm**, the mean distance outside over the frames outside (1.7 m person); "
         "**skate**, foot skate during contacts (cm/s); **jerk**, mean joint jerk (m/s³); **L2P**, LaFAN1's global "
         "position error."),
        "",
        "### In-betweening (LaFAN1's windows): the truth, balance off, the default",
        "",
        ("The truth is measured on its own contacts (detected on the protocol's window), the generated frames on "
         "the contacts the in-betweening used (the support feet it held); the same windows for all rows. Each "
         f"window is measured inside its clip: with {PAD} frames of the clip on either side (the ZMP filter's "
         "reach, `segue.balance.zmp.filter_reach`; a clip's first window repeats its first frame where the clip "
         "has none), the generated frames spliced into it, so that no measured frame reads the filter's edge and "
         "truth and methods are measured identically; *truth, window alone* measures the protocol's frames "
         "alone, the filter's edges inside them."),
        "",
        *inbetween_table(inbetweening),
    ]
    if transitions:
        lines += ["", "### Transitions (balance off / on, the default target)", "", *table("case", transitions)]
    if sitting:
        lines += ["", "### Stand → sit, in-betweening (off / static balance)", "",
                  ("The sitting down of a clip regenerated (`segue.inbetween`) between its standing and its seated "
                   "frames, both fixed in the world, as in the paper's Fig. 9, balanced statically (target `com`); "
                   "*jerk bound by the capture's*: the acceptance lets the gap's mean jerk rise up to the captured "
                   "sitting down's (`BalanceSettings.max_jerk`) instead of 10 % above the interpolated frames'; "
                   "the last rows measure the captured sitting down itself (the truth) with the seat:"), "",
                  *table("case", sitting)]
    lines += [
        "",
        "### Default",
        "",
        (f"`segue.transition` and `segue.inbetween` balance their new frames by default (`balance=None`: "
         f"**{'on' if DEFAULT_BALANCE else 'off'}** where the skeleton has legs, "
         "`segue.synthesis.checks.DEFAULT_BALANCE`), dynamically (target `zmp`); `balance=False` and "
         "`--no-balance` keep the frames as the method and the support feet made them."),
    ]
    return "\n".join(lines) + "\n"


def inbetween_table(rows: list[list[str]]) -> list[str]:
    """The markdown table of :func:`evaluate_inbetweening`'s rows."""
    head = ["data set", "length", "row", *METRICS, "L2P", "seconds"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    return lines + ["| " + " | ".join(row) + " |" for row in rows]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.balance_eval", description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=lafan_benchmark.REPO / "docs" / "evaluation.md")
    parser.add_argument("--shared", type=Path, default=lafan_benchmark.SHARED,
                        help="folder of the shared mocap corpus")
    parser.add_argument("--print", action="store_true", help="also print the section")
    parser.add_argument("--quick", action="store_true", help="in-betweening at 30 frames only")
    parser.add_argument("--lengths", type=lambda text: tuple(int(v) for v in text.split(",")), default=lafan.LENGTHS,
                        help="in-betweening lengths, comma-separated (default: the protocol's)")
    parser.add_argument("--limit", type=int, default=None, help="the first windows of each data set only")
    parser.add_argument("--skip-transitions", action="store_true", help="in-betweening only (the rest left out)")
    args = parser.parse_args(argv)
    if not args.shared.is_dir():
        print(f"the shared mocap corpus is not at {args.shared} (give --shared)", file=sys.stderr)
        return 2
    begin = time.perf_counter()
    transitions = [] if args.skip_transitions else evaluate_transitions(args.shared)
    sitting = [] if args.skip_transitions else evaluate_sitting(args.shared)
    inbetweening = evaluate_inbetweening(args.shared, (30,) if args.quick else args.lengths, args.limit)
    command = "python -m benchmarks.balance_eval " + " ".join(argv if argv is not None else sys.argv[1:])
    text = section(transitions, sitting, inbetweening, time.perf_counter() - begin, command.strip())
    lafan_benchmark.put_section(args.output, SECTION, text)
    if args.print:
        print(text)
    print(f"wrote the section Balance of {args.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
