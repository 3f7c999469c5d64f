"""Physical-plausibility metrics of a clip: foot skate, ground contact, jerk, seams, bone lengths, balance.

Every length is reported in body heights ``H`` (``Scene.height``) and, beside it, in centimetres for a 1.7 m
person (keys ending in ``_cm``); speeds per second. The report is a dict of named sections, each a dict made
by one function of :data:`SECTIONS` from a :class:`Clip` (the motion with its character — body map and
scene —, its forward kinematics and its contacts, computed once). Another module adds a section by adding a
function to :data:`SECTIONS`; :func:`measure` runs them all, or those named. The tunable values are the
fields of :class:`segue.metrics.settings.MeasureSettings`; :mod:`segue.metrics.summary` picks the headline
numbers of a report.

Definitions (``p`` world positions, frame ``k`` at time ``k / fps``):

* **Foot skate**: for each contact point and each pair of consecutive frames ``(k - 1, k)`` both in contact,
  the horizontal motion ``|g(k) - g(k - 1)|`` of the point (``g`` its ground-plane projection); mean and max
  over those pairs, per frame and as a speed (times fps). The same over the pairs where the point also
  *rests* — lies within ``resting_clearance`` of its resting level at both frames: a slide. The contact
  detector lets a contact last while its point rises to 0.035 H, so the pairs of all contact frames also hold
  a heel rolling off about the resting toe and a foot lifting off or coming down, which are not skate
  (``docs/contacts.md``).
* **Floor slide**: what the foot skate cannot see, a foot moving flat on the floor too fast to be in contact
  (a blend dragging a foot to its next place): for each foot and each pair of consecutive frames where its
  heel and toe both lie within ``floor_clearance`` of their resting level (0.02 body heights, the contact
  height of :func:`segue.feet.detection.detect_contacts`) and neither is in contact at both frames, the
  horizontal motion of the foot (the mean of its heel's and toe's); the total, the largest step, and the
  total per second of the clip. Captured takes slide this way too, in the frames around heel strikes and
  toe-offs where a contact has not started or has ended (``docs/contacts.md``).
* **Skate ratio**: among frames with a contact pair, the share in which some contacting point moves faster
  than :data:`SKATE_SPEED_M_S` (0.5 m/s) for a 1.7 m person (``0.5 / 1.7`` body heights per second).
* **Skating ratio** (Guided Motion Diffusion's, :mod:`segue.metrics.skating`): the share of 0.05 s steps in
  which a toe below 5 cm above its resting level (at both ends) moves faster than 0.5 m/s, on its 0.25 s
  average too, for a 1.7 m person; and its instantaneous reading (no average). Where the seams come in pairs
  (the first new frame of a gap and the first frame after it, as transitions and in-betweening report them),
  the same over the steps within the gaps' frames (seams included), and the share of the new frames with a
  foot in contact. An edit measured from its source (``reference``) reads heights from the source's floor and
  resting levels: a cleanup that lowers a toe by 1 cm reads 1 cm lower, not "at its new resting level".
* **Penetration**: per frame, how far the lowest foot point (heels, toes and the End Sites below the ankles)
  lies below the floor (zero when above); mean over frames, max, and the share of frames more than
  ``penetration_tolerance`` (0.001 H, 1.7 mm at 1.7 m) below.
* **Floating**: for each contact point at its contact frames, how far it lies above its own resting level
  (the 5th percentile of its height during its contacts): a planted heel or toe that hovers or bobs. (The
  ankle and toe joints are not the sole, so their resting level, not the floor, is the reference.)
* **Jerk**: the third difference of joint positions times ``fps³``, its norm averaged over joints; mean and
  max over frames.
* **Seams**: at a seam frame ``s`` (the first frame after a cut, between ``s - 1`` and ``s``), the velocity
  jump is the largest joint-averaged second difference whose stencil spans the cut, times fps (a change of
  velocity); the acceleration jump the same with third differences times ``fps²``. Each is compared with the
  median of the same statistic (the largest of as many consecutive stencils) within ``seam_window`` seconds
  that shares no stencil with the seam's. The ``ratio`` divides the jump by that typical value or by a
  perceptual floor, whichever is larger (``seam_velocity_floor``, ``seam_acceleration_floor``): next to a
  body standing nearly still the typical change is a few millimetres per second, and a jump too small to see
  would otherwise read as dozens of times "typical". About 1 is as smooth as the surroundings; a large ratio
  is a jump both unusual for the clip and large enough to see.
* **Bone-length drift**: per bone, the range over frames of the distance between a joint and its parent;
  the largest, absolute and as a fraction of that bone's length. (A joint with position channels right
  below a root carries the body's motion, as Bandai's ``Hips``: that link is not a bone.)
* **Balance**: on the frames with support (a sole part in contact — :func:`segue.feet.detection.sole_contacts`,
  or the given contacts — or a user-given support point such as a seat), the signed distance of the ground
  projection of the COM (de Leva body model, :mod:`segue.character.segments`) and of the zero moment point
  (the whole body's linear and angular momentum through a 4 Hz filter, :mod:`segue.balance.zmp`) to the
  support polygon (the convex hull of the sole points bearing weight and the support points,
  :func:`segue.balance.support.pose_support_polygons`; negative inside): the share of those frames outside,
  the shares more than 1, 2 and 3 % of the body height outside (``settings.balance_tolerances``; 3 % is the
  measure's accuracy on clean captures, ``docs/balance.md``), and the mean and largest distance outside over
  the frames outside. The ZMP is undefined where the load is under half the body weight: those frames are
  counted apart (``undefined``), as are the frames without support (``flight_frames``). As a second reading,
  the ZMP's shares beyond the tolerances against the support of the frames within ±``support_reach`` seconds
  (``beyond_near``): the 4 Hz filter spreads each frame's reaction over about ±0.1 s, so at a landing or a
  push-off the filtered ZMP may lie over a foot that lands or leaves a few frames away.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable, Iterable, Sequence

import numpy as np

from ..character.bodymap import BodyMap, point_name
from ..character.character import Character, character_of
from ..character.scene import CM_PER_BODY_HEIGHT, REFERENCE_HEIGHT_M, Scene
from ..feet.detection import FootSignals, detect_contacts, foot_signals, sole_contacts
from ..kinematics.derivatives import joint_differences, joint_jerk
from ..kinematics.forward import WorldPose
from ..model.contacts import CONTACT_POINTS, FEET, FOOT_POINTS, Contacts, expect_contacts
from ..model.intervals import intervals
from ..model.motion import Motion
from ..model.skeleton import Skeleton
from .settings import MeasureSettings
from .skating import SKATE_SPEED_M_S, SKATING_STEP_S, skating_ratio, skating_steps


@dataclass(frozen=True, eq=False)
class Clip:
    """A motion prepared for measuring: what every section reads.

    Attributes
    ----------
    motion : Motion
        The clip, ``F`` frames.
    character : Character
        Its skeleton's body map and scene (floor, up axis, body height ``H``); the body map is needed.
    pose : WorldPose
        Its forward kinematics: world positions of the joints ``(F, J, 3)`` and of every point (joints then
        End Sites) ``(F, J + E, 3)``, file units.
    contacts : Contacts
        The contacts measured against, ``F`` frames.
    contacts_given : bool
        True when the contacts came from the caller, False when detected.
    signals : FootSignals
        The foot points' clearance and speed ``(F, 4)`` (:func:`segue.feet.detection.foot_signals`), what
        contacts are detected from and the floor slide reads.
    seams : tuple of int
        Seam frames, each the first frame after a cut.
    support_points : tuple
        User-given support points (:class:`segue.balance.support.SupportPoint`: a seat, a hand on a table)
        added to the feet's support polygons.
    settings : MeasureSettings
        The tunable values of the measures.
    support : Contacts or None
        The heel-pad and forefoot contacts the balance section's support polygons are made of
        (:func:`segue.feet.detection.sole_contacts`, or the given contacts); None: ``contacts``.
    """

    motion: Motion
    character: Character
    pose: WorldPose
    contacts: Contacts
    contacts_given: bool
    signals: FootSignals
    seams: tuple[int, ...] = ()
    support_points: tuple = ()
    settings: MeasureSettings = field(default_factory=MeasureSettings)
    support: Contacts | None = None

    @property
    def support_contacts(self) -> Contacts:
        """The contacts of the balance section's support polygons (:attr:`support`, else :attr:`contacts`)."""
        return self.contacts if self.support is None else self.support

    @property
    def scene(self) -> Scene:
        """The character's scene: up axis, floor, body height ``H`` (file units)."""
        return self.character.scene

    def lengths(self, value, name: str) -> dict:
        """``{name: value / H, name_cm: ...}`` for a length (or lengths) ``value`` in file units: body heights
        and cm for a 1.7 m person."""
        fraction = np.asarray(value, dtype=float) / self.scene.height
        return {name: _plain(fraction), f"{name}_cm": _plain(fraction * CM_PER_BODY_HEIGHT)}


