"""Foot skate before and after ``segue cleanup`` on every shared clip (every bundled clip without the corpus).

For each clip with a human body map: contacts are detected on the source (:func:`segue.detect_contacts`,
default thresholds), :func:`segue.cleanup` runs with its defaults, and both motions are measured with the
same contacts, body map and scene (:func:`segue.metrics.measure.measure_before_after`). Lengths are in cm for a 1.7 m
person (body-height units scaled by 170). Columns:

* *contact*: share of frames with at least one foot point in contact;
* *skate mean / max*: horizontal motion per frame of contact points during their contacts, before → after;
* *skate ratio*: share of contact frames with a contacting point faster than 0.5 m/s (at 1.7 m), before → after;
* *jerk*: change of the mean joint jerk (third difference of joint positions);
* *body moved*: the largest translation the cleanup gave the body (where a goal was out of reach);
* *time*: wall-clock of one ``cleanup`` call (contact detection excluded), on a shared machine.

``run()`` returns the markdown section of ``docs/benchmarks.md`` (``python -m benchmarks cleanup``; the same as
``python -m benchmarks.bench_cleanup``).
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np

import segue
from benchmarks import shared_folder
from segue.character.bodymap import BodyMapError, find_body_map
from segue.character.scene import infer_scene
from segue.data import bundled
from segue.feet.settings import PlantSettings
from segue.metrics.measure import bone_joints, measure_before_after

CM = 170.0  # cm per body height for a 1.7 m person
SKATING_MARGIN = 0.01  # the goals of issue 14
SKATE_SHARE = 0.25
JERK_RATIO = 1.15
BONE_TOLERANCE_CM = 1e-7  # rounding of forward kinematics, for a 1.7 m person


def corpus() -> tuple[list[Path], str]:
    """The clips to measure and where they came from: the shared corpus (:func:`benchmarks.shared_folder`),
    else the bundled clips."""
    folder = shared_folder()
    clips = sorted(folder.glob("*.bvh")) if folder is not None else []
    if clips:
        return clips, f"the shared corpus ({len(clips)} clips)"
    return bundled(), "the bundled clips (shared corpus not found)"


def bone_drift(before: segue.Motion, after: segue.Motion) -> float:
    """The largest change of any bone's length (:func:`segue.metrics.measure.bone_joints`) on any frame from
    ``before`` to ``after``, file units (rounding only for an edit that turns joints and moves the root)."""
    points = [segue.world_positions(motion) for motion in (before, after)]
    joints = bone_joints(before.skeleton)
    parents = before.skeleton.parents[joints]
    lengths = [np.linalg.norm(p[:, joints] - p[:, parents], axis=-1) for p in points]
    return float(np.abs(lengths[1] - lengths[0]).max()) if joints.size else 0.0


def same_skeleton(first: segue.Skeleton, second: segue.Skeleton) -> bool:
    """Whether two skeletons are identical: names, parents, offsets, channels and End Sites, bit for bit."""
    arrays = ("parents", "offsets", "end_site_parents", "end_site_offsets")
    return (first.names == second.names and first.channels == second.channels
            and first.end_site_headers == second.end_site_headers
            and all(np.array_equal(getattr(first, name), getattr(second, name)) for name in arrays))


def measure_clip(path: Path) -> dict | str:
    """The row of one clip, or the reason it was skipped."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        motion = segue.read_bvh(path)
    try:
        body = find_body_map(motion.skeleton)
    except BodyMapError:
        return "no human body map"
    scene = infer_scene(motion, body)
    contacts = segue.detect_contacts(motion, body, scene)
    begin = time.perf_counter()
    cleaned = segue.cleanup(motion, contacts, body=body, scene=scene)
    seconds = time.perf_counter() - begin
    report = measure_before_after(motion, cleaned, contacts, body, scene)
    before, after = report["before"], report["after"]
    body_moved = np.abs(segue.world_positions(cleaned)[:, body.pelvis] - segue.world_positions(motion)[:, body.pelvis])
    totals = [{reading: skate[reading]["mean_cm"] * skate[reading]["pairs"] for reading in ("all", "resting")}
              for skate in (before["foot_skate"], after["foot_skate"])]
    row = {
        "frames": motion.num_frames,
        "totals": totals,
        "fps": motion.fps,
        "contact": float((contacts.left | contacts.right).mean()),
        "skating": (before["skating"]["ratio"], after["skating"]["ratio"]),
        "skate_mean": (before["foot_skate"]["all"]["mean_cm"], after["foot_skate"]["all"]["mean_cm"]),
        "resting": (before["foot_skate"]["resting"]["mean_cm"], after["foot_skate"]["resting"]["mean_cm"]),
        "skate_max": (before["foot_skate"]["all"]["max_cm"], after["foot_skate"]["all"]["max_cm"]),
        "jerk": after["jerk"]["mean_per_s3"] / before["jerk"]["mean_per_s3"] if before["jerk"]["mean_per_s3"] else 1.0,
        "bones": bone_drift(motion, cleaned) / scene.height * CM,
        "skeleton": same_skeleton(motion.skeleton, cleaned.skeleton),
        "moved": float(np.linalg.norm(body_moved, axis=-1).max() / scene.height * CM),
        "seconds": seconds,
    }
    row["goals"] = goals_met(row)
    return row


