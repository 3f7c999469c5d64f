"""Dynamic balance of a window of generated frames: the body follows a COM path planned for a ZMP reference
over its support (:mod:`segue.balance.preview`), the support feet held exactly.

1. **Measure**: the whole-body ZMP of the motion (:func:`segue.balance.zmp.pose_zmp`), its COM height (the
   cart-table lever ``c_h / g``), the soles' heel and ball centres and the support polygons of the window, from
   the contacts (the support feet held on the new frames).
2. **Plan**: the ZMP reference (:func:`segue.balance.preview.zmp_reference`), and the COM displacement that
   brings the predicted ZMP inside the support, towards the reference (:func:`segue.balance.preview.com_path`),
   the frames counted outside chosen again from the prediction ``active_set_passes`` times.
3. **Follow**: the displacement moves the root (pelvis) horizontally; it is smooth and zero with its velocity
   at the held ends of the window (the seams), so the window joins the rest with C1 continuity and small jerk.
   The legs of the support feet are then re-solved by the limb IK so that each support foot is where it was
   (:func:`segue.balance.feet.restore_support_feet_from`); swing feet move with the body, at their heights.
4. **Correct**: the ZMP of the displaced motion is measured again (the legs changed, and the whole body is not
   a cart on a table), and the displacement is planned again with the measured error, ``corrections`` times.

Frames without support get no reference. Where the body is in flight by its dynamics (a jump: the measured
vertical load under :attr:`segue.balance.settings.ZmpSettings.min_load`, or a ZMP farther than
:attr:`~segue.balance.settings.PreviewSettings.max_zmp_offset` from the COM's projection) the displacement keeps
their acceleration (:attr:`~segue.balance.settings.PreviewSettings.flight_weight`), so a ballistic COM stays
ballistic. Frames that the support plan leaves without a foot on the ground while the measured load carries the
body are no flight: the path is free there (smooth by its jerk term), so that it can balance the supports on
either side of them (the demo's walk coming to a stop). The report names both.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..character.character import Character
from ..character.sole import SOLE_POINTS
from ..feet.ik import limb_chain, limb_reach
from ..feet.planting import BLEND_SECONDS
from ..kinematics.com import BodyModel, center_of_mass
from ..kinematics.forward import WorldPose
from ..model.contacts import Contacts
from ..model.intervals import widen
from ..model.motion import Motion
from .acceptance import outside_stats, window_jerk
from .feet import loose_feet, restore_support_feet_from
from .preview import com_path, difference_operator, hip_drop, seam_taper, smooth_envelope, zmp_reference
from .report import BalanceReport
from .settings import BalanceSettings
from .support import SupportPoint, SupportPolygons, foot_support_points, pose_support_polygons, signed_distance
from .zmp import GRAVITY, filter_reach, pose_zmp


def follow_zmp(
    motion: Motion,
    contacts: Contacts,
    start: int,
    stop: int,
    character: Character,
    body: BodyModel | None = None,
    *,
    support_points=(),
    settings: BalanceSettings = BalanceSettings(),
    in_place: bool = False,
) -> BalanceReport:
    """Balance the frames strictly between ``start`` and ``stop`` dynamically (module docstring).

    The work is done on the frames it reads (:func:`balance_span`: the window and the padding the ZMP's filter
    and the jerk read around it), so its cost grows with the window, not with the motion.

    Parameters
    ----------
    motion : Motion
        The motion (``F`` frames).
    contacts : Contacts
        Its foot contacts (on the window: the support feet to hold).
    start, stop : int
        The window's held ends (seams), ``0 <= start``, ``start + 1 < stop <= F - 1``; both keep their values.
    character : Character
        The skeleton's character (legs, scene).
    body : BodyModel, optional
        Segment masses (default ``character.segments()``).
    support_points : sequence of SupportPoint
        Extra support points (a seat), part of the support polygons.
    settings : BalanceSettings
        :attr:`~segue.balance.settings.BalanceSettings.preview` (weights), ``zmp`` (the ZMP) and
        ``foot_exact``.
    in_place : bool
        Write the balanced frames into ``motion``'s own arrays (a caller's copy that nothing else shares) instead
        of copying the whole motion; the report's motion is then ``motion`` itself.

    Returns
    -------
    BalanceReport
        The balanced motion (only the frames strictly inside the window changed), target ``'zmp'``, no key
        frames; ``before`` and ``after`` measured on the same support polygons; ``skipped`` names the flight
        frames left to their dynamics.
    """
    frames = motion.num_frames
    if not 0 <= start < stop - 1 < frames - 1:
        raise ValueError(f"window [{start}, {stop}]: expected 0 <= start < stop - 1 and stop <= {frames - 1}")
    body = character.segments() if body is None else body
    first, last = balance_span(frames, start, stop, motion.fps, settings)
    points = [moved for moved in (_shifted(point, first, last) for point in support_points) if moved is not None]
    local = _follow_local(motion[first:last], contacts[first:last], start - first, stop - first, character, body,
                          points, settings)
    rotations, translations = ((motion.rotations, motion.translations) if in_place
                               else (motion.rotations.copy(), motion.translations.copy()))
    # only the frames strictly inside the window change (the padding keeps its values)
    inner = slice(start + 1 - first, stop - first)
    rotations[start + 1 : stop], translations[start + 1 : stop] = (local.motion.rotations[inner],
                                                                   local.motion.translations[inner])
    balanced = motion if in_place else motion.with_arrays(rotations=rotations, translations=translations)
    return replace(local, motion=balanced, start=start, stop=stop,
                   skipped=tuple((frame + first, reason) for frame, reason in local.skipped),
                   loose_feet=tuple((frame + first, side, distance) for frame, side, distance in local.loose_feet))


def balance_span(frames: int, start: int, stop: int, fps: float, settings: BalanceSettings = BalanceSettings(),
                 ) -> tuple[int, int]:
    """The frames ``first..last - 1`` of a motion that :func:`follow_zmp` reads to balance its window
    ``[start, stop]``: the window and, on either side, the frames the filtered ZMP's derivatives and the jerk read
    (:func:`segue.balance.zmp.filter_reach`), within the motion's ``frames``.

    Returns
    -------
    first, last : int
        The span's first frame and the one after its last.
    """
    pad = filter_reach(fps, settings.zmp)
    return max(0, start - pad), min(frames, stop + 1 + pad)


def _shifted(point: SupportPoint, first: int, last: int) -> SupportPoint | None:
    """A support point's active frames in the frames ``first..last - 1`` (numbered from ``first``); None when it
    is active on none of them."""
    if not point.frames:
        return point
    spans = ((max(a, first) - first, min(b, last) - first) for a, b in point.frames)
    kept = tuple((a, b) for a, b in spans if a < b)
    return replace(point, frames=kept) if kept else None


def _follow_local(
    motion: Motion, contacts: Contacts, start: int, stop: int, character: Character, body: BodyModel,
    support_points: list[SupportPoint], settings: BalanceSettings,
) -> BalanceReport:
    """:func:`follow_zmp` on the frames around its window (the frames of the report are those of ``motion``)."""
    scene, height, preview = character.scene, character.scene.height, settings.preview
    inner = slice(start + 1, stop)
    window = slice(start, stop + 1)
    source_pose = WorldPose.of(motion)
    polygons = pose_support_polygons(character, source_pose, contacts, list(support_points), frames=inner)
    window_pose = WorldPose(source_pose.rotations[inner], source_pose.positions[inner], source_pose.points[inner])
    corners, _ = foot_support_points(character, window_pose, contacts[inner])
    ground = scene.ground(corners).reshape(len(corners), 2, len(SOLE_POINTS), 2) / height  # (N, foot, point, 2)
    heels, balls = (ground[:, :, [SOLE_POINTS.index(f"{name}_out"), SOLE_POINTS.index(f"{name}_in")]].mean(axis=2)
                    for name in ("heel", "ball"))
    feet = np.stack([contacts[inner].foot_points(side) for side in (0, 1)], axis=1)  # (N, foot, heel|toe)
    reference = zmp_reference(heels, balls, feet[..., 0], feet[..., 1])
    flight = ~polygons.supported
    reference[flight] = np.nan
    measured = pose_zmp(source_pose, motion.fps, body, scene, settings=settings.zmp).zmp
    com = center_of_mass(body, source_pose.rotations, source_pose.positions)
    lever = scene.height_of(com[inner]) / (GRAVITY / scene.metres_per_unit)
    acceleration = difference_operator(stop - start - 1, 2, motion.fps)
    zmp_before = measured[inner] / height
    projection = scene.ground(com[inner]) / height
    # no ZMP (a vertical load under ZmpSettings.min_load) or an ill-conditioned one: no reference there
    ill = ~(np.linalg.norm(zmp_before - projection, axis=-1) <= preview.max_zmp_offset)
    reference[ill] = np.nan
    undefined = np.isnan(zmp_before).any(axis=1)
    # the COM keeps its acceleration where the body is (nearly) in free fall, the ill frames: a flight by the
    # measured load, not by the contacts (a frame the plan leaves without a foot down, the body carried, is free)
    airborne = ill
    zmp_before = np.where(undefined[:, None], projection, zmp_before)
    # the seam holds in turn, the next one only where the support feet would not stay exact (the path scaled down)
    # or a seam pops (a leg re-solved next to it)
    tapers = []
    for hold in preview.seam_holds:
        taper = _taper(contacts[start : stop + 1], motion.fps, preview, hold)
        if any(np.array_equal(taper, tried) for tried in tapers):
            continue  # no seam with a contact change near it: every hold is the same
        tapers.append(taper)
        error = np.zeros_like(zmp_before)  # the measured ZMP minus the prediction of the last plan
        scale = 1.0
        for _ in range(1 + preview.corrections):
            base = zmp_before + error
            outside = _distance(polygons, base, height) > -preview.margin
            predicted = base
            for _ in range(preview.active_set_passes):
                target = reference if preview.toward_reference else _inside(polygons, predicted, reference, height,
                                                                            preview.margin)
                displacement = com_path(base, target, lever, outside, motion.fps, preview, taper, airborne)
                predicted = base + displacement - lever[:, None] * (acceleration @ displacement)
                outside = outside | (_distance(polygons, predicted, height) > -preview.margin)
            largest = np.linalg.norm(displacement, axis=-1).max()
            displacement *= min(1.0, preview.max_shift / largest) if largest > 0 else 1.0
            planned = np.abs(displacement).max()
            current, after_pose, displacement = _follow(motion, source_pose, contacts, character, start, stop,
                                                        displacement, taper, settings)
            scale = min(scale, np.abs(displacement).max() / planned if planned > 0 else 1.0)
            zmp_after = pose_zmp(after_pose, motion.fps, body, scene, settings=settings.zmp).zmp[inner] / height
            predicted = zmp_before + displacement - lever[:, None] * (acceleration @ displacement)
            error = np.nan_to_num(zmp_after - predicted)
        if scale == 1.0 and _seam_pop(source_pose, after_pose, start, stop) <= preview.seam_pop * height:
            break
    com_after = center_of_mass(body, after_pose.rotations, after_pose.positions)
    before = _stats(polygons, projection, np.where(undefined[:, None], np.nan, zmp_before), height)
    after = _stats(polygons, scene.ground(com_after[inner]) / height, zmp_after, height)
    skipped = ()
    for frames, reason in (
        (flight & airborne, "have no support and a vertical load under ZmpSettings.min_load (flight): no ZMP "
                            "reference, their COM keeps its acceleration (the dynamics they have)"),
        (flight & ~airborne, "have no foot on the ground while the measured load carries the body: no ZMP "
                             "reference, the COM path is free there")):
        if frames.any():
            skipped += ((int(np.flatnonzero(frames)[0]) + start + 1,
                         f"{int(frames.sum())} frames of the window {reason}"),)
    loose = loose_feet(character, source_pose, after_pose, contacts, inner, settings.foot_exact)
    if scale < 1.0:
        reason = f"the planned COM path was scaled by {scale:g} to keep the support feet within the legs' reach"
        skipped += ((start + 1, reason),)
    return BalanceReport(current, start, stop, "zmp", np.zeros(0, dtype=np.intp), (), skipped, (),
                         np.zeros(0, dtype=np.intp), before, after, window_jerk(motion, window, scene),
                         window_jerk(current, window, scene), loose)


def _seam_pop(source: WorldPose, pose: WorldPose, start: int, stop: int) -> float:
    """How much the largest joint second difference over the stencils that cross the seams ``start`` and ``stop``
    grew beyond 1.5 times the source's, file units per frame² (0 where it did not)."""
    worst = 0.0
    for low, high in ((start - 1, start + 3), (stop - 2, stop + 2)):
        low, high = max(low, 0), min(high, len(pose.positions))
        if high - low < 3:
            continue
        before, after = (np.linalg.norm(np.diff(p.positions[low:high], 2, axis=0), axis=-1).max()
                         for p in (source, pose))
        worst = max(worst, after - 1.5 * before)
    return worst


