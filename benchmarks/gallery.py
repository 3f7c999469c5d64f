"""The paper's figures on real data: ``python -m benchmarks.gallery`` writes ``docs/gallery.md`` and its
pictures into ``docs/images/gallery/``.

* **Fig. 4/5** — a transition into standing (GAMES-105 walk → idle, both bundled), once with the right foot
  given as the support foot and once with the left (``support=``, frames of the transition), each leaving
  the walk in the middle of a step on that foot. Poses where they are in the world, overlaid; the held
  foot's ankle marked on the frames it supports.
* **Fig. 8** — static balance of a raised leg: the bundled GAMES-105 idle with its left leg raised 40° forward at
  the hip on every frame (:func:`benchmarks.balance_measure.raise_leg`), balanced as ``segue balance`` does it
  (:func:`segue.balance.window.balance_window`, contacts from the soles). A pose before and after, with the COM,
  its ground projection and the support polygon, and from above the stance sole's support polygon with the
  paths of the COM's ground projection and of the zero moment point over the clip, before and after.
* **Fig. 9** — stand → sit without and with balance: the sitting down of Mixamo's Mia ``standToSit``
  regenerated between its standing and seated frames (:func:`segue.inbetween`), the chair's seat given as
  support points (``benchmarks.balance_eval.seat``), balanced with the acceptance's jerk bound taken from the
  captured sitting down, once as by default and once with static balance asked of every frame
  (:func:`sitting_settings`), with the metrics of each and of the captured sitting down. This clip is not
  bundled: it comes from ``../shared/mocap``, and the figure is skipped where that is absent.

Options: ``--output FILE`` (default ``docs/gallery.md``; the pictures go into ``images/gallery/`` beside it),
``--shared DIR``.
"""

from __future__ import annotations

import argparse
import io
import sys
import warnings
from dataclasses import replace
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
from PIL import Image

from benchmarks import REPO, shared_folder
from benchmarks.balance_eval import Totals, seat
from benchmarks.balance_measure import raise_leg
from segue import read_bvh, transition, world_positions
from segue.balance.acceptance import window_jerk
from segue.balance.pose import balance_model
from segue.balance.settings import BalanceSettings
from segue.balance.window import balance_window
from segue.character.bodymap import find_body_map
from segue.character.character import Character
from segue.character.scene import CM_PER_BODY_HEIGHT, REFERENCE_HEIGHT_M, infer_scene
from segue.data import bundled_path
from segue.feet.detection import sole_contacts
from segue.io.files import atomic_write
from segue.metrics.measure import balance_signals, prepare
from segue.model.motion import concatenate
from segue.render import Overlays, render_strip
from segue.synthesis.inbetween import inbetween_result
from segue.synthesis.settings import Settings

#: Fig. 4/5: per support foot, the walk's last frame kept (mid-stance of that foot); the idle's first frame
#: kept and the new frames; the frames of the transition the support foot holds.
SUPPORT_FROM = {"right": 87, "left": 50}
SUPPORT_TO, SUPPORT_LENGTH = 40, 40
SUPPORT_FRAMES = (0, 20)
#: poses shown per row of Fig. 4/5.
SUPPORT_POSES = 7
#: Fig. 9: the clip and the gap regenerated (its standing and seated frames).
SITTING = ("mixamo-mia__standToSit.bvh", (15, 55))
#: pictures are written as palette PNGs of at most this many colours (line art: small files).
COLOURS = 64
WIDTH = 1200


def save_png(image: np.ndarray, path: Path) -> int:
    """Write RGB pixels ``(H, W, 3)`` as a palette PNG; returns its size in bytes."""
    buffer = io.BytesIO()
    Image.fromarray(image).quantize(COLOURS, dither=Image.Dither.NONE).save(buffer, format="PNG", optimize=True)
    with atomic_write(path, "wb") as handle:
        handle.write(buffer.getvalue())
    return len(buffer.getvalue())


