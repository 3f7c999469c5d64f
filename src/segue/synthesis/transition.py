"""Transitions between clips and in-betweening inside one clip: one engine, four methods.

Both forms fill a *gap*: ``N`` new frames between a seam frame ``A`` (the last kept frame before) and a seam
frame ``B`` (the first kept frame after). Normalised time over the gap is ``s = k / (N + 1)`` for the new
frame ``k = 1 … N``; the gap lasts ``T = (N + 1) / fps`` seconds. Every method treats all joints alike: local
rotations ``(F, J, 4)`` and local translations ``(F, J, 3)`` (the root's world transform included), vectorised
over frames and joints.

Methods (``method=``)
---------------------
``interp``
    LaFAN1's baseline: translations by linear interpolation, rotations by slerp from ``A`` to ``B``.
``hermite``
    C1 at both seams: cubic Hermite offsets added to ``interp``. Translations: ``p = lerp + h10 m0 + h11 m1``
    with tangents ``m = v T - (p_B - p_A)``. Rotations in the quaternion tangent space:
    ``q = slerp(q_A, q_B, s) · exp(h10 m0 + h11 m1)`` with ``m = ω T - log(q_A⁻¹ q_B)`` (``ω`` the body-frame
    angular velocity at the seam). The slerp's body angular velocity is the constant ``log(q_A⁻¹ q_B) / T``,
    and ``exp(δ)`` adds ``δ'`` to it where ``δ = 0``, so both seams match the source velocities exactly.
``crossfade``
    Blends a track continuing ``A`` into a track leading into ``B`` with ``w = 10s³ - 15s⁴ + 6s⁵`` (zero
    first and second derivatives at both ends, so each seam keeps its own track's velocity). A track is the
    real motion where the clip has it — the frames of clip ``A`` after the cut and of clip ``B`` before it, in a
    transition — and an extrapolation elsewhere (always in in-betweening, where the gap may not be read):
    the seam pose moved on with the seam velocity decaying with ``halflife`` (the root's ground translation
    keeps its velocity: momentum), as in dead blending.
``inertialize``
    ``interp`` plus the velocity offset at each seam decayed to zero (value, velocity and acceleration)
    within ``blend_time`` by Bollo's quintic (inertialization, GDC 2016/18): at seam ``A`` the source is
    ``A`` and the target the interpolation, so the offset starts at value 0 with velocity ``v_A - v_interp``;
    seam ``B`` is the same backwards in time. The correction stays near the seams, where the source velocity
    predicts the motion, instead of spreading over the whole gap as ``hermite`` does.
``match``
    Real motion: the segments of a library (the clip itself outside its gaps, the two clips of a transition,
    and clips the caller passes as ``library=``) that best match the poses, velocities and root trajectory at
    both seams, each stretched to the gap and warped to meet both seams, blended (:mod:`segue.synthesis.matching`);
    ``inertialize`` where nothing matches well enough.

Velocities at a seam come from the frames on the seam's own side only (second-order one-sided differences,
first order with two frames). Where a side has a single frame (a clip's end, LaFAN1's lone target frame) its
velocity is unknown: ``hermite`` takes the natural end of its cubic there (zero acceleration of the offset,
``m_B = -m_A / 2``), ``inertialize`` no offset (the interpolation's own velocity: there is no source velocity
to carry).

Defaults: in-betweening fills with ``match`` (:data:`segue.synthesis.inbetween.DEFAULT_INBETWEEN_METHOD`),
transitions with ``inertialize`` (:data:`DEFAULT_METHOD`), both with the support feet held (below). A clip's own
frames outside its gaps are a library in-betweening always has, and ``match`` fills from it where a segment
matches (``inertialize`` where none does). A transition's library is only its two clips (and what the caller
adds), where matching has nothing to show that a ground truth could check, so transitions keep
``inertialize``, the best of the methods that need no library: ``hermite``'s whole-gap tangents overshoot on
long gaps, and ``crossfade`` can only extrapolate where the gap may not be read. How each method compares with
LaFAN1's baseline on its transition protocol, what the blend time changes, and what holding the support feet
costs and gains, is measured in ``docs/evaluation.md`` (``python -m benchmarks.inbetween``) and summarised in
``docs/transitions.md``.

Support feet (the paper's spacetime constraints)
-------------------------------------------------
After the method, :func:`segue.synthesis.support.hold_gap_support` holds the support feet still: on the new
frames, each contact interval pins the foot's ankle at one world position and orientation and the leg is
solved by the analytic limb IK (:func:`segue.feet.planting.plant_feet` over :mod:`segue.feet.ik`: swivel
continuity, corrections fading in and out, the body moved only where a goal is out of reach). Intervals come
from the user (``support=``, frames of the transition or of the clip) or from the sources, through the blend
(:class:`segue.synthesis.carried.CarriedContacts`): each source's contacts are detected on the source itself,
where its feet are real — clip ``A`` after the cut and ``B`` before its seam in a transition, the known frames
``<= A`` and ``>= B`` in in-betweening (nothing inside a gap is read; a seam's state goes on for
:attr:`segue.synthesis.settings.SupportSettings.seam_contact_s` where the side has no frames of its own), the
blended segments' own for ``match`` — and weighed as the blend weighs the sources; detection on the new frames
stands in where no source knows, and a foot the new frames rest on the ground is a support whatever the
sources say. They are then adjusted so that a plant never fights the sources
(:func:`segue.synthesis.support.plan_detected_support`: a plant reaching a seam is cut where the foot drifts
from its seam pose, and one the body walks away from splits into steps), and a swing the blend drags over the
floor (a blend of a standing and a walking clip shuffles its feet, too fast for a contact) becomes a step from
plant to plant (:func:`segue.synthesis.support.step_path`). The seams are held at their own poses, so the seams
stay continuous and only the new frames change.
Last, after balance (which moves the swinging feet with the body), a foot of the new frames that still moves
fast low over the floor is lifted (:func:`segue.synthesis.support.lift_gap_feet`, as in in-betweening, with
:attr:`segue.synthesis.settings.SupportSettings.transition_lift`).

Where the body travels over a blend (every method but a ``match`` that found real motion, whose segments keep their
own contacts), footsteps are planned instead (``steps=True``, the default; :mod:`segue.synthesis.steps`): the gait
at each seam from its known frames, steps at the walk's cadence, plants on the blend's pelvis path, the feet along
the captured gait cycle of walking and the pelvis's bob, held by the same limb IK; the planner leaves a gap to the
contacts above where it is too short, a seam runs or shows a flight, the body stands, or no step count fits.

Transitions
-----------
``transition(a, b, from_frame, to_frame, length)`` gives ``a[:from_frame + 1]``, ``length`` new frames, then
``b[to_frame:]``, with ``b`` resampled to ``a``'s frame rate and rigidly moved (a rotation about the up axis
and a shift on the ground) so that it continues from ``a``. The heading of a frame is the root's forward
direction projected on the ground; the root's forward axis (in its own frame) is the average over frames of
the body's facing (hip axis × up). Frame ``to_frame - length - 1`` of ``b`` corresponds to ``from_frame`` of
``a`` (``b`` advances ``length + 1`` frames to reach its seam), so ``b`` is placed to arrive at its seam after
the mean of the two clips' own progress over those frames: root ground displacement and heading change of
``a`` after the cut and of ``b`` before its seam, each extrapolated at its end velocity where the clip is too
short.

Choosing the cut (:func:`segue.synthesis.cut.find_cut`): for candidate pairs ``(i, k)`` the point clouds of all
joints over a short window around frame ``i`` of ``a`` and frame ``k`` of ``b`` are compared after the optimal
rotation about the up axis and shift on the ground (Kovar, Gleicher, Pighin 2002, closed form), on a coarse grid
of pairs and then at full resolution around the best ones; the cut is ``from_frame = i``,
``to_frame = k + length + 1``. The length, where not given, is the time to change the root's ground speed from
``a``'s at the cut to ``b``'s at ``k`` at :attr:`segue.synthesis.settings.CutSettings.comfortable_acceleration`,
at least :attr:`~segue.synthesis.settings.CutSettings.min_length_s`.

In-betweening
-------------
``inbetween(motion, gaps=[(A, B), …])`` regenerates the frames strictly inside each gap from frames ``<= A``
and ``>= B`` only: gaps are filled in order, each from the frames before it (earlier gaps already filled)
back to the previous gap's end and the frames after it up to the next gap's start, never from a frame inside a
gap. Frames outside gaps keep their values exactly; both ends stay where they are in the world.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache, cached_property

import numpy as np

from ..balance.dynamic import balance_span
from ..balance.settings import check_target
from ..balance.support import SupportPoint
from ..balance.window import BalanceReport
from ..character.character import Character
from ..character.scene import Scene
from ..feet.detection import detect_contacts
from ..model.contacts import Contacts
from ..model.checks import expect_whole
from ..model.motion import Motion, expect_motion, resample
from ..model.rotation import quat_rotate
from .balancing import balance_gaps
from .carried import CarriedContacts, carried_from_seams
from .checks import DEFAULT_BALANCE, DEFAULT_BALANCE_TARGET, DEFAULT_METHOD, check_library, check_method, on_skeleton
from .cut import Cut, find_cut
from .matching import GapMatcher
from .placement import Facing, at_rate, clip_progress, find_facing, same_rate, turn_on_ground, yaw
from .seams import Frames, Side, fill_gap
from .settings import CutSettings, Settings
from .support import gap_contacts, hold_gap_support, lift_gap_feet, parse_support, support_contacts, support_masks


@dataclass(frozen=True)
class TransitionResult:
    """A transition and what was chosen for it.

    Attributes
    ----------
    motion : Motion
        ``a[:from_frame + 1]``, ``length`` new frames, then ``b`` from its seam on (at ``a``'s rate, on ``a``'s
        skeleton, moved to continue from ``a``).
    cut : Cut
        The frames and length used, with the reason.
    method : str
        The method that made the new frames.
    seams : tuple of int
        The two seam frames of ``motion``: ``(from_frame, from_frame + length + 1)``.
    generated : range
        The frames of ``motion`` made by the method.
    turn : float
        Rotation of ``b`` about the up axis (radians, see :func:`segue.synthesis.placement.yaw`).
    shift : ndarray, shape (3,)
        Translation of ``b``'s roots (file units): on the ground, plus the difference of the two clips' floors
        along the up axis (``b`` stands on ``a``'s floor).
    contacts : Contacts or None
        The foot contacts of ``motion`` (:func:`segue.synthesis.support.support_contacts`: detected on the
        sources, the support feet held on the new frames, before balance and the lift); None for a skeleton
        without legs. Detected over the whole of ``motion`` when first read (the dynamic balance and the lift read
        their own, on the frames around the new ones: :func:`segue.synthesis.support.gap_contacts`), so a
        transition costs what its new frames cost, not what the clips do.
    balance : BalanceReport or None
        What balancing the new frames did (:func:`segue.balance.window.balance_window`), None when not asked
        for.
    blend : Motion or None
        The same frames as the method made them, before the support feet and balance (what
        ``support=False, balance=False`` returns); ``motion`` itself when neither was applied.
    find_contacts : callable or None
        Returns :attr:`contacts` (called once, when they are first read); None: no contacts.
    """

    motion: Motion
    cut: Cut
    method: str
    seams: tuple[int, int]
    generated: range
    turn: float
    shift: np.ndarray
    balance: BalanceReport | None = None
    blend: Motion | None = None
    find_contacts: Callable[[], Contacts | None] | None = field(default=None, repr=False, compare=False)

    @cached_property
    def contacts(self) -> Contacts | None:
        """The foot contacts of :attr:`motion` (see the class docstring)."""
        return None if self.find_contacts is None else self.find_contacts()


def transition(
    a: Motion,
    b: Motion,
    from_frame: int | None = None,
    to_frame: int | None = None,
    length: int | None = None,
    method: str = DEFAULT_METHOD,
    support: str | Mapping | bool | None = None,
    *,
    steps: bool = True,
    balance: bool | None = None,
    balance_target: str = DEFAULT_BALANCE_TARGET,
    support_points: Sequence[SupportPoint] = (),
    blend_time: float | None = None,
    halflife: float | None = None,
    library=None,
    settings: Settings | None = None,
    character: Character | None = None,
) -> TransitionResult:
    """A transition from clip ``a`` into clip ``b`` (module docstring).

    Parameters
    ----------
    a, b : Motion
        Clips of the same skeleton (joint names and hierarchy; ``a``'s offsets are used); ``b`` is resampled to
        ``a``'s frame rate if they differ.
    from_frame, to_frame : int, optional
        The last frame of ``a`` and the first frame of ``b`` (as given) kept; searched when None.
    length : int, optional
        New frames (at ``a``'s rate, >= 1); from the root speeds when None.
    method : str
        One of :data:`segue.synthesis.checks.METHODS`.
    support : str, mapping, False or None
        The support feet on the frames of the transition, 0 (``from_frame``) to ``length + 1`` (the first of
        ``b``): ``"left:0-12,right:8-30"`` or ``{"left": [(0, 12)], "right": [(8, 30)]}`` (first and last
        frames, inclusive); None: the sources' contacts carried through the blend; ``False``: the feet as the
        method made them (:func:`segue.synthesis.support.hold_gap_support`).
    steps : bool
        Plan footsteps where the body travels over a blend (:mod:`segue.synthesis.steps`; default); False holds
        only the sources' contacts.
    balance, balance_target : bool, str
        Balance the new frames: True (an error for a skeleton without legs), False, or None for
        :data:`segue.synthesis.checks.DEFAULT_BALANCE` where the skeleton has legs; ``'zmp'`` (dynamic
        balance, the default) or ``'com'`` (static balance) (:func:`segue.synthesis.balancing.balance_gaps`).
    support_points : sequence of SupportPoint
        Extra support points for the balance (a seat, a hand on a table), frames of the result.
    blend_time, halflife : float, optional
        Seconds; override ``settings.blend``'s (``inertialize``, ``crossfade``).
    library : Motion, sequence of Motion or MotionLibrary, optional
        Method ``match`` only: clips of the same skeleton searched besides ``a`` and ``b``.
    settings : Settings, optional
        The tunable values of every step (default :class:`segue.synthesis.settings.Settings`).
    character : Character, optional
        ``a``'s character (default :meth:`segue.character.Character.of` ``a``: its scene inferred from ``a``).

    Returns
    -------
    TransitionResult
    """
    expect_motion(a, "a")
    expect_motion(b, "b")
    settings = (settings or Settings()).with_options(blend_time, halflife)
    check_method(method)
    check_target(balance_target)
    check_library(method, library)
    character = character or Character.of(a)  # b and the result are on a's skeleton
    b = character.clip_analysis(b, ("on skeleton", a.skeleton), lambda: on_skeleton(a.skeleton, b))
    from_frame, to_frame, length = _checked_frames(a, b, from_frame, to_frame, length)
    facing = character.clip_analysis(a, "facing", lambda: find_facing(a, character))
    cut = _choose_cut(a, b, from_frame, to_frame, length, facing, character, settings.cut)
    b, seam = at_rate(b, a.fps, cut.to_frame)
    start, count, end = cut.from_frame, cut.length, cut.from_frame + cut.length + 1
    placement = _place(a, b, start, seam, count, facing, character)
    blend, carried = _fill(a, b, placement, seam, start, count, method, library, facing, character, settings)
    motion, held = _hold_support(blend, a, b, start, seam, count, support, carried, character, settings, steps)
    # The balance and the lift write over the new frames only: the held ones are kept to find the result's
    # contacts from when they are read.
    new_frames = slice(start + 1, end)
    held_rotations, held_translations = motion.rotations[new_frames].copy(), motion.translations[new_frames].copy()
    zmp = balance_target == "zmp"
    balanced = balance or (balance is None and DEFAULT_BALANCE and character.body_map is not None)
    lifted = held is not None and settings.support.lift_low_feet
    local = None
    if character.body_map is not None and (lifted or (balanced and zmp)):
        # The frames the dynamic balance and the lift read, and no more (issue 15: the cost of the new frames).
        first, last = balance_span(motion.num_frames, start, end, motion.fps, settings.balance)
        reach = max(start - first, last - 1 - end, round(settings.support.transition_lift.context_seconds * a.fps))
        local = gap_contacts(motion, start, end, held, character, reach, settings.contacts)

    report = None
    if balanced:
        contacts = local if zmp else support_contacts(motion, [(start, end)], [held], character, settings.contacts)
        # The balance writes its frames into the result's arrays: the support feet's own copy, or one made here
        # where the result is still the method's (kept as the blend).
        owned = motion.with_arrays(motion.rotations.copy(), motion.translations.copy()) if motion is blend else motion
        motion, (report,) = balance_gaps(owned, [(start, end)], contacts, character, target=balance_target,
                                         support_points=support_points, settings=settings.balance, in_place=True)
    if lifted:  # last: balance moves the swinging feet with the body
        motion = lift_gap_feet(motion, start, end, character, local, settings, settings.support.transition_lift,
                               in_place=True)  # the support feet's own copy
    result = motion

    @cache
    def find_contacts() -> Contacts | None:
        """The contacts of the motion with its support feet held (before balance and lift), over all its frames."""
        if character.body_map is None:
            return None
        rotations, translations = result.rotations.copy(), result.translations.copy()
        rotations[new_frames], translations[new_frames] = held_rotations, held_translations
        return support_contacts(result.with_arrays(rotations, translations), [(start, end)], [held], character,
                                settings.contacts)

    return TransitionResult(motion, cut, method, (start, end), range(start + 1, end), placement.turn,
                            placement.shift, report, blend, find_contacts)


def _checked_frames(a: Motion, b: Motion, from_frame, to_frame, length) -> tuple[int | None, int | None, int | None]:
    """``from_frame`` (of ``a``), ``to_frame`` (of ``b``) and ``length`` checked (None where searched)."""
    if from_frame is not None:
        from_frame = expect_whole(from_frame, "from_frame", 0, a.num_frames - 1)
    if to_frame is not None:
        to_frame = expect_whole(to_frame, "to_frame", 0, b.num_frames - 1)
    if length is not None:
        length = expect_whole(length, "length", 1)
    return from_frame, to_frame, length


def _choose_cut(a: Motion, b: Motion, from_frame: int | None, to_frame: int | None, length: int | None,
                facing: Facing, character: Character, settings: CutSettings) -> Cut:
    """The cut as given, or searched where anything is missing (:func:`segue.synthesis.cut.find_cut`, on ``b``
    at ``a``'s rate; ``to_frame`` stays a frame of ``b`` as given)."""
    if from_frame is not None and to_frame is not None and length is not None:
        return Cut(from_frame, to_frame, length, None, "given")
    on_rate = b if same_rate(b.fps, a.fps) else resample(b, a.fps)
    to_on_rate = None if to_frame is None else min(round(to_frame * a.fps / b.fps), on_rate.num_frames - 1)
    cut = find_cut(a, on_rate, from_frame, to_on_rate, length, facing=facing, settings=settings, character=character)
    to_frame = to_frame if to_frame is not None else min(b.num_frames - 1, round(cut.to_frame * b.fps / a.fps))
    return Cut(cut.from_frame, to_frame, cut.length, cut.cost, cut.reason)


@dataclass(frozen=True)
class _Placement:
    """How ``b`` is moved to continue from ``a``: turned by ``turn`` (radians) about the vertical through
    ``pivot`` and carried to ``target`` (ground points, file units), then lifted by ``lift (3,)`` onto ``a``'s
    floor."""

    turn: float
    pivot: np.ndarray
    target: np.ndarray
    lift: np.ndarray
    scene: Scene

    @property
    def shift(self) -> np.ndarray:
        """The translation of ``b``'s roots ``(3,)`` (file units)."""
        return self.target - self.pivot + self.lift

    def apply(self, frames: Frames, roots: np.ndarray, copy: bool = True) -> Frames:
        """``frames`` of ``b`` moved (new arrays, or those given turned in place where not ``copy``)."""
        rotations, translations = turn_on_ground(frames.rotations, frames.translations, roots, self.turn, self.pivot,
                                                 self.target, self.scene, copy=copy)
        translations[:, roots] += self.lift
        return Frames(rotations, translations)


def _place(a: Motion, b: Motion, start: int, seam: int, count: int, facing: Facing,
           character: Character) -> _Placement:
    """How ``b`` (at ``a``'s rate) is moved to continue from ``a`` (module docstring, *Transitions*): its seam
    arrives after the mean progress of both clips over ``count + 1`` frames, and it stands on ``a``'s floor."""
    scene = facing.scene
    heading_a, ground_a = _track(a, facing, character)
    heading_b, ground_b = _track(b, facing, character)
    turn_a, move_a = clip_progress(heading_a, ground_a, start, start + count + 1)
    turn_b, move_b = clip_progress(heading_b, ground_b, seam - count - 1, seam)
    turn = float(heading_a[start] + 0.5 * (turn_a + turn_b) - heading_b[seam])
    target = ground_a[start] + 0.5 * (move_a + quat_rotate(yaw(turn, scene), move_b))
    # b's floor onto a's: clips captured (or cleaned) apart may stand a few centimetres higher or lower.
    lift = (scene.floor - character.clip_analysis(b, "scene", lambda: character.scene_of(b)).floor) * scene.up
    return _Placement(turn, ground_b[seam], target, lift, scene)


def _track(motion: Motion, facing: Facing, character: Character) -> tuple[np.ndarray, np.ndarray]:
    """The headings ``(F,)`` and ground positions ``(F, 3)`` of a clip (:meth:`Facing.track`), found once per clip."""
    return character.clip_analysis(motion, ("track", facing.joint, *facing.axis), lambda: facing.track(motion))


def _fill(a: Motion, b: Motion, placement: _Placement, seam: int, start: int, count: int, method: str, library,
          facing: Facing, character: Character, settings: Settings) -> tuple[Motion, CarriedContacts | None]:
    """The transition as the method makes it: ``a`` up to the cut, ``count`` new frames, then ``b`` from its
    ``seam`` on, moved by ``placement``; and, for ``match``, the matched segments' contacts (None otherwise).
    Only the frames of ``b`` that the method reads, and the roots of the rest, are moved apart."""
    roots = a.skeleton.roots
    first = max(0, seam - count)
    placed = placement.apply(Frames(b.rotations, b.translations).take(slice(first, seam + settings.blend.seam_frames)),
                             roots)
    before = Side.ending_at(a, start, settings.blend.seam_frames)
    after = Side.starting_at(placed, seam - first, settings.blend.seam_frames)
    carried = None
    if method == "match":
        matcher = GapMatcher.for_transition(a, b, library, character=character, settings=settings)
        matched = matcher.fill(before, after, count, (start, start + count + 1))
        frames, carried = matched.frames, matched.carried
    else:
        lead_out = Frames(a.rotations, a.translations).take(slice(start + 1, start + 1 + count))
        lead_in = placed.take(slice(0, seam - first))
        frames = fill_gap(before, after, count, a.fps, method, facing.momentum(a.skeleton), settings=settings.blend,
                          lead_out=lead_out, lead_in=lead_in)
    # b's kept roots are turned apart (small arrays) and written over the copy: turning them in the result
    # would gather them again from arrays too large for the cache.
    kept_roots = placement.apply(Frames(b.rotations[seam:, roots], b.translations[seam:, roots]),
                                 np.arange(len(roots)), copy=False)
    rotations = np.concatenate((a.rotations[: start + 1], frames.rotations, b.rotations[seam:]))
    translations = np.concatenate((a.translations[: start + 1], frames.translations, b.translations[seam:]))
    rotations[start + count + 1 :, roots] = kept_roots.rotations
    translations[start + count + 1 :, roots] = kept_roots.translations
    return Motion(a.skeleton, rotations, translations, a.fps), carried


def _clips_contacts(a: Motion, b: Motion, start: int, seam: int, count: int, character: Character,
                    settings: Settings) -> CarriedContacts:
    """The sources' own contacts, detected on each clip where its feet are real (``a``'s after the cut and
    ``b``'s before its seam), carried through the blend (:func:`segue.synthesis.carried.carried_from_seams`)."""
    def contacts_of(clip: Motion) -> np.ndarray:
        return detect_contacts(clip, character=character, settings=settings.contacts).feet

    feet_a, feet_b = (character.clip_analysis(clip, ("contacts", settings.contacts), lambda clip=clip: contacts_of(clip))
                      for clip in (a, b))
    return carried_from_seams(feet_a[start], feet_b[seam], count, a.fps, feet_a[start + 1 : start + 1 + count],
                              feet_b[max(0, seam - count) : seam], settings=settings.support)


def _hold_support(motion: Motion, a: Motion, b: Motion, start: int, seam: int, count: int, support,
                  carried: CarriedContacts | None, character: Character, settings: Settings,
                  steps: bool) -> tuple[Motion, Contacts | None]:
    """The support feet of the new frames held (:func:`segue.synthesis.support.hold_gap_support`), and the support
    held (None without it or without legs): none where ``support`` is False; as given (frames of the
    transition); else from the sources' contacts — a matched segment's own (``carried``), or each clip's
    (:func:`_clips_contacts`), with footsteps where ``steps`` asks for them on a blend."""
    if support is False:
        return motion, None
    end = start + count + 1
    given = None if support is None else support_masks(
        parse_support(support), 0, count + 2,
        f"the transition has frames 0 (the last of A) to {count + 1} (the first of B)")
    if character.body_map is None:
        if given is not None:
            raise ValueError("support feet need a body map (legs) of the skeleton")
        return motion, None
    steps = steps and carried is None  # a matched segment's real motion keeps its own contacts
    if support is None and carried is None:
        carried = _clips_contacts(a, b, start, seam, count, character, settings)
    margin = round(motion.fps)
    return hold_gap_support(motion, start, end, given, character,
                            context=(max(0, start - margin), min(motion.num_frames - 1, end + margin)),
                            carried=carried, settings=settings, steps=steps)