def _plain(value):
    """A float (or list of floats) for JSON."""
    value = np.asarray(value, dtype=float)
    return float(value) if value.ndim == 0 else [float(v) for v in value]


def prepare(
    motion: Motion,
    *,
    contacts: Contacts | None = None,
    seams: Iterable[int] = (),
    body: BodyMap | None = None,
    scene: Scene | None = None,
    seam_window: float | None = None,
    support_points: Sequence = (),
    character: Character | None = None,
    settings: MeasureSettings | None = None,
    reference: Motion | None = None,
    support: Contacts | None = None,
) -> Clip:
    """A :class:`Clip` of ``motion``: forward kinematics, foot signals and contacts computed once.

    Parameters
    ----------
    motion : Motion
        The clip, ``F`` frames.
    contacts : Contacts, optional
        Contacts of ``F`` frames to measure against; detected from the motion when None.
    support : Contacts, optional
        Heel-pad and forefoot contacts of the balance section; ``contacts`` when those are given, else detected
        from the soles (:func:`segue.feet.detection.sole_contacts`).
    seams : iterable of int
        Seam frames, each the first frame after a cut (``1 <= s < F``).
    body, scene : BodyMap, Scene, optional
        Body map and scene (found from the motion when None); or give ``character``.
    seam_window : float, optional
        Overrides ``settings.seam_window`` (seconds).
    support_points : sequence of SupportPoint
        Extra support points of the balance section.
    character : Character, optional
        The skeleton's character (body map, scene and soles), built once by the caller.
    settings : MeasureSettings, optional
        The tunable values (the defaults when None).
    reference : Motion, optional
        The source of an edit (same skeleton, ``F`` frames): the foot points' clearances are measured from its
        floor and resting levels (:meth:`segue.feet.detection.FootSignals.measured_from`).

    Raises
    ------
    ValueError
        When the contacts or the reference do not cover ``F`` frames or a seam frame lies outside
        ``1 .. F - 1``.
    """
    character = character_of(motion, character, body, scene)
    settings = settings or MeasureSettings()
    if seam_window is not None:
        settings = replace(settings, seam_window=seam_window)
    pose = WorldPose.of(motion)
    signals = foot_signals(motion, character.body_map, character.scene, positions=pose.points)
    if reference is not None:
        if reference.num_frames != motion.num_frames:
            raise ValueError(f"the reference has {reference.num_frames} frames, the motion {motion.num_frames}")
        signals = signals.measured_from(foot_signals(reference, character=character))
    given = contacts is not None
    if contacts is None:
        contacts = detect_contacts(motion, character.body_map, character.scene, positions=pose.points, signals=signals)
    elif contacts.num_frames != motion.num_frames:
        raise ValueError(f"contacts cover {contacts.num_frames} frames, the motion has {motion.num_frames}")
    if support is None and not given and character.sole is not None:
        support = sole_contacts(motion, character=character, pose=pose, settings=settings.sole_contacts)
    elif support is not None and support.num_frames != motion.num_frames:
        raise ValueError(f"support contacts cover {support.num_frames} frames, the motion has {motion.num_frames}")
    seams = tuple(sorted({int(s) for s in seams}))
    for s in seams:
        if not 1 <= s < motion.num_frames:
            raise ValueError(f"seam frame {s}: expected 1 to {motion.num_frames - 1} (the first frame after a cut)")
    return Clip(motion, character, pose, contacts, given, signals, seams, tuple(support_points), settings, support)