def _distance(polygons: SupportPolygons, points: np.ndarray, height: float) -> np.ndarray:
    """Signed distances ``(N,)`` of ground points in body heights to the polygons, body heights (−inf where no
    support: never counted outside)."""
    distance = signed_distance(polygons, points * height)[0] / height
    return np.where(np.isnan(distance), -np.inf, distance)


def _inside(polygons: SupportPolygons, points: np.ndarray, reference: np.ndarray, height: float,
            margin: float) -> np.ndarray:
    """Where ``points (N, 2)`` (body heights) lie less than ``margin`` inside the polygons, the nearest point
    ``margin`` inside (along the signed distance's gradient: exact for a convex polygon whose edge is near),
    elsewhere the points themselves; NaN where ``reference`` is (no reference: flight, an ill-defined ZMP)."""
    distance, gradient = signed_distance(polygons, points * height)
    distance = np.nan_to_num(distance / height, nan=-np.inf)
    step = np.maximum(distance + margin, 0.0)
    step = np.where(np.isfinite(step), step, 0.0)
    return np.where(np.isnan(reference), np.nan, points - step[:, None] * gradient)


def _stats(polygons: SupportPolygons, com: np.ndarray, zmp: np.ndarray, height: float) -> dict:
    """:func:`segue.balance.acceptance.outside_stats` of the COM and the ZMP (body heights) on the polygons."""
    return {name: outside_stats(signed_distance(polygons, point * height)[0] / height)
            for name, point in (("com", com), ("zmp", zmp))}


