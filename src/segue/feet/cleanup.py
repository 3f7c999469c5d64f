"""Footskate cleanup of any clip: every plant holds its foot still on the ground and lets it go in the air (Kovar,
Schreiner, Gleicher 2002; ``docs/contacts.md``)."""

from __future__ import annotations

from ..character.bodymap import BodyMap
from ..character.character import Character, character_of
from ..character.scene import Scene
from ..kinematics.forward import WorldPose
from ..model.contacts import Contacts, expect_contacts
from ..model.motion import Motion, expect_motion
from .detection import detect_contacts, foot_signals
from .ik import JointLimits
from .planting import plant_feet
from .settings import PlantSettings, with_overrides


def cleanup(
    motion: Motion,
    contacts: Contacts | None = None,
    *,
    body: BodyMap | None = None,
    scene: Scene | None = None,
    blend: float | None = None,
    limits: JointLimits | None = None,
    character: Character | None = None,
    settings: PlantSettings | None = None,
) -> Motion:
    """Remove foot skate: every plant of ``contacts`` (detected when left out) holds its foot still where it
    slides, and releases it in the air (:func:`segue.feet.planting.pin_targets`, *Releases* of
    :mod:`segue.feet.planting`).

    Parameters
    ----------
    motion : Motion
        Any clip with two legs in its body map, ``F`` frames.
    contacts : Contacts, optional
        The contacts to enforce (``F`` frames); detected when left out
        (:func:`segue.feet.detection.detect_contacts`, default settings).
    body, scene : BodyMap, Scene, optional
        Its body map and scene, found from ``motion`` when left out (or taken from ``character``).
    blend : float, optional
        Overrides ``settings.blend_seconds``: seconds over which corrections fade in and out at the ends of
        each plant.
    limits : JointLimits, optional
        Joint limits for the leg solver.
    character : Character, optional
        The character of ``motion``'s skeleton, instead of ``body`` and ``scene``.
    settings : PlantSettings, optional
        Planting settings (default :class:`segue.feet.settings.PlantSettings`).

    Returns
    -------
    Motion
        The motion with the same skeleton and channel layout; see :func:`segue.feet.planting.plant_feet`.
        Exported as ``segue.cleanup``.
    """
    expect_contacts(contacts, expect_motion(motion).num_frames)
    character = character_of(motion, character, body, scene)
    settings = with_overrides(PlantSettings, settings, blend_seconds=blend)
    pose = WorldPose.of(motion)
    signals = foot_signals(motion, character=character, pose=pose)
    if contacts is None:
        contacts = detect_contacts(motion, character=character, signals=signals)
    frames = int(round(settings.blend_seconds * motion.fps))
    return plant_feet(motion, contacts, character=character, pose=pose, signals=signals, blend_frames=frames,
                      limits=limits, settings=settings).motion