def contact_point_positions(clip: Clip) -> np.ndarray:
    """World positions ``(F, 4, 3)`` of the contact points, file units, columns in
    :data:`~segue.model.contacts.CONTACT_POINTS` order (a missing toe repeats the heel; its mask is empty)."""
    return clip.pose.points[:, clip.character.contact_points]


def skate_steps(clip: Clip) -> tuple[np.ndarray, np.ndarray]:
    """How far each contact point moves on the ground between consecutive frames, and where it is in contact.

    Returns
    -------
    steps : np.ndarray, shape (F - 1, 4)
        Horizontal motion of each contact point from frame ``k - 1`` to ``k``, file units.
    in_contact : np.ndarray of bool, shape (F - 1, 4)
        The pairs where the point is in contact at both frames.
    """
    ground = clip.scene.ground(contact_point_positions(clip))
    steps = np.linalg.norm(np.diff(ground, axis=0), axis=-1)
    masks = clip.contacts.array
    return steps, masks[1:] & masks[:-1]


def floor_slide_steps(clip: Clip) -> tuple[np.ndarray, np.ndarray]:
    """How far each foot moves between consecutive frames, and where it slides flat on the floor (see the
    module docstring, *floor slide*).

    Returns
    -------
    steps : np.ndarray, shape (F - 1, 2)
        Horizontal motion of the left and right foot (the mean of its heel's and toe's), file units.
    sliding : np.ndarray of bool, shape (F - 1, 2)
        The pairs where the foot lies within ``settings.floor_clearance`` of its resting level at both
        frames without being in contact.
    """
    steps, in_contact = skate_steps(clip)
    signals = clip.signals
    on_floor = signals.clearance < clip.settings.floor_clearance  # only present points are read below
    flat = on_floor[1:] & on_floor[:-1]
    motion = np.empty((len(steps), 2))
    sliding = np.empty((len(steps), 2), dtype=bool)
    for side, names in enumerate(FOOT_POINTS.values()):
        points = [k for k, name in enumerate(CONTACT_POINTS) if name in names and signals.present[k]]
        motion[:, side] = steps[:, points].mean(axis=1) if points else 0.0
        sliding[:, side] = bool(points) & flat[:, points].all(axis=1) & ~in_contact[:, points].any(axis=1)
    return motion, sliding


