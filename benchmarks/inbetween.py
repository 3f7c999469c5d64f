"""LaFAN1's transition benchmark on the shared clips: ``python -m benchmarks.inbetween`` writes
``docs/evaluation.md``.

The protocol (windows, normalisation, L2Q, L2P, NPSS) is :mod:`segue.metrics.lafan`. Each data set is a skeleton
family of the shared corpus (``../shared/mocap``), resampled to 30 fps; its L2P statistics come from its own
windows. For every window and transition length the methods see the 10 context frames and the target frame
only (the LaFAN1 task); a second table lets them also see the 10 frames after the target, as a transition
between two complete clips does. Rows: zero velocity (the last context frame held), ``interp`` (LaFAN1's
interpolation baseline) and segue's methods.

``match`` (:mod:`segue.synthesis.matching`) also reads a motion library: for a window, the other clips of its data set
(and clips too short for a window, :data:`LIBRARY_ONLY`) and its own clip outside the window and
:data:`GUARD` frames on either side of it. This is more data than the other rows see; the rows "nearest
segment" (the best segment only, stretched and placed, not warped) and "one segment" (warped, not blended)
show what the warping and the blending add.

Sections that other modules write into the same document (between ``<!-- NAME -->`` and ``<!-- end NAME
-->``, such as ``benchmarks.balance_eval``'s "Balance") are kept, at the end.

Options: ``--output FILE`` (default ``docs/evaluation.md``), ``--shared DIR`` (default ``$SEGUE_SHARED_MOCAP``
or the first ``shared/mocap`` beside the checkout or a folder above it), ``--print`` (also print the document).
"""

from __future__ import annotations

import argparse
import importlib
import os
import platform
import re
import sys
import time
import warnings
from collections.abc import Sequence
from datetime import datetime, timezone
from pathlib import Path

# BLAS threads only slow down the search's small matrix products on a shared machine: one thread each.
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

import numpy as np

from benchmarks import REPO, shared_folder
from segue import read_bvh
from segue.character.bodymap import find_body_map
from segue.character.character import Character
from segue.character.scene import CM_PER_BODY_HEIGHT, infer_scene
from segue.feet.detection import detect_contacts
from segue.io.files import atomic_write
from segue.metrics.measure import floor_slide_steps, prepare, skate_steps, toe_skating_steps

lafan = importlib.import_module("segue.metrics.lafan")
engine = importlib.import_module("segue.synthesis")
matching = importlib.import_module("segue.synthesis.matching")
inbetween_module = importlib.import_module("segue.synthesis.inbetween")
transition_module = importlib.import_module("segue.synthesis.transition")
placement = importlib.import_module("segue.synthesis.placement")
synthesis_settings = importlib.import_module("segue.synthesis.settings")
#: the defaults of method ``match`` and of the blend kernels.
MATCH = synthesis_settings.MatchSettings()
BLEND = synthesis_settings.BlendSettings()

SHARED = shared_folder() or REPO.parent / "shared" / "mocap"  # the default of --shared (named when absent)
DATASETS = {
    "LaFAN1 take": ["lafan1-skeleton__bvhTools_test2.bvh"],
    "Bandai": [
        "bandai__dataset-1_bow_normal_001.bvh",
        "bandai__dataset-1_dance-short_normal_001.bvh",
        "bandai__dataset-1_kick_normal_001.bvh",
        "bandai__dataset-1_walk_normal_001.bvh",
        "bandai__dataset-2_run_normal_001.bvh",
        "bandai__dataset-2_walk-turn-left_normal_001.bvh",
        "bandai__dataset-2_walk-turn-right_normal_001.bvh",
        "bandai__dataset-2_walk_elderly_001.bvh",
        "bandai__dataset-2_walk_normal_001.bvh",
    ],
    "CMU": ["cmu-cgspeed__01_01.bvh", "cmu-cgspeed__walk.bvh"],
    "GAMES-105": ["games105__idle.bvh", "games105__walk60.bvh", "games105__walk_and_turn_left.bvh"],
}
#: clips of a data set's skeleton too short for a window, in its motion library only.
LIBRARY_ONLY = {
    "Bandai": ["bandai__dataset-1_dash_normal_001.bvh", "bandai__dataset-1_walk-back_normal_001.bvh"],
    "GAMES-105": ["games105__run_forward.bvh"],
}
#: frames of a window's own clip left out of its library on either side of the window (1 s).
GUARD = round(MATCH.guard * lafan.FPS)
SEGUE_METHODS = ("hermite", "crossfade", "inertialize")
#: rows of the matching method: options of :class:`segue.synthesis.matching.GapMatcher` (the feet as it makes them).
MATCH_ROWS = {"nearest segment": {"neighbours": 1, "displace": False}, "one segment": {"neighbours": 1},
              "match": {}}
