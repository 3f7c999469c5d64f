"""Limb chains: the unchanging model of a limb (shoulder or hip, elbow or knee, wrist or ankle) on a skeleton.

The analytic IK of :mod:`segue.feet.ik` solves a chain; its hinge axis and swivel reference may be estimated
from a motion once (:func:`segue.feet.ik.limb_chain`) or at every solve.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.checks import expect_whole
from ..model.skeleton import Skeleton, expect_skeleton
from .bodymap import LIMBS, Limb, point_name

#: what a limb argument may be, as messages say it.
LIMB_FORMS = f"a limb name ({', '.join(LIMBS)}), a Limb (body.left_leg), or (upper, middle, end) point indices"


@dataclass(frozen=True, eq=False)
class LimbChain:
    """The unchanging model of one limb on one skeleton (the solver's per-call data is the motion).

    Attributes
    ----------
    skeleton : Skeleton
        The skeleton the indices refer to.
    upper : int
        Hip or shoulder joint ``S1``.
    middle : int
        Knee or elbow joint ``F``.
    end : int
        Ankle or wrist point ``S2``: a joint, or an End Site (point index ``>= J``, see
        :mod:`segue.character.bodymap`), in which case its orientation cannot be prescribed.
    end_joint : int or None
        The joint whose rotation orients the end (``end`` itself), or None for an End Site.
    upper_to_middle : tuple of int
        Joints strictly between ``upper`` and ``middle`` (carried rigidly).
    middle_to_end : tuple of int
        Joints strictly between ``middle`` and the end (carried rigidly; for an End Site end, its parent joint is
        included unless it is ``middle``).
    hinge_axis : numpy.ndarray, shape (3,), or None
        Unit hinge axis in the frame of ``middle``'s parent, or None to estimate it from each motion solved
        (:func:`segue.feet.ik.hinge_axis`).
    reference_axis, reference : numpy.ndarray, shape (3,), or None
        Unit ``n_ref`` and ``u_ref ⟂ n_ref`` in the frame of ``upper``'s parent, defining ``φ = 0``
        (:mod:`segue.feet.ik`), or None to estimate them from each motion solved
        (:func:`segue.feet.ik.swivel_reference`).
    """

    skeleton: Skeleton
    upper: int
    middle: int
    end: int
    end_joint: int | None
    upper_to_middle: tuple[int, ...]
    middle_to_end: tuple[int, ...]
    hinge_axis: np.ndarray | None = None
    reference_axis: np.ndarray | None = None
    reference: np.ndarray | None = None

    @property
    def joints(self) -> tuple[int, ...]:
        """The joints whose rotations the solver may change: upper, middle and the end joint if any."""
        return (self.upper, self.middle) + (() if self.end_joint is None else (self.end_joint,))

    def name(self) -> str:
        """``upper-middle-end`` joint names, for messages (e.g. ``LeftUpLeg-LeftLeg-LeftFoot``)."""
        sk = self.skeleton
        return f"{sk.names[self.upper]}-{sk.names[self.middle]}-{point_name(sk, self.end)}"


def chain_of(skeleton: Skeleton, limb: Limb | tuple[int, int, int]) -> LimbChain:
    """The chain of a limb: its joints, with the hinge axis and swivel reference left to be estimated.

    Parameters
    ----------
    skeleton : Skeleton
        The skeleton.
    limb : Limb or (int, int, int)
        A :class:`segue.character.bodymap.Limb`, or ``(upper, middle, end)`` point indices.

    Returns
    -------
    LimbChain

    Raises
    ------
    ValueError
        Naming the points when they do not form a limb.
    """
    expect_skeleton(skeleton)
    if isinstance(limb, Limb):
        upper, middle, end = limb.upper, limb.middle, limb.end
    else:
        points = tuple(limb) if isinstance(limb, (tuple, list, np.ndarray)) else ()
        if len(points) != 3:
            raise ValueError(f"limb {limb!r}: expected {LIMB_FORMS}")
        upper, middle, end = (expect_whole(point, f"limb {limb!r}") for point in points)
    joints = skeleton.num_joints
    if not (0 <= upper < joints and 0 <= middle < joints and 0 <= end < joints + skeleton.num_end_sites):
        raise ValueError(f"limb {upper, middle, end}: indices out of range for a skeleton of {joints} joints")
    end_joint = end if end < joints else None
    end_parent = end if end_joint is not None else int(skeleton.end_site_parents[end - joints])
    try:
        upper_path = skeleton.chain(upper, middle)
        lower_path = skeleton.chain(middle, end_parent)
    except ValueError as error:
        raise ValueError(
            f"limb {point_name(skeleton, upper)}-{point_name(skeleton, middle)}-{point_name(skeleton, end)}: {error}"
        ) from None
    if middle == upper or (end_parent == middle and end_joint is not None):
        raise ValueError(f"limb {upper, middle, end}: upper, middle and end must be three different points")
    lower = lower_path[1:] if end_joint is None else lower_path[1:-1]
    return LimbChain(skeleton, int(upper), int(middle), int(end), end_joint, tuple(upper_path[1:-1]), tuple(lower))