def _floor_slide(clip: Clip) -> dict:
    """The floor-slide entry of the foot-skate section: per foot and over both."""
    steps, sliding = floor_slide_steps(clip)
    duration = max(clip.motion.num_frames - 1, 1) / clip.motion.fps
    result: dict = {}
    for side, name in enumerate((*FEET, "all")):
        values = steps[sliding[:, side], side] if name != "all" else steps[sliding]
        total = values.sum()
        entry = {"pairs": int(values.size)}
        entry.update(clip.lengths(total, "total"))
        entry.update(clip.lengths(values.max() if values.size else 0.0, "max"))
        entry.update(clip.lengths(total / duration, "per_s"))
        result[name] = entry
    return result


def foot_skate_section(clip: Clip) -> dict:
    """Foot skate per contact point and overall, of resting points, the skate ratio and the floor slide (see the
    module docstring)."""
    steps, in_contact = skate_steps(clip)
    fps = clip.motion.fps
    result: dict = {}
    for k, name in enumerate(CONTACT_POINTS + ("all",)):
        result[name] = _skate_entry(clip, steps[in_contact[:, k], k] if name != "all" else steps[in_contact])
    clearance, resting = clip.signals.clearance, clip.settings.resting_clearance
    result["resting"] = _skate_entry(clip, steps[in_contact & (clearance[1:] < resting) & (clearance[:-1] < resting)])
    limit = SKATE_SPEED_M_S / REFERENCE_HEIGHT_M * clip.scene.height / fps
    frames = in_contact.any(axis=1)
    skating = (in_contact & (steps > limit)).any(axis=1)
    result["skate_ratio"] = float(skating.sum() / frames.sum()) if frames.any() else 0.0
    result["skate_speed_limit"] = clip.lengths(limit * fps, "per_s")
    result["floor_slide"] = _floor_slide(clip)
    return result


def _skate_entry(clip: Clip, values: np.ndarray) -> dict:
    """Pairs, mean and max per frame and mean per second of the horizontal steps ``values (N,)`` (file units)."""
    mean = values.mean() if values.size else 0.0
    entry = {"pairs": int(values.size)}
    entry.update(clip.lengths(mean, "mean"))
    entry.update(clip.lengths(values.max() if values.size else 0.0, "max"))
    entry.update(clip.lengths(mean * clip.motion.fps, "mean_per_s"))
    return entry


def toe_skating_steps(clip: Clip, *, average: bool = True) -> np.ndarray:
    """Per 0.05 s step and toe of ``clip``, whether the toe skates (:func:`segue.metrics.skating.skating_steps`
    on the toes' clearance above their resting level and their ground track, body heights).

    Returns
    -------
    numpy.ndarray, shape (F − ⌈0.05 · fps⌉, T)
        Bool, T the toes the rig has (at most two); step ``k`` starts at frame ``k``.
    """
    toes = [CONTACT_POINTS.index(f"{foot}_toe") for foot in FEET]
    toes = [k for k in toes if clip.signals.present[k]]
    clearance = clip.signals.clearance[:, toes]
    ground = clip.scene.ground(contact_point_positions(clip)[:, toes]) / clip.scene.height
    return skating_steps(clearance, ground, clip.motion.fps, average=average)


