"""In-betweening: regenerating the frames inside gaps of one clip from the frames around them (module docstring
of :mod:`segue.synthesis.transition`, *In-betweening*)."""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..balance.settings import check_target
from ..balance.support import SupportPoint
from ..balance.window import BalanceReport
from ..character.character import Character
from ..character.scene import Scene
from ..feet.detection import detect_contacts
from ..model.contacts import Contacts
from ..model.motion import Motion, expect_motion
from .balancing import balance_gaps
from .carried import CarriedContacts, carried_from_seams
from .checks import (DEFAULT_BALANCE, DEFAULT_BALANCE_TARGET, DEFAULT_INBETWEEN_METHOD, check_gaps, check_library,
                     check_method)
from .matching import GapFill, GapMatcher, MatchFallback
from .placement import Momentum
from .seams import Side, fill_gap, known_frames
from .settings import Settings
from .support import hold_gap_support, lift_gap_feet, parse_support, support_contacts, support_masks


def inbetween(motion: Motion, gaps: Sequence[tuple[int, int]], method: str | None = None, support=None,
              **options) -> Motion:
    """Every gap's frames regenerated from the frames around it: the motion of :func:`inbetween_result`.

    Parameters
    ----------
    motion, gaps, method, support, **options
        As :func:`inbetween_result` takes them.

    Returns
    -------
    Motion
        The motion with every gap filled.
    """
    expect_motion(motion)
    return inbetween_result(motion, gaps, method, support, **options).motion


@dataclass(frozen=True)
class InbetweenResult:
    """In-betweening and what it used.

    Attributes
    ----------
    motion : Motion
        The motion with every gap filled.
    gaps : tuple of (int, int)
        The gaps ``(A, B)``, sorted.
    contacts : Contacts or None
        The foot contacts of ``motion`` (:func:`segue.synthesis.support.support_contacts`); None without legs.
    balance : tuple of BalanceReport
        Per gap, what balancing it did (:func:`segue.balance.window.balance_window`); empty when not asked.
    """

    motion: Motion
    gaps: tuple[tuple[int, int], ...]
    contacts: Contacts | None
    balance: tuple[BalanceReport, ...] = ()


def inbetween_result(
    motion: Motion,
    gaps: Sequence[tuple[int, int]],
    method: str | None = None,
    support: str | Mapping | bool | None = None,
    *,
    steps: bool = True,
    balance: bool | None = None,
    balance_target: str = DEFAULT_BALANCE_TARGET,
    support_points: Sequence[SupportPoint] = (),
    scene: Scene | None = None,
    blend_time: float | None = None,
    halflife: float | None = None,
    library=None,
    settings: Settings | None = None,
    character: Character | None = None,
) -> InbetweenResult:
    """Regenerate the frames strictly inside each gap ``(A, B)`` from the frames ``<= A`` and ``>= B``.

    Frames outside the gaps keep their values exactly; nothing inside a gap is read (it may hold garbage).
    Gaps may share an end frame but not overlap; each is filled from the frames back to the previous gap's end
    (filled already) and up to the next gap's start.

    Parameters
    ----------
    motion, gaps : Motion, sequence of (int, int)
        The clip and its gaps ``(A, B)``, frames of the motion.
    method : str, optional
        One of :data:`segue.synthesis.checks.METHODS`; None is :data:`DEFAULT_INBETWEEN_METHOD` (``match``),
        which fills a gap no library segment matches with ``inertialize`` quietly (``method="match"`` warns
        :class:`segue.synthesis.matching.MatchFallback`; :func:`match_inbetween` reports every gap's fill).
    support : str, mapping, False or None
        The support feet (:func:`segue.synthesis.support.hold_gap_support`): None carries them from the frames
        around each gap through the blend (with ``match``, the segments' own contacts); ``False`` leaves the
        feet as the method made them; ``"left:41-55,right:60-70"`` or ``{"left": [(41, 55)], ...}`` are frames
        of the motion (first and last, inclusive), each interval inside one gap ``A..B``.
    steps : bool
        Plan footsteps where the body travels over a blend (:mod:`segue.synthesis.steps`; default); False holds
        only the sources' contacts.
    balance, balance_target : bool, str
        Balance each gap's frames: True (an error for a skeleton without legs), False, or None for
        :data:`segue.synthesis.checks.DEFAULT_BALANCE` where the skeleton has legs; ``'zmp'`` (dynamic, the
        default) or ``'com'`` (static) (:func:`segue.synthesis.balancing.balance_gaps`).
    support_points : sequence of SupportPoint
        Extra support points for the balance, frames of the motion.
    scene : Scene, optional
        Up axis and body height (default: inferred from the frames outside the gaps).
    blend_time, halflife : float, optional
        Seconds; override ``settings.blend``'s.
    library : Motion, sequence of Motion, MotionLibrary or GapMatcher, optional
        Method ``match`` only: clips of the same skeleton searched besides the clip itself, or a
        :class:`segue.synthesis.matching.GapMatcher` (which records what filled each gap).
    settings : Settings, optional
        The tunable values (default :class:`segue.synthesis.settings.Settings`).
    character : Character, optional
        The clip's character (default: built from the frames outside the gaps, in ``scene``).

    Returns
    -------
    InbetweenResult
    """
    settings = (settings or Settings()).with_options(blend_time, halflife)
    quiet = method is None
    method = check_method(DEFAULT_INBETWEEN_METHOD if method is None else method)
    check_target(balance_target)
    check_library(method, library)
    gaps = check_gaps(gaps, motion.num_frames)
    character = character or Character.of(known_frames(motion, gaps), scene=scene)
    given = _gap_support(support, gaps, character)
    filling = _Filling(method, _matcher(motion, gaps, method, library, character, settings), quiet, support, steps,
                       character, settings)
    filled, held = motion, []
    for index in range(len(gaps)):
        filled, gap_held = _fill_gap(filled, gaps, index, given[index], filling)
        held.append(gap_held)
    contacts = None if character.body_map is None else support_contacts(filled, gaps, held, character,
                                                                         settings.contacts)
    reports: tuple[BalanceReport, ...] = ()
    if balance or (balance is None and DEFAULT_BALANCE and contacts is not None):
        filled, reports = balance_gaps(filled, gaps, contacts, character, target=balance_target,
                                       support_points=support_points, settings=settings.balance)
    filled = _lift_held(filled, gaps, held, contacts, character, settings)
    return InbetweenResult(filled, tuple(gaps), contacts, reports)