#: the default of in-betweening: its default method with the support feet held (segue's default behaviour: with
#: footsteps where the body travels over a blend).
DEFAULT_ROW = f"{inbetween_module.DEFAULT_INBETWEEN_METHOD} + support"
#: the default of transitions, with the support feet held: the method that needs no library.
TRANSITION_ROW = f"{transition_module.DEFAULT_METHOD} + support"
#: the same two with the sources' contacts only (``steps=False``): the support feet before footsteps were planned.
NO_STEPS = ", no steps"
DEFAULT_BEFORE, TRANSITION_BEFORE = DEFAULT_ROW + NO_STEPS, TRANSITION_ROW + NO_STEPS
#: the foot measures of the new frames beside the truth's (:func:`foot_measures`), with their formats.
FOOT_COLUMNS = {"skating": "{:.2f}", "contact": "{:.2f}", "steps/s": "{:.2f}"}
FUTURE = 10
#: a section another module writes into the document: kept when this module rewrites the rest.
KEPT_SECTION = re.compile(r"<!-- (\w+) -->\n.*?<!-- end \1 -->\n", re.DOTALL)
BLEND_TIMES = (0.15, 0.3, 0.5)


def load(files: list[str], shared: Path, library_only: Sequence[str] = (), pad: int = 0):
    """Windows of the clips of one data set, the scene of the first clip, and the motion library of all clips
    (``files`` first, in order, then ``library_only``), at the protocol's rate; ``pad``: the clip's frames kept
    around each window (:func:`segue.metrics.lafan.make_windows`)."""
    parts, scene, clips = [], None, []
    for name in files:
        motion = lafan.at_protocol_rate(read_bvh(shared / name))
        body = find_body_map(motion.skeleton)
        clip_scene = infer_scene(motion, body)
        scene = scene or clip_scene
        character = Character.of(motion, body_map=body, scene=clip_scene)
        parts.append(lafan.make_windows(motion, placement.find_facing(motion, character), name, pad=pad))
        clips.append(motion)
    clips += [lafan.at_protocol_rate(read_bvh(shared / name)) for name in library_only]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # CMU: two finger joints named differently, matched by place
        facing = placement.find_facing(clips[0], Character.of(clips[0], scene=scene))
        library = matching.MotionLibrary.build(clips, scene=scene, facing=facing,
                                               names=[*files, *library_only])
    return lafan.join_windows(parts), scene, library


def predict(windows, scene, length: int, method: str, future: int = 0, **options):
    """Predicted windows ``(W, context + length + 1, J, ·)`` of one row (``future`` frames after the target
    are visible to it, then dropped). Rows are a method with its feet as it makes them (``support=False``, no
    balance),
    or :data:`TRANSITION_ROW`, the transitions' default with the support feet held (and
    :data:`TRANSITION_BEFORE`, the same without footsteps)."""
    context = lafan.CONTEXT
    visible = context + length + 1 + future
    rotations, translations = [], []
    for index in range(len(windows)):
        motion = windows.motion(index, slice(0, visible))
        if method == "zero-velocity":
            rot, trans = motion.rotations.copy(), motion.translations.copy()
            rot[context : context + length] = rot[context - 1]
            trans[context : context + length] = trans[context - 1]
        else:
            support = None if method in (TRANSITION_ROW, TRANSITION_BEFORE) else False
            filled = engine.inbetween(motion, [(context - 1, context + length)], method.split(" ")[0], support,
                                      steps=method != TRANSITION_BEFORE, scene=scene,
                                      balance=None if support is None else False, **options)
            rot, trans = filled.rotations, filled.translations
        rotations.append(rot[: context + length + 1])
        translations.append(trans[: context + length + 1])
    return np.array(rotations), np.array(translations)