def _follow(
    motion: Motion, source_pose: WorldPose, contacts: Contacts, character: Character, start: int, stop: int,
    displacement: np.ndarray, taper: np.ndarray, settings: BalanceSettings,
) -> tuple[Motion, WorldPose, np.ndarray]:
    """``motion`` with its root moved by ``displacement (N, 2)`` (ground plane, body heights) on the frames
    strictly inside ``[start, stop]``, the support feet put back by the limb IK, and its world transforms. Where
    a support foot is then off its place (out of the displaced hip's reach), the displacement is halved, up to
    :attr:`segue.balance.settings.PreviewSettings.reach_tries` times, then dropped: the support feet are a hard
    constraint; the hips' drop is tapered by ``taper (N,)`` at the seams as the displacement is. Returns the
    motion, its world transforms and the displacement applied."""
    scene = character.scene
    root = int(motion.skeleton.roots[0])
    window = slice(start, stop + 1)
    source = motion[window]
    source_pose = WorldPose(*(getattr(source_pose, name)[window] for name in ("rotations", "positions", "points")))
    contacts = contacts[window]
    inner = slice(1, stop - start)
    legs = character.body("support feet").legs
    points = source_pose.points[inner]
    hips, ankles = (_ground_up(points[:, [getattr(leg, name) for leg in legs]], scene) for name in ("upper", "end"))
    reach = np.stack([(1.0 - settings.reach_margin) * limb_reach(source, limb_chain(source.skeleton, leg, source))
                      for leg in legs], axis=1)[inner]
    # the feet the limb IK holds: the support feet, or with hold_swing_feet both feet on every frame (the swing
    # feet keep their world paths, lifted as they were, and no correction blends in or out)
    held = Contacts.from_feet(np.ones((stop - start + 1, 2), dtype=bool)) if settings.preview.hold_swing_feet \
        else contacts
    # the legs the IK moves: the held feet and the frames their corrections blend over
    blend = max(1, round(BLEND_SECONDS * motion.fps))
    supporting = widen(held.feet, blend)[inner]
    flight = ~contacts.feet[inner].any(axis=1)
    for attempt in range(settings.preview.reach_tries + 1):
        if attempt == settings.preview.reach_tries:
            displacement = np.zeros_like(displacement)
        translations = source.translations.copy()
        for k, axis in enumerate(scene.ground_axes):
            translations[inner, root, axis] += displacement[:, k] * scene.height
        drop = hip_drop(hips, ankles, displacement * scene.height, supporting, reach)
        drop = smooth_envelope(drop, motion.fps, settings.preview.jerk_weight, flight,
                               settings.preview.flight_weight) * taper
        translations[inner, root, scene.up_axis] -= scene.up_sign * drop
        moved = source.with_arrays(translations=translations)
        # the held ends planted too: their displacement is zero (no correction blends out past a seam)
        moved = restore_support_feet_from(source, source_pose, moved, held, character, 0, stop - start,
                                          (False, False))
        pose = WorldPose.of(moved)
        if not loose_feet(character, source_pose, pose, contacts, inner, settings.foot_exact):
            break
        displacement = 0.5 * displacement
    rotations, translations = motion.rotations.copy(), motion.translations.copy()
    rotations[inner.start + start : stop], translations[inner.start + start : stop] = (moved.rotations[inner],
                                                                                       moved.translations[inner])
    moved = motion.with_arrays(rotations=rotations, translations=translations)
    pose = WorldPose.of(moved)
    return moved, pose, displacement


