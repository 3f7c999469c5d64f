"""Motion matching for in-betweening and transitions: fill a gap with real segments of motion from a library.

Method ``match`` of :mod:`segue.synthesis.transition`. Instead of inventing the frames between two seams, take them
from motion that was really captured: search a *library* of clips of the same skeleton for the segments that
best continue the context before the gap and arrive at the target after it (motion graphs, Kovar, Gleicher,
Pighin 2002; motion matching, Holden et al. 2020), stretch each to the gap's length, warp it so that it meets
both seams exactly (motion warping, Witkin & Popović 1995), blend the nearest few, and hold the support feet
with the limb IK. The names in ``code`` below (``guard``, ``stretch``, ``limit``, …) are the fields of
:class:`segue.synthesis.settings.MatchSettings`.

Library (:class:`MotionLibrary`)
--------------------------------
By default the library is the clip itself outside its gaps and a guard of ``guard`` seconds around each gap
(in-betweening reads nothing inside a gap: the clip is cut into the pieces outside the gaps and guards before
anything is computed), plus any clips of the same skeleton the caller passes; in a transition it is the two
clips. Every clip is brought onto the query's skeleton and frame rate. Per frame the library holds, in the
frame's own *heading frame* (origin on the ground under the body's root, first ground axis along its facing,
so that nothing depends on where the body is or which way it faces) and in body heights: the positions of the
joints and of the feet's end points; their one-sided velocities, backwards (as the context before a gap sees
them) and forwards (as the frames after a target do), each followed by the heading's rate (which way the body
turns: few points move when it turns on the spot); and the joints' orientations as the first two columns of
their rotation matrices (a Euclidean form: a twisted forearm moves no point, and LaFAN1's L2Q counts it).
Also the root's ground position and heading.

Search (:func:`search`)
-----------------------
For a gap of ``n`` new frames between seams ``A`` and ``B``, a candidate is a library frame ``s`` standing for
``A`` and a length ``m`` in ``n · stretch`` (``[0.8, 1.25]``): frames ``s .. e = s + m + 1`` will be
stretched to ``n + 2``. Its cost is the root mean square of these terms, each a squared length in body
heights:

* the poses at ``s`` and ``e`` against ``A``'s and ``B``'s: weighted mean squared point distances, the four
  foot points weighing ``foot_weight`` joints each (they decide the phase of the steps);
* the orientations at ``s`` and ``e``: mean squared axis differences times ``twist_lever``²;
* the velocities at ``s`` (backwards) and ``e`` (forwards) against the seams', times ``velocity_time``,
  a library velocity scaled by the stretch ``(m + 1) / (n + 1)``; a seam with one known frame (LaFAN1's lone
  target) has no velocity and drops its term;
* the root's ground travel from ``s`` to ``e`` in ``s``'s heading frame against that from ``A`` to ``B`` in
  ``A``'s;
* the heading change, times ``turn_lever``. The seams give it modulo a full turn and bodies do spin
  further within a second (Bandai's dances): the distance is to the nearest full-turn branch, each full turn
  beyond the shorter way costing as much as a ``spin`` error, so that a segment turning 190° one way is
  not taken for a turn of 170° the other way unless everything else points to it.

Every term of every candidate comes from per-frame arrays by index arithmetic and one matrix-vector product
per feature kind (``|x − q|² = |x|² − 2 x·q + |q|²``, the norms stored): one array operation over all start
frames and lengths of the library (or over the candidates a large library's index picks, below), no loop over
frames. A candidate must lie
inside one run of allowed frames of one clip with the frames its velocities need. The ``neighbours``
cheapest candidates whose starts lie ``n / 4`` frames apart and that turn the same number of full turns as the
best are kept.

Search of a large library (:func:`indexed_search`)
--------------------------------------------------
A library of ``exhaustive_frames`` frames or more is searched through its frame index
(:class:`segue.synthesis.frame_index.FrameIndex`: a k-d tree over the leading principal axes of the pose and
orientation features, its distances lower bounds of theirs). Two of the cost's terms depend on the start frame
only (its pose and orientations against ``A``'s: ``S(s)``) and two on the end frame only (``E(e)``, against
``B``'s); the others are never negative. The candidates examined are every length starting at the ``k``
frames nearest ``A`` in the index and every length ending at the ``k`` nearest ``B``; any other candidate has
``S(s) ≥ β_A`` and ``E(e) ≥ β_B`` (the bounds the index gives with them), so its cost is at least
``(β_A + β_B) / N`` over the ``N`` terms. Where every candidate the choice below depends on (the cheapest
ones, up to the last one chosen) is cheaper than that, the result is the exhaustive search's, proven (up to
the order of candidates of equal cost); else ``k`` grows fourfold, from ``index_frames`` to at most
``index_frames_max``, where the search keeps the best of what it examined. The work grows with ``k`` and the
lengths searched, not with the library (``docs/benchmarks.md``: time per gap on libraries of 10⁴ to 10⁶ frames,
and how often the result is the exhaustive one's).

Fallback
--------
The gap is filled by :data:`FALLBACK` (segue's default before matching), and the reason reported
(:class:`GapFill`, and a :class:`MatchFallback` warning), where it lasts less than ``shortest`` seconds (no room
for a step: what the seams' velocities predict is better), where no clip holds a long enough segment, where the
best segment's poses lie farther than ``limit`` from the seams' (root mean square of the weighted
point distances at both ends, body heights), or where its root travels farther than ``travel_limit`` off
the seams' travel (a segment bent that far would glide).

Warping (:func:`warp`, all candidates at once)
-----------------------------------------------
Each segment is resampled to ``n + 2`` frames (:func:`segue.model.motion.resample`: local slerp and lerp), then:

1. **Placed and bent.** The joint that carries the body (the deepest joint with position channels from the
   skeleton's root to the pelvis) is moved in the world: turned about the up axis and shifted on the ground so
   that the root's ground position and heading equal ``A``'s at the first frame. The heading error left at
   the last frame is spread over the gap by ``w = smootherstep(s)`` (``s = k / (n + 1)``) and the ground steps
   turned with it (the path bends rather than the body spinning on the spot); the ground position error left
   at the end is added with the same ``w``. ``w`` has zero slope at both ends: the seams keep the segment's
   own velocities.
2. **Displaced.** Every remaining difference at the seams is an offset: local rotations in the quaternion
   tangent space ``δ = log(q_seg⁻¹ q_seam)`` and translations for every joint, and the carrier's world
   rotation and position. Each fades over the gap with ``1 − smootherstep(s / ρ)`` from ``A`` and
   ``1 − smootherstep((1 − s) / ρ)`` from ``B`` (``ρ``: ``offset_time`` seconds as a share of the gap, all
   of it on shorter gaps); the joints above the carrier (a root that stays at the origin) hold the seams'
   values over the whole gap. The velocity differences at the seams decay within
   :attr:`segue.synthesis.settings.BlendSettings.blend_time` by Bollo's quintic, as in ``inertialize``; the
   segment's own velocity at a seam is measured from the library frames around it the same way as the seam's
   (the two one-sided estimates of a real motion differ by its acceleration). A rotation is ``q_seg · exp(δ_value) ·
   exp(δ_velocity)``: where the value offset's slope is zero (at the seams) the velocity offset adds its rate
   to the body angular velocity of ``q_seg · exp(δ_value)``, the segment's turned by ``exp(−δ_value)``, so the
   seam velocities are met exactly. Where a seam's velocity is unknown the segment keeps its own.
3. The carrier's local transform is its world transform in its parent's frame.

Blend and support feet
----------------------
The warped segments are averaged, weighted by their costs to the power ``-sharpness`` (rotations aligned to one
hemisphere and normalised): each meets both seams with their velocities, so the average does too. Under
uncertainty a single plausible segment scores about √2 times worse than the conditional mean on L2 metrics;
the blend of near neighbours, which agree on the phase of their steps, approaches it and keeps the steps
(``docs/evaluation.md`` shows one segment, the nearest segment unwarped, and the blend). The support feet are
then held by :func:`segue.synthesis.support.hold_gap_support` as for every method, with the segments' own
contacts
(detected on their library clips, stretched as their frames are and weighed as in the blend:
:attr:`GapFill.feet`).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from ..character.bodymap import BodyMapError, find_body_map
from ..character.character import Character
from ..character.scene import Scene, infer_scene
from ..feet.detection import detect_contacts
from ..feet.planting import offset_decay, smootherstep
from ..feet.settings import ContactSettings
from ..kinematics.forward import WorldPose, forward_kinematics
from ..model.intervals import intervals
from ..model.motion import Motion, resample
from ..model.rotation import (
    quat_conj,
    quat_from_rotvec,
    quat_mean,
    quat_mul,
    quat_normalize,
    quat_rotate,
    quat_to_matrix,
    quat_to_rotvec,
)
from ..model.skeleton import Skeleton
from .carried import CarriedContacts
from .checks import check_gaps, on_skeleton
from .frame_index import FrameIndex
from .placement import SAME_RATE, Facing, Momentum, find_facing, root_of, yaw
from .seams import Frames, Side, fill_gap, known_frames
from .settings import MatchSettings, Settings

#: the method a gap falls back to.
FALLBACK = "inertialize"


class MatchFallback(UserWarning):
    """A gap was filled by :data:`FALLBACK` because no library segment matched it well enough."""


def _seam_velocity(x0: np.ndarray, x1: np.ndarray, x2: np.ndarray | None, direction: int, fps: float):
    """Velocity forward in time at a seam from the seam value ``x0`` and the next ones away from it ``x1``,
    ``x2`` (second order; first order without ``x2``); ``direction`` -1 going back in time, +1 forward."""
    step = (1.5 * (x0 - x1) - 0.5 * (x1 - x2)) if x2 is not None else x0 - x1
    return -direction * step * fps


@dataclass(frozen=True, eq=False)
class _Conventions:
    """How features are made: the character (skeleton, body map or None without legs, scene), its facing, the
    frame rate, the compared points and their weights, and the settings that weigh the terms."""

    character: Character
    facing: Facing
    fps: float
    points: np.ndarray
    weights: np.ndarray
    settings: MatchSettings

    @classmethod
    def of(cls, character: Character, facing: Facing, fps: float, settings: MatchSettings) -> _Conventions:
        body = character.body_map
        joints = character.skeleton.num_joints
        feet = [] if body is None else [p for leg in body.legs for p in (leg.end, leg.tip) if p is not None]
        points = np.array(sorted(set(range(joints)) | set(feet)), dtype=np.intp)
        weights = np.ones(len(points))
        weights[np.isin(points, feet)] = settings.foot_weight
        return cls(character, facing, float(fps), points, weights / weights.sum(), settings)

    @property
    def skeleton(self) -> Skeleton:
        """The query's skeleton."""
        return self.character.skeleton

    @property
    def scene(self) -> Scene:
        """The scene lengths are measured in."""
        return self.character.scene

    def prepared(self, clip: Motion) -> Motion:
        """``clip`` on the query's skeleton (:func:`segue.synthesis.checks.on_skeleton`) and frame rate
        (resampled where it differs)."""
        clip = on_skeleton(self.skeleton, clip)
        return resample(clip, self.fps) if abs(clip.fps - self.fps) > SAME_RATE * self.fps else clip

    def frames(self, rotations: np.ndarray, translations: np.ndarray):
        """Per frame of ``(F, J, ·)`` arrays: the compared points in world space ``(F, P, 3)``, the heading
        ``(F,)`` (unwrapped), the root's ground point ``(F, 3)`` (up component zero), file units, and the
        joints' world rotations in the heading frame as the first two columns of their matrices ``(F, J, 6)``
        (a Euclidean form of the orientations: twists move no point)."""
        world = WorldPose.compute(self.skeleton, rotations, translations)
        heading = self.facing.pose_headings(world.rotations)
        points, root, axes = self.placed(world, heading)
        return points, heading, root, axes

    def placed(self, world: WorldPose, heading: np.ndarray):
        """Of the forward kinematics ``world`` of ``F`` frames and their headings ``(F,)``: the compared points
        ``(F, P, 3)``, the root's ground point ``(F, 3)`` and the orientations ``(F, J, 6)`` of
        :meth:`frames`."""
        turned = quat_mul(yaw(-heading, self.scene)[:, None], world.rotations)
        axes = quat_to_matrix(turned)[..., :2].reshape(len(heading), -1, 6)
        return world.points[:, self.points], self.scene.horizontal(world.positions[:, self.facing.joint]), axes

    def scaled(self, pose: np.ndarray, velocity: np.ndarray | None, axes: np.ndarray,
               turn_rate: np.ndarray | None = None):
        """Feature vectors whose squared Euclidean distances are the search's terms: heading-frame points
        ``(F, P, 3)`` times the square roots of their weights; their velocities ``(F, P, 3)`` also times
        ``velocity_time``, followed by the heading's rate ``(F,)`` (radians / s) times ``velocity_time`` and
        ``turn_lever`` (which way the body turns: few points move when it turns on the spot); orientations
        ``(F, J, 6)`` times ``twist_lever`` / √J; flattened per frame (:class:`MatchSettings`)."""
        settings = self.settings
        root = np.sqrt(self.weights)[:, None]
        if velocity is not None:
            velocity = self.scaled_velocity(velocity, turn_rate)
        return _flat(pose * root), velocity, _flat(axes * (settings.twist_lever / np.sqrt(axes.shape[1])))

    def scaled_velocity(self, velocity: np.ndarray, turn_rate: np.ndarray) -> np.ndarray:
        """The velocity features ``(F, 3P + 1)`` of :meth:`scaled` alone."""
        settings = self.settings
        root = np.sqrt(self.weights)[:, None]
        return np.concatenate((_flat(velocity * (settings.velocity_time * root)),
                               (settings.velocity_time * settings.turn_lever * turn_rate)[:, None]), axis=1)

    def local(self, vectors: np.ndarray, heading: np.ndarray) -> np.ndarray:
        """World vectors ``(F, P, 3)`` in the heading frames ``(F,)``, in body heights."""
        return quat_rotate(yaw(-heading, self.scene)[:, None], vectors) / self.scene.height

    def ground(self, points: np.ndarray) -> np.ndarray:
        """Ground coordinates ``(..., 2)`` in body heights."""
        return self.scene.ground(points) / self.scene.height