def predict_match(windows, scene, library, length: int, future: int = 0, steps: Sequence[bool] = (), **options):
    """Predicted windows of a matching row (see :func:`predict`); the same with their support feet held, with
    footsteps or not (``steps=True`` / ``False``), one per value of ``steps``; the share of windows filled by
    matching (the rest fell back) and the mean time of a fill (ms, without the support feet). A window's library
    leaves out its own frames and :data:`GUARD` frames on either side."""
    context = lafan.CONTEXT
    visible = context + length + 1 + future
    gap = (context - 1, context + length)
    filled, held, matched, seconds = [], [[] for _ in steps], 0, 0.0
    for index in range(len(windows)):
        name, start = windows.origins[index]
        own = library.excluding(library.names.index(name), start - GUARD, start + lafan.WINDOW + GUARD)
        began = time.perf_counter()
        result = engine.match_inbetween(windows.motion(index, slice(0, visible)), [gap], own, support=False,
                                          scene=scene, balance=False, **options)
        seconds += time.perf_counter() - began
        matched += result.fills[0].method == "match"
        filled.append(result.motion)
        for planned, motions in zip(steps, held):
            # the same search again, the support feet held from the segments' own contacts (steps on a fallback)
            motions.append(engine.match_inbetween(windows.motion(index, slice(0, visible)), [gap], own, scene=scene,
                                                  steps=planned, **options).motion)

    def stacked(motions):
        return (np.array([m.rotations[: context + length + 1] for m in motions]),
                np.array([m.translations[: context + length + 1] for m in motions]))

    return stacked(filled), [stacked(m) for m in held], matched / len(windows), 1e3 * seconds / len(windows)


def scores(windows, truth, stats, predicted, length: int, body, scene, truth_contacts=None) -> dict:
    """L2Q, L2P and NPSS of the generated frames, and with ``truth_contacts`` (the truth's contacts per
    window) their foot measures (:func:`foot_measures`) and the skate where the truth's feet rest."""
    context = lafan.CONTEXT
    gap = slice(context, context + length)
    quaternions, positions = lafan.global_transforms(windows.skeleton, *predicted)
    true_q, true_p = truth
    result = {
        "L2Q": lafan.l2q(quaternions[:, gap], true_q[:, gap]),
        "L2P": lafan.l2p(positions[:, gap], true_p[:, gap], *stats),
        "NPSS": lafan.npss(true_q[:, gap], quaternions[:, gap]),
    }
    if truth_contacts is not None:
        result.update(foot_measures(windows, predicted, length, body, scene))
        result["skate where the truth rests"] = foot_measures(windows, predicted, length, body, scene,
                                                              truth_contacts)["skate"]
    return result


def foot_measures(windows, predicted, length: int, body, scene, contacts=None) -> dict[str, float]:
    """The feet of the generated frames, over every window.

    * ``skate``: foot skate (cm/s for a 1.7 m person), the mean horizontal speed of the contact points over the
      steps into, inside and out of the gap where the point is in contact at both ends;
    * ``steps``: the mean number per window of touchdowns in the gap (frames of the new ones where a foot's heel
      or toe comes into contact), and ``steps/s`` the same per second of new frames;
    * ``contact``: the share of new frames where a foot (heel or toe) is in contact;
    * ``skating``: GMD's skating ratio of the toes over the 0.05 s steps from the last context frame that end by
      the target (:func:`segue.metrics.measure.toe_skating_steps`);
    * ``floor slide``: the mean distance per window (cm for a 1.7 m person) the feet slide flat on the floor
      outside contacts over the same steps as the skate (:func:`segue.metrics.measure.floor_slide_steps`).

    Contacts are detected (:mod:`segue.feet.detection`) on the motion itself, or given per window.
    """
    context = lafan.CONTEXT
    shown = slice(0, context + length + 1)
    steps_in_gap = slice(context - 1, context + length)  # step k joins frames k and k + 1
    total, pairs, touchdowns, slid, supported, skating, skating_steps = 0.0, 0, 0, 0.0, 0, 0, 0
    for index in range(len(windows)):
        motion = windows.motion(index, shown).with_arrays(predicted[0][index], predicted[1][index])
        given = None if contacts is None else contacts[index]
        clip = prepare(motion, contacts=given, body=body, scene=scene)
        steps, in_contact = skate_steps(clip)
        chosen = in_contact[steps_in_gap]
        total += steps[steps_in_gap][chosen].sum()
        pairs += int(chosen.sum())
        feet = clip.contacts.feet
        touchdowns += int((feet[context : context + length] & ~feet[context - 1 : context + length - 1]).sum())
        supported += int(feet[context : context + length].any(axis=1).sum())
        moves, sliding = floor_slide_steps(clip)
        slid += moves[steps_in_gap][sliding[steps_in_gap]].sum()
        skates = toe_skating_steps(clip).any(axis=1)[context - 1 :]  # the window ends at the target: every step ends by it
        skating += int(skates.sum())
        skating_steps += len(skates)
    count = len(windows)
    return {"skate": total / max(pairs, 1) * windows.fps / scene.height * CM_PER_BODY_HEIGHT,
            "steps": touchdowns / count, "steps/s": touchdowns / count * windows.fps / length,
            "contact": supported / (count * length), "skating": skating / max(skating_steps, 1),
            "floor slide": slid / count / scene.height * CM_PER_BODY_HEIGHT}