def _ground_up(points: np.ndarray, scene) -> np.ndarray:
    """World points ``(..., 3)`` as two ground coordinates then the height above the floor."""
    return np.concatenate((scene.ground(points), scene.height_of(points)[..., None]), axis=-1)


def _taper(contacts: Contacts, fps: float, preview, hold_seconds: float) -> np.ndarray:
    """:func:`segue.balance.preview.seam_taper` of the frames strictly inside the window whose ``contacts``
    (held ends included) are given, with the ramp of ``preview``; a hold of ``hold_seconds`` (one of
    :attr:`segue.balance.settings.PreviewSettings.seam_holds`) only at a seam with a foot contact starting or
    ending within the limb IK's blend time of it (a foot correction blending out there is not cut), none at the
    others (the ramp alone joins them C2)."""
    feet = contacts.feet
    blend = max(1, round(BLEND_SECONDS * fps))
    changes = np.flatnonzero((feet[1:] != feet[:-1]).any(axis=1)) + 1  # frames where a contact starts or ends
    near = (bool(np.any(changes <= blend)), bool(np.any(changes >= len(feet) - blend)))
    hold = round(hold_seconds * fps)
    return seam_taper(len(feet) - 2, round(preview.seam_seconds * fps), tuple(hold * n for n in near))