def _library_character(skeleton: Skeleton, scene: Scene) -> Character:
    """The character of a library built without one: the skeleton's body map (None without legs) in
    ``scene``."""
    try:
        body_map = find_body_map(skeleton)
    except BodyMapError:  # no legs: every joint weighs the same
        body_map = None
    return Character(skeleton, body_map, scene, skeleton.offsets)


def _flat(array: np.ndarray) -> np.ndarray:
    return array.reshape(len(array), -1)


@dataclass(frozen=True, eq=False)
class MotionLibrary:
    """Clips of one skeleton and frame rate, joined, with the per-frame features of the search.

    Build one with :meth:`build`; :meth:`excluding` leaves frames out (cheaply: the features are shared). ``T``
    frames in all, ``P`` compared points; lengths in body heights of the query's scene.

    Attributes
    ----------
    conventions : _Conventions
        Character (skeleton, body map, scene), facing, frame rate, compared points and feature weights the
        features were made with.
    names : tuple of str
        A name per clip.
    origins : ndarray of int, shape (C,)
        Per clip, the frame of its source its first frame is (pieces of a clip cut around gaps).
    bounds : ndarray of int, shape (C + 1,)
        First frame of each clip in the joined arrays, then ``T``.
    rotations, translations : ndarray, shape (T, J, 4) and (T, J, 3)
        Local arrays on the query's skeleton.
    pose : ndarray, shape (T, 3P)
        Points in each frame's heading frame, weighted and flattened (:meth:`_Conventions.scaled`).
    behind, ahead : ndarray, shape (T, 3P + 1)
        Their one-sided velocities (body heights / s) from the frame and the two before / after it, in its
        heading frame, weighted, then the heading's rate (zero where a clip lacks those frames).
    axes : ndarray, shape (T, 6J)
        The joints' orientations in the heading frame, weighted (:meth:`_Conventions.frames`).
    norms : ndarray, shape (T, 4)
        Squared norms of ``pose``, ``behind``, ``ahead`` and ``axes`` per frame.
    ground : ndarray, shape (T, 2)
        The root's ground position (body heights).
    heading : ndarray, shape (T,)
        Its heading (radians, unwrapped).
    allowed : ndarray of bool, shape (T,)
        Frames a segment may use.
    feet : ndarray of bool, shape (T, 2)
        Whether the left and the right foot is in contact (heel or toe), detected on each clip
        (:func:`segue.feet.detection.detect_contacts`; never without a body map).
    indexes : dict of int to FrameIndex
        The frame indexes made so far, by their dimensions (:meth:`frame_index`).
    """

    conventions: _Conventions
    names: tuple[str, ...]
    origins: np.ndarray
    bounds: np.ndarray
    rotations: np.ndarray
    translations: np.ndarray
    pose: np.ndarray
    behind: np.ndarray
    ahead: np.ndarray
    axes: np.ndarray
    norms: np.ndarray
    ground: np.ndarray
    heading: np.ndarray
    allowed: np.ndarray
    feet: np.ndarray
    indexes: dict = field(default_factory=dict)

    @classmethod
    def build(
        cls,
        clips: Sequence[Motion],
        *,
        skeleton: Skeleton | None = None,
        fps: float | None = None,
        facing: Facing | None = None,
        scene: Scene | None = None,
        names: Sequence[str] | None = None,
        origins: Sequence[int] | None = None,
        character: Character | None = None,
        settings: MatchSettings = MatchSettings(),
        contacts: ContactSettings = ContactSettings(),
    ) -> MotionLibrary:
        """A library of clips with the features of the search.

        Parameters
        ----------
        clips : sequence of Motion
            Clips of the skeleton (clips of another skeleton raise ValueError,
            :func:`segue.synthesis.checks.on_skeleton`); clips of another frame rate are resampled.
        skeleton : Skeleton, optional
            The query's skeleton (default: the character's, else the first clip's).
        fps : float, optional
            The query's frame rate (default: the first clip's).
        facing : Facing, optional
            The facing the features are made with (default: found on the first clip).
        scene : Scene, optional
            The scene lengths are measured in (default: the character's, else inferred from the first clip).
        names : sequence of str, optional
            A name per clip (default: its source file).
        origins : sequence of int, optional
            Per clip, the frame of its source its first frame is (pieces of a clip cut around gaps).
        character : Character, optional
            The query's character (its skeleton, body map and scene), instead of ``skeleton`` and ``scene``.
        settings : MatchSettings
            The weights of the features (``foot_weight``, ``velocity_time``, ``turn_lever``, ``twist_lever``).
        contacts : ContactSettings
            How the clips' foot contacts are detected.

        Returns
        -------
        MotionLibrary
        """
        if not clips and (character is None and (skeleton is None or scene is None) or fps is None or facing is None):
            raise ValueError("an empty motion library needs its skeleton, fps, facing and scene")
        first = clips[0] if clips else None
        if character is None:
            character = _library_character(skeleton or first.skeleton, scene or infer_scene(first))
        fps = float(fps or first.fps)
        facing = facing or find_facing(first, Character.of(first, scene=character.scene))
        conventions = _Conventions.of(character, facing, fps, settings)
        names = tuple(names) if names is not None else tuple(c.source or f"clip {k}" for k, c in enumerate(clips))
        prepared = [conventions.prepared(clip) for clip in clips]
        bounds = np.concatenate(([0], np.cumsum([clip.num_frames for clip in prepared]))).astype(np.intp)
        joints, width = character.skeleton.num_joints, 3 * len(conventions.points)
        shapes = {"rotations": (joints, 4), "translations": (joints, 3), "pose": (width,), "behind": (width + 1,),
                  "ahead": (width + 1,), "axes": (6 * joints,), "norms": (4,), "ground": (2,), "heading": (),
                  "feet": (2,)}
        arrays = {name: np.empty((bounds[-1],) + shape, dtype=bool if name == "feet" else float)
                  for name, shape in shapes.items()}
        begin = 0
        while begin < len(prepared):  # chunks of whole clips of at most _CHUNK_FRAMES frames (or one clip)
            stop = begin + 1
            while stop < len(prepared) and bounds[stop + 1] - bounds[begin] <= _CHUNK_FRAMES:
                stop += 1
            chunk = slice(bounds[begin], bounds[stop])
            cls._fill(conventions, prepared[begin:stop], bounds[begin:stop + 1] - bounds[begin],
                      {name: array[chunk] for name, array in arrays.items()}, contacts)
            prepared[begin:stop] = [None] * (stop - begin)  # their frames are in the arrays now
            begin = stop
        origins = np.asarray(origins if origins is not None else np.zeros(len(clips)), dtype=np.intp)
        return cls(conventions, names, origins, bounds, allowed=np.ones(bounds[-1], dtype=bool), **arrays)

    @classmethod
    def restore(cls, skeleton: Skeleton, scene: Scene, facing: Facing, fps: float, settings: MatchSettings,
                names: Sequence[str], origins: np.ndarray, bounds: np.ndarray, arrays) -> MotionLibrary:
        """A library from the parts :meth:`build` made of clips (as a saved library keeps them,
        :mod:`segue.synthesis.library_files`), its conventions made again from the skeleton (its body map found
        again), scene, facing, frame rate and weights.

        Parameters
        ----------
        skeleton, scene, facing, fps, settings
            As :meth:`build` took them (``scene``: the character's).
        names, origins, bounds
            The clips' attributes.
        arrays : mapping of str to ndarray
            The per-frame arrays by attribute name (``rotations``, ``pose``, …, ``feet``).
        """
        conventions = _Conventions.of(_library_character(skeleton, scene), facing, float(fps), settings)
        return cls(conventions, tuple(names), np.asarray(origins, dtype=np.intp), np.asarray(bounds, dtype=np.intp),
                   **{name: np.asarray(arrays[name]) for name in PER_FRAME})

    def alike(self, clips: Sequence[Motion], *, names: Sequence[str] | None = None,
              contacts: ContactSettings = ContactSettings()) -> MotionLibrary:
        """A library of other clips made with this one's conventions (skeleton, frame rate, facing, scene,
        weights): :meth:`join` of the two holds the same arrays as :meth:`build` of all the clips at once.

        Parameters
        ----------
        clips : sequence of Motion
            Clips of the skeleton.
        names : sequence of str, optional
            A name per clip (default: its source file).
        contacts : ContactSettings
            How the clips' foot contacts are detected.
        """
        conventions = self.conventions
        return MotionLibrary.build(clips, character=conventions.character, fps=conventions.fps,
                                   facing=conventions.facing, names=names, settings=conventions.settings,
                                   contacts=contacts)

    @classmethod
    def join(cls, libraries: Sequence[MotionLibrary]) -> MotionLibrary:
        """Libraries made with the same conventions (:meth:`alike`) as one, the clips of each in turn.

        Raises
        ------
        ValueError
            When none is given, or when they differ in skeleton or frame rate.
        """
        if not libraries:
            raise ValueError("no motion libraries to join")
        first = libraries[0].conventions
        for other in libraries[1:]:
            if not other.conventions.skeleton.same_hierarchy(first.skeleton) or other.conventions.fps != first.fps:
                raise ValueError("motion libraries of different skeletons or frame rates cannot be joined")
        starts = np.cumsum([0] + [len(library) for library in libraries])
        bounds = np.concatenate([library.bounds[:-1] + start for library, start in zip(libraries, starts)]
                                + [starts[-1:]]).astype(np.intp)
        arrays = {name: np.concatenate([getattr(library, name) for library in libraries]) for name in PER_FRAME}
        return cls(first, sum((library.names for library in libraries), ()),
                   np.concatenate([library.origins for library in libraries]), bounds, **arrays)

    @staticmethod
    def _fill(conventions: _Conventions, clips: Sequence[Motion], bounds: np.ndarray, out: dict,
              contacts: ContactSettings) -> None:
        """Write the per-frame arrays of consecutive clips (on the conventions' skeleton and rate, their first
        frames ``bounds[:-1]`` in ``out``) into ``out`` (arrays by attribute name, a row per frame): local
        rotations and translations, the features of the search and the foot contacts (class docstring). What
        is computed per frame (forward kinematics, orientations, the heading frames) runs over all the clips at
        once; what spans frames (headings unwrapped, velocities, contacts) runs per clip, within it."""
        fps, rotations, translations = conventions.fps, out["rotations"], out["translations"]
        for clip, start, stop in zip(clips, bounds[:-1], bounds[1:]):
            rotations[start:stop], translations[start:stop] = clip.rotations, clip.translations
        world = WorldPose.compute(conventions.skeleton, rotations, translations)
        heading = out["heading"]
        for start, stop in zip(bounds[:-1], bounds[1:]):
            heading[start:stop] = conventions.facing.pose_headings(world.rotations[start:stop])
        points, root, axes = conventions.placed(world, heading)
        behind, ahead = np.zeros(points.shape), np.zeros(points.shape)
        behind_rate, ahead_rate = np.zeros(len(points)), np.zeros(len(points))
        if len(points) >= 3:
            behind[2:] = _seam_velocity(points[2:], points[1:-1], points[:-2], -1, fps)
            ahead[:-2] = _seam_velocity(points[:-2], points[1:-1], points[2:], 1, fps)
            behind_rate[2:] = _seam_velocity(heading[2:], heading[1:-1], heading[:-2], -1, fps)
            ahead_rate[:-2] = _seam_velocity(heading[:-2], heading[1:-1], heading[2:], 1, fps)
        for start, stop in zip(bounds[:-1], bounds[1:]):  # a clip's first and last two frames lack them
            behind[start:min(stop, start + 2)], behind_rate[start:min(stop, start + 2)] = 0.0, 0.0
            ahead[max(start, stop - 2):stop], ahead_rate[max(start, stop - 2):stop] = 0.0, 0.0
        local = conventions.local(points - root[:, None], heading)
        out["pose"][:], out["behind"][:], out["axes"][:] = conventions.scaled(
            local, conventions.local(behind, heading), axes, behind_rate)
        out["ahead"][:] = conventions.scaled_velocity(conventions.local(ahead, heading), ahead_rate)
        out["ground"][:] = conventions.ground(root)
        for k, name in enumerate(("pose", "behind", "ahead", "axes")):
            out["norms"][:, k] = np.sum(out[name] ** 2, axis=-1)
        for clip, start, stop in zip(clips, bounds[:-1], bounds[1:]):
            if conventions.character.body_map is None:
                out["feet"][start:stop] = False
                continue
            pose = WorldPose(world.rotations[start:stop], world.positions[start:stop], world.points[start:stop])
            out["feet"][start:stop] = detect_contacts(clip, character=conventions.character, pose=pose,
                                                      settings=contacts).feet

    def __len__(self) -> int:
        return int(self.bounds[-1])

    def excluding(self, clip: int, start: int, stop: int) -> MotionLibrary:
        """The library without frames ``start`` to ``stop - 1`` of clip number ``clip`` (clipped to the clip)."""
        first, end = self.bounds[clip], self.bounds[clip + 1]
        allowed = self.allowed.copy()
        allowed[min(end, first + max(0, start)) : min(end, first + max(0, stop))] = False
        return replace(self, allowed=allowed)

    @cached_property
    def run_starts(self) -> np.ndarray:
        """For each frame, the first frame of the run of allowed frames of one clip ending there.

        Returns
        -------
        ndarray of int, shape (T,)
            Frame + 1 where the frame itself is not allowed: frames ``lo..hi`` may be used iff
            ``run_starts[hi] <= lo``.
        """
        frames = np.arange(len(self))
        marks = np.where(self.allowed, 0, frames + 1)
        starts = self.bounds[:-1][self.bounds[:-1] < len(self)]
        marks[starts] = np.maximum(marks[starts], starts)
        return np.maximum.accumulate(marks) if len(marks) else marks

    def frame_index(self, dimensions: int) -> FrameIndex:
        """The index of the frames' pose and orientation features on ``dimensions`` principal axes
        (:class:`segue.synthesis.frame_index.FrameIndex`), made on first use and shared with the libraries
        :meth:`excluding` makes."""
        if dimensions not in self.indexes:
            self.indexes[dimensions] = FrameIndex.of(self.pose, self.axes, dimensions)
        return self.indexes[dimensions]

    def where(self, frame: int) -> tuple[str, int]:
        """The clip name and the frame of its source that joined frame ``frame`` is."""
        clip = int(np.searchsorted(self.bounds, frame, side="right") - 1)
        return self.names[clip], int(self.origins[clip] + frame - self.bounds[clip])