def skating_section(clip: Clip) -> dict:
    """The skating ratio of the toes, its instantaneous reading and, where the seams bound gaps, the same over
    the gaps with the share of their new frames in contact (see the module docstring)."""
    fps = clip.motion.fps
    steps = toe_skating_steps(clip)
    result = {
        "ratio": skating_ratio(steps),
        "ratio_instant": skating_ratio(toe_skating_steps(clip, average=False)),
        "steps": len(steps),
        "step_frames": SKATING_STEP_S * fps,
    }
    spans = gap_spans(clip.seams)
    if spans:
        new = np.zeros(clip.motion.num_frames, dtype=bool)
        within = np.zeros(len(steps), dtype=bool)
        lag = clip.motion.num_frames - len(steps)
        for first, stop in spans:
            new[first:stop] = True
            within[first - 1 : max(stop - lag + 1, first - 1)] = True  # steps from frame first - 1 to stop
        touching = clip.contacts.left | clip.contacts.right
        result["new_frames"] = {"frames": int(new.sum()), "contact_share": float(touching[new].mean()),
                                "steps": int(within.sum()), "ratio": skating_ratio(steps[within])}
    return result


def gap_spans(seams: Sequence[int]) -> list[tuple[int, int]]:
    """The new frames of the gaps that seams bound, taken in pairs: ``(first new frame, first frame after)``, as
    :func:`segue.render.edit_report.gap_seams` gives them (an odd last seam bounds none).

    Parameters
    ----------
    seams : sequence of int
        Sorted seam frames, each the first frame after a cut.

    Returns
    -------
    list of (int, int)
        Intervals ``(start, stop)``, ``stop`` excluded.
    """
    return [(int(seams[k]), int(seams[k + 1])) for k in range(0, len(seams) - 1, 2)]


def foot_region_points(skeleton, ankle: int) -> list[int]:
    """Point indices of the foot below (and including) point ``ankle``: the joints of its subtree and their
    End Sites (points numbered as in :mod:`segue.character.bodymap`; an End Site ``ankle`` is itself)."""
    joints = skeleton.num_joints
    if ankle >= joints:
        return [ankle]
    below = skeleton.descendants(ankle)
    sites = [joints + e for e, parent in enumerate(skeleton.end_site_parents) if below[parent]]
    return [int(j) for j in np.flatnonzero(below)] + sites


def lowest_foot_heights(clip: Clip) -> np.ndarray:
    """Height above the floor ``(F, 2)`` of the lowest point of the left and right foot, file units."""
    skeleton = clip.motion.skeleton
    heights = []
    for leg in clip.character.body("the foot metrics").legs:
        points = foot_region_points(skeleton, leg.end)
        if leg.tip is not None and leg.tip not in points:
            points.append(leg.tip)
        heights.append(clip.scene.height_of(clip.pose.points[:, points]).min(axis=1))
    return np.stack(heights, axis=1)


def ground_section(clip: Clip) -> dict:
    """Ground penetration and floating (see the module docstring)."""
    lowest = lowest_foot_heights(clip)
    depth = np.maximum(0.0, -lowest.min(axis=1))
    penetration = {"share": float((depth > clip.settings.penetration_tolerance * clip.scene.height).mean())}
    penetration.update(clip.lengths(depth.mean(), "mean"))
    penetration.update(clip.lengths(depth.max(initial=0.0), "max"))
    heights = clip.scene.height_of(contact_point_positions(clip))
    masks = clip.contacts.array
    hover = []
    for k in range(len(CONTACT_POINTS)):
        planted = heights[masks[:, k], k]
        if planted.size:
            hover.append(np.maximum(0.0, planted - np.percentile(planted, 5)))
    hover = np.concatenate(hover) if hover else np.zeros(0)
    floating = {"samples": int(hover.size)}
    floating.update(clip.lengths(hover.mean() if hover.size else 0.0, "mean"))
    floating.update(clip.lengths(hover.max(initial=0.0), "max"))
    return {"penetration": penetration, "floating": floating}


def jerk_section(clip: Clip) -> dict:
    """Mean and max over frames of the joint-averaged jerk (body heights per s³, and cm/s³ at 1.7 m)."""
    jerk = joint_jerk(clip.pose.positions, clip.motion.fps)
    result = {"frames": int(jerk.size)}
    result.update(clip.lengths(jerk.mean() if jerk.size else 0.0, "mean_per_s3"))
    result.update(clip.lengths(jerk.max(initial=0.0), "max_per_s3"))
    return result


