"""Foot contacts: which of the four foot points (heel and toe of each foot) rest on the ground at each frame.

Each foot has two contact points (:data:`CONTACT_POINTS`): the *heel* is the ankle point and the *toe* the toe
point of the leg (see :func:`segue.character.bodymap.foot_points`). Frames are 0-based; intervals follow
:mod:`segue.model.intervals` (``stop`` excluded). Detection lives in :mod:`segue.feet.detection`, the file formats
in :mod:`segue.io.contact_files`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .checks import expect_instance
from .intervals import intervals

#: the contact points, in the order of :attr:`Contacts.array` columns.
CONTACT_POINTS = ("left_heel", "left_toe", "right_heel", "right_toe")
#: the feet, in the order of :attr:`Contacts.feet` columns (side 0 is the left foot).
FEET = ("left", "right")
#: each foot's contact points (a whole foot in user files stands for both).
FOOT_POINTS = {"left": ("left_heel", "left_toe"), "right": ("right_heel", "right_toe")}


@dataclass(frozen=True, eq=False)
class Contacts:
    """Contact masks of the four foot points (True: the point rests on the ground).

    Attributes
    ----------
    left_heel, left_toe, right_heel, right_toe : numpy.ndarray, shape (F,)
        Bool masks over frames, one per point of :data:`CONTACT_POINTS`.
    """

    left_heel: np.ndarray
    left_toe: np.ndarray
    right_heel: np.ndarray
    right_toe: np.ndarray

    def __post_init__(self) -> None:
        masks = [np.asarray(getattr(self, name), dtype=bool).reshape(-1) for name in CONTACT_POINTS]
        if len({len(m) for m in masks}) != 1:
            raise ValueError(f"contact masks differ in length: {[len(m) for m in masks]}")
        for name, mask in zip(CONTACT_POINTS, masks):
            object.__setattr__(self, name, mask)

    @classmethod
    def from_array(cls, array: np.ndarray) -> Contacts:
        """Contacts from one bool array.

        Parameters
        ----------
        array : array_like, shape (F, 4)
            Columns in :data:`CONTACT_POINTS` order.

        Returns
        -------
        Contacts
        """
        array = np.asarray(array, dtype=bool)
        if array.ndim != 2 or array.shape[1] != len(CONTACT_POINTS):
            raise ValueError(f"contacts array must be shaped (F, 4), got {array.shape}")
        return cls(*array.T)

    @classmethod
    def from_feet(cls, feet: np.ndarray) -> Contacts:
        """Contacts from whole-foot masks: heel and toe alike.

        Parameters
        ----------
        feet : array_like, shape (F, 2)
            Columns :data:`FEET` (left, right).

        Returns
        -------
        Contacts
        """
        feet = np.asarray(feet, dtype=bool)
        if feet.ndim != 2 or feet.shape[1] != len(FEET):
            raise ValueError(f"foot contacts must be shaped (F, 2), got {feet.shape}")
        return cls(feet[:, 0], feet[:, 0], feet[:, 1], feet[:, 1])

    @classmethod
    def none(cls, num_frames: int) -> Contacts:
        """No contact at any frame.

        Parameters
        ----------
        num_frames : int
            ``F``.

        Returns
        -------
        Contacts
        """
        return cls.from_array(np.zeros((num_frames, len(CONTACT_POINTS)), dtype=bool))

    @property
    def num_frames(self) -> int:
        """Number of frames ``F`` of the masks."""
        return len(self.left_heel)

    def __len__(self) -> int:
        return self.num_frames

    @property
    def array(self) -> np.ndarray:
        """All masks as one bool array ``(F, 4)``, columns in :data:`CONTACT_POINTS` order."""
        return np.stack([getattr(self, name) for name in CONTACT_POINTS], axis=1)

    def point(self, name: str) -> np.ndarray:
        """The mask of a contact point or of a whole foot.

        Parameters
        ----------
        name : str
            One of :data:`CONTACT_POINTS`, or ``left``/``right`` for a whole foot (heel or toe).

        Returns
        -------
        numpy.ndarray, shape (F,)
            Bool mask.

        Raises
        ------
        KeyError
            Naming the point and the names expected.
        """
        if name in FEET:
            return getattr(self, name)
        if name not in CONTACT_POINTS:
            raise KeyError(f"no contact point {name!r}: expected one of {', '.join(CONTACT_POINTS + FEET)}")
        return getattr(self, name)

    @property
    def left(self) -> np.ndarray:
        """Frames where the left foot touches the ground (heel or toe), ``(F,)``."""
        return self.left_heel | self.left_toe

    @property
    def right(self) -> np.ndarray:
        """Frames where the right foot touches the ground (heel or toe), ``(F,)``."""
        return self.right_heel | self.right_toe

    @property
    def feet(self) -> np.ndarray:
        """Whole-foot contacts ``(F, 2)``, columns :data:`FEET`: the foot touches the ground (heel or toe)."""
        return np.stack((self.left, self.right), axis=1)

    def foot(self, side: int | str) -> np.ndarray:
        """The contacts of one foot (heel or toe).

        Parameters
        ----------
        side : int or str
            0 or ``"left"``, 1 or ``"right"``.

        Returns
        -------
        numpy.ndarray, shape (F,)
            Bool mask.
        """
        return self.feet[:, side if isinstance(side, (int, np.integer)) else FEET.index(side)]

    def foot_points(self, side: int) -> np.ndarray:
        """The heel and toe contacts of one foot.

        Parameters
        ----------
        side : int
            0 left, 1 right.

        Returns
        -------
        numpy.ndarray, shape (F, 2)
            Bool columns heel, toe.
        """
        return self.array[:, 2 * side : 2 * side + 2]

    def __or__(self, other: Contacts) -> Contacts:
        """The contacts of either (frame by frame, point by point)."""
        return Contacts.from_array(self.array | other.array)

    @property
    def double_support(self) -> np.ndarray:
        """Frames where both feet touch the ground, ``(F,)``."""
        return self.left & self.right

    @property
    def flight(self) -> np.ndarray:
        """Frames where no foot touches the ground, ``(F,)``."""
        return ~(self.left | self.right)

    def __getitem__(self, frames) -> Contacts:
        """The contacts at a slice or an index array of frames."""
        return Contacts.from_array(self.array[frames])

    def intervals(self) -> dict[str, list[tuple[int, int]]]:
        """The contact intervals of the four points.

        Returns
        -------
        dict
            ``{point: [(start, stop), ...]}`` for the points of :data:`CONTACT_POINTS`, ``stop`` excluded.
        """
        return {name: intervals(getattr(self, name)) for name in CONTACT_POINTS}

    def as_dict(self) -> dict:
        """The JSON form of the contact file format (:mod:`segue.io.contact_files`).

        Returns
        -------
        dict
            ``{"frames": F, point: [[start, stop], ...], ...}``.
        """
        result: dict = {"frames": self.num_frames}
        result.update({name: [list(i) for i in spans] for name, spans in self.intervals().items()})
        return result


def expect_contacts(value: object, num_frames: int | None = None, name: str = "contacts") -> Contacts | None:
    """``value`` when it is None or :class:`~segue.model.contacts.Contacts` (of ``num_frames`` frames when
    given), else TypeError or ValueError naming ``name``."""
    if value is None:
        return None
    expect_instance(value, Contacts, name, "Contacts (segue.detect_contacts finds them) or None")
    if num_frames is not None and value.num_frames != num_frames:
        raise ValueError(f"{name} cover {value.num_frames} frames, the motion has {num_frames}")
    return value