#: the most frames :meth:`MotionLibrary.build` computes the per-frame features of at once (clips are never
#: split; the features are the same for any value: it bounds the temporaries, about 5 kB a frame).
_CHUNK_FRAMES = 1 << 12
#: the arrays of a :class:`MotionLibrary` with a row per frame.
PER_FRAME = ("rotations", "translations", "pose", "behind", "ahead", "axes", "norms", "ground", "heading", "allowed",
              "feet")


@dataclass(frozen=True)
class _Seam:
    """Features of a seam frame, weighted as the library's (:meth:`_Conventions.scaled`): pose ``(3P,)``,
    velocity forward in time ``(3P,)`` or None, orientations ``(6J,)``; the root's ground position ``(2,)``
    (body heights) and heading (radians)."""

    pose: np.ndarray
    velocity: np.ndarray | None
    axes: np.ndarray
    ground: np.ndarray
    heading: float

    @classmethod
    def of(cls, conventions: _Conventions, side: Side) -> _Seam:
        points, heading, root, axes = conventions.frames(side.rotations, side.translations)
        velocity = rate = None
        if len(points) >= 2:
            third = len(points) >= 3
            world = _seam_velocity(points[0], points[1], points[2] if third else None, side.direction,
                                   conventions.fps)
            velocity = conventions.local(world[None], heading[:1])
            rate = _seam_velocity(heading[:1], heading[1:2], heading[2:3] if third else None, side.direction,
                                  conventions.fps)
        pose, velocity, axes = conventions.scaled(conventions.local((points[0] - root[0])[None], heading[:1]),
                                                  velocity, axes[:1], rate)
        return cls(pose[0], None if velocity is None else velocity[0], axes[0], conventions.ground(root[0]),
                   float(heading[0]))


