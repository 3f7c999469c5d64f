"""Support polygons: the convex hull of the ground projections of the support points, per frame.

The support points are the sole points of the contacting feet (:mod:`segue.character.sole`: a heel contact puts
the heel pad on the ground, a toe contact the forefoot) and the user-given points (a hand on a table, a seat).
The hulls are found for all frames at once (:func:`convex_polygons`, gift wrapping vectorised over frames: one
step per hull vertex); one point and a segment are valid polygons. The signed distance of a point to the
polygon (:func:`signed_distance`) is negative inside. :func:`pose_support_polygons` can also give each frame
the support of the frames around it (``reach``): the zero-phase filter of the zero moment point spreads every
frame's reaction over its neighbours, so a filtered ZMP may lie over a foot that lands a few frames later.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..character.bodymap import BodyMap, point_index
from ..character.character import Character, character_of
from ..character.scene import Scene
from ..io.support_points import read_support_entries
from ..kinematics.forward import WorldPose
from ..model.contacts import CONTACT_POINTS, Contacts
from ..model.motion import Motion
from ..model.skeleton import Skeleton


@dataclass(frozen=True, eq=False)
class SupportPolygons:
    """The support polygon of every frame, in ground-plane coordinates (:meth:`segue.character.scene.Scene.ground`,
    file units).

    Attributes
    ----------
    vertices : ndarray, shape (F, V, 2)
        Counter-clockwise; a polygon of ``n < V`` vertices repeats its last vertex.
    counts : ndarray, shape (F,)
        Vertices per frame: 0 no support, 1 a point, 2 a segment, 3 or more a polygon.
    """

    vertices: np.ndarray
    counts: np.ndarray

    @property
    def num_frames(self) -> int:
        """Number of frames ``F``."""
        return len(self.counts)

    @property
    def supported(self) -> np.ndarray:
        """Frames with at least one support point ``(F,)``."""
        return self.counts > 0

    def polygon(self, frame: int) -> np.ndarray:
        """The vertices of one frame's polygon.

        Parameters
        ----------
        frame : int
            The frame, 0-based.

        Returns
        -------
        ndarray, shape (n, 2)
            Counter-clockwise, file units.
        """
        return self.vertices[frame, : self.counts[frame]]

    def __getitem__(self, frames) -> SupportPolygons:
        return SupportPolygons(self.vertices[frames], self.counts[frames])

    def world(self, scene: Scene) -> np.ndarray:
        """The polygons as world points on the floor.

        Parameters
        ----------
        scene : Scene
            Gives the ground axes, the up axis and the floor.

        Returns
        -------
        ndarray, shape (F, V, 3)
            File units; rows of NaN past each frame's vertices (the form
            :class:`segue.render.overlays.Overlays` draws).
        """
        points = np.zeros(self.vertices.shape[:2] + (3,))
        points[..., list(scene.ground_axes)] = self.vertices
        points[..., scene.up_axis] = scene.up_sign * scene.floor
        points[np.arange(points.shape[1])[None, :] >= self.counts[:, None]] = np.nan
        return points

    @cached_property
    def edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Edge vectors ``(F, V, 2)`` from each vertex to the next, their inverse squared lengths ``(F, V)``
        (0 for repeated vertices) and unit outward normals ``(F, V, 2)`` (0 for repeated vertices)."""
        edge = np.roll(self.vertices, -1, axis=1) - self.vertices
        length2 = np.sum(edge**2, axis=-1)
        inverse = np.where(length2 > 0, 1.0 / np.where(length2 > 0, length2, 1.0), 0.0)
        normal = np.stack((edge[..., 1], -edge[..., 0]), axis=-1) * np.sqrt(inverse)[..., None]
        return edge, inverse, normal