def goals_met(row: dict) -> str:
    """The cleanup goals of issue 14 a row meets, one letter each or ``·``: **S** skating ratio at most the
    input's + 0.01, **F** foot skate during contacts at most a quarter of the input's, **J** mean jerk at most
    1.15× the input's, **B** the skeleton identical and every bone's length on every frame within rounding
    (``BONE_TOLERANCE_CM``) of the input's."""
    met = (
        row["skating"][1] <= row["skating"][0] + SKATING_MARGIN,
        row["skate_mean"][1] <= SKATE_SHARE * row["skate_mean"][0],
        row["jerk"] <= JERK_RATIO,
        row["bones"] < BONE_TOLERANCE_CM and row["skeleton"],
    )
    return "".join(letter if ok else "·" for letter, ok in zip("SFJB", met))


def _lifting(row: dict) -> str:
    """Where the skate a cleanup leaves lies: on contact pairs whose point rests, or lifts (lifting off, landing,
    turning on the other point while the detector's contact lasts)."""
    (before, after) = row["totals"]
    lifting = [total["all"] - total["resting"] for total in (before, after)]
    return (f"summed over its contact pairs, skate {before['all']:.3g} → {after['all']:.3g} cm; on resting points "
            f"{before['resting']:.3g} → {after['resting']:.3g} cm ({after['resting'] / before['resting']:.0%}); on "
            f"lifting points {lifting[0]:.3g} → {lifting[1]:.3g} cm ({lifting[1] / max(lifting[0], 1e-300):.0%}), "
            f"{lifting[1] / after['all']:.0%} of what is left.")


def _pair(values: tuple[float, float], digits: str = ".2g") -> str:
    return f"{values[0]:{digits}} → {values[1]:{digits}}"


def run() -> str:
    """Measure every clip and return the markdown section."""
    clips, origin = corpus()
    rows, skipped = [], []
    for path in clips:
        result = measure_clip(path)
        if isinstance(result, str):
            skipped.append(f"`{path.name}` ({result})")
            continue
        rows.append((path.stem, result))
    header = (
        "| clip | frames | contact | skating ratio | skate mean (cm/frame) | skate of resting points (cm/frame) | "
        "skate max (cm/frame) | jerk ÷ input's | bones (cm) | body moved (cm) | time (ms) | goals |"
    )
    lines = [
        "## Footskate cleanup: foot skate before → after `segue cleanup`",
        "",
        (f"On {origin}; defaults of `detect_contacts` and `cleanup` (blend {PlantSettings().blend_seconds} s, "
        f"releases over swings of up to {PlantSettings().swing_seconds} s). Each pair is the input's value → the "
        "cleaned clip's, measured with the input's contacts, floor and resting levels. Lengths in cm for a 1.7 m "
        "person. *Skating ratio*: the share of 0.05 s steps where a toe is below 5 cm and faster than 0.5 m/s "
        "(GMD's `calculate_skating_ratio`, `docs/contacts.md`); *skate*: horizontal motion per frame of contact "
        "points during their contacts (all contact frames; *of resting points*: only where the point also lies "
        "within 8.5 mm of its resting level); *bones*: the largest change of a bone's length on any frame. "
        f"*Goals* (issue 14): **S** skating ratio ≤ input's + {SKATING_MARGIN}, **F** skate mean ≤ "
        f"{SKATE_SHARE:g} × input's, **J** jerk ≤ {JERK_RATIO}× input's, **B** bone lengths and skeleton exact. The input is the truth."),
        "",
        header,
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for name, r in rows:
        lines.append(
            f"| {name} | {r['frames']} @ {r['fps']:.0f} | {r['contact']:.0%} | {_pair(r['skating'], '.3f')} | "
            f"{_pair(r['skate_mean'])} | {_pair(r['resting'])} | {_pair(r['skate_max'])} | {r['jerk']:.3f} | "
            f"{r['bones']:.1g} | {r['moved']:.2g} | {r['seconds'] * 1000:.0f} | {r['goals']} |"
        )
    if rows:
        jerks = np.array([r["jerk"] for _, r in rows])
        missed = {letter: [name for name, r in rows if letter not in r["goals"]] for letter in "SFJB"}
        lines += [
            "",
            "Goals met: " + ", ".join(
                f"{letter} {len(rows) - len(names)}/{len(rows)}" + (f" (not: {', '.join(names)})" if names else "")
                for letter, names in missed.items()
            )
            + f". Jerk ÷ input's: median {np.median(jerks):.3f}, range {jerks.min():.3f} to {jerks.max():.3f}.",
        ]
        lines += [f"- {name}: {_lifting(r)}" for name, r in rows if "F" not in r["goals"]]
    if skipped:
        lines += ["", "Skipped: " + ", ".join(skipped) + "."]
    return "\n".join(lines) + "\n"


def main() -> None:
    """``python -m benchmarks.bench_cleanup``: this section of ``docs/benchmarks.md`` (``python -m benchmarks
    cleanup``)."""
    from benchmarks.__main__ import main as run_sections

    raise SystemExit(run_sections(["cleanup"]))


if __name__ == "__main__":
    main()