@dataclass(frozen=True)
class Match:
    """A candidate segment for a gap.

    Attributes
    ----------
    first : int
        Its first joined library frame (standing for seam ``A``); ``first + length + 1`` stands for ``B``.
    length : int
        Its new frames (before the stretch).
    cost : float
        Search cost: root mean square of the terms (body heights).
    distance : float
        Distance from the seams' poses: root mean square of the weighted point distances at both ends (body
        heights).
    travel : float
        Error of its root's ground travel from ``A`` to ``B`` (body heights).
    spins : int
        The full turns it turns beyond the seams' shorter way.
    """

    first: int
    length: int
    cost: float
    distance: float
    travel: float
    spins: int


def _searched_lengths(count: int, settings: MatchSettings) -> tuple[int, int]:
    """The shortest and longest segment (new frames) searched for a gap of ``count`` new frames."""
    low, high = settings.stretch
    return max(1, int(np.ceil(low * count))), max(1, int(np.floor(high * count)))


def search(library: MotionLibrary, before: _Seam, after: _Seam, count: int,
           settings: MatchSettings = MatchSettings()) -> list[Match]:
    """The cheapest candidate segments for a gap (module docstring, *Search*).

    A library of fewer than ``exhaustive_frames`` frames is searched exhaustively, a larger one through its
    frame index (:func:`indexed_search`).

    Parameters
    ----------
    library : MotionLibrary
        The frames searched.
    before, after : _Seam
        The features of the two seams.
    count : int
        New frames of the gap.
    settings : MatchSettings
        ``neighbours`` (how many), ``stretch``, ``turn_lever``, ``spin`` and the search's ``exhaustive_frames``,
        ``index_dimensions``, ``index_frames`` and ``index_frames_max``.

    Returns
    -------
    list of Match
        At most ``neighbours`` candidates, best first, their starts at least ``count / 4`` frames apart and
        all turning the same number of full turns beyond the seams' shorter way as the best; empty when the
        library holds no segment of a searched length with the frames it needs.
    """
    if not len(library):
        return []
    if len(library) >= settings.exhaustive_frames:
        return indexed_search(library, before, after, count, settings).matches
    lengths = _lengths(count, settings)
    every = _candidates(library, before, after, count, lengths, np.arange(len(library))[None],
                        np.arange(len(lengths))[:, None], slice(None), settings)
    return [] if every is None else _chosen(every, _pool(library, lengths, settings), count, settings.neighbours)[0]


@dataclass(frozen=True)
class IndexedSearch:
    """What :func:`indexed_search` found.

    Attributes
    ----------
    matches : list of Match
        As :func:`search` returns them.
    proven : bool
        The matches are those of the exhaustive search: every candidate the choice depended on is cheaper than
        the bound on the candidates not examined.
    frames : int
        Frames nearest each seam the candidates start or end at (``index_frames`` times a power of four, at
        most ``index_frames_max`` or the library's frames).
    """

    matches: list[Match]
    proven: bool
    frames: int