def evaluate(windows, scene, library) -> dict:
    """``{(table, row): {length: scores}}`` for one data set; the ``truth`` row holds the truth's own skate,
    matching rows also the share of windows they filled by matching (``matched``)."""
    body = find_body_map(windows.skeleton)
    truth = lafan.global_transforms(windows.skeleton, windows.rotations, windows.translations)
    stats = lafan.position_stats(truth[1])
    rows = ("zero-velocity", "interp") + SEGUE_METHODS + (TRANSITION_BEFORE, TRANSITION_ROW)
    results: dict = {}
    for length in lafan.LENGTHS:
        shown = slice(0, lafan.CONTEXT + length + 1)
        contacts = [detect_contacts(windows.motion(i, shown), body, scene) for i in range(len(windows))]
        own = foot_measures(windows, (windows.rotations[:, shown], windows.translations[:, shown]), length, body,
                            scene)
        results.setdefault(("task", "truth"), {})[length] = {**own, "skate where the truth rests": own["skate"]}
        future_rows = ("interp", *SEGUE_METHODS, TRANSITION_ROW)
        for table, future, names in (("task", 0, rows), ("future", FUTURE, future_rows)):
            for method in names:
                predicted = predict(windows, scene, length, method, future=future)
                results.setdefault((table, method), {})[length] = scores(windows, truth, stats, predicted, length,
                                                                          body, scene, contacts)
        for row, options in MATCH_ROWS.items():
            for table, future in (("task", 0), ("future", FUTURE)) if row == "match" else (("task", 0),):
                steps = ((True, False) if table == "task" else (True,)) if row == "match" else ()
                free, held, share, ms = predict_match(windows, scene, library, length, future, steps, **options)
                for name, predicted in zip((row, DEFAULT_ROW, DEFAULT_BEFORE), (free, *held)):
                    results.setdefault((table, name), {})[length] = {
                        **scores(windows, truth, stats, predicted, length, body, scene, contacts),
                        "matched": share, "ms": ms}
        for blend in BLEND_TIMES:
            predicted = predict(windows, scene, length, "inertialize", blend_time=blend)
            results.setdefault(("blend", blend), {})[length] = scores(windows, truth, stats, predicted, length,
                                                                       body, scene)
    return results


def metric_table(results: dict, table: str, rows) -> list[str]:
    lengths = lafan.LENGTHS
    metrics = ("L2Q", "L2P", "NPSS", "skate")
    head = ["row"] + [f"{metric} {n}" for metric in metrics for n in lengths]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in rows:
        values = results[(table, row)]
        cells = [f"**{row}** (default)" if row == DEFAULT_ROW else f"**{row}** (transitions' default)"
                 if row == TRANSITION_ROW else row]
        for metric in metrics:
            for n in lengths:
                value = values[n].get(metric)
                cells.append("" if value is None else f"{value:.4f}" if metric == "NPSS" else
                             f"{value:.1f}" if metric == "skate" else f"{value:.3f}")
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def goal_line(name: str, results: dict, table: str, row: str = DEFAULT_ROW) -> str:
    default, baseline = results[(table, row)], results[(table, "interp")]
    misses = [f"{metric} at {n}" for n in lafan.LENGTHS for metric in ("L2Q", "L2P")
              if not default[n][metric] < baseline[n][metric]]
    truth = results[("task", "truth")]
    skates = [f"{n}" for n in lafan.LENGTHS if default[n]["skate"] > truth[n]["skate"]]
    verdict = ("beats `interp` on L2Q and L2P at every length" if not misses
               else f"does **not** beat `interp` on {', '.join(misses)}")
    skate_verdict = ("foot skate no higher than the truth's at every length" if not skates
                     else f"foot skate **higher** than the truth's at length {', '.join(skates)}")
    return f"* {name}: `{row}` {verdict}; {skate_verdict}."