def seam_jumps(positions: np.ndarray, fps: float, seam: int, order: int, window: int) -> tuple[float, float]:
    """The ``order``-th difference jump at a seam and its typical value nearby.

    ``diff[i]`` (joint-averaged norm) has the stencil ``i .. i + order``; the ``order`` stencils starting at
    ``seam - order .. seam - 1`` span the cut between ``seam - 1`` and ``seam``, and the jump is their
    largest. The typical value is the median of the same statistic — the largest of ``order`` consecutive
    stencils — over the groups within ``window`` frames that share no stencil with the seam's.

    Parameters
    ----------
    positions : np.ndarray, shape (F, J, 3)
        World joint positions, file units.
    fps : float
        Frames per second.
    seam : int
        The first frame after the cut.
    order : int
        2 for the velocity jump, 3 for the acceleration jump.
    window : int
        Frames on each side of the seam where the typical value is taken.

    Returns
    -------
    jump, typical : float
        File units per second to the power ``order - 1``; ``typical`` is NaN when no group lies in the
        window.
    """
    values = joint_differences(positions, order).mean(axis=1) * fps ** (order - 1)
    if len(values) < order:
        return 0.0, float("nan")
    groups = np.lib.stride_tricks.sliding_window_view(values, order).max(axis=1)
    first = max(0, seam - order)
    jump = float(values[first:seam].max())
    start = np.arange(len(groups))
    nearby = (np.abs(start - first) <= window) & (np.abs(start - first) >= order)
    typical = float(np.median(groups[nearby])) if nearby.any() else float("nan")
    return jump, typical


def seams_section(clip: Clip) -> dict:
    """Velocity and acceleration jumps at each seam frame, against the typical values around it."""
    settings = clip.settings
    window = max(4, int(round(settings.seam_window * clip.motion.fps)))
    result = {}
    for seam in clip.seams:
        entry = {}
        for name, order, unit, floor in (("velocity_jump", 2, "per_s", settings.seam_velocity_floor),
                                         ("acceleration_jump", 3, "per_s2", settings.seam_acceleration_floor)):
            jump, typical = seam_jumps(clip.pose.positions, clip.motion.fps, seam, order, window)
            item = {}
            item.update(clip.lengths(jump, unit))
            item.update(clip.lengths(typical, f"typical_{unit}"))
            item.update(clip.lengths(floor * clip.scene.height, f"floor_{unit}"))
            # NaN when the clip is too short for a typical value: the floor alone is then the reference.
            item["ratio"] = jump / np.fmax(typical, floor * clip.scene.height)
            entry[name] = item
        result[str(seam)] = entry
    return result


def bone_joints(skeleton: Skeleton) -> np.ndarray:
    """The joints whose link to their parent is a bone: every joint with a parent, but one with position
    channels right below a root (Bandai's Hips under a still joint_Root), which carries the body's motion.

    Parameters
    ----------
    skeleton : Skeleton

    Returns
    -------
    numpy.ndarray, shape (B,)
        Joint indices, ascending.
    """
    roots = set(int(r) for r in skeleton.roots)
    return np.array(
        [j for j in range(skeleton.num_joints)
         if skeleton.parents[j] >= 0 and not (skeleton.parents[j] in roots and skeleton.position_axes(j))],
        dtype=np.intp,
    )


def bones_section(clip: Clip) -> dict:
    """The largest bone-length drift over the clip, absolute and relative to the bone's length."""
    skeleton = clip.motion.skeleton
    children = bone_joints(skeleton)
    if not len(children):
        return {"bone": None, **clip.lengths(0.0, "max_drift"), "max_relative_drift": 0.0}
    joints = clip.pose.positions
    lengths = np.linalg.norm(joints[:, children] - joints[:, skeleton.parents[children]], axis=-1)
    drift = lengths.max(axis=0) - lengths.min(axis=0)
    typical = np.median(lengths, axis=0)
    relative = np.where(typical > 1e-9 * clip.scene.height, drift / np.maximum(typical, 1e-300), 0.0)
    worst = int(np.argmax(drift))
    return {
        "bone": point_name(skeleton, int(children[worst])),
        **clip.lengths(drift[worst], "max_drift"),
        "max_relative_drift": float(relative.max()),
    }


def clip_section(clip: Clip) -> dict:
    """Frames, fps, body height and units of the clip."""
    scene = clip.scene
    return {
        "frames": clip.motion.num_frames,
        "fps": clip.motion.fps,
        "height": scene.height,
        "unit": scene.unit,
        "height_m": scene.to_metres(scene.height),
        "up": scene.up_name,
    }


def contacts_section(clip: Clip) -> dict:
    """Where the contacts came from, and how many frames and intervals each point has."""
    contacts = clip.contacts
    result: dict = {"source": "given" if clip.contacts_given else "detected"}
    for name in CONTACT_POINTS:
        mask = contacts.point(name)
        result[name] = {"frames": int(mask.sum()), "intervals": len(intervals(mask))}
    result["double_support_frames"] = int(contacts.double_support.sum())
    result["flight_frames"] = int(contacts.flight.sum())
    return result