def indexed_search(library: MotionLibrary, before: _Seam, after: _Seam, count: int,
                   settings: MatchSettings = MatchSettings()) -> IndexedSearch:
    """:func:`search` through the library's frame index (module docstring, *Search of a large library*).

    The candidates are the segments starting at the ``k`` frames whose pose and orientations lie nearest seam
    ``A``'s (:meth:`segue.synthesis.frame_index.FrameIndex.nearest`) or ending at the ``k`` nearest ``B``'s;
    ``k`` starts at ``index_frames`` and grows four times until the result is proven or reaches
    ``index_frames_max``.

    Parameters
    ----------
    library, before, after, count, settings
        As :func:`search` takes them.

    Returns
    -------
    IndexedSearch
        The matches, whether they are proven to be the exhaustive search's, and ``k``.
    """
    lengths = _lengths(count, settings)
    total = len(library)
    if not total:
        return IndexedSearch([], True, 0)
    index = library.frame_index(settings.index_dimensions)
    pool = _pool(library, lengths, settings)
    rows = np.arange(len(lengths))[:, None]
    wanted = min(settings.index_frames, total)
    while True:
        starts, start_bound = index.nearest(before.pose, before.axes, wanted)
        ends, end_bound = index.nearest(after.pose, after.axes, wanted)
        ending = ends[None] - lengths[:, None] - 1  # the starts of the segments ending at `ends`
        row, start = np.divmod(_distinct(np.concatenate(((rows * total + starts[None]).ravel(),
                                                         (rows * total + ending)[ending >= 0]))), total)
        frames = _distinct(np.concatenate((start, np.minimum(start + lengths[row] + 1, total - 1))))
        found = _candidates(library, before, after, count, lengths, start, row,
                            frames if 2 * len(frames) < total else slice(None), settings)
        matches, reach = ([], np.inf) if found is None else _chosen(found, pool, count, settings.neighbours)
        every = wanted == total
        # A candidate not examined starts at none of the frames found and ends at none: its mean of terms is at
        # least the two bounds over the terms' count (less a margin for rounding).
        terms = 6 + (before.velocity is not None) + (after.velocity is not None)
        proven = every or reach < (start_bound + end_bound) / terms * (1.0 - 1e-6)
        if proven or wanted >= settings.index_frames_max:
            return IndexedSearch(matches, proven, wanted)
        wanted = min(4 * wanted, settings.index_frames_max, total)


def _distinct(values: np.ndarray) -> np.ndarray:
    """The distinct values of an integer array, sorted."""
    values = np.sort(values)
    return values[np.concatenate(([True], values[1:] != values[:-1]))]


def _lengths(count: int, settings: MatchSettings) -> np.ndarray:
    """The segment lengths (new frames) searched for a gap of ``count`` new frames."""
    low, high = _searched_lengths(count, settings)
    return np.arange(low, high + 1)


def _pool(library: MotionLibrary, lengths: np.ndarray, settings: MatchSettings) -> int:
    """How many of the cheapest candidates the choice of :func:`_chosen` looks through."""
    return min(len(lengths) * len(library) - 1, 64 * settings.neighbours) + 1


@dataclass(frozen=True)
class _Candidates:
    """Candidate segments of a library for one gap, as arrays broadcastable to the shape of :attr:`cost`: their
    first frames and lengths, costs (mean of the terms, infinite where invalid), full turns beyond the seams'
    shorter way, pose terms at the two ends and travel term; ``terms`` is the number of terms."""

    start: np.ndarray
    length: np.ndarray
    cost: np.ndarray
    spins: np.ndarray
    poses: tuple[np.ndarray, np.ndarray]
    travel: np.ndarray
    terms: int


def _candidates(library: MotionLibrary, before: _Seam, after: _Seam, count: int, lengths: np.ndarray,
                start: np.ndarray, row: np.ndarray, frames, settings: MatchSettings) -> _Candidates | None:
    """The costs of the candidates starting at frames ``start`` with lengths ``lengths[row]`` (integer arrays
    broadcast together), None where none is valid. ``frames`` (an index of the library's frames, or
    ``slice(None)``) holds every start and end frame: the features are compared with the seams' there only."""
    total = len(library)
    length = lengths[row]
    end = start + length + 1
    back = 2 if before.velocity is not None else 0
    forward = 2 if after.velocity is not None else 0
    first, last = start - back, end + forward
    valid = (first >= 0) & (last < total)
    valid &= library.run_starts[np.minimum(last, total - 1)] <= first
    if not valid.any():
        return None
    end = np.minimum(end, total - 1)
    scale = (length + 1) / (count + 1)  # the stretch scales velocities
    norms = library.norms

    def products(features: np.ndarray, *queries: np.ndarray) -> list[np.ndarray]:
        """``x·q`` ``(T,)`` of the frames' features with each query (computed at ``frames`` only)."""
        rows = features[frames]
        values = [np.empty(total) for _ in queries]
        for value, query in zip(values, queries):
            value[frames] = rows @ query
        return values

    def distances(features: np.ndarray, column: int, *queries: np.ndarray) -> list[np.ndarray]:
        """Squared distances ``(T,)`` of the frames' features to each query: |x|² - 2 x·q + |q|²."""
        values = products(features, *queries)
        for value, query in zip(values, queries):
            value[frames] = np.maximum(norms[frames, column] - 2.0 * value[frames] + query @ query, 0.0)
        return values

    pose_a, pose_b = distances(library.pose, 0, before.pose, after.pose)
    axes_a, axes_b = distances(library.axes, 3, before.axes, after.axes)
    terms = [pose_a[start], pose_b[end], axes_a[start], axes_b[end]]
    for seam, features, column, at in ((before, library.behind, 1, start), (after, library.ahead, 2, end)):
        if seam.velocity is not None:  # |k v - u|² = k² |v|² - 2k v·u + |u|²
            dot = products(features, seam.velocity)[0]
            terms.append(np.maximum(scale**2 * norms[at, column] - 2.0 * scale * dot[at]
                                    + seam.velocity @ seam.velocity, 0.0))
    heading = library.heading[start]
    # The root's travel in the heading frame of its start, the segment's against the seams'.
    moved = _rotate_ground(library.ground[end] - library.ground[start], -heading)
    wanted = _rotate_ground(after.ground - before.ground, -before.heading)
    travel = np.sum((moved - wanted) ** 2, axis=-1)
    terms.append(travel)
    # The seams give the turn modulo a full turn (a body may spin further within the gap): the distance is to
    # the nearest full-turn branch, each full turn beyond the shorter way costing as much as `spin` radians.
    shorter = (after.heading - before.heading + np.pi) % (2.0 * np.pi) - np.pi
    excess = library.heading[end] - heading - shorter
    spins = np.round(excess / (2.0 * np.pi))
    terms.append(settings.turn_lever**2 * ((excess - 2.0 * np.pi * spins) ** 2 + (settings.spin * spins) ** 2))
    cost = sum(np.broadcast_to(term, valid.shape) for term in terms) / len(terms)
    return _Candidates(start, length, np.where(valid, cost, np.inf), spins, (terms[0], terms[1]), travel, len(terms))