def _lift_held(motion: Motion, gaps: list[tuple[int, int]], held: list[Contacts | None], contacts: Contacts | None,
               character: Character, settings: Settings) -> Motion:
    """The feet of the gaps whose support feet were held lifted where they still move fast low over the floor,
    last, after balance, which moves the swinging feet with the body (:func:`segue.synthesis.support.lift_gap_feet`)."""
    if not settings.support.lift_low_feet:
        return motion
    for (start, end), gap_held in zip(gaps, held):
        if gap_held is not None and contacts is not None:
            motion = lift_gap_feet(motion, start, end, character, contacts, settings, settings.support.lift)
    return motion


def _matcher(motion: Motion, gaps: list[tuple[int, int]], method: str, library, character: Character,
             settings: Settings) -> GapMatcher | None:
    """For method ``match``, the matcher given as ``library`` or one over the clip and ``library``; else None."""
    if method != "match":
        return None
    if isinstance(library, GapMatcher):
        return library
    return GapMatcher.for_inbetween(motion, gaps, library, character=character, settings=settings)


@dataclass(frozen=True, eq=False)
class _Filling:
    """What fills every gap of one in-betweening: the method (and its matcher, quiet when ``match`` is the
    default), the support asked for (None: from the sources, False: none, else given), whether footsteps are
    planned, the character and the settings."""

    method: str
    matcher: GapMatcher | None
    quiet: bool
    support: str | Mapping | bool | None
    steps: bool
    character: Character
    settings: Settings

    @property
    def momentum(self) -> Momentum:
        """The joints carrying the body, from the skeleton's root to the pelvis (else the first root)."""
        body = self.character.body_map
        root = body.pelvis if body is not None else int(self.character.skeleton.roots[0])
        return Momentum.of(self.character.skeleton, root, self.character.scene.up)


def _fill_gap(motion: Motion, gaps: list[tuple[int, int]], index: int, given: Contacts | None,
              filling: _Filling) -> tuple[Motion, Contacts | None]:
    """``motion`` with gap ``index`` filled from its known frames only (back to the previous gap's end, filled
    already, and up to the next gap's start) and its support feet held; and the support held (None where the
    feet were left alone)."""
    start, end = gaps[index]
    first = gaps[index - 1][1] if index else 0
    last = gaps[index + 1][0] if index + 1 < len(gaps) else motion.num_frames - 1
    seam_frames = filling.settings.blend.seam_frames
    before = Side.ending_at(motion, start, seam_frames, first)
    after = Side.starting_at(motion, end, seam_frames, last)
    carried = None
    if filling.matcher is not None:
        with warnings.catch_warnings():
            if filling.quiet:  # the default's fallback is part of it (docstring)
                warnings.simplefilter("ignore", MatchFallback)
            matched = filling.matcher.fill(before, after, end - start - 1, (start, end))
        frames, carried = matched.frames, matched.carried
    else:
        frames = fill_gap(before, after, end - start - 1, motion.fps, filling.method, filling.momentum,
                          settings=filling.settings.blend)
    character, support = filling.character, filling.support
    real = carried is not None  # a matched segment's motion: its own contacts, no planned steps
    if support is None and character.body_map is not None and carried is None:
        carried = _seam_contacts(motion, first, start, end, last, character, filling.settings)
    rotations, translations = motion.rotations.copy(), motion.translations.copy()
    rotations[start + 1 : end], translations[start + 1 : end] = frames
    motion = motion.with_arrays(rotations, translations)
    if support is False or character.body_map is None or (support is not None and given is None):
        return motion, None
    return hold_gap_support(motion, start, end, given, character, context=(first, last), carried=carried,
                            settings=filling.settings, steps=filling.steps and not real)