@dataclass(frozen=True, eq=False)
class BalanceSignals:
    """What the balance section measures, per frame.

    Attributes
    ----------
    com : np.ndarray, shape (F, 3)
        Whole-body centre of mass, world, file units (de Leva body model).
    zmp : np.ndarray, shape (F, 2)
        Zero moment point in ground-plane coordinates, file units (whole body: the segments' linear and angular
        momentum, :func:`segue.balance.zmp.pose_zmp`); NaN where the load is under half the body weight.
    load : np.ndarray, shape (F,)
        The vertical ground reaction over the body weight.
    polygons : segue.balance.support.SupportPolygons
        The support polygons of every frame: the sole parts in contact and the support points.
    distance : dict
        ``{'com': (F,), 'zmp': (F,)}``: signed distances of the COM's ground projection and of the ZMP to
        the polygon, body heights (negative inside; NaN without support or without a ZMP).
    near : np.ndarray, shape (F,)
        The ZMP's signed distance to the support of the frames within
        :attr:`~segue.metrics.settings.MeasureSettings.support_reach` seconds, body heights.
    """

    com: np.ndarray
    zmp: np.ndarray
    load: np.ndarray
    polygons: object
    distance: dict
    near: np.ndarray

    @property
    def supported(self) -> np.ndarray:
        """Frames with support ``(F,)``."""
        return self.polygons.supported


def balance_signals(clip: Clip) -> BalanceSignals:
    """COM, ZMP, support polygons and their signed distances of every frame of ``clip``.

    The body model's masses are placed on the median local translations of ``clip.motion`` itself
    (:func:`segue.character.segments.body_model`), so two motions of one character each get their own; the
    soles are the character's, the contacts :attr:`Clip.support_contacts`.
    """
    from ..balance.support import pose_support_polygons, signed_distance
    from ..balance.zmp import pose_zmp
    from ..character.segments import body_model
    from ..kinematics.com import center_of_mass

    motion, scene, body = clip.motion, clip.scene, clip.character.body("the balance metrics")
    model = body_model(motion.skeleton, body, height=scene.height, translations=motion.translations)
    contacts, points = clip.support_contacts, list(clip.support_points)
    polygons = pose_support_polygons(clip.character, clip.pose, contacts, points)
    com = center_of_mass(model, clip.pose.rotations, clip.pose.positions)
    dynamic = pose_zmp(clip.pose, motion.fps, model, scene, settings=clip.settings.zmp)
    ground = {"com": scene.ground(com), "zmp": dynamic.zmp}
    distance = {name: signed_distance(polygons, point)[0] / scene.height for name, point in ground.items()}
    reach = int(round(clip.settings.support_reach * motion.fps))
    around = pose_support_polygons(clip.character, clip.pose, contacts, points, reach=reach) if reach else polygons
    near = signed_distance(around, dynamic.zmp)[0] / scene.height
    return BalanceSignals(com, dynamic.zmp, dynamic.load, polygons, distance, near)


def outside_summary(clip: Clip, distance: np.ndarray, supported: np.ndarray | None = None) -> dict:
    """Supported frames, the share of them outside the polygon and beyond each tolerance, and the mean and
    largest distance outside.

    Parameters
    ----------
    clip : Clip
        The measured clip (its body height and ``settings.balance_tolerances``).
    distance : np.ndarray, shape (F,)
        Signed distances to the support polygon, body heights (positive outside, NaN without support or
        without the point).
    supported : np.ndarray, shape (F,), optional
        Bool: the frames with support (default: those with a distance).

    Returns
    -------
    dict
        ``frames`` (supported, with a distance), ``undefined`` (supported, without), ``share_outside``,
        ``beyond`` (``{tolerance: share of the frames more than tolerance body heights outside}``, the keys
        ``'0.01'``, …), and ``mean_outside``/``max_outside`` in body heights and cm at 1.7 m.
    """
    from ..balance.acceptance import outside_stats

    stats = outside_stats(distance, supported)
    values = distance[~np.isnan(distance)]
    result = {"frames": stats["frames"], "undefined": stats["undefined"], "share_outside": stats["share_outside"],
              "beyond": {f"{t:g}": float(np.mean(values > t)) if values.size else 0.0
                         for t in clip.settings.balance_tolerances}}
    for key in ("mean_outside", "max_outside"):
        result.update(clip.lengths(stats[key] * clip.scene.height, key))
    return result


