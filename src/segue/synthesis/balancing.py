"""Balancing the new frames of transitions and in-betweening (paper §2): dynamically by default (the body follows
a COM path planned for a ZMP reference over its support, :mod:`segue.balance.dynamic`), or statically with the
balance poses and displacement maps of :mod:`segue.balance.window`."""

from __future__ import annotations

import warnings
from collections.abc import Sequence

from ..balance.dynamic import follow_zmp
from ..balance.pose import balance_model
from ..balance.settings import BalanceSettings
from ..balance.support import SupportPoint
from ..balance.window import BalanceReport, BalanceWarning, balance_window
from ..character.character import Character
from ..model.contacts import Contacts
from ..model.motion import Motion
from .checks import DEFAULT_BALANCE_TARGET



def balance_gaps(
    motion: Motion,
    gaps: Sequence[tuple[int, int]],
    contacts: Contacts | None,
    character: Character,
    *,
    target: str = DEFAULT_BALANCE_TARGET,
    support_points: Sequence[SupportPoint] = (),
    settings: BalanceSettings = BalanceSettings(),
    in_place: bool = False,
) -> tuple[Motion, tuple[BalanceReport, ...]]:
    """Balance the frames ``A..B`` of each gap (paper §2).

    With ``target='zmp'`` (dynamic balance, the default) by :func:`segue.balance.dynamic.follow_zmp`: the frames
    strictly between the seams follow a COM path planned for a ZMP reference over their support feet, which the
    limb IK holds exactly; the seams keep their values, position and velocity. With ``target='com'`` (static
    balance) by :func:`segue.balance.window.balance_window`: the window of a gap runs from seam to seam: its displacement is held at zero at both (C2), also at a
    seam that is the clip's first or last frame, so the frames outside the gaps keep their values; no key
    frame lies within :attr:`segue.balance.settings.BalanceSettings.edge_seconds` of a seam (a gap shorter than
    twice that gets none). The joint limits come from the whole motion (its ranges widened by 10°), the segment
    masses are placed on its median pose. Key frames that cannot be balanced are left as they were and listed in
    each report's ``skipped`` (no warning per frame).

    Parameters
    ----------
    motion : Motion
        The motion with its gaps filled.
    gaps : sequence of (int, int)
        The gaps ``(A, B)``, balanced in order.
    contacts : Contacts or None
        The foot contacts of ``motion`` (the support feet held on the new frames,
        :func:`segue.synthesis.support.support_contacts`); None without legs (an error).
    character : Character
        The motion's character (body map and scene).
    target : str
        ``'com'`` (static balance) or ``'zmp'`` (dynamic balance).
    support_points : sequence of SupportPoint
        Extra support points (frames of the motion).
    settings : BalanceSettings
        Passes, acceptance, key frames and the balance pose (:mod:`segue.balance.settings`).
    in_place : bool
        With ``target='zmp'``: write the balanced frames into ``motion``'s own arrays (a caller's copy that nothing
        else shares) instead of copying the whole motion per gap (``follow_zmp``'s ``in_place``); the static
        balance always returns new arrays.

    Returns
    -------
    motion : Motion
        The balanced motion.
    reports : tuple of BalanceReport
        One per gap.
    """
    if contacts is None or character.body_map is None:
        raise ValueError("balance needs a body map (legs and spine) of the skeleton")
    if target == "zmp":
        return _follow_gaps(motion, gaps, contacts, character, support_points, settings, in_place)
    model = balance_model(motion, character.body_map, character.scene)
    reports = []
    for start, end in gaps:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BalanceWarning)
            report = balance_window(motion, contacts, start, end, model=model, support_points=list(support_points),
                                    target=target, held=(True, True), settings=settings)
        reports.append(report)
        motion = report.motion
    return motion, tuple(reports)


def _follow_gaps(
    motion: Motion,
    gaps: Sequence[tuple[int, int]],
    contacts: Contacts,
    character: Character,
    support_points: Sequence[SupportPoint],
    settings: BalanceSettings,
    in_place: bool,
) -> tuple[Motion, tuple[BalanceReport, ...]]:
    """:func:`balance_gaps` with the ZMP target: :func:`segue.balance.dynamic.follow_zmp` on each gap with new
    frames, the segment masses placed once."""
    body = character.segments()
    reports = []
    for start, end in gaps:
        if end - start < 2:
            continue
        report = follow_zmp(motion, contacts, start, end, character, body, support_points=list(support_points),
                            settings=settings, in_place=in_place)
        reports.append(report)
        motion = report.motion
    return motion, tuple(reports)
