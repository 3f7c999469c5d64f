"""The skeleton: joint names, a parents array, offsets and the BVH channel layout — nothing that changes per frame.

A skeleton is a forest of ``J`` joints stored in BVH file order (depth first), so every parent comes before
its children. Roots have parent ``-1``; a file with several ROOT blocks gives several roots. End Sites are
kept apart from joints (they carry no channels) with their parent joint and offset, so that they round-trip
and their world positions can be computed. Offsets are in file units.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .checks import expect_instance, quoted
from .rotation import check_order

POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")


ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")


CHANNEL_NAMES = POSITION_CHANNELS + ROTATION_CHANNELS


@dataclass(frozen=True, eq=False)
class Skeleton:
    """An unchanging joint hierarchy.

    Attributes
    ----------
    names : tuple of str, length J
        Joint names, unique, in file order.
    parents : numpy.ndarray, shape (J,)
        Parent index of each joint, ``-1`` for a root; ``parents[j] < j``.
    offsets : numpy.ndarray, shape (J, 3)
        Joint offsets from the parent in file units (the ``OFFSET`` lines).
    channels : tuple of tuple of str, length J
        Per joint, its channel names in file order, each one of ``Xposition``, ``Yposition``, ``Zposition``,
        ``Xrotation``, ``Yrotation``, ``Zrotation``. The rotation channels in order give the joint's Euler order
        (intrinsic, see :mod:`segue.model.rotation`).
    end_site_parents : numpy.ndarray, shape (E,)
        Joint index of each End Site.
    end_site_offsets : numpy.ndarray, shape (E, 3)
        End Site offsets from their joint, file units.
    end_site_headers : tuple of str, length E
        The line that opens each End Site block, kept to round-trip: usually ``"End Site"``; some exporters
        write ``"End LeftToeBase_End"`` or a leaf ``"JOINT Site"`` with ``CHANNELS 0``.
    """

    names: tuple[str, ...]
    parents: np.ndarray
    offsets: np.ndarray
    channels: tuple[tuple[str, ...], ...]
    end_site_parents: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    end_site_offsets: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    end_site_headers: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        parents = np.asarray(self.parents, dtype=np.intp)
        offsets = np.asarray(self.offsets, dtype=float).reshape(-1, 3)
        site_parents = np.asarray(self.end_site_parents, dtype=np.intp).reshape(-1)
        site_offsets = np.asarray(self.end_site_offsets, dtype=float).reshape(-1, 3)
        names = tuple(self.names)
        channels = tuple(tuple(c) for c in self.channels)
        site_headers = tuple(self.end_site_headers) or ("End Site",) * len(site_parents)
        count = len(names)
        if not (len(parents) == len(offsets) == len(channels) == count):
            raise ValueError(
                f"skeleton arrays disagree: {count} names, {len(parents)} parents, "
                f"{len(offsets)} offsets, {len(channels)} channel lists"
            )
        if count == 0:
            raise ValueError("a skeleton needs at least one joint")
        if np.any(parents >= np.arange(count)) or np.any(parents < -1):
            raise ValueError("parents must come before their children (parents[j] < j, -1 for a root)")
        if len(set(names)) != count:
            seen: set[str] = set()
            duplicate = next(n for n in names if n in seen or seen.add(n))
            raise ValueError(f"joint name {duplicate!r} appears twice")
        for name, chans in zip(names, channels):
            unknown = [c for c in chans if c not in CHANNEL_NAMES]
            if unknown or len(set(chans)) != len(chans):
                raise ValueError(f"joint {name!r}: bad channel list {list(chans)}")
            order = "".join(c[0] for c in chans if c in ROTATION_CHANNELS)
            if order:
                check_order(order)
        if not (len(site_parents) == len(site_offsets) == len(site_headers)):
            raise ValueError("End Site arrays disagree in length")
        if np.any(site_parents < 0) or np.any(site_parents >= count):
            raise ValueError("End Site parent out of range")
        for name, value in (
            ("names", names),
            ("parents", parents),
            ("offsets", offsets),
            ("channels", channels),
            ("end_site_parents", site_parents),
            ("end_site_offsets", site_offsets),
            ("end_site_headers", site_headers),
        ):
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, name, value)

    def __len__(self) -> int:
        return len(self.names)

    @property
    def num_joints(self) -> int:
        """Number of joints ``J`` (End Sites not counted)."""
        return len(self.names)

    @property
    def num_end_sites(self) -> int:
        """Number of End Sites ``E``."""
        return len(self.end_site_parents)

    @cached_property
    def roots(self) -> np.ndarray:
        """Indices of the root joints."""
        return np.flatnonzero(self.parents < 0)

    def index(self, name: str) -> int:
        """Index of a joint.

        Parameters
        ----------
        name : str
            The joint's name.

        Returns
        -------
        int
            Its index in ``names``.

        Raises
        ------
        KeyError
            Naming the joint, if absent.
        """
        try:
            return self._index_of[name]
        except KeyError:
            raise KeyError(f"no joint named {quoted(str(name))}") from None

    @cached_property
    def _index_of(self) -> dict[str, int]:
        return {n: i for i, n in enumerate(self.names)}

    def rotation_order(self, joint: int) -> str:
        """Euler order of a joint's rotation channels.

        Parameters
        ----------
        joint : int
            The joint whose rotation channels are read.

        Returns
        -------
        str
            E.g. ``"ZXY"``; ``""`` when the joint has no rotation channels.
        """
        return "".join(c[0] for c in self.channels[joint] if c in ROTATION_CHANNELS)

    def position_axes(self, joint: int) -> tuple[int, ...]:
        """Axes of a joint's position channels.

        Parameters
        ----------
        joint : int
            The joint whose position channels are read.

        Returns
        -------
        tuple of int
            0, 1, 2 for X, Y, Z, in file order.
        """
        return tuple("XYZ".index(c[0]) for c in self.channels[joint] if c in POSITION_CHANNELS)

    @cached_property
    def num_channels(self) -> int:
        """Total number of channels: the number of values in one motion row."""
        return sum(len(c) for c in self.channels)

    @cached_property
    def channel_starts(self) -> np.ndarray:
        """Column of each joint's first channel in a motion row ``(J,)``."""
        counts = np.array([len(c) for c in self.channels])
        return np.concatenate(([0], np.cumsum(counts)[:-1])).astype(np.intp)

    @cached_property
    def children(self) -> tuple[tuple[int, ...], ...]:
        """Child joint indices of each joint."""
        kids: list[list[int]] = [[] for _ in self.names]
        for j, p in enumerate(self.parents):
            if p >= 0:
                kids[p].append(j)
        return tuple(tuple(k) for k in kids)

    def descendants(self, joint: int) -> np.ndarray:
        """A joint and every joint below it.

        Parameters
        ----------
        joint : int
            Joint index.

        Returns
        -------
        numpy.ndarray, shape (J,)
            Bool mask.
        """
        mask = np.zeros(len(self.names), dtype=bool)
        mask[joint] = True
        for j in range(joint + 1, len(self.names)):
            mask[j] = mask[self.parents[j]]
        return mask

    def chain(self, start: int, end: int) -> list[int]:
        """The joints from one joint down to another.

        Parameters
        ----------
        start : int
            The upper joint.
        end : int
            A joint below ``start``.

        Returns
        -------
        list of int
            Joint indices from ``start`` to ``end``, both included.

        Raises
        ------
        ValueError
            When ``end`` does not lie below ``start``.
        """
        path = [end]
        while path[-1] != start:
            parent = int(self.parents[path[-1]])
            if parent < 0:
                raise ValueError(f"joint {self.names[end]!r} is not below {self.names[start]!r}")
            path.append(parent)
        return path[::-1]

    def same_hierarchy(self, other: Skeleton) -> bool:
        """Whether another skeleton has the same joint names and parents (offsets may differ).

        Parameters
        ----------
        other : Skeleton
            The skeleton to compare with.

        Returns
        -------
        bool
        """
        return self.names == other.names and np.array_equal(self.parents, other.parents)


def joint_depths(parents: np.ndarray) -> np.ndarray:
    """The depth of each joint in its tree: 0 for a root, its parent's + 1 below.

    Parameters
    ----------
    parents : array_like, shape (J,)
        Each joint's parent, -1 for a root, parents before children.

    Returns
    -------
    numpy.ndarray, shape (J,)
        Integers.
    """
    parents = np.asarray(parents, dtype=np.intp)
    depth = np.zeros(len(parents), dtype=np.intp)
    for joint, parent in enumerate(parents.tolist()):
        if parent >= 0:
            depth[joint] = depth[parent] + 1
    return depth


def expect_skeleton(value: object, name: str = "skeleton") -> Skeleton:
    """``value`` when it is a :class:`~segue.model.skeleton.Skeleton` (else TypeError naming ``name``)."""
    return expect_instance(value, Skeleton, name, "a Skeleton (motion.skeleton)")