def convex_polygons(points: np.ndarray, active: np.ndarray) -> SupportPolygons:
    """Convex hulls of the active points of each frame, all frames at once.

    Gift wrapping vectorised over frames: each frame starts at its leftmost (then lowest) active point heading
    down, and each step takes the active point reached by the smallest counter-clockwise turn (the farthest of
    equal turns, so points on an edge are skipped), until it is back at the start or its heading has turned
    once round; each step works on the frames still wrapping, as many steps as the largest hull has vertices.
    Points within 1e-5 of the points' spread of each other count as one (a held foot repeats its sole points
    over the frames around a frame to within rounding), collinear ones give the segment between the extremes.

    Parameters
    ----------
    points : array_like, shape (F, P, 2)
        Ground-plane points, file units.
    active : array_like, shape (F, P)
        Bool: which points of each frame support.

    Returns
    -------
    SupportPolygons
    """
    points = np.asarray(points, dtype=float)
    active = np.asarray(active, dtype=bool)
    frames, count = active.shape
    rows = np.arange(frames)
    # points this close count as one (told apart, a held foot's repeated sole points made the wrap miss its start
    # and go round again); relative to the points' spread, so that turning and moving a clip changes nothing
    spread = np.linalg.norm(points[active] - points[active].mean(axis=0), axis=1).max() if active.any() else 1.0
    tolerance = 1e-5 * max(float(spread), 1e-300)
    x = np.where(active, points[..., 0], np.inf)
    leftmost = active & (x <= x.min(axis=1, keepdims=True) + tolerance)
    start = np.argmin(np.where(leftmost, points[..., 1], np.inf), axis=1)
    vertices = np.zeros((frames, max(count, 1) + 1, 2))
    vertices[:, 0] = points[rows, start]
    counts = active.any(axis=1).astype(np.intp)
    current, heading, turned = start.copy(), np.tile([0.0, -1.0], (frames, 1)), np.zeros(frames)
    wrapping = np.flatnonzero(counts > 0)  # the frames whose hull is not closed yet: each step works on them only
    for _ in range(count):
        if not len(wrapping):
            break
        here = np.arange(len(wrapping))
        step = points[wrapping] - points[wrapping, current[wrapping]][:, None]
        direction = heading[wrapping]
        along = direction[:, :1] * step[..., 0] + direction[:, 1:] * step[..., 1]
        left = direction[:, :1] * step[..., 1] - direction[:, 1:] * step[..., 0]
        length = np.abs(along) + np.abs(left)  # the step's length times the heading's
        # A pseudo-angle of the turn, increasing with the counter-clockwise angle from the heading: 0 ahead,
        # 1 a quarter turn left, 2 behind, up to 4 (a turn just short of all the way round counts as none).
        cosine = along / np.maximum(length, 1e-300)
        turn = np.where(left >= 0.0, 1.0 - cosine, 3.0 + cosine)
        turn = np.where(turn > 4.0 - 1e-12, 0.0, turn)
        apart = length > tolerance * np.abs(direction).sum(axis=1, keepdims=True)  # not the current point
        turn = np.where(active[wrapping] & apart, turn, np.inf)
        least = turn.min(axis=1, keepdims=True)
        following = np.argmax(np.where(turn <= least + 1e-12, length, -1.0), axis=1)
        back = np.linalg.norm(points[wrapping, following] - points[wrapping, start[wrapping]], axis=1) <= tolerance
        # the heading turns once round a convex hull: a step beyond that full turn has come back past the start
        # (to a point that repeats it a little apart)
        ahead = step[here, following]
        turned[wrapping] += np.maximum(np.arctan2(direction[:, 0] * ahead[:, 1] - direction[:, 1] * ahead[:, 0],
                                                  direction[:, 0] * ahead[:, 0] + direction[:, 1] * ahead[:, 1]), 0.0)
        going = np.isfinite(least[:, 0]) & ~back & (turned[wrapping] < 2.0 * np.pi + 1e-9)
        moved, onto = wrapping[going], following[going]
        vertices[moved, counts[moved]] = points[moved, onto]
        heading[moved] = step[here[going], onto]
        current[moved] = onto
        counts[moved] += 1
        wrapping = moved
    size = max(int(counts.max(initial=1)), 1)
    vertices = vertices[:, :size]
    pad = np.arange(size)[None, :] >= np.maximum(counts, 1)[:, None]
    vertices[pad] = np.broadcast_to(vertices[rows, np.maximum(counts, 1) - 1][:, None], vertices.shape)[pad]
    return SupportPolygons(vertices, counts)