def _seam_contacts(motion: Motion, first: int, start: int, end: int, last: int, character: Character,
                   settings: Settings) -> CarriedContacts:
    """The contacts of the known frames ``first..start`` and ``end..last`` around a gap (detected on those two
    pieces only: nothing inside the gap is read) carried into the gap's frames ``start..end``
    (:func:`segue.synthesis.carried.carried_from_seams`)."""
    frames = np.r_[first : start + 1, end : last + 1]
    feet = detect_contacts(motion[frames], character=character, settings=settings.contacts,
                           breaks=[start - first + 1]).feet
    return carried_from_seams(feet[start - first], feet[start - first + 1], end - start - 1, motion.fps,
                              settings=settings.support)


def _gap_support(support, gaps: list[tuple[int, int]], character: Character) -> list[Contacts | None]:
    """Per gap, the user's support intervals (frames of the motion, :func:`segue.synthesis.support.parse_support`)
    over its frames ``A..B``; None for a gap without any (its feet are left alone), and everywhere when the
    support is not given (None or False). Given support needs the character's legs."""
    if support is None or support is False:
        return [None] * len(gaps)
    per_gap: list[dict[str, list[tuple[int, int]]]] = [{} for _ in gaps]
    for foot, spans in parse_support(support).items():
        for start, stop in spans:
            home = [k for k, (a, b) in enumerate(gaps) if a <= start and stop - 1 <= b]
            if not home:
                raise ValueError(f"support {foot}:{start}-{stop - 1} lies in no gap (each interval must lie within "
                                 "the frames A to B of one gap)")
            per_gap[home[0]].setdefault(foot, []).append((start, stop))
    if character.body_map is None:
        raise ValueError("support feet need a body map (legs) of the skeleton")
    return [support_masks(spans, a, b - a + 1, f"the gap has frames {a} to {b}") if spans else None
            for spans, (a, b) in zip(per_gap, gaps)]


@dataclass(frozen=True)
class MatchedInbetween:
    """An in-betweening by ``match``: the motion and what filled each gap.

    Attributes
    ----------
    motion : Motion
        The motion with every gap filled.
    fills : tuple of GapFill
        Per gap, in order, what filled it and why.
    """

    motion: Motion
    fills: tuple[GapFill, ...]


def match_inbetween(motion: Motion, gaps: Sequence[tuple[int, int]], library=None, support=None, *,
                    steps: bool = True, scene: Scene | None = None, settings: Settings | None = None,
                    displace: bool = True, balance: bool | None = None, **options) -> MatchedInbetween:
    """:func:`inbetween` with ``method="match"``, returning what filled each gap as well.

    Parameters
    ----------
    motion, gaps, support, steps, scene
        As :func:`inbetween_result` takes them.
    library : Motion, sequence of Motion or MotionLibrary, optional
        Clips of the same skeleton searched besides the clip itself.
    settings : Settings, optional
        The tunable values (default :class:`segue.synthesis.settings.Settings`).
    displace : bool
        Warp the segments onto the seams (False: the nearest segment as found).
    balance : bool or None
        As :func:`inbetween_result` takes it (None: the default, dynamic balance where the skeleton has legs).
    **options
        ``blend_time`` and :class:`segue.synthesis.settings.MatchSettings` fields by name (``limit``,
        ``guard``, ``neighbours``, …), applied to ``settings``.

    Returns
    -------
    MatchedInbetween
        The motion and one :class:`segue.synthesis.matching.GapFill` per gap.
    """
    expect_motion(motion)
    settings = (settings or Settings()).with_options(**options)
    character = Character.of(known_frames(motion, check_gaps(gaps, motion.num_frames)), scene=scene)
    matcher = GapMatcher.for_inbetween(motion, gaps, library, character=character, settings=settings,
                                       displace=displace)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MatchFallback)  # reported in the fills
        filled = inbetween(motion, gaps, "match", support, steps=steps, library=matcher, settings=settings,
                           character=character, balance=balance)
    return MatchedInbetween(filled, tuple(matcher.fills))