def _chosen(candidates: _Candidates, pool: int, count: int, neighbours: int) -> tuple[list[Match], float]:
    """The best candidates with starts apart from each other (neighbouring starts are nearly the same segment)
    and turning the same way round as the best (an average of bodies spinning apart faces nowhere), taken in
    order of cost from the ``pool`` cheapest.

    Returns the matches and the highest mean of terms the choice depended on: that of the last candidate chosen
    when ``neighbours`` were, else that of the pool's last (infinite when a candidate was invalid or the pool
    not full)."""
    cost = candidates.cost.ravel()
    size = min(len(cost), pool) - 1
    order = np.argpartition(cost, size)[: size + 1]
    order = order[np.argsort(cost[order])]
    at = np.unravel_index(order, candidates.cost.shape)
    shape = candidates.cost.shape
    start, length, spins, travel = (np.broadcast_to(values, shape)[at] for values in
                                    (candidates.start, candidates.length, candidates.spins, candidates.travel))
    pose = 0.5 * (np.broadcast_to(candidates.poses[0], shape)[at] + np.broadcast_to(candidates.poses[1], shape)[at])
    spacing = max(2, count // 4)
    chosen: list[Match] = []
    for k, index in enumerate(order):
        if len(chosen) == neighbours:
            return chosen, float(cost[order[k - 1]])
        if not np.isfinite(cost[index]):
            return chosen, np.inf
        if all(abs(start[k] - m.first) >= spacing for m in chosen) and spins[k] == spins[0]:
            chosen.append(Match(int(start[k]), int(length[k]), float(np.sqrt(cost[index])), float(np.sqrt(pose[k])),
                                float(np.sqrt(travel[k])), int(spins[k])))
    full = len(chosen) == neighbours or len(order) == pool
    return chosen, float(cost[order[-1]]) if full else np.inf


def _carrier(skeleton: Skeleton, facing: Facing) -> tuple[int, list[int]]:
    """The joint moved in the world (the deepest joint with position channels from the root down to the
    facing joint, else that chain's root) and the joints above it."""
    chain = skeleton.chain(root_of(skeleton, facing.joint), facing.joint)
    moving = [j for j in chain if skeleton.position_axes(j)]
    carrier = moving[-1] if moving else chain[0]
    return carrier, chain[: chain.index(carrier)]


def _rotate_ground(vectors: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Ground vectors ``(..., 2)`` turned by ``angle`` (radians, from the first ground axis to the second)."""
    cos, sin = np.cos(angle), np.sin(angle)
    return np.stack((cos * vectors[..., 0] - sin * vectors[..., 1], sin * vectors[..., 0] + cos * vectors[..., 1]),
                    axis=-1)


def _offsets(rotation: np.ndarray, translation: np.ndarray, own: Side, stretch: np.ndarray, seam: Side,
             fps: float):
    """Value offsets ``(log(q_seg⁻¹ q_seam), p_seam − p_seg)`` from a segment's end values ``rotation (N, 4)``
    and ``translation (N, 3)`` to the seam, and velocity offsets: the seam's velocity minus the segment's (from
    its frames ``own``, scaled by ``stretch (N, 1)``) turned by the value offset, forward in time; zeros where
    the seam's velocity is unknown."""
    value_rot = quat_to_rotvec(quat_mul(quat_conj(rotation), seam.rotation))
    value_trans = seam.translation - translation
    known, velocity = seam.velocities(fps), own.velocities(fps)
    if known is None or velocity is None:
        return (value_rot, value_trans), (np.zeros_like(value_rot), np.zeros_like(value_trans))
    turned = quat_rotate(quat_conj(quat_from_rotvec(value_rot)), stretch * velocity[0])
    return (value_rot, value_trans), (known[0] - turned, known[1] - stretch * velocity[1])


def _displace(rotations, translations, lead: Side, trail: Side, stretch: np.ndarray, before: Side,
              after: Side, fps: float, blend_time: float, offset_time: float) -> Frames:
    """``rotations (F, N, 4)`` and ``translations (F, N, 3)`` (``F = n + 2`` frames from seam to seam, ``N``
    tracks) displaced to meet ``before`` at their first frame and ``after`` at their last, values and
    velocities (module docstring, step 2). ``lead`` and ``trail`` are the segment's own frames at its ends,
    taken the same way as ``before`` and ``after`` (from the seam outwards, at the library's rate): they give
    its velocities there, which the stretch scales by ``stretch (N, 1)``. Value offsets fade over
    ``offset_time`` seconds from each seam (``np.inf``: blended over the whole gap)."""
    frames = len(rotations)
    duration = (frames - 1) / fps
    s = (np.arange(frames) / (frames - 1))[:, None, None]
    reach = min(1.0, offset_time / duration)
    from_a, from_b = 1.0 - smootherstep(s / reach), 1.0 - smootherstep((1.0 - s) / reach)
    fade = min(1.0, blend_time / duration)
    rise, fall = fade * offset_decay(s / fade), fade * offset_decay((1.0 - s) / fade)
    (value_a, move_a), (spin_a, speed_a) = _offsets(rotations[0], translations[0], lead, stretch, before, fps)
    (value_b, move_b), (spin_b, speed_b) = _offsets(rotations[-1], translations[-1], trail, stretch, after, fps)
    value = quat_from_rotvec(from_a * value_a + from_b * value_b)
    velocity = quat_from_rotvec(duration * (rise * spin_a - fall * spin_b))
    rotations = quat_normalize(quat_mul(quat_mul(rotations, value), velocity))
    translations = (translations + from_a * move_a + from_b * move_b
                    + duration * (rise * speed_a - fall * speed_b))
    return Frames(rotations, translations)


def _tracks(rotations: np.ndarray, translations: np.ndarray, direction: int | None = None) -> Frames | Side:
    """Arrays ``(K, F, N, ·)`` of ``K`` candidates as ``(F, K·N, ·)``: each candidate's joints become tracks of
    their own (every displacement operation is per track). With ``direction``, a :class:`Side` of those
    frames (in time order) going away from the seam that way."""
    frames = rotations.shape[1]
    rotations = rotations.transpose(1, 0, 2, 3).reshape(frames, -1, 4)
    translations = translations.transpose(1, 0, 2, 3).reshape(frames, -1, 3)
    if direction is None:
        return Frames(rotations, translations)
    return (Side.before if direction < 0 else Side.after)(rotations, translations)


def _untracks(tracks: np.ndarray, count: int) -> np.ndarray:
    """Tracks ``(F, K·N, ·)`` back as ``(K, F, N, ·)``."""
    return tracks.reshape(len(tracks), count, -1, tracks.shape[-1]).transpose(1, 0, 2, 3)


def _repeated(side: Side, copies: int, joints=slice(None)) -> Side:
    """``side`` (of the given joints) repeated for ``copies`` candidates, as tracks (see :func:`_tracks`)."""
    return Side(np.tile(side.rotations[:, joints], (1, copies, 1)), np.tile(side.translations[:, joints],
                 (1, copies, 1)), side.direction)


def _ends(library: MotionLibrary, matches: Sequence[Match], before: int, after: int) -> list[Frames]:
    """The library frames at each segment's ends taken as the seams' sides are: ``before`` frames up to its
    first frame and ``after`` frames from its last, as frames ``(K, frames, J, ·)`` for the two ends (in time
    order)."""
    spans = ([slice(m.first + 1 - before, m.first + 1) for m in matches],
             [slice(m.first + m.length + 1, m.first + m.length + 1 + after) for m in matches])
    return [Frames(np.stack([library.rotations[f] for f in frames]),
                   np.stack([library.translations[f] for f in frames])) for frames in spans]


def _displace_joints(rotations, translations, ends: list[Frames], before: Side, after: Side, stretch: np.ndarray,
                     joints: np.ndarray, fps: float, blend_time: float, offset_time: float) -> Frames:
    """The local values ``(K, F, len(joints), ·)`` of ``joints`` of the ``K`` stretched segments ``(K, F, J, ·)``
    displaced onto the seams (:func:`_displace`, each candidate's joints as tracks); ``ends`` from
    :func:`_ends`, ``stretch (K,)`` the candidates' stretch factors."""
    count = len(rotations)
    pick = [(r[:, :, joints], t[:, :, joints]) for r, t in ends]
    displaced = _displace(*_tracks(rotations[:, :, joints], translations[:, :, joints]), _tracks(*pick[0], -1),
                          _tracks(*pick[1], 1), np.repeat(stretch, len(joints))[:, None],
                          _repeated(before, count, joints), _repeated(after, count, joints), fps, blend_time,
                          offset_time)
    return Frames(*(_untracks(track, count) for track in displaced))


def _carried_side(skeleton: Skeleton, side: Side, joint: int) -> Side:
    """The world transform of ``joint`` over a side's frames, as a one-joint side."""
    world_rot, world_pos = forward_kinematics(skeleton, side.rotations, side.translations)
    return Side(world_rot[:, joint : joint + 1], world_pos[:, joint : joint + 1], side.direction)


def warp(conventions: _Conventions, library: MotionLibrary, matches: Sequence[Match], before: Side,
         after: Side, count: int, *, blend_time: float, displace: bool = True) -> Frames:
    """The segments of ``matches`` stretched to the gap, placed, bent and displaced to meet both seams (module
    docstring, *Warping*), all at once.

    Parameters
    ----------
    conventions : _Conventions
        The features' conventions (skeleton, facing, scene, frame rate, ``offset_time``).
    library : MotionLibrary
        The library the matches index.
    matches : sequence of Match
        ``K`` segments, library frames from the one standing for seam ``A`` to the one standing for ``B``.
    before, after : Side
        The seams' known frames.
    count : int
        New frames of the gap.
    blend_time : float
        Seconds over which the seams' velocity offsets decay.
    displace : bool
        False: a segment is only stretched and placed at ``A`` (the nearest neighbour as found).

    Returns
    -------
    Frames
        The new frames of each segment ``(K, count, J, ·)``.
    """
    segments = _stretched(conventions, library, matches, count)
    carrier, above = _carrier(conventions.skeleton, conventions.facing)
    turns, carried_rot, carried_pos = _placed(conventions, segments, before, after, carrier, displace)
    if displace:
        segments, carried_rot, carried_pos = _displaced(conventions, library, matches, segments, before, after,
                                                        turns, (carried_rot, carried_pos), carrier, above,
                                                        blend_time)
    else:
        segments.rotations[:, :, above] = before.rotation[above]
        segments.translations[:, :, above] = before.translation[above]
    return _carrier_in_parent(conventions.skeleton, segments, carried_rot, carried_pos, carrier).take(slice(1, -1))


def _stretched(conventions: _Conventions, library: MotionLibrary, matches: Sequence[Match], count: int) -> Frames:
    """The segments of ``matches`` resampled (local slerp and lerp) to ``count + 2`` frames ``(K, F, J, ·)``."""
    skeleton, fps = conventions.skeleton, conventions.fps
    segments = []
    for match in matches:
        segment = Motion(skeleton, library.rotations[match.first : match.first + match.length + 2],
                         library.translations[match.first : match.first + match.length + 2], fps)
        if match.length != count:
            segment = resample(segment, fps * (count + 1) / (match.length + 1))[: count + 2]
        segments.append(segment)
    return Frames(np.stack([m.rotations for m in segments]), np.stack([m.translations for m in segments]))


def _placed(conventions: _Conventions, segments: Frames, before: Side, after: Side, carrier: int, bend: bool):
    """Step 1 of the warp (module docstring): the segments placed at ``A`` and, with ``bend``, bent to arrive
    at ``B``'s ground position and heading. Returns the turns about the up axis ``(K, F, 4)`` and the
    carrier's world rotations ``(K, F, 4)`` and positions ``(K, F, 3)``."""
    skeleton, scene, facing = conventions.skeleton, conventions.scene, conventions.facing
    candidates, frames = segments.rotations.shape[:2]
    world_rot, world_pos = forward_kinematics(skeleton, *segments)
    heading = facing.headings(skeleton, *segments)  # (K, F)
    root = scene.ground(world_pos[..., facing.joint, :])
    _, heading_a, root_a, _ = conventions.frames(before.rotations[:1], before.translations[:1])
    _, heading_b, root_b, _ = conventions.frames(after.rotations[:1], after.translations[:1])
    placing = heading_a[0] - heading[:, :1]
    path = scene.ground(root_a[0]) + _rotate_ground(root - root[:, :1], placing)
    w = smootherstep(np.arange(frames) / (frames - 1))
    angle = np.broadcast_to(placing, (candidates, frames))
    if bend:
        # The segment's own turn decides the branch: the heading error at B is taken the shorter way.
        bent = ((heading_b[0] - heading[:, -1:] - placing + np.pi) % (2.0 * np.pi) - np.pi) * w
        steps = _rotate_ground(np.diff(path, axis=1), 0.5 * (bent[:, 1:] + bent[:, :-1]))
        path = path[:, :1] + np.concatenate((np.zeros((candidates, 1, 2)), np.cumsum(steps, axis=1)), axis=1)
        path = path + w[:, None] * (scene.ground(root_b[0]) - path[:, -1:])
        angle = angle + bent
    turns = yaw(angle, scene)  # (K, F, 4)
    g0, g1 = scene.ground_axes
    pivot = scene.horizontal(world_pos[..., facing.joint, :])
    moved = pivot.copy()
    moved[..., g0], moved[..., g1] = path[..., 0], path[..., 1]
    carried_rot = quat_mul(turns, world_rot[..., carrier, :])
    carried_pos = moved + quat_rotate(turns, world_pos[..., carrier, :] - pivot)
    return turns, carried_rot, carried_pos


def _displaced(conventions: _Conventions, library: MotionLibrary, matches: Sequence[Match], segments: Frames,
               before: Side, after: Side, turns: np.ndarray, carried: tuple[np.ndarray, np.ndarray], carrier: int,
               above: list[int], blend_time: float):
    """Step 2 of the warp (module docstring): the local values of every joint displaced onto the seams (those
    above the carrier over the whole gap), and the carrier's world transform ``carried`` (rotations, positions
    ``(K, F, ·)``). The segment's own velocities at its ends come from the library frames around it, taken as
    the seams' are. Returns the displaced segments and the carrier's world rotations and positions."""
    skeleton, fps, offset_time = conventions.skeleton, conventions.fps, conventions.settings.offset_time
    candidates, frames, joints = segments.rotations.shape[:3]
    ends = _ends(library, matches, len(before.rotations), len(after.rotations))
    stretch = np.array([(m.length + 1) / (frames - 1) for m in matches])
    rotations, translations = segments.rotations.copy(), segments.translations.copy()
    for chosen, fading in ((np.arange(joints), offset_time), (np.array(above, dtype=np.intp), np.inf)):
        if len(chosen):
            rotations[:, :, chosen], translations[:, :, chosen] = _displace_joints(
                *segments, ends, before, after, stretch, chosen, fps, blend_time, fading)
    world_ends = []
    for (end_rot, end_trans), edge in zip(ends, (0, -1)):
        end_world_rot, end_world_pos = forward_kinematics(skeleton, end_rot, end_trans)
        spin = turns[:, edge, None]
        world_ends.append((quat_mul(spin, end_world_rot[..., carrier, :])[:, :, None],
                           quat_rotate(spin, end_world_pos[..., carrier, :])[:, :, None]))
    seams = [_carried_side(skeleton, side, carrier) for side in (before, after)]
    displaced = _displace(*_tracks(carried[0][:, :, None], carried[1][:, :, None]), _tracks(*world_ends[0], -1),
                          _tracks(*world_ends[1], 1), stretch[:, None], _repeated(seams[0], candidates),
                          _repeated(seams[1], candidates), fps, blend_time, offset_time)
    carried_rot, carried_pos = (_untracks(track, candidates)[:, :, 0] for track in displaced)
    return Frames(rotations, translations), carried_rot, carried_pos


def _carrier_in_parent(skeleton: Skeleton, segments: Frames, carried_rot: np.ndarray, carried_pos: np.ndarray,
                       carrier: int) -> Frames:
    """Step 3 of the warp: ``segments`` with the carrier's local transform set to its world transform
    ``carried_rot (K, F, 4)``, ``carried_pos (K, F, 3)`` in its parent's frame (the arrays are written to)."""
    rotations, translations = segments
    parent = skeleton.parents[carrier]
    if parent >= 0:
        parent_rot, parent_pos = forward_kinematics(skeleton, rotations, translations)
        inverse = quat_conj(parent_rot[..., parent, :])
        carried_rot = quat_mul(inverse, carried_rot)
        carried_pos = quat_rotate(inverse, carried_pos - parent_pos[..., parent, :])
    rotations[:, :, carrier] = quat_normalize(carried_rot)
    if skeleton.position_axes(carrier):
        translations[:, :, carrier] = carried_pos
    return segments


@dataclass(frozen=True)
class GapFill:
    """What filled one gap.

    Attributes
    ----------
    gap : tuple of int
        The seams ``(A, B)`` (frames of the motion).
    method : str
        ``"match"``, or the fallback method that filled it.
    source : str or None
        The library clip the best segment came from (None on a fallback).
    frames : tuple of int or None
        The frames of that clip standing for ``A`` and ``B`` (at the motion's frame rate; None on a fallback).
    distance : float or None
        The distance of the best segment found from the seams (body heights, :class:`Match`), None where there
        was no candidate.
    travel : float or None
        The error of that segment's root travel (body heights, :class:`Match`), None likewise.
    segments : int
        How many segments were blended (0 on a fallback).
    reason : str
        One line saying what was chosen and why.
    feet : ndarray, shape (n + 2, 2), or None
        Over the frames ``A..B``: the blended segments' foot contacts (left, right), each segment's own
        (detected on its library clip) stretched as its frames are and weighed as they are in the blend; None
        on a fallback.
    """

    gap: tuple[int, int]
    method: str
    source: str | None
    frames: tuple[int, int] | None
    distance: float | None
    travel: float | None
    segments: int
    reason: str
    feet: np.ndarray | None = None

    def carried(self) -> CarriedContacts | None:
        """The segments' contacts as :class:`segue.synthesis.carried.CarriedContacts` (all known); None on a
        fallback."""
        if self.feet is None:
            return None
        return CarriedContacts(self.feet.astype(float), np.zeros(self.feet.shape))


@dataclass(frozen=True, eq=False)
class MatchedGap:
    """What :meth:`GapMatcher.fill` made for one gap.

    Attributes
    ----------
    frames : Frames
        The new frames ``(n, J, ·)``.
    fill : GapFill
        What filled the gap and why.
    """

    frames: Frames
    fill: GapFill

    @property
    def carried(self) -> CarriedContacts | None:
        """The blended segments' contacts (:meth:`GapFill.carried`); None on a fallback."""
        return self.fill.carried()


@dataclass(eq=False)
class GapMatcher:
    """Fills gaps by matching segments of its libraries (module docstring) and records what it did in
    :attr:`fills`.

    Attributes
    ----------
    libraries : list of MotionLibrary
        The libraries searched (the clip's own pieces first), sharing their conventions.
    settings : Settings
        ``match`` (limits, neighbours, …) and ``blend`` (the seams' velocity offsets decay over
        ``blend.blend_time``, here and in the fallback).
    displace : bool
        Warp the segments to meet the seams (False: the nearest neighbour as found, for comparison).
    fills : list of GapFill
        One per filled gap, in order.
    """

    libraries: list[MotionLibrary]
    settings: Settings = field(default_factory=Settings)
    displace: bool = True
    fills: list[GapFill] = field(default_factory=list)

    @classmethod
    def for_inbetween(cls, motion: Motion, gaps: Sequence[tuple[int, int]], library=None, *,
                      scene: Scene | None = None, character: Character | None = None, settings: Settings | None = None,
                      displace: bool = True, **options) -> GapMatcher:
        """A matcher for the gaps of one clip.

        Its library is the clip's own frames outside the gaps and ``guard`` seconds around each (never read
        inside), plus ``library``. The gaps are checked as :func:`segue.synthesis.inbetween.inbetween` checks
        them.

        Parameters
        ----------
        motion : Motion
            The clip.
        gaps : sequence of (int, int)
            Its gaps ``(A, B)``.
        library : Motion, sequence of Motion or MotionLibrary, optional
            More clips of the same skeleton.
        scene : Scene, optional
            The scene (default: inferred from the frames outside the gaps).
        character : Character, optional
            The clip's character, its scene that of the frames outside the gaps (default: built from them).
        settings : Settings, optional
            Default :class:`segue.synthesis.settings.Settings`.
        displace : bool
            Warp the segments onto the seams.
        **options
            ``blend_time`` and :class:`segue.synthesis.settings.MatchSettings` fields by name (``limit``,
            ``guard``, ``neighbours``, …), applied to ``settings``.
        """
        settings = (settings or Settings()).with_options(**options)
        gaps = check_gaps(gaps, motion.num_frames)
        allowed = np.ones(motion.num_frames, dtype=bool)
        margin = round(settings.match.guard * motion.fps)
        for start, end in gaps:
            allowed[max(0, start + 1 - margin) : end + margin] = False
        pieces = [(a, b) for a, b in intervals(allowed) if b - a >= 5]
        known = known_frames(motion, gaps)
        character = character or Character.of(known, scene=scene)
        own = [motion[a:b] for a, b in pieces]
        return cls._with_own(motion, known, character, own, ("the clip itself",) * len(own),
                             [a for a, _ in pieces] or None, library, settings, displace)

    @classmethod
    def for_transition(cls, a: Motion, b: Motion, library=None, *, character: Character | None = None,
                       settings: Settings | None = None, displace: bool = True, **options) -> GapMatcher:
        """A matcher for a transition from ``a`` into ``b`` (``b`` on ``a``'s skeleton and rate): both clips whole,
        plus ``library``.

        Parameters
        ----------
        a, b : Motion
            The two clips.
        library : Motion, sequence of Motion or MotionLibrary, optional
            More clips of the same skeleton.
        character : Character, optional
            ``a``'s character (default :meth:`segue.character.Character.of` ``a``).
        settings : Settings, optional
            Default :class:`segue.synthesis.settings.Settings`.
        displace : bool
            Warp the segments onto the seams.
        **options
            As :meth:`for_inbetween` takes them.
        """
        settings = (settings or Settings()).with_options(**options)
        character = character or Character.of(a)
        return cls._with_own(a, a, character, [a, b], ("A", "B"), None, library, settings, displace)

    @classmethod
    def _with_own(cls, motion: Motion, known: Motion, character: Character, clips: list[Motion],
                  names: tuple[str, ...], origins: list[int] | None, library, settings: Settings,
                  displace: bool) -> GapMatcher:
        """A matcher searching ``clips`` (the motion's own) and then ``library``, its facing found on the
        ``known`` frames of the motion (unless ``library`` is a :class:`MotionLibrary`: then its facing and
        scene)."""
        given = library
        if isinstance(given, MotionLibrary):
            conventions = given.conventions
            if not conventions.skeleton.same_hierarchy(motion.skeleton):
                raise ValueError("the motion library's skeleton differs from the motion's (joint names or hierarchy)")
            if abs(conventions.fps - motion.fps) > SAME_RATE * motion.fps:
                raise ValueError(f"the motion library is at {conventions.fps:g} fps, the motion at {motion.fps:g}: "
                                 "build it at the motion's rate")
            facing, character = conventions.facing, character.with_scene(conventions.scene)
        else:
            facing = find_facing(known, character)
        common = {"fps": motion.fps, "facing": facing, "character": character, "settings": settings.match,
                  "contacts": settings.contacts}
        libraries = [MotionLibrary.build(clips, names=names, origins=origins, **common)]
        if given is not None and not isinstance(given, MotionLibrary):
            given = list(given) if isinstance(given, Sequence) else [given]
            given = MotionLibrary.build(given, **common) if given else None
        if given is not None:
            libraries.append(given)
        return cls(libraries, settings, displace)

    @property
    def conventions(self) -> _Conventions:
        """How the libraries make their features (skeleton, facing, scene, frame rate), shared by all of them."""
        return self.libraries[0].conventions

    def fill(self, before: Side, after: Side, count: int, gap: tuple[int, int]) -> MatchedGap:
        """The new frames between two seams, from the library's best segments or by :data:`FALLBACK`; records
        what filled them in :attr:`fills` (and warns :class:`MatchFallback` on a fallback).

        Parameters
        ----------
        before, after : Side
            The seams' known frames (as :func:`segue.synthesis.seams.fill_gap` takes them).
        count : int
            New frames.
        gap : tuple of int
            The seams ``(A, B)``, frames of the motion (for the record).

        Returns
        -------
        MatchedGap
            The frames ``(count, J, ·)`` and the :class:`GapFill`.
        """
        conventions, settings = self.conventions, self.settings.match
        duration = (count + 1) / conventions.fps
        found: list[tuple[Match, MotionLibrary]] = []
        if duration >= settings.shortest:
            seams = _Seam.of(conventions, before), _Seam.of(conventions, after)
            found = sorted(((match, library) for library in self.libraries
                            for match in search(library, *seams, count, settings)), key=lambda f: f[0].cost)
            found = [f for f in found if f[0].spins == found[0][0].spins][: settings.neighbours]
        best = found[0] if found else None
        if best is None or best[0].distance > settings.limit or best[0].travel > settings.travel_limit:
            return self._fall_back(before, after, count, gap, best)
        groups: dict[int, tuple[MotionLibrary, list[Match]]] = {}
        for match, library in found:
            groups.setdefault(id(library), (library, []))[1].append(match)
        warped = [warp(conventions, library, matches, before, after, count, blend_time=self.settings.blend.blend_time,
                       displace=self.displace) for library, matches in groups.values()]
        costs = np.array([match.cost for _, matches in groups.values() for match in matches])
        weights = 1.0 / np.maximum(costs, 1e-9) ** settings.sharpness
        weights /= weights.sum()
        rotations = quat_mean(np.concatenate([r for r, _ in warped]), weights)
        translations = np.einsum("k,k...->...", weights, np.concatenate([t for _, t in warped]))
        stretched = np.arange(count + 2) / (count + 1)
        feet = np.stack([library.feet[m.first + np.round(stretched * (m.length + 1)).astype(np.intp)]
                         for library, matches in groups.values() for m in matches])
        feet = np.einsum("k,kfs->fs", weights, feet.astype(float))
        match, library = best
        name, frame = library.where(match.first)
        others = f" blended with {len(found) - 1} more" if len(found) > 1 else ""
        reason = (f"gap {gap}: frames {frame}-{frame + match.length + 1} of {name} ({match.length} new frames "
                  f"stretched to {count}, {match.distance:.3f} body heights from the seams){others}")
        record = GapFill(gap, "match", name, (frame, frame + match.length + 1), match.distance, match.travel,
                         len(found), reason, feet)
        self.fills.append(record)
        return MatchedGap(Frames(rotations, translations), record)

    def _fall_back(self, before: Side, after: Side, count: int, gap: tuple[int, int],
                   best: tuple[Match, MotionLibrary] | None) -> MatchedGap:
        """The gap filled by :data:`FALLBACK`, the reason recorded and warned (:class:`MatchFallback`)."""
        conventions, settings = self.conventions, self.settings.match
        duration = (count + 1) / conventions.fps
        if duration < settings.shortest:
            why = f"the gap lasts {duration:.2f} s, less than {settings.shortest:g} s"
        elif best is None:
            low, high = _searched_lengths(count, settings)
            why = f"no library segment of {low} to {high} frames with the frames around it"
        else:
            name, frame = best[1].where(best[0].first)
            why = (f"the best segment ({name}, frame {frame}) is {best[0].distance:.3f} body heights from the "
                   f"seams' poses, its root travels {best[0].travel:.3f} body heights off (at most "
                   f"{settings.limit:g} and {settings.travel_limit:g})")
        reason = f"gap {gap}: {why}: filled by {FALLBACK}"
        warnings.warn(reason, MatchFallback, stacklevel=5)  # the caller of transition or inbetween_result
        record = GapFill(gap, FALLBACK, None, None, None if best is None else best[0].distance,
                         None if best is None else best[0].travel, 0, reason)
        self.fills.append(record)
        momentum = Momentum.of(conventions.skeleton, conventions.facing.joint, conventions.scene.up)
        return MatchedGap(fill_gap(before, after, count, conventions.fps, FALLBACK, momentum,
                                   settings=self.settings.blend), record)
