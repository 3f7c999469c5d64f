"""The character: everything segue finds once about a skeleton and keeps — the model next to the per-motion data.

As pinocchio splits an unchanging ``Model`` from the ``Data`` each call computes, segue builds a
:class:`Character` once per skeleton (its body map, its scene, its segment masses, its degrees of freedom, its
leg chains) and passes it to every solver, which computes per-motion arrays (:class:`segue.kinematics.WorldPose`)
from it. Nothing below the public API infers a body map or a scene from a motion again.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from dataclasses import dataclass, field, replace
from functools import cached_property, lru_cache
from typing import TypeVar
from weakref import WeakKeyDictionary

import numpy as np

from ..kinematics.com import BodyModel
from ..kinematics.dofs import EulerDofs, euler_dofs
from ..model.checks import expect_instance
from ..model.motion import Motion, expect_motion
from ..kinematics.forward import WorldPose
from ..model.skeleton import Skeleton
from .bodymap import BodyMap, BodyMapError, body_root, contact_point_indices, find_body_map
from .limbs import LimbChain, chain_of
from .scene import Scene, infer_scene
from .segments import body_model
from .settings import SoleSettings
from .sole import SoleModel, fit_soles

_T = TypeVar("_T")


@dataclass(frozen=True, eq=False)
class Character:
    """A skeleton with what segue knows about the body it carries.

    What is found about one clip of the skeleton (its facing, its heading track, its contacts: whole-clip
    analyses that transitions read a few frames of) is kept with the character while the clip lives
    (:meth:`clip_analysis`), so that transitions between the same clips do not compute it again. A clip is a
    value: its arrays are not written to in place once it has been analysed.

    Attributes
    ----------
    skeleton : Skeleton
        The joint hierarchy, ``J`` joints.
    body_map : BodyMap or None
        Its limbs, spine and head (:func:`segue.character.bodymap.find_body_map`), or None for a skeleton that
        is not a human body (no legs found).
    scene : Scene
        Up axis, floor, body height and units (:func:`segue.character.scene.infer_scene`).
    reference : numpy.ndarray, shape (J, 3)
        Local joint translations of the reference pose, file units: the median over the frames of the motion
        the character was found in. The segment masses are placed on it.
    sole : SoleModel or None
        The soles of the feet (:mod:`segue.character.sole`), fitted on the motion the character was found in;
        None without a body map or where a foot has no toe point to orient its sole by.
    """

    skeleton: Skeleton
    body_map: BodyMap | None
    scene: Scene
    reference: np.ndarray
    sole: SoleModel | None = None
    _analyses: WeakKeyDictionary = field(default_factory=WeakKeyDictionary, init=False, repr=False)

    @classmethod
    def of(
        cls,
        motion: Motion,
        *,
        body_map: BodyMap | None = None,
        scene: Scene | None = None,
        mapping=None,
        sole: SoleSettings = SoleSettings(),
    ) -> Character:
        """The character of a motion's skeleton, its scene inferred from the motion unless given, its soles
        fitted on the motion.

        Parameters
        ----------
        motion : Motion
            A clip of the skeleton (its frames give the scene and the reference pose).
        body_map : BodyMap, optional
            The body map, found from the names (and ``mapping``) when None; a skeleton without one gives
            ``body_map=None``.
        scene : Scene, optional
            The scene, inferred from ``motion`` when None.
        mapping : dict or path-like, optional
            A mapping file or dict for :func:`segue.character.bodymap.find_body_map`.
        sole : SoleSettings
            The soles' proportions (:func:`segue.character.sole.fit_soles`).

        Returns
        -------
        Character
        """
        if body_map is None:
            try:
                body_map = find_body_map(motion.skeleton, mapping)
            except BodyMapError:
                if mapping is not None:
                    raise
                body_map = None
        scene = infer_scene(motion, body_map) if scene is None else scene
        return cls(motion.skeleton, body_map, scene, np.median(motion.translations, axis=0),
                   _fitted_soles(motion, body_map, scene, sole))

    def soles(self, what: str) -> SoleModel:
        """The sole model, for a job that needs one.

        Parameters
        ----------
        what : str
            The job, for the message (e.g. ``"support polygons"``).

        Returns
        -------
        SoleModel

        Raises
        ------
        ValueError
            Saying that ``what`` needs the soles, when the character has none.
        """
        if self.sole is None:
            raise ValueError(f"{what} need(s) the soles of the feet: a body map whose legs have toe points ahead of "
                             "the ankles")
        return self.sole

    def __getstate__(self) -> dict:
        """What a pickle keeps: everything but the clips' analyses (kept by the clips' identity, which another
        process does not share)."""
        return {name: value for name, value in self.__dict__.items() if name != "_analyses"}

    def __setstate__(self, state: dict) -> None:
        """A character from a pickle, with no clip analysed yet."""
        self.__dict__.update(state, _analyses=WeakKeyDictionary())

    def clip_analysis(self, motion: Motion, key: Hashable, compute: Callable[[], _T]) -> _T:
        """What ``compute()`` finds about one clip, computed once per clip and ``key`` while ``motion`` lives.

        Parameters
        ----------
        motion : Motion
            A clip of :attr:`skeleton` (kept by identity, not by value: its arrays must not change in place).
        key : hashable
            What is computed, with every value it depends on besides the clip and this character (settings).
        compute : callable
            Computes it (called at most once per clip and key).

        Returns
        -------
        The value, the same object at every call.
        """
        found = self._analyses.setdefault(motion, {})
        if key not in found:
            found[key] = compute()
        return found[key]

    def scene_of(self, motion: Motion, **facts) -> Scene:
        """The scene of another clip of this skeleton (its own floor and facing), found with this body map.

        Parameters
        ----------
        motion : Motion
            A clip of :attr:`skeleton`.
        **facts
            Facts to give instead of inferring them: ``up``, ``height``, ``unit``, ``floor``, ``sample``
            (:func:`segue.character.scene.infer_scene`).

        Returns
        -------
        Scene
            The clip's up axis, floor, body height, units and facing.
        """
        return infer_scene(motion, self.body_map, **facts)

    def with_scene(self, scene: Scene) -> Character:
        """The same character in another scene (e.g. a clip's own floor).

        Parameters
        ----------
        scene : Scene
            The scene.

        Returns
        -------
        Character
        """
        return replace(self, scene=scene)

    @property
    def height(self) -> float:
        """Body height ``H`` in file units: the unit of every threshold."""
        return self.scene.height

    def body(self, what: str) -> BodyMap:
        """The body map, for a job that needs one.

        Parameters
        ----------
        what : str
            The job, for the message (e.g. ``"support feet"``).

        Returns
        -------
        BodyMap

        Raises
        ------
        ValueError
            Saying that ``what`` needs a body map, when the skeleton has none.
        """
        if self.body_map is None:
            raise ValueError(f"{what} need(s) a body map (legs and spine) of the skeleton")
        return self.body_map

    @cached_property
    def mover(self) -> int | None:
        """The joint whose translation moves the body (:func:`segue.character.bodymap.body_root`), None without
        a body map or where no joint above the pelvis has position channels."""
        return None if self.body_map is None else body_root(self.skeleton, self.body_map)

    @cached_property
    def dofs(self) -> EulerDofs:
        """The Euler channels of every joint and the translation of :attr:`mover` (else the first root)."""
        return euler_dofs(self.skeleton, self.mover)

    @cached_property
    def legs(self) -> tuple[LimbChain, LimbChain]:
        """The left and the right leg as limb chains (hinge and swivel reference estimated at each solve)."""
        left, right = self.body("legs").legs
        return chain_of(self.skeleton, left), chain_of(self.skeleton, right)

    @cached_property
    def contact_points(self) -> list[int]:
        """The point indices of the four contact points, in :data:`segue.model.contacts.CONTACT_POINTS` order."""
        return contact_point_indices(self.body("foot contacts"))

    def segments(self, sex: str = "male", mass: float = 1.0) -> BodyModel:
        """de Leva's segment masses placed on the reference pose (:func:`segue.character.segments.body_model`).

        Parameters
        ----------
        sex : {'male', 'female'}
            The table used.
        mass : float
            Total body mass, kilograms (1 gives fractions).

        Returns
        -------
        BodyModel
        """
        return _segments(self, sex, mass)


def character_of(
    motion: Motion,
    character: Character | None = None,
    body_map: BodyMap | None = None,
    scene: Scene | None = None,
) -> Character:
    """The character a public entry point works with, built once at its door.

    Parameters
    ----------
    motion : Motion
        The clip the entry point was given.
    character : Character, optional
        The caller's character of ``motion``'s skeleton; ``body_map`` and ``scene``, when given too, replace
        its own.
    body_map : BodyMap, optional
        The body map; without one (and without ``character``) it is found from the joint names of
        ``motion``'s skeleton (:func:`segue.character.bodymap.find_body_map`).
    scene : Scene, optional
        The scene; without one (and without ``character``) it is inferred from ``motion``.

    Returns
    -------
    Character
        The character, with a body map.

    Raises
    ------
    BodyMapError
        When no body map is given and ``motion``'s skeleton has none.
    """
    expect_motion(motion)
    expect_instance(character, (Character, type(None)), "character", "a Character (Character.of(motion)) or None")
    expect_instance(body_map, (BodyMap, type(None)), "body", "a BodyMap (find_body_map(motion)) or None")
    expect_instance(scene, (Scene, type(None)), "scene", "a Scene (infer_scene(motion)) or None")
    if character is not None:
        if body_map is not None:
            character = replace(character, body_map=body_map)
        return character if scene is None else character.with_scene(scene)
    body_map = find_body_map(motion.skeleton) if body_map is None else body_map
    return Character.of(motion, body_map=body_map, scene=scene)


def _fitted_soles(motion: Motion, body_map: BodyMap | None, scene: Scene, settings: SoleSettings) -> SoleModel | None:
    """The soles fitted on up to ``settings.frames`` evenly spaced frames of ``motion``; None without a body map
    or where a foot cannot be oriented."""
    if body_map is None:
        return None
    frames = np.unique(np.linspace(0, motion.num_frames - 1, min(settings.frames, motion.num_frames)).astype(int))
    try:
        return fit_soles(motion.skeleton, body_map, scene, WorldPose.of(motion[frames]), settings)
    except ValueError:
        return None


@lru_cache(maxsize=64)
def _segments(character: Character, sex: str, mass: float) -> BodyModel:
    return body_model(character.skeleton, character.body("the body model"), height=character.height, sex=sex,
                      mass=mass, translations=character.reference)