def signed_distance(polygons: SupportPolygons, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance of one point per frame to that frame's polygon, and its gradient.

    Parameters
    ----------
    polygons : SupportPolygons
        ``F`` polygons.
    points : array_like, shape (F, 2)
        Ground-plane points, file units (NaN for a frame without one: an undefined zero moment point).

    Returns
    -------
    distance : ndarray, shape (F,)
        File units, negative inside; NaN on frames without support or without a point.
    gradient : ndarray, shape (F, 2)
        Unit vector of the distance's gradient; zero on frames without support or without a point.
    """
    points = np.asarray(points, dtype=float)
    if points.shape != (polygons.num_frames, 2):
        raise ValueError(f"points must be shaped ({polygons.num_frames}, 2), got {points.shape}")
    known = ~np.isnan(points).any(axis=1)
    points = np.where(known[:, None], points, 0.0)
    edge, inverse, normal = polygons.edges
    # Per frame and edge (component arrays, few temporaries: this runs once per objective evaluation): P
    # relative to the edge's start, the nearest point's place along the edge, and what is left of P from it.
    rel_x = points[:, :1] - polygons.vertices[..., 0]
    rel_y = points[:, 1:] - polygons.vertices[..., 1]
    edge_x, edge_y = edge[..., 0], edge[..., 1]
    along = np.minimum(np.maximum((rel_x * edge_x + rel_y * edge_y) * inverse, 0.0), 1.0)
    away_x = rel_x - along * edge_x
    away_y = rel_y - along * edge_y
    nearest = np.argmin(away_x * away_x + away_y * away_y, axis=1)
    rows = np.arange(len(points))
    away = np.stack((away_x[rows, nearest], away_y[rows, nearest]), axis=1)
    distance = np.hypot(away[:, 0], away[:, 1])
    inside = (polygons.counts >= 3) & ((edge_x * rel_y - edge_y * rel_x).min(axis=1) >= 0.0)
    sign = np.where(inside, -1.0, 1.0)
    # The gradient points from the nearest boundary point to P (outwards): away / distance, or the edge's
    # outward normal when P is on the boundary.
    on_edge = distance <= 1e-12
    outwards = (sign / np.where(on_edge, 1.0, distance))[:, None] * away
    gradient = np.where(on_edge[:, None], normal[rows, nearest], outwards)
    measured = (polygons.counts > 0) & known
    return np.where(measured, sign * distance, np.nan), np.where(measured[:, None], gradient, 0.0)


def polygon_depth(polygon: np.ndarray) -> float:
    """How deep the polygon's vertex centroid lies inside it.

    Parameters
    ----------
    polygon : ndarray, shape (n, 2)
        Counter-clockwise vertices, file units.

    Returns
    -------
    float
        File units; 0 for a point or a segment.
    """
    if len(polygon) < 3:
        return 0.0
    one = SupportPolygons(polygon[None], np.array([len(polygon)]))
    return max(0.0, -float(signed_distance(one, polygon.mean(axis=0)[None])[0][0]))


def as_contacts(contacts: Contacts | np.ndarray, frames: int) -> Contacts:
    """Foot contacts as :class:`segue.model.contacts.Contacts`, checked against the number of frames.

    Parameters
    ----------
    contacts : Contacts or array_like
        Contacts, or a bool array ``(F, 4)`` with columns in :data:`segue.model.contacts.CONTACT_POINTS` order.
    frames : int
        The number of frames ``F`` they must cover.

    Returns
    -------
    Contacts

    Raises
    ------
    ValueError
        When the shape is not ``(frames, 4)``.
    """
    if isinstance(contacts, Contacts) and contacts.num_frames == frames:
        return contacts
    array = np.asarray(getattr(contacts, "array", contacts), dtype=bool)
    if array.shape != (frames, len(CONTACT_POINTS)):
        raise ValueError(f"contacts must be shaped ({frames}, 4) ({', '.join(CONTACT_POINTS)}), got {array.shape}")
    return Contacts.from_array(array)


def foot_support_points(character: Character, pose: WorldPose, contacts: Contacts) -> tuple[np.ndarray, np.ndarray]:
    """World sole points of both feet and which bear weight.

    Parameters
    ----------
    character : Character
        The skeleton's character (its soles, :attr:`segue.character.Character.sole`).
    pose : WorldPose
        World transforms of the ``F`` frames.
    contacts : Contacts
        Heel and toe contacts of the ``F`` frames (the heel pad and the forefoot of each foot).

    Returns
    -------
    points : ndarray, shape (F, 2 K, 3)
        World sole points, file units: the left foot's :data:`segue.character.sole.SOLE_POINTS`, then the right's.
    active : ndarray, shape (F, 2 K)
        Bool: a heel contact activates the heel pad, a toe contact the forefoot.
    """
    sole = character.soles("support polygons")
    points = sole.points(pose)
    frames = points.shape[0]
    return points.reshape(frames, -1, 3), sole.active(contacts).reshape(frames, -1)


@dataclass(frozen=True)
class SupportPoint:
    """A user-given support point: a fixed world position, or a skeleton point (joint or ``'<joint>/End Site'``)
    followed over the frames, active on ``frames`` (``[start, stop)`` intervals; all frames when empty)."""

    position: tuple[float, float, float] | None = None
    point: str | None = None
    frames: tuple[tuple[int, int], ...] = ()


def read_support_points(path: str | os.PathLike) -> list[SupportPoint]:
    """Support points from a JSON file: ``{"points": [{"position": [x, y, z], "frames": [[a, b]]},
    {"joint": "LeftHand", "frames": [[20, 60]]}]}`` (``"joint"`` names a joint or ``'<joint>/End Site'``;
    ``"frames"`` optional: 0-based ``[start, stop)`` intervals); see :mod:`segue.io.support_points`."""
    return [SupportPoint(**entry) for entry in read_support_entries(path)]


def user_support_points(
    skeleton: Skeleton, pose: WorldPose, points: list[SupportPoint]
) -> tuple[np.ndarray, np.ndarray]:
    """World positions and activity of user-given support points.

    Parameters
    ----------
    skeleton : Skeleton
        Names the joints and End Sites that ``points`` follow.
    pose : WorldPose
        World transforms of the ``F`` frames (``points (F, J + E, 3)``, file units).
    points : list of SupportPoint
        The ``U`` support points.

    Returns
    -------
    positions : ndarray, shape (F, U, 3)
        World positions, file units.
    active : ndarray, shape (F, U)
        Bool: the point supports at that frame.

    Raises
    ------
    ValueError
        For frames outside the clip.
    """
    frames = len(pose.points)
    positions = np.zeros((frames, len(points), 3))
    active = np.zeros((frames, len(points)), dtype=bool)
    for u, support in enumerate(points):
        if support.point is None:
            positions[:, u] = support.position
        else:
            positions[:, u] = pose.points[:, point_index(skeleton, support.point)]
        if not support.frames:
            active[:, u] = True
        for start, stop in support.frames:
            if not 0 <= start < stop <= frames:
                raise ValueError(f"support point {u}: frames [{start}, {stop}) outside the clip's 0..{frames}")
            active[start:stop, u] = True
    return positions, active


def support_polygons(
    motion: Motion,
    contacts: Contacts | np.ndarray,
    body: BodyMap | None = None,
    scene: Scene | None = None,
    support_points: list[SupportPoint] = (),
    *,
    frames: slice = slice(None),
    character: Character | None = None,
) -> SupportPolygons:
    """The support polygon of every frame from foot contacts and user-given support points.

    Parameters
    ----------
    motion : Motion
        The motion (``F`` frames).
    contacts : Contacts or array_like
        Heel and toe contacts, or a bool array ``(F, 4)`` in :data:`segue.model.contacts.CONTACT_POINTS` order.
    body, scene : BodyMap, Scene, optional
        Build the character (:func:`segue.character.character_of`) when ``character`` is None: found from ``motion`` when None.
    support_points : list of SupportPoint
        User-given support points (a seat, a hand on a table).
    frames : slice
        The frames whose polygons to build; all by default.
    character : Character, optional
        The skeleton's character (body map, scene, soles); ``body`` and ``scene`` are not used with it.

    Returns
    -------
    SupportPolygons
        Ground-plane coordinates, file units, one polygon per frame of ``frames``.
    """
    character = character_of(motion, character, body, scene)
    return pose_support_polygons(character, WorldPose.of(motion), as_contacts(contacts, motion.num_frames),
                                 support_points, frames=frames)


def all_support_points(
    character: Character, pose: WorldPose, contacts: Contacts, support_points: list[SupportPoint] = ()
) -> tuple[np.ndarray, np.ndarray]:
    """The sole points of the feet (:func:`foot_support_points`) and the user-given support points.

    Parameters
    ----------
    character : Character
        The skeleton's character.
    pose : WorldPose
        World transforms of the ``F`` frames.
    contacts : Contacts
        Heel and toe contacts of the ``F`` frames.
    support_points : list of SupportPoint
        User-given support points.

    Returns
    -------
    points : ndarray, shape (F, P, 3)
        World positions, file units.
    active : ndarray, shape (F, P)
        Bool: the point supports at that frame.
    """
    points, active = foot_support_points(character, pose, contacts)
    if support_points:
        extra, extra_active = user_support_points(character.skeleton, pose, list(support_points))
        points = np.concatenate((points, extra), axis=1)
        active = np.concatenate((active, extra_active), axis=1)
    return points, active


def pose_support_polygons(
    character: Character,
    pose: WorldPose,
    contacts: Contacts,
    support_points: list[SupportPoint] = (),
    *,
    frames: slice = slice(None),
    reach: int = 0,
) -> SupportPolygons:
    """:func:`support_polygons` of frames whose world transforms are computed.

    Parameters
    ----------
    character : Character
        The skeleton's character (body map, scene, soles).
    pose : WorldPose
        World transforms of the ``F`` frames.
    contacts : Contacts
        Heel and toe contacts of the ``F`` frames.
    support_points : list of SupportPoint
        User-given support points.
    frames : slice
        The frames whose polygons to build.
    reach : int
        Each frame's polygon holds the support points of the frames within this many frames of it, each where it
        is on its own frame (0: the frame's own support).

    Returns
    -------
    SupportPolygons
        Ground-plane coordinates, file units.
    """
    points, active = all_support_points(character, pose, contacts, support_points)
    ground = character.scene.ground(points)
    if reach:
        # the hull of the frames around a frame is that of their own hulls' vertices: fewer points to wrap
        own = convex_polygons(ground, active)
        ground, active = within_frames(own.vertices, np.arange(own.vertices.shape[1]) < own.counts[:, None], reach)
    return convex_polygons(ground[frames], active[frames])


def within_frames(points: np.ndarray, active: np.ndarray, reach: int) -> tuple[np.ndarray, np.ndarray]:
    """Every frame's points with those of the frames within ``reach`` frames of it (none beyond the ends).

    Parameters
    ----------
    points : ndarray, shape (F, P, D)
        Points per frame.
    active : ndarray, shape (F, P)
        Bool: which are active.
    reach : int
        Frames on either side.

    Returns
    -------
    points : ndarray, shape (F, (2 reach + 1) P, D)
    active : ndarray, shape (F, (2 reach + 1) P)
    """
    frames = len(points)
    index = np.arange(frames)[:, None] + np.arange(-reach, reach + 1)
    inside = (index >= 0) & (index < frames)
    index = np.clip(index, 0, frames - 1)
    spread = active[index] & inside[..., None]
    return points[index].reshape(frames, -1, points.shape[-1]), spread.reshape(frames, -1)