#: the goals of footsteps in new frames (issue 14) for both defaults: per measure, the relative band around the
#: truth's it must lie in, or None where it must be at most the truth's (L2P: at most the same default's without
#: footsteps).
FOOT_GOALS = {"skating": None, "contact": 0.2, "steps/s": 0.25}


def meets_foot_goal(measure: str, value: float, truth: float) -> bool:
    """Whether a foot measure of new frames meets its goal (:data:`FOOT_GOALS`) against the truth's."""
    band = FOOT_GOALS[measure]
    return value <= truth if band is None else abs(value - truth) <= band * truth


def footstep_goals(all_results: dict) -> list[str]:
    """The goal table of footsteps: per data set and default, at 5 / 15 / 30 / 45 frames, each foot measure
    beside the truth's and whether it lies within :data:`FOOT_GOALS` of it, and L2P beside the same default's
    without footsteps (no higher)."""
    lines = ["| data set | default | " + " | ".join(f"{m} (truth)" for m in FOOT_COLUMNS) + " | L2P (no steps) |",
             "|---|---|" + "---|" * (len(FOOT_COLUMNS) + 1)]
    for name, results in all_results.items():
        truth = results[("task", "truth")]
        for row, before in ((DEFAULT_ROW, DEFAULT_BEFORE), (TRANSITION_ROW, TRANSITION_BEFORE)):
            values, old = results[("task", row)], results[("task", before)]
            cells = []
            for measure, form in FOOT_COLUMNS.items():
                cells.append(" / ".join(
                    f"{form.format(values[n][measure])} ({form.format(truth[n][measure])}) "
                    + ("✓" if meets_foot_goal(measure, values[n][measure], truth[n][measure]) else "✗")
                    for n in lafan.LENGTHS))
            cells.append(" / ".join(f"{values[n]['L2P']:.3f} ({old[n]['L2P']:.3f}) "
                                    + ("✓" if values[n]["L2P"] <= old[n]["L2P"] else "✗") for n in lafan.LENGTHS))
            lines.append(f"| {name} | `{row}` | " + " | ".join(cells) + " |")
    return lines


def row_table(all_results: dict, rows, metric: str, lengths, form: str) -> list[str]:
    """A table of one metric of the task table: a line per row, a column per data set, lengths joined by /."""
    lines = ["| row | " + " | ".join(all_results) + " |", "|---|" + "---|" * len(all_results)]
    for row in rows:
        cells = [" / ".join(form.format(results[("task", row)][n][metric]) for n in lengths)
                 for results in all_results.values()]
        lines.append(f"| {row} | " + " | ".join(cells) + " |")
    return lines


