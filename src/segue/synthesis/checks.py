"""Checks of the arguments of transitions and in-betweening: methods, frames, gaps and skeletons."""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Sequence

import numpy as np

from ..model.motion import Motion
from ..model.checks import expect_choice, expect_whole
from ..model.skeleton import Skeleton

#: the methods that fill a gap (module docstring of :mod:`segue.synthesis.transition`).
METHODS = ("interp", "hermite", "crossfade", "inertialize", "match")

#: the default method of transitions (module docstring of :mod:`segue.synthesis.transition`, *defaults*).
DEFAULT_METHOD = "inertialize"

#: whether :func:`segue.synthesis.transition.transition` and :func:`segue.synthesis.inbetween.inbetween` balance
#: their new frames unless told, where the skeleton has legs (``docs/balance.md``).
DEFAULT_BALANCE = True

#: the balance target they use unless told: ``'zmp'``, dynamic balance (:func:`segue.balance.dynamic.follow_zmp`).
DEFAULT_BALANCE_TARGET = "zmp"

#: the default method of in-betweening (module docstring of :mod:`segue.synthesis.transition`, *defaults*).
DEFAULT_INBETWEEN_METHOD = "match"


def check_method(method: str) -> str:
    """``method`` after checking it is one of :data:`METHODS` (else ValueError naming them)."""
    return expect_choice(method, METHODS, "method")


def check_library(method: str, library) -> None:
    """Raise ValueError when a motion ``library`` (not None) is given to a ``method`` other than ``match``."""
    if library is not None and method != "match":
        raise ValueError(f"a motion library is searched by method 'match' only, not {method!r}")


#: share of joints that may be named differently in two clips of one hierarchy (they are matched by place).
RENAMED_SHARE = 0.1


def on_skeleton(skeleton: Skeleton, motion: Motion) -> Motion:
    """``motion`` on ``skeleton`` (the first clip's), raising ValueError naming the first difference when the
    two do not share a skeleton.

    They share it when they have the same joint names with the same parents, perhaps listed in another order
    (GAMES-105 clips list the same tree's branches differently): joints are reordered to ``skeleton``'s order. An
    identical parents array in which a few joints (at most :data:`RENAMED_SHARE` of them) are named differently
    (CMU conversions name the finger joint ``LFingers`` or ``LeftHandIndex1``) also counts, the joints matched by
    place, with a warning. The translations of joints without position channels in ``skeleton`` become its
    offsets (small offset differences between takes: ``skeleton`` wins).

    Parameters
    ----------
    skeleton : Skeleton
        The skeleton to be on.
    motion : Motion
        A clip of the same hierarchy.

    Returns
    -------
    Motion
        Its frames on ``skeleton`` (same frame rate and source).
    """
    order = joint_order(skeleton, motion.skeleton)
    fixed = np.array([not skeleton.position_axes(j) for j in range(skeleton.num_joints)])
    if np.array_equal(order, np.arange(skeleton.num_joints)) and _holds_offsets(motion.translations, skeleton.offsets,
                                                                                fixed):
        # Already on it, bit for bit: the clip's own arrays, not copies of a long clip.
        return Motion(skeleton, motion.rotations, motion.translations, motion.fps, motion.source)
    translations = np.where(fixed[:, None], skeleton.offsets, motion.translations[:, order])
    return Motion(skeleton, motion.rotations[:, order], translations, motion.fps, motion.source)


def _holds_offsets(translations: np.ndarray, offsets: np.ndarray, fixed: np.ndarray) -> bool:
    """Whether the translations ``(F, J, 3)`` of the ``fixed`` joints ``(J,)`` are the ``offsets (J, 3)`` on every
    frame, bit for bit (so that ``-0.0`` is not ``0.0``)."""
    frames = np.ascontiguousarray(translations, dtype=float).reshape(len(translations), -1).view(np.uint64)
    same = frames == np.ascontiguousarray(offsets, dtype=float).reshape(-1).view(np.uint64)  # one pass, rows
    same |= np.repeat(~fixed, 3)  # the joints with position channels may hold anything
    return bool(same.all())


def joint_order(skeleton: Skeleton, theirs: Skeleton) -> np.ndarray:
    """Where each joint of ``skeleton`` is in ``theirs``, shape (J,): by name where both name the same joints
    with the same parents (in any order), else by place where the parents arrays are identical and at most
    :data:`RENAMED_SHARE` of the joints are named differently (with a warning); see :func:`on_skeleton`.

    Raises
    ------
    ValueError
        Naming the first joint that differs.
    """
    missing = [n for n in skeleton.names if n not in theirs._index_of]
    if missing:
        renamed = [j for j, (x, y) in enumerate(zip(skeleton.names, theirs.names)) if x != y]
        same_tree = skeleton.num_joints == theirs.num_joints and np.array_equal(skeleton.parents, theirs.parents)
        if not (same_tree and len(renamed) <= RENAMED_SHARE * skeleton.num_joints):
            raise ValueError(
                f"the clips have different skeletons: joint {missing[0]!r} of the first is missing from the "
                f"second ({skeleton.num_joints} and {theirs.num_joints} joints)"
            )
        warnings.warn(
            "matching joints by their place in the hierarchy: "
            + ", ".join(f"{skeleton.names[j]!r} = {theirs.names[j]!r}" for j in renamed),
            stacklevel=3,
        )
        return np.arange(skeleton.num_joints)
    extra = [n for n in theirs.names if n not in skeleton._index_of]
    if extra:
        raise ValueError(f"the clips have different skeletons: the second has a joint {extra[0]!r} the first lacks")
    order = np.array([theirs.index(n) for n in skeleton.names])
    for j, name in enumerate(skeleton.names):
        parent, other = skeleton.parents[j], theirs.parents[order[j]]
        mine = skeleton.names[parent] if parent >= 0 else None
        their_parent = theirs.names[other] if other >= 0 else None
        if mine != their_parent:
            raise ValueError(f"the clips have different skeletons: joint {name!r} hangs from {mine!r} in the "
                             f"first and from {their_parent!r} in the second")
    return order


def check_gaps(gaps: Sequence[tuple[int, int]], count: int) -> list[tuple[int, int]]:
    """Gaps checked and sorted.

    Parameters
    ----------
    gaps : sequence of (int, int)
        Gaps ``(A, B)``: each must lie in the clip, have at least one frame strictly inside, and overlap no other
        (they may share an end frame).
    count : int
        Frames of the clip.

    Returns
    -------
    list of (int, int)
        The gaps sorted by ``A``.
    """
    checked = []
    for gap in gaps:
        try:
            start, end = gap
        except (TypeError, ValueError):
            raise ValueError(f"gap {gap!r}: expected a pair of frames (A, B)") from None
        start, end = (expect_whole(value, f"gap {gap!r}") for value in (start, end))
        if start >= end:
            raise ValueError(f"gap ({start}, {end}): A must come before B")
        if start < 0 or end >= count:
            raise ValueError(f"gap ({start}, {end}) lies outside the clip (frames 0 to {count - 1})")
        if end - start < 2:
            raise ValueError(f"gap ({start}, {end}) has no frames strictly between its ends (zero length)")
        checked.append((start, end))
    if not checked:
        raise ValueError("no gaps given")
    checked.sort()
    for (a0, b0), (a1, b1) in itertools.pairwise(checked):
        if a1 < b0:
            raise ValueError(f"gaps ({a0}, {b0}) and ({a1}, {b1}) overlap")
    return checked