def support_figure(folder: Path) -> tuple[str, dict]:
    """Fig. 4/5: walk → idle with the right and then the left foot held; returns the file name and facts."""
    walk, idle = read_bvh(bundled_path("games105__walk60")), read_bvh(bundled_path("games105__idle"))
    body = find_body_map(walk.skeleton)
    scene = infer_scene(walk, body)
    start, stop = SUPPORT_FRAMES
    strips, facts = [], {}
    for side, leg in (("right", body.right_leg), ("left", body.left_leg)):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = transition(walk, idle, SUPPORT_FROM[side], SUPPORT_TO, SUPPORT_LENGTH,
                                support=f"{side}:{start}-{stop}")
        first, last = result.seams
        frames = np.arange(first + start, first + stop + 1)
        points = world_positions(result.motion, end_sites=True)
        ankle = points[frames, leg.end]
        held = np.zeros((result.motion.num_frames, 1), dtype=bool)
        held[frames] = True
        shown = np.unique(np.linspace(first, last, SUPPORT_POSES).round().astype(int))
        name = f"{side} foot supports (walk frame {first} → idle)"
        strips.append(render_strip({name: result.motion}, frames=shown, layout="overlay",
                                   overlays={name: Overlays(contacts=held, contact_points=(leg.end,))},
                                   size=(WIDTH // 2, 420)).image())
        toes = [scene.height_of(points[first : last + 1, limb.tip]).min() for limb in body.legs]
        facts[side] = {
            "drift_cm": float(np.linalg.norm(ankle - ankle[0], axis=-1).max() / scene.height * CM_PER_BODY_HEIGHT),
            "lowest_toe_cm": float(min(toes) / scene.height * CM_PER_BODY_HEIGHT),
            "warnings": [str(w.message) for w in caught],
            "seams": result.seams,
            "frames": shown.tolist(),
        }
    name = "fig5-support-feet.png"
    facts["bytes"] = save_png(np.concatenate(strips, axis=1), folder / name)
    return name, facts

#: Fig. 8: the clip whose leg is raised, and the frame whose poses are drawn.
FIG8_CLIP, FIG8_FRAME = "games105__idle", 100


def balance_pose_figure(folder: Path) -> tuple[str, dict]:
    """Fig. 8: the idle with a leg raised, before and after static balance: a pose of each with its COM and
    support polygon, and from above the support polygon with the COM's and the ZMP's paths."""
    idle = read_bvh(bundled_path(FIG8_CLIP))
    raised = raise_leg(idle, Character.of(idle))
    model = balance_model(raised)
    character = model.character
    contacts = sole_contacts(raised, character=character)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        report = balance_window(raised, contacts, model=model)
    signals = {name: balance_signals(prepare(motion, contacts=contacts, character=character))
               for name, motion in (("raised leg", raised), ("balanced", report.motion))}
    frame = FIG8_FRAME
    both = concatenate([raised[frame : frame + 1], report.motion[frame : frame + 1]])
    standing = contacts.feet[[frame, frame]]
    sides = np.flatnonzero(standing[0])
    support = [signals[name].polygons.world(character.scene)[frame, : signals[name].polygons.counts[frame]]
               for name in signals]
    overlays = Overlays(com=np.stack([signals[name].com[frame] for name in signals]), support=support,
                        contacts=standing[:, sides], contact_points=tuple(model.body_map.legs[k].end for k in sides))
    images = [render_strip({"raised leg → balanced": both}, frames=[0, 1], layout="spread", view=view,
                           overlays=overlays, size=(WIDTH // 3, 420)).image() for view in ("side", "three-quarter")]
    images.append(top_view(signals, character.scene, (WIDTH - 2 * (WIDTH // 3), 420)))
    name = "fig8-balance-pose.png"
    size = save_png(np.concatenate(images, axis=1), folder / name)
    inside = {key: float(np.mean(value.distance["com"][value.supported] < 0)) for key, value in signals.items()}
    zmp_inside = {key: float(np.nanmean(value.distance["zmp"][value.supported] < 0)) for key, value in signals.items()}
    after = signals["balanced"].distance["com"]
    soles = [character.sole.points(pose)[:, 1] for pose in (prepare(raised).pose, prepare(report.motion).pose)]
    return name, {
        "frame": frame, "frames": raised.num_frames, "inside": inside, "zmp_inside": zmp_inside,
        "margin_cm": float(-np.median(after) * CM_PER_BODY_HEIGHT),
        "least_cm": float(-np.max(after) * CM_PER_BODY_HEIGHT),
        "exact": float(np.linalg.norm(soles[1] - soles[0], axis=-1).max() / character.height),
        "keys": len(report.key_frames), "moved": sum(r.accepted for r in report.results),
        "passes": len(report.passes), "bytes": size,
    }


def top_view(signals: dict, scene, size: tuple[int, int], frames: slice = slice(None), every: int = 10,
             title: str = "from above: stance sole, COM and ZMP (cm)") -> np.ndarray:
    """The support polygons (every ``every``-th frame of ``frames``) and the paths of the COM's ground
    projection and of the ZMP over ``frames``, of each motion's balance signals (dashed, then solid), seen from
    above (ground axes in cm for a 1.7 m person): RGB pixels ``(H, W, 3)``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    scale = CM_PER_BODY_HEIGHT / scene.height
    figure = Figure(figsize=(size[0] / 100, size[1] / 100), dpi=100)
    FigureCanvasAgg(figure)
    axes = figure.add_subplot()
    first = next(iter(signals.values()))
    for frame in range(first.polygons.num_frames)[frames][::every]:
        if first.polygons.counts[frame]:
            polygon = np.vstack((first.polygons.polygon(frame), first.polygons.polygon(frame)[:1])) * scale
            axes.plot(*polygon.T, color="0.6", lw=0.8)
    for (name, value), style in zip(signals.items(), ("--", "-", ":", "-.")):
        com, zmp = scene.ground(value.com[frames]) * scale, value.zmp[frames] * scale
        axes.plot(*com.T, style, color="tab:red", lw=1.4, label=f"COM, {name}")
        axes.plot(*zmp.T, style, color="tab:blue", lw=0.9, label=f"ZMP, {name}")
    axes.set_aspect("equal", adjustable="datalim")
    axes.set_title(title, fontsize=9)
    axes.tick_params(labelsize=7)
    axes.legend(fontsize=7, loc="best")
    figure.tight_layout()
    figure.canvas.draw()
    return np.asarray(figure.canvas.buffer_rgba())[..., :3].copy()


def sitting_settings(captured_jerk: float) -> dict[str, BalanceSettings]:
    """Fig. 9's two balanced sittings down, by label: the acceptance judged against the captured sitting down
    (its mean jerk over the gap, body heights per s³, bounds the jerk: ``max_jerk``), and the same with static
    balance asked of every frame (the COM target on the moving frames too, the ZMP allowed up to three times
    farther outside on average than in the interpolated frames: ``cross_tolerance`` 2)."""
    judged = BalanceSettings(max_jerk=captured_jerk)
    return {"with balance (seat given, jerk bound by the capture's)": judged,
            "static balance on every frame (ZMP guard relaxed)": replace(
                judged, static_speed=float("inf"), static_zmp_offset=float("inf"), cross_tolerance=2.0)}


def sitting_figure(folder: Path, shared: Path | None) -> tuple[str, dict] | None:
    """Fig. 9: stand → sit regenerated without and with balance, the seat given; None without the clip."""
    clip, gap = SITTING
    if shared is None or not (shared / clip).exists():
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        motion = read_bvh(shared / clip)
    plain = inbetween_result(motion, [gap])
    body = find_body_map(motion.skeleton)
    scene = infer_scene(motion, body)
    points = seat(plain.motion, body, scene, gap[1])
    frames = slice(gap[0], gap[1] + 1)
    captured_jerk = window_jerk(motion, frames, scene)
    balanced = {label: inbetween_result(motion, [gap], balance=True, support_points=points,
                                        settings=replace(Settings(), balance=settings))
                for label, settings in sitting_settings(captured_jerk).items()}
    motions = {"without balance": plain.motion, **{label: result.motion for label, result in balanced.items()}}
    reports = {label: result.balance[0] for label, result in balanced.items()}
    overlays, metrics, signals = {}, {}, {}
    for name, result in motions.items():
        clip_ = prepare(result, contacts=plain.contacts, body=body, scene=scene, support_points=points)
        signals[name] = balance_signals(clip_)
        overlays[name] = Overlays(com=signals[name].com, support=signals[name].polygons.world(scene))
        totals = Totals()
        totals.add(result, plain.contacts, frames, body, scene, points, reports.get(name))
        metrics[name] = totals.row()
    captured = Totals()
    captured.add(motion, plain.contacts, frames, body, scene, points)
    metrics["captured (the truth)"] = captured.row()
    shown = np.unique(np.linspace(gap[0], gap[1], 8).round().astype(int))
    strip = render_strip(motions, frames=shown, layout="spread", overlays=overlays,
                         size=(WIDTH, 330 * len(motions)))
    signals["captured"] = balance_signals(prepare(motion, contacts=plain.contacts, body=body, scene=scene,
                                                  support_points=points))
    judged, static = reports
    top = top_view({"without": signals["without balance"], "judged by the capture": signals[judged],
                    "captured": signals["captured"], "static on every frame": signals[static]}, scene, (WIDTH, 480),
                   frames, every=3,
                   title="from above: support polygons (feet, then feet and seat), COM and ZMP over the gap (cm)")
    name = "fig9-stand-to-sit.png"
    size = save_png(np.concatenate((strip.image(), _fit_width(top, strip.image().shape[1])), axis=0), folder / name)
    passes = {label: {"keys": report.key_frames.tolist(), "moved": sum(r.accepted for r in report.results),
                      "scales": [p.scale for p in report.passes]} for label, report in reports.items()}
    return name, {"metrics": metrics, "bytes": size, "frames": shown.tolist(), "passes": passes,
                  "captured_jerk": captured_jerk, "clip": clip, "gap": gap}


def _fit_width(image: np.ndarray, width: int) -> np.ndarray:
    """``image (H, W, 3)`` padded with white (or cropped) to ``width`` columns, centred."""
    if image.shape[1] >= width:
        start = (image.shape[1] - width) // 2
        return image[:, start : start + width]
    left = (width - image.shape[1]) // 2
    return np.pad(image, ((0, 0), (left, width - image.shape[1] - left), (0, 0)), constant_values=255)


def document(support, pose, sitting, images: str) -> str:
    support_name, s = support
    pose_name, p = pose
    lines = [
        "# Gallery: the paper's figures on real data",
        "",
        f"Written by `python -m benchmarks.gallery` on {datetime.now(timezone.utc):%Y-%m-%d} (see the module's "
        "docstring for how each figure is made). Figures 4/5 and 8 use the bundled GAMES-105 clips (BSD "
        "3-Clause, `src/segue/data`).",
        "",
        "## Fig. 4/5: a transition into standing, right or left foot as support",
        "",
        f"GAMES-105 walk → idle (from frame {SUPPORT_TO}), {SUPPORT_LENGTH} new frames, `inertialize`, leaving "
        f"the walk in the middle of a step on the right foot (frame {SUPPORT_FROM['right']}, left picture) and on "
        f"the left foot (frame {SUPPORT_FROM['left']}, right picture); the support foot given over the "
        f"transition's frames {SUPPORT_FRAMES[0]}–{SUPPORT_FRAMES[1]} (`--support right:{SUPPORT_FRAMES[0]}-"
        f"{SUPPORT_FRAMES[1]}`, `--support left:…`) and held there by the limb IK. Poses from the last frame of "
        "the walk to the first of the idle, overlaid where they are and fading from the oldest; the ring marks "
        "the held ankle on the frames it supports. As in the paper, the supporting foot stays put while the "
        "body moves over it into the standing pose.",
        "",
        f"![Fig. 4/5]({images}/{support_name})",
        "",
        *[f"* {side} foot: the held ankle moves by at most {s[side]['drift_cm']:.2f} cm (1.7 m person); the lowest "
          f"toe of the transition is {s[side]['lowest_toe_cm']:.1f} cm from the floor"
          + (f"; segue warns: {s[side]['warnings'][0]}" if s[side]["warnings"] else "") + "."
          for side in ("right", "left")],
        "",
        "## Fig. 8: static balance of a raised leg",
        "",
        f"The GAMES-105 idle with its left leg raised 40° forward at the hip on every frame: the body stands on its "
        "right foot with its COM where two feet held it, outside the stance sole. `segue balance` (the COM "
        "target, contacts detected from the soles: the raised foot bears no weight) finds balance poses at key "
        "frames (paper eq. 10, L-BFGS-B within the joint limits) and spreads them over the clip with the "
        "displacement maps; the hips are kept within the stance leg's reach, so the limb IK puts the stance foot "
        f"back exactly. Left: frame {p['frame']} before and after, side and three-quarter views (the red dot is "
        "the COM, the cross below it its ground projection, the outline the support polygon of the stance sole); "
        "right: from above, the support polygon (every tenth frame) with the paths of the COM's ground projection "
        "and of the zero moment point over the clip, dashed before and solid after: the hips shift over the "
        "stance foot, the COM's path moves inside the sole and the ZMP's with it.",
        "",
        f"![Fig. 8]({images}/{pose_name})",
        "",
        f"COM inside the stance sole on {p['inside']['raised leg']:.0%} → {p['inside']['balanced']:.0%} of the "
        f"{p['frames']} frames ({p['margin_cm']:.1f} cm inside on the median frame, at least {p['least_cm']:.1f} "
        f"cm, 1.7 m person), the ZMP on {p['zmp_inside']['raised leg']:.0%} → {p['zmp_inside']['balanced']:.0%}; "
        f"{p['moved']} of {p['keys']} key poses in {p['passes']} pass(es); the stance sole's largest move "
        f"{p['exact']:.1e} body heights.",
        "",
        "## Fig. 9: stand → sit without and with balance",
        "",
    ]
    if sitting is None:
        lines += ["The shared clip `mixamo-mia__standToSit.bvh` was not found: this figure was skipped.", ""]
    else:
        name, q = sitting
        (plain_label, plain_row), *balanced_rows, (truth_label, truth_row) = q["metrics"].items()
        (judged, j), (static, t) = q["passes"].items()
        jerk_m = q["captured_jerk"] * REFERENCE_HEIGHT_M
        lines += [
            f"Data: `{q['clip']}` from the shared corpus — Mixamo's character Mia (Adobe Mixamo export, taken from "
            "alinen/animation-toolkit, MIT-licensed code with no separate statement for the motions, so Adobe's "
            "Mixamo terms may govern the data; not bundled with segue). Its sitting down, frames "
            f"{q['gap'][0]}–{q['gap'][1]}, regenerated from the standing and seated frames (`segue inbetween "
            f"--gap {q['gap'][0]} {q['gap'][1]}`, support feet held), without balance and balanced twice; the chair "
            "is not in the data, so its seat is given as support points at the seated hips and knees, active once "
            "the pelvis is within 5 cm of its seated height, part of the support polygon of both the COM and the "
            "ZMP. The truth is the reference: both balanced versions accept a pass only if the gap's mean joint "
            f"jerk stays at most the captured sitting down's ({jerk_m:.0f} m/s³, `BalanceSettings.max_jerk`; the "
            "default tolerance, 10 % above the interpolated frames' own jerk, admits only a fraction of the step: "
            "[balance.md](balance.md#what-to-expect)). "
            f"**{judged}**: the COM target on the quasi-static frames, the ZMP guarded as by "
            f"default; balance poses at {j['moved']} of {len(j['keys'])} key frames in {len(j['scales'])} "
            f"pass(es) (scales {', '.join(f'{x:g}' for x in j['scales'])}). **{static}**: static balance asked of "
            "every frame (`static_speed` and `static_zmp_offset` infinite) and the ZMP allowed three times farther "
            f"outside on average than in the interpolated frames (`cross_tolerance` 2); {t['moved']} of "
            f"{len(t['keys'])} key frames in {len(t['scales'])} pass(es) (scales "
            f"{', '.join(f'{x:g}' for x in t['scales'])}). Only the second keeps the COM inside on 90 % of the "
            "supported frames, and only by moving the ZMP: the captured sitting down itself has its COM behind the "
            "feet for the 0.6 s before its seat becomes active (the actor drops onto the chair), so a COM held "
            "over the feet there is balance the captured body does not have, paid with a ZMP outside on more "
            "frames and farther than the truth's. Top: frames "
            f"{', '.join(map(str, q['frames']))}, with the COM and the support polygon. Bottom: from above, the "
            "support polygons of every third frame of the gap (the soles, then the soles and the seat) with the "
            "paths of the COM's ground projection (red) and of the zero moment point (blue) over the gap: dashed "
            "without balance, solid judged by the capture, dotted the captured sitting down, dash-dotted static "
            "balance on every frame. Made by `python -m benchmarks.gallery`.",
            "",
            f"![Fig. 9]({images}/{name})",
            "",
            "| | COM outside | COM cm | ZMP outside | ZMP cm | skate cm/s | jerk m/s³ | key frames |",
            "|---|---|---|---|---|---|---|---|",
            f"| {plain_label} | " + " | ".join(plain_row) + " | — |",
            *[f"| {label} | " + " | ".join(row) + f" | {p['moved']} of {len(p['keys'])} |"
              for (label, row), p in zip(balanced_rows, q["passes"].values())],
            f"| {truth_label} | " + " | ".join(truth_row) + " | — |",
            "",
            "Measured on the regenerated frames as in `docs/evaluation.md` (section Balance): share of the "
            "supported frames whose COM (ZMP) lies outside the support polygon and mean distance outside (1.7 m "
            "person), foot skate during contacts, mean joint jerk.",
            "",
        ]
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.gallery", description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=REPO / "docs" / "gallery.md")
    parser.add_argument("--shared", type=Path, default=shared_folder(),
                        help="folder of the shared mocap corpus")
    args = parser.parse_args(argv)
    folder = args.output.parent / "images" / "gallery"
    folder.mkdir(parents=True, exist_ok=True)
    support = support_figure(folder)
    pose = balance_pose_figure(folder)
    sitting = sitting_figure(folder, args.shared)
    with atomic_write(args.output, encoding="utf-8") as handle:
        handle.write(document(support, pose, sitting, "images/gallery"))
    for name, facts in (support, pose) + ((sitting,) if sitting else ()):
        print(f"wrote {folder / name} ({facts['bytes'] / 1024:.0f} KB)", file=sys.stderr)
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
