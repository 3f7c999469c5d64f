"""The balance measure validated on captured motion, and static balance of a raised leg (issue 13):
``python -m benchmarks.balance_measure`` writes the section "The measure on captured motion" of
``docs/balance.md`` (the rest of the document is kept).

* **Every captured clip** of ``../shared/mocap`` (and the three motion clips of ``odd/``), measured as
  ``segue metrics`` measures it (:func:`segue.metrics.measure.balance_signals`: the character's soles, the sole
  parts' contacts, the whole-body ZMP through a 4 Hz filter): supported frames, flight frames (with the COM's
  mean vertical acceleration in g over their inner frames: −1 is free fall), frames with an undefined ZMP, the
  shares of the supported frames with the ZMP and the COM more than 1, 2 and 3 % of the body height outside
  the support polygon, the ZMP's share beyond 3 % H against the support of the frames within ±0.1 s, the 95th
  percentile of the ZMP's distance, and whether the clip reads balanced (at most 5 % of its supported frames
  with the ZMP beyond 3 % H).
* **Filters**: the same shares (median and worst clip of each kind) and the flight phases' free fall for
  other cut-offs of the ZMP's filter, as the cut-off was chosen.
* **Forms of the ZMP**: cart-table, the multibody form with point masses, and with the segments' own spin.
* **Static balance with a leg raised** (the paper's Fig. 8 case): :data:`STANDING`'s clips with one leg raised
  :data:`RAISED_DEGREES` forward at the hip on every frame (:func:`raise_leg`), balanced by ``segue balance``
  (:func:`segue.balance.window.balance_window`, static target, contacts detected from the soles): the share of
  frames with the COM inside the stance sole and its distance inside, the stance sole's largest move, and the
  joint limits that stopped it where they did.

Options: ``--output FILE`` (default ``docs/balance.md``), ``--shared DIR``, ``--print``.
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

from benchmarks import REPO, markdown_table, shared_folder
from benchmarks.inbetween import put_section
from segue import read_bvh
from segue.balance.pose import balance_model
from segue.balance.settings import ZmpSettings
from segue.balance.support import signed_distance
from segue.balance.window import balance_window
from segue.balance.zmp import GRAVITY, pose_zmp
from segue.character.character import Character
from segue.feet.detection import sole_contacts
from segue.kinematics.com import motion_com
from segue.kinematics.derivatives import low_pass_derivatives
from segue.kinematics.forward import WorldPose, fk
from segue.metrics.measure import Clip, balance_signals, prepare
from segue.metrics.settings import MeasureSettings
from segue.model.intervals import intervals
from segue.model.motion import Motion
from segue.model.rotation import quat_conj, quat_from_axis_angle, quat_mul, quat_rotate

SECTION = "balance_measure"
SHARED = shared_folder() or REPO.parent / "shared" / "mocap"
#: the tolerance (body heights) and the share of supported frames beyond it a balanced clip stays within.
TOLERANCE, BALANCED_SHARE = MeasureSettings().balance_tolerance, 0.05
#: the clips of ``odd/`` that are motion (the rest are single poses, templates, synthetic chains, a hand).
ODD_MOTIONS = ("odd/npybvh__example.bvh", "odd/mixamo-warrok__WarrokRun.bvh",
               "odd/anim_utils__custom_skeleton_walk_example.bvh")
#: what each clip is, for the filter study and the tables.
KINDS = {
    "still": ("games105__idle.bvh", "mixamo-beta__idle.bvh", "bandai__dataset-1_bow_normal_001.bvh"),
    "walk": ("cmu-cgspeed__walk.bvh", "iclone-cmu__002_01.bvh", "games105__walk60.bvh",
             "games105__walk_and_turn_left.bvh", "bandai__dataset-1_walk_normal_001.bvh",
             "bandai__dataset-1_walk-back_normal_001.bvh", "bandai__dataset-2_walk_normal_001.bvh",
             "bandai__dataset-2_walk-turn-left_normal_001.bvh", "bandai__dataset-2_walk-turn-right_normal_001.bvh",
             "bandai__dataset-2_walk_elderly_001.bvh", "mixamo-beta__left_turn_90.bvh",
             "odd/anim_utils__custom_skeleton_walk_example.bvh"),
    "run": ("bandai__dataset-2_run_normal_001.bvh", "bandai__dataset-1_dash_normal_001.bvh",
            "games105__run_forward.bvh", "odd/mixamo-warrok__WarrokRun.bvh"),
    "jump": ("cmu-cgspeed__01_01.bvh", "mixamo-beta__jump.bvh", "odd/npybvh__example.bvh"),
    "kick, dance": ("bandai__dataset-1_kick_normal_001.bvh", "bandai__dataset-1_dance-short_normal_001.bvh",
                    "lafan1-skeleton__bvhTools_test2.bvh"),
    "sit": ("mixamo-mia__sitToStand.bvh", "mixamo-mia__standToSit.bvh", "mocapbank__test_mocapbank.bvh"),
    "machine": ("arena__louise.bvh",),
}
KIND_OF = {name: kind for kind, names in KINDS.items() for name in names}
#: the cut-offs of the filter study, Hz, and the clips whose flight phases say how well free fall is kept.
CUTOFFS = (2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 12.0)
FALL_CLIPS = ("cmu-cgspeed__01_01.bvh", "mixamo-beta__jump.bvh", "bandai__dataset-2_run_normal_001.bvh",
              "bandai__dataset-1_dance-short_normal_001.bvh", "lafan1-skeleton__bvhTools_test2.bvh")
#: clean captures retargeted onto Bandai's proportions (hip joints × 0.7, leg bones × 1.13).
RETARGET_CLIPS = ("cmu-cgspeed__walk.bvh", "iclone-cmu__002_01.bvh")
RETARGET = (0.7, 1.13)
#: why a clip does not read balanced: the cause, with the evidence the tables below give.
CAUSES = {
    "arena__louise.bvh": "an exercise machine the data does not hold: after 6.4 s the subject steps onto moving "
                         "pedals (the feet circle 8–15 % H above the floor, the hands hold handles); the stance "
                         "soles slide with the pedals",
    "mixamo-mia__standToSit.bvh": "a chair the data does not hold: the seated frames (pelvis below 0.4 H) have "
                                  "the COM on the seat, 10–20 % H behind the feet (give the seat with "
                                  "`--support-points`)",
    "mixamo-mia__sitToStand.bvh": "a chair the data does not hold (the seated frames at the start)",
    "bandai__dataset-2_run_normal_001.bvh": "a run at 30 fps: stances of 3–7 frames carry 2.5 body weights, "
                                            "which a 4 Hz filter spreads into the flights",
    "bandai__dataset-1_dash_normal_001.bvh": "a run at 30 fps, 12 supported frames",
    "games105__run_forward.bvh": "a run (60 fps, retargeted), 30 supported frames",
    "odd/mixamo-warrok__WarrokRun.bvh": "an in-place run cycle: its feet slide backwards at running speed (the "
                                        "game engine's root motion moves it), so no support is found",
    "odd/npybvh__example.bvh": "a 0.6 s sprint fragment: too short for the floor and the feet's resting heights",
    "bandai__dataset-1_kick_normal_001.bvh": "edited data: in the high kicks the stance foot slides 5–6 % H under "
                                             "full weight and the COM stays 6–10 % H beside it for 0.9 s",
    "bandai__dataset-1_dance-short_normal_001.bvh": "edited data: half its single supports slide more than 1 % H "
                                                    "(up to 11 %), with long one-foot poses beside the stance foot",
    "lafan1-skeleton__bvhTools_test2.bvh": "dance- and fight-like moves: slides in a fifth of its single supports "
                                           "and long one-foot poses; landings and push-offs within the filter's "
                                           "reach (the ±0.1 s reading)",
    "games105__walk_and_turn_left.bvh": "retargeted feet out of step with the body: they reach the floor still "
                                        "gliding (contacts start late and end early); the ±0.1 s reading",
    "games105__walk60.bvh": "retargeted (GAMES-105's README): the ZMP leaves the stance foot sideways in single "
                            "support; its COM sways 0.8 of half its feet's separation",
    "bandai__dataset-1_walk_normal_001.bvh": "retargeted onto Bandai's rig (narrow hips, long legs): its feet in "
                                             "one line, the COM sways farther than they are apart",
    "bandai__dataset-1_walk-back_normal_001.bvh": "retargeted onto Bandai's rig; 31 frames",
    "bandai__dataset-2_walk_normal_001.bvh": "retargeted onto Bandai's rig: narrow misses in single support",
    "bandai__dataset-2_walk-turn-left_normal_001.bvh": "retargeted onto Bandai's rig: narrow misses in single "
                                                       "support",
    "bandai__dataset-2_walk-turn-right_normal_001.bvh": "retargeted onto Bandai's rig: narrow misses in single "
                                                        "support",
    "mixamo-beta__left_turn_90.bvh": "a 29-frame turn on the spot, a third of its frames within the filter's "
                                     "edge",
    "mixamo-beta__jump.bvh": "take-off and landing within the filter's reach (the ±0.1 s reading)",
    "odd/anim_utils__custom_skeleton_walk_example.bvh": "47 frames at 72 fps on a custom rig",
}

#: the standing clips of the raised-leg case: file in ``../shared/mocap`` and the frames used (``None``: all;
#: mocapbank's take sits down after frame 110).
STANDING = (
    ("games105__idle.bvh", None),
    ("mixamo-beta__idle.bvh", None),
    ("bandai__dataset-1_bow_normal_001.bvh", None),
    ("mocapbank__test_mocapbank.bvh", (0, 110)),
)
#: how far the leg is raised forward at the hip, degrees.
RAISED_DEGREES = 40.0


def raise_leg(motion: Motion, character: Character, side: int = 0, degrees: float = RAISED_DEGREES) -> Motion:
    """The motion with one leg raised forward at the hip on every frame: the hip joint turned by ``degrees``
    about the pelvis's lateral axis (from the right hip to the left, made horizontal), the rest as it was.

    Parameters
    ----------
    motion : Motion
        A standing clip, ``F`` frames.
    character : Character
        Its character (the legs and the scene's up axis).
    side : int
        0 raises the left leg, 1 the right.
    degrees : float
        Hip flexion added, degrees (forward).

    Returns
    -------
    Motion
    """
    body, scene = character.body("raising a leg"), character.scene
    world_rot, world_pos = fk(motion)
    left = scene.horizontal(world_pos[:, body.left_leg.upper] - world_pos[:, body.right_leg.upper])
    left /= np.linalg.norm(left, axis=-1, keepdims=True)
    hip = body.legs[side].upper
    parent = motion.skeleton.parents[hip]
    # A turn by −θ about the left axis swings a leg hanging down forward (right-handed, forward = left × up).
    axis = quat_rotate(quat_conj(world_rot[:, parent]), left)
    turn = quat_from_axis_angle(axis, np.full(len(axis), -np.radians(degrees)))
    rotations = motion.rotations.copy()
    rotations[:, hip] = quat_mul(turn, rotations[:, hip])
    return motion.with_arrays(rotations=rotations)


def corpus(shared: Path) -> list[str]:
    """Every captured clip of the corpus: its motion clips and :data:`ODD_MOTIONS`."""
    return sorted(p.name for p in shared.glob("*.bvh")) + [n for n in ODD_MOTIONS if (shared / n).exists()]


def load(shared: Path, name: str) -> Motion:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_bvh(shared / name)


def shares(distance: np.ndarray, tolerances=(0.01, 0.02, 0.03)) -> list[float]:
    """The shares of the frames with a distance (body heights) beyond each tolerance."""
    values = distance[~np.isnan(distance)]
    return [float(np.mean(values > t)) if values.size else float("nan") for t in tolerances]


def free_fall(clip: Clip, supported: np.ndarray, com: np.ndarray, cutoff: float = 4.0) -> tuple[int, float]:
    """Flight frames (no support, 1/30 s trimmed at each end of a flight) and the COM's mean vertical
    acceleration over them, in g (−1: ballistic)."""
    trim = max(1, round(clip.motion.fps / 30))
    mask = np.zeros(len(supported), dtype=bool)
    for a, b in intervals(~supported):
        if b - a > 2 * trim:
            mask[a + trim : b - trim] = True
    if not mask.any():
        return 0, float("nan")
    acceleration = low_pass_derivatives(com, clip.motion.fps, cutoff)[2] @ clip.scene.up
    return int(mask.sum()), float(acceleration[mask].mean() / (GRAVITY / clip.scene.metres_per_unit))


def clip_row(shared: Path, name: str) -> dict:
    """The measure of one clip (the module docstring's first table) and the physical facts that explain it."""
    motion = load(shared, name)
    clip = prepare(motion)
    signals = balance_signals(clip)
    supported = signals.supported
    flight, fall = free_fall(clip, supported, signals.com)
    zmp = signals.distance["zmp"]
    tips = clip.character.sole.tip_from_end_site
    row = {"clip": name, "kind": KIND_OF.get(name, "other"), "frames": motion.num_frames, "fps": motion.fps,
           "supported": int(np.sum(supported & ~np.isnan(zmp))), "undefined": int(np.sum(supported & np.isnan(zmp))),
           "flight": int((~supported).sum()), "flight_inner": flight, "fall": fall,
           "zmp": shares(zmp), "com": shares(signals.distance["com"]), "near": shares(signals.near),
           "p95": float(np.nanpercentile(zmp, 95)) if np.isfinite(zmp).any() else float("nan"),
           "tip": "End Site" if tips.all() else ("proportions" if not tips.any() else "mixed")}
    row.update(facts(clip, signals))
    return row


def facts(clip: Clip, signals) -> dict:
    """What does not depend on the ZMP's filter: the share of frames with the pelvis below 0.4 H (seated), and
    how far the stance sole slides over the single supports (the stillest sole point's largest move from the
    support's first frame, median and largest over them, body heights)."""
    scene, body, height = clip.scene, clip.character.body_map, clip.scene.height
    pelvis = scene.height_of(clip.pose.positions[:, body.pelvis]) / height
    active = clip.character.sole.active(clip.support_contacts)
    points = scene.ground(clip.character.sole.points(clip.pose)) / height
    slides = []
    for side in range(2):
        alone = active[:, side].any(axis=1) & ~active[:, 1 - side].any(axis=1)
        for a, b in intervals(alone):
            if b - a < max(3, 0.1 * clip.motion.fps):
                continue
            on = active[a:b, side] & active[a, side]
            moved = np.where(on, np.linalg.norm(points[a:b, side] - points[a, side], axis=-1), np.nan)
            if np.isfinite(moved).any():
                slides.append(float(np.nanmin(np.nanmax(moved, axis=0))))
    return {"seated": float(np.mean(pelvis < 0.4)), "single_supports": len(slides),
            "slide": [float(np.median(slides)), float(np.max(slides))] if slides else None}


def filter_rows(shared: Path, names: list[str]) -> list[dict]:
    """Per cut-off of :data:`CUTOFFS`: the median and worst share of ZMP beyond 3 % H of each kind's clips, and
    the free fall of the flights of :data:`FALL_CLIPS`."""
    clips = {name: prepare(load(shared, name)) for name in names if name in KIND_OF}
    rows = []
    for cutoff in CUTOFFS:
        settings = replace(MeasureSettings(), zmp=ZmpSettings(cutoff=cutoff))
        measured = {name: balance_signals(replace(clip, settings=settings)) for name, clip in clips.items()}
        row = {"cutoff": cutoff, "kinds": {}, "fall": {}}
        for kind in ("still", "walk", "jump", "kick, dance", "run"):
            values = [shares(measured[n].distance["zmp"])[-1] for n in KINDS[kind] if n in measured]
            row["kinds"][kind] = [float(np.nanmedian(values)), float(np.nanmax(values))] if values else None
        for name in FALL_CLIPS:
            if name in measured:
                row["fall"][name] = free_fall(clips[name], measured[name].supported, measured[name].com, cutoff)[1]
        rows.append(row)
        print(f"[balance_measure] filter {cutoff:g} Hz", file=sys.stderr, flush=True)
    return rows


def form_rows(shared: Path, names: list[str]) -> list[dict]:
    """Per kind, the median share of ZMP beyond 3 % H of its clips with the cart-table form, the multibody form of
    point masses, and the multibody form with the segments' own spin."""
    forms = {"cart-table": ("cart-table", ZmpSettings()), "multibody, point masses":
             ("multibody", ZmpSettings(inertia=False)), "multibody + the segments' spin": ("multibody", ZmpSettings())}
    rows = []
    for kind in ("walk", "jump", "kick, dance", "run"):
        values = {label: [] for label in forms}
        for name in (n for n in KINDS[kind] if n in names):
            clip = prepare(load(shared, name))
            signals = balance_signals(clip)
            body = clip.character.segments()
            for label, (method, settings) in forms.items():
                zmp = pose_zmp(clip.pose, clip.motion.fps, body, clip.scene, method, settings).zmp
                values[label].append(shares(signed_distance(signals.polygons, zmp)[0] / clip.scene.height)[-1])
        rows.append({"kind": kind, **{label: float(np.nanmedian(v)) for label, v in values.items()}})
    return rows


def retarget(motion: Motion, character: Character, hips: float, legs: float) -> Motion:
    """Joint-angle retargeting onto other proportions, the way corpora are put on one rig: the same local
    rotations, the hip joints' offsets scaled by ``hips``, the leg bones below them and the root's translation by
    ``legs``."""
    skeleton, body = motion.skeleton, character.body_map
    translations, offsets = motion.translations.copy(), skeleton.offsets.copy()
    for leg in body.legs:
        for joint, scale in ((leg.upper, hips), *((j, legs) for j in skeleton.chain(leg.upper, leg.end)[1:])):
            translations[:, joint] *= scale
            offsets[joint] *= scale
    translations[:, skeleton.roots[0]] *= legs
    return Motion(replace(skeleton, offsets=offsets), motion.rotations, translations, motion.fps)


def retarget_rows(shared: Path) -> list[dict]:
    """:data:`RETARGET_CLIPS` as captured and retargeted onto Bandai's proportions: ZMP beyond 1, 2, 3 % H."""
    rows = []
    for name in (n for n in RETARGET_CLIPS if (shared / n).exists()):
        motion = load(shared, name)
        for hips, legs in ((1.0, 1.0), RETARGET):
            moved = motion if (hips, legs) == (1.0, 1.0) else retarget(motion, Character.of(motion), hips, legs)
            clip = prepare(moved)
            body = clip.character.body_map
            width = np.median(np.linalg.norm(clip.pose.positions[:, body.left_leg.upper]
                                             - clip.pose.positions[:, body.right_leg.upper], axis=-1))
            rows.append({"clip": name, "hips": hips, "legs": legs, "width": float(width / clip.scene.height),
                         "zmp": shares(balance_signals(clip).distance["zmp"])})
    return rows


def raised_rows(shared: Path) -> list[dict]:
    """:data:`STANDING`'s clips with the left leg raised, before and after ``segue balance``."""
    rows = []
    for name, frames in STANDING:
        if not (shared / name).exists():
            continue
        motion = load(shared, name)
        motion = raise_leg(motion[slice(*frames)] if frames else motion, Character.of(motion))
        model = balance_model(motion)
        character = model.character
        contacts = sole_contacts(motion, character=character)
        begin = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            report = balance_window(motion, contacts, model=model)
        seconds = time.perf_counter() - begin
        distance = [signed_distance(_polygons(m, contacts, character), _com(m, character))[0] / character.height
                    for m in (motion, report.motion)]
        soles = [character.sole.points(WorldPose.of(m))[:, 1] for m in (motion, report.motion)]
        supported = contacts.right
        rows.append({"clip": name, "frames": motion.num_frames, "inside": [float(np.mean(d[supported] < 0))
                                                                          for d in distance],
                     "margin": [float(np.median(distance[1][supported])), float(np.percentile(distance[1][supported], 95))],
                     "exact": float(np.linalg.norm(soles[1] - soles[0], axis=-1)[supported].max() / character.height),
                     "keys": len(report.key_frames), "moved": sum(r.accepted for r in report.results),
                     "jerk": [report.jerk_before, report.jerk_after], "limited": report.limited,
                     "seconds": seconds})
    return rows


def _polygons(motion: Motion, contacts, character: Character):
    from segue.balance.support import support_polygons

    return support_polygons(motion, contacts, character=character)


def _com(motion: Motion, character: Character) -> np.ndarray:
    return character.scene.ground(motion_com(motion, character.segments()))


def pct(value: float | None) -> str:
    return "—" if value is None or not np.isfinite(value) else f"{100 * value:.0f} %"


def balanced(row: dict) -> bool:
    return row["supported"] > 0 and row["zmp"][-1] <= BALANCED_SHARE


def clip_table(rows: list[dict]) -> str:
    headers = ["clip", "kind", "frames (fps)", "supported", "undefined ZMP", "flight (COM fall, g)",
               "ZMP > 1 / 2 / 3 % H", "ZMP > 3 % H, support ±0.1 s", "ZMP distance, 95th pct.", "COM > 1 / 2 / 3 % H",
               "toe tip", "balanced"]
    body = []
    for r in rows:
        fall = f"{r['flight']} ({r['fall']:+.2f})" if r["flight_inner"] else str(r["flight"])
        verdict = "—" if not r["supported"] else ("yes" if balanced(r) else "**no**")
        body.append([f"`{r['clip']}`", r["kind"], f"{r['frames']} ({r['fps']:.0f})", r["supported"], r["undefined"],
                     fall, " / ".join(pct(v) for v in r["zmp"]), pct(r["near"][-1]), f"{100 * r['p95']:.1f} % H",
                     " / ".join(pct(v) for v in r["com"]), r["tip"], verdict])
    return markdown_table(headers, body, "l" + "r" * 10 + "l")


def cause_table(rows: list[dict]) -> str:
    headers = ["clip", "ZMP > 3 % H", "pelvis below 0.4 H", "stance sole slide, median / max (% H)", "cause"]
    body = []
    for r in rows:
        if not r["supported"] or balanced(r):
            continue
        slide = f"{100 * r['slide'][0]:.1f} / {100 * r['slide'][1]:.1f}" if r["slide"] else "—"
        body.append([f"`{r['clip']}`", pct(r["zmp"][-1]), pct(r["seated"]), slide, CAUSES.get(r["clip"], "—")])
    return markdown_table(headers, body, "lrrrl")


def filter_table(rows: list[dict]) -> str:
    kinds = list(rows[0]["kinds"])
    falls = list(rows[0]["fall"])
    headers = (["cut-off", *[f"{k}: ZMP > 3 % H (median / worst)" for k in kinds]]
               + [f"free fall, {n.split('__')[0]} {n.split('__')[1][:14]}" for n in falls])
    body = [[f"{r['cutoff']:g} Hz", *[f"{pct(v[0])} / {pct(v[1])}" if v else "—" for v in r["kinds"].values()],
             *[f"{v:+.2f} g" if np.isfinite(v) else "—" for v in r["fall"].values()]] for r in rows]
    return markdown_table(headers, body)


def lowest_keeping_free_fall(rows: list[dict], within: float = 0.1) -> float | None:
    """The lowest cut-off at which every flight falls within ``within`` of g."""
    kept = [r["cutoff"] for r in rows if all(abs(v + 1.0) <= within for v in r["fall"].values() if np.isfinite(v))]
    return min(kept) if kept else None


def form_table(rows: list[dict]) -> str:
    labels = [k for k in rows[0] if k != "kind"]
    return markdown_table(["kind (median over its clips)", *[f"ZMP > 3 % H, {k}" for k in labels]],
                          [[r["kind"], *[pct(r[k]) for k in labels]] for r in rows])


def retarget_table(rows: list[dict]) -> str:
    body = [[f"`{r['clip']}`", f"× {r['hips']:g}", f"× {r['legs']:g}", f"{r['width']:.3f}",
             " / ".join(pct(v) for v in r["zmp"])] for r in rows]
    return markdown_table(["clip", "hip joints", "leg bones", "hip-joint width (H)", "ZMP > 1 / 2 / 3 % H"], body)


def raised_table(rows: list[dict]) -> str:
    body = []
    for r in rows:
        limited = "; ".join(f"{k} ({len(v)} key frames)" for k, v in r["limited"].items()) or "none"
        body.append([f"`{r['clip']}`", r["frames"], f"{pct(r['inside'][0])} → {pct(r['inside'][1])}",
                     f"{-100 * r['margin'][0]:.1f} / {-100 * r['margin'][1]:.1f}", f"{r['exact']:.1e}",
                     f"{r['moved']}/{r['keys']}", f"{r['jerk'][0]:.2f} → {r['jerk'][1]:.2f}", limited,
                     f"{r['seconds']:.1f}"])
    return markdown_table(["clip (left leg raised 40°)", "frames", "COM inside the stance sole",
                           "COM inside by, median / least of 95 % (% H)", "stance sole's largest move (H)",
                           "key poses moved", "mean jerk (H/s³)", "joint limits reached", "seconds"], body,
                          "lrrrrrrlr")


#: captures not retargeted onto other proportions (their own subjects' rigs): where the measure's accuracy is read.
CLEAN = ("cmu-cgspeed__walk.bvh", "cmu-cgspeed__01_01.bvh", "iclone-cmu__002_01.bvh", "mocapbank__test_mocapbank.bvh",
         "mixamo-beta__idle.bvh")


def document(clips: list[dict], filters: list[dict], forms: list[dict], retargets: list[dict],
             raised: list[dict], seconds: float) -> str:
    clean = [r for r in clips if r["clip"] in CLEAN]
    worst_clean = max(r["zmp"][-1] for r in clean)
    p95 = [r["p95"] for r in clean if np.isfinite(r["p95"])]
    cutoff = lowest_keeping_free_fall(filters)
    count = sum(balanced(r) for r in clips)
    lines = [
        "## The measure on captured motion",
        "",
        (f"Written by `python -m benchmarks.balance_measure` on {datetime.now(timezone.utc):%Y-%m-%d %H:%M UTC} "
        f"({platform.machine()}, Python {platform.python_version()}, {seconds:.0f} s); every clip of "
        "`../shared/mocap` and the motion clips of its `odd/` folder, measured as `segue metrics` measures them "
        "(`segue.metrics.measure.balance_signals`)."),
        "",
        ("**The measure.** The support polygon is the convex hull of the sole points that bear weight: eight per "
        "foot, fixed in the ankle's and the toe's frames (`segue.character.sole`: the heel 0.22 of the foot "
        "length behind the ankle, the foot 0.152 H long and 0.055 H wide, the toe tip from the rig's End Site "
        "where it lies where a toe tip can, else from these proportions), the heel pad for a heel contact and "
        "the forefoot for a toe contact, the contacts found per sole part from the sole points "
        "(`segue.feet.detection.sole_contacts`). The zero moment point is the whole body's: the linear and "
        "angular momentum of the 16 de Leva segments (their radii of gyration, `segue.character.segments`), "
        "positions and rotations differentiated through a zero-phase Butterworth filter at 4 Hz "
        "(`segue.balance.zmp`). Where the vertical load is under half the body weight the ZMP is undefined and "
        "those frames are counted apart (*undefined ZMP*), as are the frames without support (*flight*, with "
        "the COM's mean vertical acceleration over their inner frames: −1 g is free fall). The ZMP's second "
        "reading is against the support of the frames within ±0.1 s, the filter's reach: at a landing or a "
        "push-off the filtered ZMP may lie over a foot that lands or leaves a few frames away."),
        "",
        (f"**The tolerance: {100 * TOLERANCE:.0f} % H, and a clip reads balanced when at most "
        f"{100 * BALANCED_SHARE:.0f} % of its supported frames have the ZMP beyond it.** The distance of the "
        "estimated ZMP to the estimated support errs by, for a 1.7 m person: the capture's joint centres 1–2 cm, "
        "de Leva's COM on a given rig 1–2 cm, the sole model 1–2 cm, the dynamic term `(h/g)·δa` 2–3 cm for "
        "acceleration errors of 0.2–0.3 m/s²; in quadrature about 3.5 cm, 2 % H. Beyond 3 % H (5 cm) a measure "
        "with these errors puts a few per cent of a physical motion's frames. The clean captures bear it out: "
        "the clips captured on their own subjects' rigs (CMU's walk and jumps, iClone's CMU walk, mocapbank's "
        f"sit-down, Mixamo Beta's idle) have the ZMP beyond 3 % H on at most {pct(worst_clean)} of their "
        f"supported frames, the ZMP's 95th percentile at most {100 * max(p95):.1f} % H outside. A wider tolerance "
        "would make the retargeted walks below pass by calling the measure less accurate than it is on clean "
        "data; on a retargeted corpus, judge generated motion against the truth's share on the same windows and "
        "the same measure, not against the 5 %."),
        "",
        (f"**Headline:** {count} of {len(clips)} clips read balanced, every clean capture among them; every clip "
        "that does not is explained below by what is in its data."),
        "",
        clip_table(clips),
        "",
        "### Clips that do not read balanced, and why",
        "",
        ("Numbers that do not depend on the ZMP's filter: the share of frames with the pelvis below 0.4 H "
        "(seated), and how far the stance sole slides over each single support (the stillest sole point's largest "
        "move: a foot carrying the whole body does not slide centimetres without a skid)."),
        "",
        cause_table(clips),
        "",
        ("Bandai's eleven clips share one skeleton to the millimetre (its README: *proportion alignment*), with the "
        "narrowest hips of the corpus and long legs; GAMES-105's motions were retargeted (its README). Joint-angle "
        "retargeting of the clean walks onto those proportions alone makes them read as Bandai's walks do, "
        "sideways misses in single support:"),
        "",
        retarget_table(retargets),
        "",
        "### The filter's cut-off",
        "",
        ("The shares beyond 3 % H (median and worst clip of each kind) and the COM's fall in the flight phases "
        "(−1 g is the truth) for other cut-offs:"),
        "",
        filter_table(filters),
        "",
        ("Every walk, kick and dance reads more balanced the lower the cut-off: the ZMP's excursions outside the "
        "soles lie above a few hertz, where the estimate amplifies what the model gets wrong by the square of "
        "the frequency, while walking's own accelerations (step frequency, 2 Hz) lie below. The cut-off cannot "
        "go lower than the flights allow: below it the filter smears take-offs and landings into the flights. "
        f"{f'{cutoff:g} Hz is the lowest cut-off of the table that keeps every free fall within 10 % of g' if cutoff else 'No cut-off of the table keeps every free fall within 10 % of g'}; "
        "segue uses 4 Hz (`segue.balance.settings.ZmpSettings.cutoff`). Runs at 30 fps read unbalanced at every "
        "cut-off: their stances (3–7 frames) are not resolved."),
        "",
        "### The whole-body form",
        "",
        form_table(forms),
        "",
        ("The cart-table model reads captured walks as more balanced than the whole body does: human walking "
        "regulates its whole-body angular momentum (the arms' and legs' contributions cancel), and with a mass "
        "model that is not the subject's they cancel less. The whole-body form stays the measure: it is the "
        "physics, and it judges generated motion whose limbs may not cancel at all."),
        "",
        "### Static balance with a leg raised (the paper's Fig. 8 case)",
        "",
        ("The standing clips with the left leg raised 40° forward at the hip on every frame "
        "(`benchmarks.balance_measure.raise_leg`): the body stands on its right foot with its COM where two feet "
        "held it. `segue balance` (static target, contacts from the soles): the share of the frames with the COM "
        "inside the stance sole before → after, how far inside (the median, and the least of the 95 % of frames "
        "farthest inside; the target is the polygon shrunk by up to 2 % H), the stance sole's largest move, the "
        "key poses, the window's mean jerk, the joint limits that stopped a key pose (`BalanceReport.limited`). "
        "mocapbank's take is used over its first 110 frames, before it sits down. The hips are kept within the "
        "stance leg's reach (the body lowered where needed, the knee bending) so that the limb IK meets the foot "
        "exactly."),
        "",
        raised_table(raised),
    ]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.balance_measure", description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=REPO / "docs" / "balance.md")
    parser.add_argument("--shared", type=Path, default=SHARED, help="folder of the shared mocap corpus")
    parser.add_argument("--print", action="store_true", help="also print the section")
    args = parser.parse_args(argv)
    if not args.shared.is_dir():
        print(f"the shared mocap corpus is not at {args.shared} (give --shared)", file=sys.stderr)
        return 2
    begin = time.perf_counter()
    names = corpus(args.shared)
    clips = []
    for name in names:
        clips.append(clip_row(args.shared, name))
        print(f"[balance_measure] {name}", file=sys.stderr, flush=True)
    filters = filter_rows(args.shared, names)
    forms = form_rows(args.shared, names)
    retargets = retarget_rows(args.shared)
    raised = raised_rows(args.shared)
    text = document(clips, filters, forms, retargets, raised, time.perf_counter() - begin)
    put_section(args.output, SECTION, text)
    if args.print:
        print(text)
    print(f"wrote the section 'The measure on captured motion' of {args.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