def balance_section(clip: Clip) -> dict:
    """COM and ZMP against the support polygon (see the module docstring)."""
    signals = balance_signals(clip)
    supported = signals.supported
    result = {name: outside_summary(clip, distance, supported) for name, distance in signals.distance.items()}
    result["zmp"]["beyond_near"] = outside_summary(clip, signals.near, supported)["beyond"]
    result["support_reach_s"] = clip.settings.support_reach
    result["flight_frames"] = int((~supported).sum())
    return result


#: the report's sections, in order: name → function of a :class:`Clip` returning a dict.
SECTIONS: dict[str, Callable[[Clip], dict]] = {
    "clip": clip_section,
    "contacts": contacts_section,
    "foot_skate": foot_skate_section,
    "skating": skating_section,
    "ground": ground_section,
    "jerk": jerk_section,
    "seams": seams_section,
    "bones": bones_section,
    "balance": balance_section,
}


def measure(
    motion: Motion | Clip,
    *,
    contacts: Contacts | None = None,
    seams: Iterable[int] = (),
    body: BodyMap | None = None,
    scene: Scene | None = None,
    sections: Sequence[str] | None = None,
    support_points: Sequence = (),
    character: Character | None = None,
    settings: MeasureSettings | None = None,
    reference: Motion | None = None,
) -> dict:
    """The metrics report of a motion: ``{section name: {...}}`` (see the module docstring).

    Parameters
    ----------
    motion : Motion or Clip
        The clip, ``F`` frames, or a prepared :class:`Clip` (then the other arguments but ``sections`` are
        not used).
    contacts : Contacts, optional
        Contacts of ``F`` frames to measure against; detected from the motion when None. To compare a clip
        before and after an edit, pass the same contacts and character both times
        (:func:`measure_before_after` does).
    seams : iterable of int
        Seam frames, each the first frame after a cut (the ``seams`` section is empty without them).
    body, scene : BodyMap, Scene, optional
        Body map and scene (found from the motion when None); or give ``character``.
    sections : sequence of str, optional
        Names of the sections to compute (default: all of :data:`SECTIONS`).
    support_points : sequence of SupportPoint
        Extra support points of the ``balance`` section (:class:`segue.balance.support.SupportPoint`).
    character : Character, optional
        The skeleton's character (body map and scene), built once by the caller.
    settings : MeasureSettings, optional
        The tunable values of the measures (the defaults when None).
    reference : Motion, optional
        The source of an edit, ``F`` frames: clearances are measured from its floor and resting levels
        (:func:`prepare`).

    Returns
    -------
    dict
        Plain JSON values: lengths in body heights and, under keys ending in ``_cm``, in cm for a 1.7 m person.

    Raises
    ------
    ValueError
        For an unknown section name, contacts of another length or a seam frame outside the clip.
    """
    expect_contacts(contacts)
    if isinstance(motion, Clip):
        clip = motion
    else:
        clip = prepare(motion, contacts=contacts, seams=seams, body=body, scene=scene, support_points=support_points,
                       character=character, settings=settings, reference=reference)
    names = list(SECTIONS) if sections is None else list(sections)
    unknown = [n for n in names if n not in SECTIONS]
    if unknown:
        raise ValueError(f"unknown metrics section(s) {', '.join(unknown)}: expected {', '.join(SECTIONS)}")
    return {name: SECTIONS[name](clip) for name in names}


def measure_before_after(
    before: Motion,
    after: Motion,
    contacts: Contacts | None = None,
    body: BodyMap | None = None,
    scene: Scene | None = None,
    *,
    character: Character | None = None,
    **options,
) -> dict:
    """The metrics of a motion before and after an edit, measured alike so that the numbers compare.

    Both are measured with the same contacts and the same character — body map and scene — those of
    ``before`` (the source) unless given, and the heights of both from the source's floor and resting levels
    (``reference``).

    Parameters
    ----------
    before, after : Motion
        The source and the edited motion, the same skeleton and frame count ``F``.
    contacts : Contacts, optional
        Contacts of ``F`` frames for both; detected on ``before`` when None.
    body, scene : BodyMap, Scene, optional
        Body map and scene (found from ``before`` when None); or give ``character``.
    character : Character, optional
        The skeleton's character, built once by the caller.
    **options
        Passed to :func:`measure` for both (``seams``, ``sections``, ``support_points``, ``settings``).

    Returns
    -------
    dict
        ``{"before": report, "after": report}`` of :func:`measure`.
    """
    character = character_of(before, character, body, scene)
    if contacts is None:
        contacts = detect_contacts(before, character.body_map, character.scene)
    return {
        "before": measure(before, contacts=contacts, character=character, **options),
        "after": measure(after, contacts=contacts, character=character, reference=before, **options),
    }
