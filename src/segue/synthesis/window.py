"""The frames of a gap, seam to seam, and what the support feet read of them (:class:`GapWindow`)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..character.bodymap import BodyMap, Limb
from ..character.character import Character
from ..character.limbs import LimbChain
from ..character.scene import Scene
from ..feet.ik import limb_chain
from ..feet.planting import shift_body
from ..feet.settings import ContactSettings, PlantSettings
from ..kinematics.forward import WorldPose
from ..model.motion import Motion
from .settings import Settings, SupportSettings


@dataclass(frozen=True, eq=False)
class GapWindow:
    """The frames ``A..B`` of a gap (seams included) and what every step of the support feet reads of them.

    Attributes
    ----------
    motion : Motion
        The window, ``N`` frames from seam ``A`` to seam ``B``.
    start : int
        The frame of the whole motion that seam ``A`` is.
    character : Character
        Its character (with a body map).
    pose : WorldPose
        The window's forward kinematics ``(N, ·)``.
    reach : ndarray, shape (N, 2)
        How far from the hip a detected plant's pose may lie (file units), per foot (left, right):
        :attr:`SupportSettings.plant_reach` of the leg's length, or the source's own ankle distance if larger.
    arriving : float
        How much farther the pose of a plant reaching the last seam may lie (:attr:`SupportSettings.plant_shift`,
        file units): the body arrives at it.
    blend_frames : int
        Frames over which the legs' corrections fade in and out.
    planting : PlantSettings
        How the legs are solved (:func:`segue.feet.planting.plant_feet`).
    contacts : ContactSettings or None
        How the new frames' foot clearances are measured for the swing clocks of released plants
        (:attr:`SupportSettings.release_in_air`); None: plants fade over the blend in plain time.
    chains : tuple of LimbChain or None
        The left and the right leg, their hinge axes and swivel references estimated on the known frames around
        the gap (:meth:`of`), so that the legs are solved about the sources' knee hinges; None: estimated on the
        window at each solve.
    """

    motion: Motion
    start: int
    character: Character
    pose: WorldPose
    reach: np.ndarray
    arriving: float
    blend_frames: int
    planting: PlantSettings = PlantSettings()
    contacts: ContactSettings | None = None
    chains: tuple[LimbChain, LimbChain] | None = None

    @classmethod
    def of(cls, motion: Motion, start: int, end: int, character: Character, settings: Settings,
           context: tuple[int, int] | None = None) -> GapWindow:
        """The window of seams ``start`` and ``end`` of ``motion``.

        The legs' hinge axes are estimated on the known frames of ``context`` (the seams and the frames outside
        the gap), never on the window alone: a window's knees may be nearly straight or, where a blend
        overshoots, bent backwards (an idle's straight legs blended into a walk's stride), and the hinge the
        window gives then points anywhere, even the wrong way, so the solver would bend the knee backwards.

        Parameters
        ----------
        motion : Motion
            The motion with the gap filled.
        start, end : int
            The seams ``A`` and ``B``.
        character : Character
            The motion's character (with a body map).
        settings : Settings
            ``support.plant_reach``, ``support.plant_shift``, ``support.release_in_air`` (with ``contacts``) and
            ``planting`` (its ``blend_seconds``: how fast the
            corrections fade).
        context : tuple of int, optional
            Frames ``(lo, hi)`` of ``motion`` (inclusive) around the gap whose known frames (``lo..start`` and
            ``end..hi``) the legs' hinge axes and swivel references are estimated on; None: the window's.

        Returns
        -------
        GapWindow
        """
        window = motion[start : end + 1]
        pose = WorldPose.of(window)
        legs = character.body("support feet").legs
        reach = np.stack([_leg_reach(pose, leg, settings.support) for leg in legs], axis=1)
        chains = None
        if context is not None:
            known = motion[np.r_[context[0] : start + 1, end : context[1] + 1]]
            left, right = (limb_chain(motion.skeleton, leg, known) for leg in legs)
            chains = (left, right)
        return cls(window, start, character, pose, reach, settings.support.plant_shift * character.scene.height,
                   max(1, round(settings.planting.blend_seconds * motion.fps)), settings.planting,
                   settings.contacts if settings.support.release_in_air else None, chains)

    @property
    def count(self) -> int:
        """Frames ``N`` of the window."""
        return self.motion.num_frames

    @property
    def scene(self) -> Scene:
        """The character's scene (up axis, floor, body height)."""
        return self.character.scene

    @property
    def body(self) -> BodyMap:
        """The character's body map."""
        return self.character.body("support feet")

    @property
    def legs(self) -> tuple[Limb, Limb]:
        """The left and the right leg (point indices)."""
        return self.body.legs

    @property
    def hips(self) -> np.ndarray:
        """World positions of the two hips ``(N, 2, 3)``."""
        return self.pose.positions[:, [leg.upper for leg in self.legs]]

    def spliced(self, motion: Motion, solved: Motion) -> Motion:
        """``motion`` with the frames strictly inside this gap taken from ``solved`` (the window's frames)."""
        rotations = motion.rotations.copy()
        translations = motion.translations.copy()
        end = self.start + self.count - 1
        rotations[self.start + 1 : end] = solved.rotations[1:-1]
        translations[self.start + 1 : end] = solved.translations[1:-1]
        return motion.with_arrays(rotations, translations)

    def shifted(self, offset: np.ndarray) -> GapWindow:
        """This window with the body moved (:func:`segue.feet.planting.shift_body` on the character's mover).

        Parameters
        ----------
        offset : ndarray, shape (N, 3)
            World translation of the body at every frame of the window, file units.

        Returns
        -------
        GapWindow
            The same gap, its motion and pose moved (the legs' reach kept).
        """
        moved = shift_body(self.motion, self.character.mover, offset, self.pose.rotations)
        return replace(self, motion=moved, pose=WorldPose.of(moved))


def _leg_reach(pose: WorldPose, leg: Limb, settings: SupportSettings) -> np.ndarray:
    """How far from the hip a detected plant's pose may lie ``(N,)``: ``plant_reach`` of the leg's length, or the
    source's ankle distance."""
    hip, knee, ankle = pose.positions[:, leg.upper], pose.positions[:, leg.middle], pose.points[:, leg.end]
    length = np.linalg.norm(knee - hip, axis=-1) + np.linalg.norm(ankle - knee, axis=-1)
    return np.maximum(settings.plant_reach * length, np.linalg.norm(ankle - hip, axis=-1))