def document(all_results: dict, counts: dict, seconds: float) -> str:
    rows = ("truth", "zero-velocity", "interp", *SEGUE_METHODS, TRANSITION_BEFORE, TRANSITION_ROW, *MATCH_ROWS,
            DEFAULT_BEFORE, DEFAULT_ROW)
    future_rows = ("interp",) + SEGUE_METHODS + (TRANSITION_ROW, "match", DEFAULT_ROW)
    lines = [
        "# Evaluation: LaFAN1's transition benchmark on the shared clips",
        "",
        f"Written by `python -m benchmarks.inbetween` on {datetime.now(timezone.utc):%Y-%m-%d %H:%M UTC} "
        f"({platform.machine()}, {platform.python_version()}, {seconds:.0f} s).",
        "",
        "Protocol (`segue.metrics.lafan`, as LaFAN1's benchmark code defines it): clips at 30 fps, windows of 65 frames "
        "every 40, centred on the ground and turned so that the last of the 10 context frames faces +X; for a "
        "transition of n frames the method sees the 10 context frames and the target frame after the gap. "
        "L2Q: mean L2 norm of the global quaternion differences; L2P: the same for global positions "
        "normalised per dimension by the data set's mean and standard deviation; NPSS: power-spectrum "
        "similarity of the global quaternions. Lower is better everywhere. The L2P statistics come from the "
        "evaluated windows themselves (LaFAN1 takes them from its training set): compare rows within a table, "
        "not with LaFAN1's published numbers.",
        "",
        "Rows: **truth** is the ground truth (its own foot skate); **zero-velocity** holds the last context "
        "frame; **interp** is LaFAN1's baseline (root lerp, local slerp); **hermite**, **crossfade** and "
        "**inertialize** are segue's methods with the feet as they make them (no balance); "
        f"**{TRANSITION_ROW}** is segue's default for transitions: `{transition_module.DEFAULT_METHOD}` with its support "
        "feet held still by the limb IK (`segue.synthesis.support.hold_gap_support`): footsteps planned where the "
        "body travels (`segue.synthesis.steps`), else the new frames' contacts carried from the context's and the "
        f"target's own through the blend; **{TRANSITION_BEFORE}** holds only the latter (`steps=False`, the support "
        "feet before footsteps). The rows with support feet are balanced as the defaults balance (dynamic balance, "
        "`docs/balance.md`). No training, no data beyond the window.",
        "",
        "**match** (`segue.synthesis.matching`) fills the gap with real motion: the 8 segments of a motion library that "
        "best match the context and the target (poses, orientations, velocities, root trajectory), each "
        "stretched to the gap, placed and bent onto the seams and displaced to meet both exactly, then "
        "blended; where the best segment lies farther than "
        f"{MATCH.limit:g} body heights from the seams, or the gap is shorter than "
        f"{MATCH.shortest:g} s, it falls back to `{matching.FALLBACK}` (the share of windows matched is "
        f"tabled below). **{DEFAULT_ROW}**, segue's default for in-betweening, holds its support feet the same "
        "way, with the contacts of the matched segments (where it falls back, the footsteps of a blend; "
        f"**{DEFAULT_BEFORE}** without them). **It reads more "
        "data than the other rows**: the library of a window is the other clips of its data set and its own "
        f"clip except the window and {GUARD} frames (1 s) on either side of it — the LaFAN1-format take is one "
        "long clip (so its windows match other parts of the same take, same actor and session), Bandai's "
        "library holds its 11 clips (2 of them too short for a window), CMU's its 2 clips, GAMES-105's its 4. "
        "LaFAN1's published numbers train on other subjects than they test; this protocol is closer to "
        "filling a gap in a long capture from the rest of it. **nearest segment** is the best segment "
        "only, stretched and placed at the last context frame without any warping (no bend, no displacement, "
        "no blend), **one segment** the same segment warped onto both seams but not blended: they show what "
        "the warping and the blending add (the same windows fall back in all matching rows).",
        "",
        "**skate**: foot skate of the new frames, cm/s for a 1.7 m person — the mean horizontal speed of the "
        "heels and toes over the steps into, inside and out of the gap where the point is in contact at both "
        "ends, contacts detected on each motion itself (`segue.metrics`; detection: `segue.feet.detection`).",
        "",
        "## Goal: the default beats interp on L2Q and L2P at every length, with foot skate no higher than the truth's",
        "",
    ]
    lines += [goal_line(name, results, "task") for name, results in all_results.items()]
    lines += [goal_line(name, results, "task", TRANSITION_ROW) for name, results in all_results.items()]
    lines += ["", "With the 10 frames after the target visible (second part below):", ""]
    lines += [goal_line(name, results, "future") for name, results in all_results.items()]
    lines += [goal_line(name, results, "future", TRANSITION_ROW) for name, results in all_results.items()]
    lines += [
        "",
        "## Goal: footsteps where the body travels",
        "",
        "Issue 14's goals for both defaults, each value with the truth's in brackets, at 5 / 15 / 30 / 45 frames: "
        "**skating**, GMD's skating ratio of the toes over the new frames (the 0.05 s steps from the last context "
        "frame to the target in which a toe less than 5 cm above its resting level moves faster than 0.5 m/s, its "
        "0.25 s average too; 1.7 m person), no higher than the truth's; **contact**, the share of new frames with a "
        f"foot (heel or toe) in contact, within ±{FOOT_GOALS['contact']:.0%} of the truth's; **steps/s**, "
        f"touchdowns per second of new frames, within ±{FOOT_GOALS['steps/s']:.0%} of the truth's; contacts and "
        "resting levels detected on each motion itself. **L2P** beside the same default's without footsteps "
        "(`steps=False`, the support feet before issue 14, in brackets): no higher.",
        "",
    ]
    lines += footstep_goals(all_results)
    for name, results in all_results.items():
        lines += ["", f"## {name} ({counts[name][0]} clips, {counts[name][1]} windows)", ""]
        lines += metric_table(results, "task", rows)
    lines += [
        "",
        "## Windows filled by matching",
        "",
        f"Share of windows `match` filled from the library (the others fell back to `{matching.FALLBACK}`: gap "
        f"shorter than {MATCH.shortest:g} s, which is every 5-frame gap, or no segment within "
        f"{MATCH.limit:g} body heights of the seams), at 5 / 15 / 30 / 45 frames, only the target "
        "frame seen and with the 10 frames after it; and the mean time of a fill (search, warps and blend of "
        "one gap, without the support feet; one thread), with the library's size:",
        "",
        "| data set | library frames | target only | with 10 frames after | ms per gap |",
        "|---|---|---|---|---|",
    ]
    for name, results in all_results.items():
        cells = [" / ".join(f"{results[(table, 'match')][n]['matched']:.0%}" for n in lafan.LENGTHS)
                 for table in ("task", "future")]
        times = " / ".join(f"{results[('task', 'match')][n]['ms']:.0f}" for n in lafan.LENGTHS)
        lines.append(f"| {name} | {counts[name][2]} | " + " | ".join(cells) + f" | {times} |")
    lines += [
        "",
        "## Foot skate where the truth's feet rest",
        "",
        "The same skate, measured over the frames where the ground truth's heels and toes are in contact "
        "(detected on the truth) instead of the motion's own: how far the new feet move where the truth's "
        "stand still. This also counts a foot that steps at another time than the truth's, which no method "
        "can know; segue's support feet hold what the blend says rests. cm/s for a 1.7 m person, at 5 / 15 / "
        "30 / 45 frames.",
        "",
    ]
    lines += row_table(all_results, rows, "skate where the truth rests", lafan.LENGTHS, "{:.1f}")
    stepping = ("truth", "interp", "inertialize", TRANSITION_BEFORE, TRANSITION_ROW, "one segment", "match",
                DEFAULT_BEFORE, DEFAULT_ROW)
    lines += [
        "",
        "## Footsteps in the gap",
        "",
        "The skating ratio of the new frames (as in the goal above), the share of new frames where a foot's heel or "
        "toe is in contact, and the touchdowns per second of new frames (frames where a foot comes into contact), "
        "contacts detected on each motion itself, at 5 / 15 / 30 / 45 frames. A gap the truth fills with steps and "
        "a method with a glide shows as fewer contacts and touchdowns than the truth's; a shuffle as more "
        "touchdowns; a foot dragged low over the floor as a higher skating ratio.",
    ]
    for measure, form in FOOT_COLUMNS.items():
        lines += ["", f"**{measure}**", ""] + row_table(all_results, stepping, measure, lafan.LENGTHS, form)
    lines += [
        "",
        "## Feet sliding on the floor",
        "",
        "What the foot skate cannot see: a foot flat on the floor (heel and toe within 0.02 body heights of "
        "their resting level) that moves too fast to be in contact, as a blend drags a foot to its next place "
        "(`segue.metrics`, *floor slide*). The distance per window, cm for a 1.7 m person, over the same steps as "
        "the skate, at 5 / 15 / 30 / 45 frames; the truth's is heel strikes and toe-offs before a contact starts "
        "or after it ends. segue's support feet turn a swing the blend slides over the floor into a step "
        "(`segue.synthesis.transition`, `docs/transitions.md`).",
        "",
    ]
    lines += row_table(all_results, ("truth", "interp", "inertialize", TRANSITION_BEFORE, TRANSITION_ROW, "match",
                                     DEFAULT_BEFORE, DEFAULT_ROW), "floor slide", lafan.LENGTHS, "{:.1f}")
    lines += [
        "",
        "## With the 10 frames after the target visible",
        "",
        "A transition between complete clips knows how B goes on after its seam: here the methods also see the "
        "10 frames after the target (LaFAN1's windows hold them), so the C1 methods take the target's velocity "
        "from the data instead of a natural end. Same scores, same windows.",
    ]
    for name, results in all_results.items():
        lines += ["", f"### {name}", ""]
        lines += metric_table(results, "future", future_rows)
    lines += [
        "",
        "## How match's settings were chosen",
        "",
        "On these same windows (there is no separate training set), as `inertialize`'s blend time was, while "
        "developing `segue.synthesis.matching`, all at once with the other settings fixed: the blend of "
        f"{MATCH.neighbours} segments (one segment, the row above, loses to `inertialize` on L2Q at every "
        "length but on CMU; 4 segments lay between; 16 gained 1–2 % more on the LaFAN1 take at twice the "
        "warping time); the orientation weight and the time a seam's pose offset fades over (halving or "
        "doubling either moved L2Q by 1–3 %, either way); the cost of a full turn beyond the seams' shorter "
        "way (as much as a heading error of an eighth or a quarter turn wins most on the spins of the LaFAN1 take and "
        "Bandai but takes the wrong way round on CMU's turns near 180°, L2Q at 30 frames 1.33 against "
        "`inertialize`'s 1.08; as much as half a turn, the setting, wins on all four); the limits "
        f"({MATCH.limit:g} body heights for the poses, {MATCH.travel_limit:g} for the travel: the "
        "travel limit turned GAMES-105's long gaps from losing to `inertialize` into ties, and cost the LaFAN1 "
        "take about 1 % at 45 frames); and the fallback below "
        f"{MATCH.shortest:g} s (at 5 frames every variant lost to `inertialize` by 1–15 %).",
        "",
        "## Sensitivity of inertialize to its blend time",
        "",
        f"`blend_time` (seconds over which a seam's velocity offset decays; default {BLEND.blend_time:g}) was "
        "picked on these windows: there is no separate training set, so these tables show how much the choice "
        "matters (the method alone, feet as it makes them). At 5 frames (0.2 s) every blend time covers the "
        "whole gap.",
    ]
    for metric in ("L2Q", "L2P"):
        lines += [
            "",
            f"{metric} at 5 / 15 / 30 / 45 frames:",
            "",
            "| data set | " + " | ".join(f"{b:g} s" for b in BLEND_TIMES) + " |",
            "|---|" + "---|" * len(BLEND_TIMES),
        ]
        for name, results in all_results.items():
            cells = [" / ".join(f"{results[('blend', b)][n][metric]:.3f}" for n in lafan.LENGTHS) for b in BLEND_TIMES]
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def put_section(path: Path, name: str, body: str) -> None:
    """Put ``body`` between the markers of section ``name`` (``<!-- name -->`` … ``<!-- end name -->``) in
    ``path``, in place of the section's old text or appended when absent, keeping the rest; this module keeps
    such sections in turn when it rewrites the rest."""
    document = path.read_text(encoding="utf-8") if path.exists() else ""
    block = f"<!-- {name} -->\n{body}<!-- end {name} -->\n"
    for match in KEPT_SECTION.finditer(document):
        if match.group(1) == name:
            document = document[: match.start()] + block + document[match.end() :]
            break
    else:
        document = document.rstrip("\n") + ("\n\n" if document else "") + block
    with atomic_write(path, encoding="utf-8") as handle:
        handle.write(document)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.inbetween", description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=REPO / "docs" / "evaluation.md")
    parser.add_argument("--shared", type=Path, default=SHARED, help="folder of the shared mocap corpus")
    parser.add_argument("--print", action="store_true", help="also print the document")
    args = parser.parse_args(argv)
    if not args.shared.is_dir():
        print(f"the shared mocap corpus is not at {args.shared} (give --shared)", file=sys.stderr)
        return 2
    start = time.perf_counter()
    all_results, counts = {}, {}
    for name, files in DATASETS.items():
        windows, scene, library = load(files, args.shared, LIBRARY_ONLY.get(name, ()))
        counts[name] = (len(files), len(windows), len(library))
        all_results[name] = evaluate(windows, scene, library)
        print(f"{name}: {len(windows)} windows ({time.perf_counter() - start:.0f} s)", file=sys.stderr)
    text = document(all_results, counts, time.perf_counter() - start)
    if args.output.exists():
        kept = [match.group(0) for match in KEPT_SECTION.finditer(args.output.read_text(encoding="utf-8"))]
        text += "".join("\n" + section for section in kept)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(args.output) as handle:
        handle.write(text)
    if args.print:
        print(text)
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
