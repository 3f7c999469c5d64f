"""What balancing a window did: its accepted passes, the key poses, the balance before and after, and warnings."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..model.motion import Motion
from .displacement import DEGREE, DisplacementMap
from .pose import BalanceResult


class BalanceWarning(UserWarning):
    """A balance pose could not be found (the pose was left as it was) or a frame was skipped."""


@dataclass(frozen=True, eq=False)
class BalancePass:
    """One accepted pass of :func:`segue.balance.window.balance_window`: key poses on the motion the previous
    pass left, their displacement map, and the scale it was added at.

    Attributes
    ----------
    key_frames : ndarray, shape (K,)
        The frames balanced.
    results : tuple of BalanceResult
        The balance pose of each key frame.
    displacement : DisplacementMap
        The displacement map (at scale 1); its channels are the log-map offsets of the report's ``joints``
        (3 each, radians) then the translation joint's translation (file units).
    scale : float
        The factor the map was added with (one of :attr:`segue.balance.settings.BalanceSettings.scales`).
    after : dict
        :func:`segue.balance.acceptance.outside_stats` of the COM and of the ZMP over the window after this
        pass (``{"com": …, "zmp": …}``).
    """

    key_frames: np.ndarray
    results: tuple[BalanceResult, ...]
    displacement: DisplacementMap
    scale: float
    after: dict


@dataclass(frozen=True, eq=False)
class BalanceReport:
    """What :func:`segue.balance.window.balance_window` did.

    Attributes
    ----------
    motion : Motion
        The balanced motion (every frame; only ``[start, stop]`` changed), or the input when no pass made the
        balance better.
    start, stop : int
        The edited window, both included (the displacement is zero at its ends inside the clip).
    target : str
        ``'com'`` or ``'zmp'``.
    key_frames : ndarray, shape (K,)
        The frames balanced over the accepted passes.
    results : tuple of BalanceResult
        Their balance poses.
    skipped : tuple of (int, str)
        ``(frame, reason)`` of frames that were asked for or considered but not balanced, and of passes that
        were not applied.
    passes : tuple of BalancePass
        The accepted passes, in order.
    joints : ndarray
        The joints the rotation channels of the maps belong to.
    before, after : dict
        :func:`segue.balance.acceptance.outside_stats` of the COM and of the ZMP over the window, before and after.
    jerk_before, jerk_after : float
        The window's mean joint jerk (:func:`segue.balance.acceptance.window_jerk`), body heights per s³.
    loose_feet : tuple of (int, str, float)
        ``(frame, side, distance)`` of every supported frame of the window where the supporting ankle of the
        ``'left'`` or ``'right'`` leg is more than :attr:`segue.balance.settings.BalanceSettings.foot_exact` body
        heights from where the input had it (the leg could not reach it), distance in body heights; empty when
        every support foot is exact.
    limited : dict of str to list of int
        Where joint limits stopped the balance: ``{channel: key frames}`` (``'lHip Z'``: a joint and its rotation
        axis, ``'translation'``: the root's) over the key poses of every pass tried whose target stayed outside
        with those channels at a bound of their range (:attr:`segue.balance.pose.BalanceResult.limits`).
    """

    motion: Motion
    start: int
    stop: int
    target: str
    key_frames: np.ndarray
    results: tuple[BalanceResult, ...]
    skipped: tuple[tuple[int, str], ...]
    passes: tuple[BalancePass, ...]
    joints: np.ndarray
    before: dict = field(default_factory=dict)
    after: dict = field(default_factory=dict)
    jerk_before: float = 0.0
    jerk_after: float = 0.0
    loose_feet: tuple[tuple[int, str, float], ...] = ()
    limited: dict = field(default_factory=dict)

    @property
    def displacement(self) -> DisplacementMap | None:
        """What the passes added as one map (None when no pass was applied): their maps at their scales,
        summed level by level (the levels share their knots). The passes apply them one after the other,
        which for the rotation offsets is their sum to first order; the map has no key frames of its own
        (``residual`` is empty)."""
        if not self.passes:
            return None
        from scipy.interpolate import BSpline

        depth = max(len(p.displacement.levels) for p in self.passes)
        first = max(self.passes, key=lambda p: len(p.displacement.levels)).displacement
        levels = []
        for level in range(depth):
            knots = first.levels[level].t
            coefficients = sum(p.scale * p.displacement.levels[level].c for p in self.passes
                               if level < len(p.displacement.levels))
            levels.append(BSpline(knots, coefficients, DEGREE, extrapolate=False))
        return DisplacementMap(first.start, first.stop, tuple(levels), np.zeros((0, first.num_channels)), first.held)

    def summary(self) -> dict:
        """What was done, as plain JSON-able values.

        Returns
        -------
        dict
            The window, the target, every key frame with its pass and result, the skipped frames, the passes,
            the balance and jerk before and after, the loose feet (distances in body heights) and the joint limits
            that stopped it.
        """
        return {
            "window": [self.start, self.stop],
            "target": self.target,
            "key_frames": [
                {
                    "frame": int(frame),
                    "pass": number,
                    "accepted": result.accepted,
                    "reason": result.reason,
                    "distance_before": result.distance_before,
                    "distance_after": result.distance_after,
                    "drift": result.drift,
                    "evaluations": result.evaluations,
                }
                for number, attempt in enumerate(self.passes, 1)
                for frame, result in zip(attempt.key_frames, attempt.results)
            ],
            "skipped": [{"frame": frame, "reason": reason} for frame, reason in self.skipped],
            "passes": [
                {"key_frames": len(attempt.key_frames), "scale": attempt.scale,
                 "levels": len(attempt.displacement.levels), "after": attempt.after}
                for attempt in self.passes
            ],
            "before": self.before,
            "jerk_before": self.jerk_before,
            "jerk_after": self.jerk_after,
            "loose_feet": [{"frame": frame, "side": side, "distance": distance}
                           for frame, side, distance in self.loose_feet],
            "after": self.after,
            "limited": self.limited,
        }


def balance_summary(reports: Sequence[BalanceReport], cm_per_height: float) -> str:
    """One line about balance reports: key frames moved, and the balanced target (COM or ZMP) outside the
    support polygon before -> after (share of the supported frames, and mean distance outside over the frames
    outside).

    Parameters
    ----------
    reports : sequence of BalanceReport
        The windows balanced by one edit (one target).
    cm_per_height : float
        Centimetres per body height of the person the distances are given for (170 at 1.7 m).
    """
    keys = sum(len(r.key_frames) for r in reports)
    moved = sum(r.displacement is not None and res.accepted for r in reports for res in r.results)
    target = reports[0].target if reports else "com"
    frames = sum(r.before[target]["frames"] for r in reports)
    parts = []
    for when in ("before", "after"):
        stats = [getattr(r, when)[target] for r in reports]
        outside = sum(s["share_outside"] * s["frames"] for s in stats)
        mean = sum(s["mean_outside"] * s["share_outside"] * s["frames"] for s in stats) / outside if outside else 0.0
        parts.append((outside / frames if frames else 0.0, mean * cm_per_height))
    (share0, mean0), (share1, mean1) = parts
    how = f"{moved} of {keys} key frames moved" if keys else "the COM path planned for a ZMP reference (no key frames)"
    return (f"balance: {how}; {target.upper()} outside the support polygon on "
            f"{share0:.0%} -> {share1:.0%} of {frames} supported frames, by {mean0:.1f} -> {mean1:.1f} cm on "
            "average where outside (1.7 m person)")
