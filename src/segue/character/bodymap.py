"""The body map: which joints are the legs, arms, spine, neck and head of a skeleton.

Found from joint names (the rules below cover CMU, LaFAN1, Mixamo with any ``prefix:``, Bandai, GAMES-105,
Arena, mocapbank, iClone / Character Creator, MakeHuman, DAZ and similar rigs) and the hierarchy; where the
names do not tell, from the tree and the geometry of the motion (:func:`find_by_geometry`); a mapping file
overrides either. ``docs/skeletons.md`` shows how to write one.

Points
------
Limb members are *point indices*: ``0 .. J-1`` are joints, ``J .. J+E-1`` are End Sites in skeleton order,
the same order as :func:`segue.kinematics.forward.world_positions` with ``end_sites=True``. An End Site stands in
where a rig has no joint (the toe of an Arena ankle, the wrist at the end of Bandai's forearm).

Name rules
----------
A name is reduced to a side (left/right/none) and a *part*: the namespace before ``:`` is dropped, the side
token is removed (``Left``/``Right``, ``l``/``r`` before a capital or a separator, ``_L``/``.l`` suffixes,
``_L_`` inside), as are ``jnt``/``joint`` and digits; what is left is lower-cased letters. Each limb is then
found from its end upwards: the foot (``foot``, ``ankle``), the knee above it (``knee``, ``calf``, ``shin``,
``leg``, ``lowleg``, ``lowerleg``) and the hip above that (``thigh``, ``upleg``, ``upperleg``, ``hip``); the hand
(``hand``, ``wrist``), elbow (``forearm``, ``lowarm``, ``lowerarm``, ``elbow``), upper arm (``arm``, ``uparm``,
``upperarm``, ``shoulder``) and clavicle (``shoulder``, ``collar``, ``clavicle``). Twist and helper bones
(``twist``, ``share``, ``roll``) in the chain are skipped, and a segment split in two (``upperleg01``,
``upperleg02``) counts from its upper part. The chest is the lowest common ancestor of the arms, the pelvis
that of the hips and the chest; the spine runs from the pelvis to the chest, the neck from the chest to the head.
"""

from __future__ import annotations

import os
import re
from dataclasses import asdict, dataclass
from itertools import combinations

import numpy as np

from ..io.mapping import LIMB_PARTS, read_mapping
from ..kinematics.forward import WorldPose
from ..model.contacts import CONTACT_POINTS
from ..model.motion import Motion
from ..model.rotation import quat_identity
from ..model.skeleton import Skeleton
from .settings import BodyMapSettings

#: the limbs of a body map, as a mapping file names them.
LIMBS = LIMB_PARTS


_FOOT = {"foot", "ankle"}


_KNEE = {"knee", "calf", "shin", "leg", "lowleg", "lowerleg"}


_THIGH = {"thigh", "upleg", "upperleg", "hip"}


_TOE = {"toe", "toes", "toebase", "toejoint"}


_HAND = {"hand", "wrist"}


_ELBOW = {"forearm", "lowarm", "lowerarm", "elbow"}


_UPPER_ARM = {"arm", "uparm", "upperarm", "shoulder"}


_HELPER = re.compile(r"twist|share|roll", re.IGNORECASE)


_PARTS = "|".join(sorted(_FOOT | _KNEE | _THIGH | _TOE | _HAND | _ELBOW | _UPPER_ARM | {"collar", "clavicle"}, key=len, reverse=True))


_SIDE_PATTERNS = [
    (re.compile(r"^(left|right)", re.IGNORECASE), ""),
    (re.compile(r"^([lr])(?=[A-Z_.\-])"), ""),
    (re.compile(rf"^([lr])(?=({_PARTS}))"), ""),
    (re.compile(r"[_.\-]([lr])$", re.IGNORECASE), ""),
    (re.compile(r"(?:^|_)([lr])_", re.IGNORECASE), "_"),
]


class BodyMapError(ValueError):
    """The body map could not be found: the message says which parts are missing."""


@dataclass(frozen=True)
class Limb:
    """One leg or arm, as point indices (see the module docstring).

    Attributes
    ----------
    upper : int
        Hip (upper leg) or upper arm joint: the limb's 3-DOF root ``S1``.
    middle : int
        Knee or elbow joint ``F``.
    end : int
        Ankle or wrist point ``S2`` (a joint, or an End Site where the rig has none).
    tip : int or None
        Toe or hand-end point.
    girdle : int or None
        Clavicle joint of an arm.
    """

    upper: int
    middle: int
    end: int
    tip: int | None = None
    girdle: int | None = None


@dataclass(frozen=True)
class BodyMap:
    """The parts of a human skeleton as point indices.

    Attributes
    ----------
    pelvis : int
        The joint both legs and the spine hang from.
    chest : int
        The joint both arms hang from.
    spine : tuple of int
        Joints from just above the pelvis up to the chest (inclusive).
    neck : tuple of int
        Joints between the chest and the head.
    head : int
        The head joint.
    head_top : int or None
        The End Site above the head (None also when it sits on the head joint).
    left_leg, right_leg, left_arm, right_arm : Limb
        The limbs.
    method : str
        How the limbs and the head were found: ``"names"``, ``"geometry"``, ``"a mapping"`` or several of them
        joined by ``" and "`` (e.g. ``"names and geometry"``).
    """

    pelvis: int
    chest: int
    spine: tuple[int, ...]
    neck: tuple[int, ...]
    head: int
    head_top: int | None
    left_leg: Limb
    right_leg: Limb
    left_arm: Limb
    right_arm: Limb
    method: str = "names"

    def limb(self, name: str) -> Limb:
        """The limb of a name.

        Parameters
        ----------
        name : str
            ``left_leg``, ``right_leg``, ``left_arm`` or ``right_arm``.

        Returns
        -------
        Limb
        """
        if name not in LIMBS:
            raise KeyError(f"no limb {name!r}: expected one of {', '.join(LIMBS)}")
        return getattr(self, name)

    @property
    def legs(self) -> tuple[Limb, Limb]:
        """``(left_leg, right_leg)``."""
        return self.left_leg, self.right_leg

    @property
    def arms(self) -> tuple[Limb, Limb]:
        """``(left_arm, right_arm)``."""
        return self.left_arm, self.right_arm

    def named(self, skeleton: Skeleton) -> dict:
        """The map with names instead of indices (End Sites as ``'<joint>/End Site'``), e.g. for JSON.

        Parameters
        ----------
        skeleton : Skeleton
            The skeleton the indices refer to.

        Returns
        -------
        dict
            The fields of the map, limbs as dicts of names, ``method`` as it is.
        """

        def name(point: int | None) -> str | None:
            return None if point is None else point_name(skeleton, point)

        result = {
            "pelvis": name(self.pelvis),
            "chest": name(self.chest),
            "spine": [name(j) for j in self.spine],
            "neck": [name(j) for j in self.neck],
            "head": name(self.head),
            "head_top": name(self.head_top),
        }
        for limb in LIMBS:
            result[limb] = {k: name(v) for k, v in asdict(getattr(self, limb)).items()}
        result["method"] = self.method
        return result


def point_name(skeleton: Skeleton, point: int) -> str:
    """The name of a point index.

    Parameters
    ----------
    skeleton : Skeleton
        ``J`` joints and their End Sites.
    point : int
        A joint (``< J``) or an End Site (``J + e``).

    Returns
    -------
    str
        The joint name, or ``'<parent joint>/End Site'``.
    """
    if point < skeleton.num_joints:
        return skeleton.names[point]
    parent = skeleton.end_site_parents[point - skeleton.num_joints]
    return f"{skeleton.names[parent]}/End Site"


def point_index(skeleton: Skeleton, name: str) -> int:
    """The point index of a joint name or of ``'<joint>/End Site'`` (the first End Site of that joint).

    Parameters
    ----------
    skeleton : Skeleton
        The skeleton.
    name : str
        The name.

    Returns
    -------
    int
        A joint index, or ``J + e`` for End Site ``e``.

    Raises
    ------
    KeyError
        Naming the joint, when absent or without an End Site.
    """
    if name.endswith("/End Site"):
        joint = skeleton.index(name[: -len("/End Site")])
        sites = np.flatnonzero(skeleton.end_site_parents == joint)
        if not len(sites):
            raise KeyError(f"joint {skeleton.names[joint]!r} has no End Site")
        return skeleton.num_joints + int(sites[0])
    return skeleton.index(name)


def body_root(skeleton: Skeleton, body: BodyMap) -> int | None:
    """The joint whose translation moves the body.

    On the path from the root down to the pelvis, the one nearest the pelvis with all three position channels
    (the pelvis itself when it has them). Translating it carries the pelvis, and with it every limb, the spine
    and the head, and leaves the joints above it as they are: a reference root that stays at the origin
    (Bandai's ``joint_Root`` above ``Hips``) keeps its values. Editing it keeps the skeleton's channel layout.

    Parameters
    ----------
    skeleton : Skeleton
        The skeleton.
    body : BodyMap
        Its body map.

    Returns
    -------
    int or None
        The joint, or None when no joint on that path has three position channels.
    """
    joint = body.pelvis
    while joint >= 0:
        if len(skeleton.position_axes(joint)) == 3:
            return int(joint)
        joint = int(skeleton.parents[joint])
    return None


def split_name(name: str) -> tuple[str | None, str]:
    """The side and the part of a joint name (module docstring, *Name rules*).

    Parameters
    ----------
    name : str
        A joint name.

    Returns
    -------
    side : str or None
        ``'left'``, ``'right'`` or None.
    part : str
        Lower-case letters.
    """
    name = name.rsplit(":", 1)[-1]
    name = re.sub(r"^CC_Base_", "", name)
    side = None
    for pattern, replacement in _SIDE_PATTERNS:
        match = pattern.search(name)
        if match:
            side = "left" if match.group(1).lower().startswith("l") else "right"
            name = name[: match.start()] + replacement + name[match.end() :]
            break
    part = re.sub(r"(?i)jnt|joint", "", name) if not re.fullmatch(r"(?i)toejoint", name) else name
    part = re.sub(r"[^a-z]", "", part.lower())
    return side, part


def find_body_map(source: Skeleton | Motion, mapping: dict | str | os.PathLike | None = None, *,
                  settings: BodyMapSettings | None = None) -> BodyMap:
    """Find the body map of a skeleton (or of a motion's skeleton) by the name rules, else by its geometry.

    Parts the name rules do not find are taken from :func:`find_by_geometry`, which uses frames of the motion
    when ``source`` is a :class:`~segue.model.motion.Motion` (better: the zero pose of many rigs is not
    upright) and the zero pose otherwise. A :class:`segue.character.Character` holds the body map it found.

    Parameters
    ----------
    source : Skeleton or Motion
        The skeleton, or a motion of it.
    mapping : dict or path-like, optional
        Overrides (a dict or a JSON file, :mod:`segue.io.mapping`): joints (or ``'<joint>/End Site'``) for any
        of the fields of :class:`BodyMap`; limbs are dicts with the fields of :class:`Limb`, e.g.
        ``{"left_leg": {"upper": "LThigh", "middle": "LShin", "end": "LFoot", "tip": "LToe"}, "head": "Head"}``.
    settings : BodyMapSettings, optional
        The settings of the geometric fallback (:func:`find_by_geometry`).

    Returns
    -------
    BodyMap

    Raises
    ------
    BodyMapError
        Naming what neither way found, or what is wrong with the mapping.
    """
    skeleton = source.skeleton if isinstance(source, Motion) else source
    overrides = _mapping_points(skeleton, mapping)
    found, missing = _by_name(skeleton, overrides)
    source_of = {key: "a mapping" if key in overrides else "names" for key in found}
    if missing:
        found.update(_by_geometry(skeleton, source if isinstance(source, Motion) else None, found, missing, settings))
        source_of.update({key: "geometry" for key in missing})
    method = " and ".join(kind for kind in ("names", "geometry", "a mapping") if kind in source_of.values())
    legs = (found["left_leg"], found["right_leg"])
    arms = (found["left_arm"], found["right_arm"])
    head = found["head"]
    chest = overrides.get(
        "chest", _common_ancestor(skeleton, arms[0].girdle or arms[0].upper, arms[1].girdle or arms[1].upper)
    )
    pelvis = overrides.get(
        "pelvis",
        _common_ancestor(skeleton, _common_ancestor(skeleton, legs[0].upper, legs[1].upper), chest),
    )
    spine = overrides.get("spine", tuple(skeleton.chain(pelvis, chest)[1:]) if _is_below(skeleton, chest, pelvis) else ())
    neck = overrides.get("neck", tuple(skeleton.chain(chest, head)[1:-1]) if _is_below(skeleton, head, chest) else ())
    head_top = overrides.get("head_top", _head_top(skeleton, head))
    return BodyMap(pelvis, chest, tuple(spine), tuple(neck), head, head_top, *legs, *arms, method=method)


def _by_name(skeleton: Skeleton, overrides: dict) -> tuple[dict, dict[str, str]]:
    """The limbs and the head found by the name rules (or given by the mapping ``overrides``), and what is
    missing: ``{part: what a name like it would look like}``."""
    names = [split_name(n) for n in skeleton.names]
    found: dict[str, Limb | int | None] = {}
    missing: dict[str, str] = {}
    for side in ("left", "right"):
        title = side.title()
        for limb, finder, example in (
            ("leg", _find_leg, f"hip, knee and foot joints named like '{title}UpLeg', '{title}Leg', '{title}Foot'"),
            ("arm", _find_arm, f"upper arm, forearm and hand joints named like '{title}Arm', '{title}ForeArm', '{title}Hand'"),
        ):
            key = f"{side}_{limb}"
            found[key] = overrides.get(key) or finder(skeleton, names, side)
            if found[key] is None:
                missing[key] = f"{side} {limb} ({example})"
    found["head"] = overrides.get("head", _find_head(skeleton, names))
    if found["head"] is None:
        missing["head"] = "head (a joint named like 'Head')"
    return found, missing


def _by_geometry(skeleton: Skeleton, motion: Motion | None, found: dict, missing: dict[str, str],
                 settings: BodyMapSettings | None) -> dict:
    """The ``missing`` parts from :func:`find_by_geometry`, checked against the ``found`` ones (BodyMapError
    saying what neither way found, or that they disagree)."""
    try:
        geometric = find_by_geometry(skeleton, motion, settings=settings)
    except BodyMapError as error:
        by_name = (
            "no legs, arms or head (joints named like 'LeftUpLeg', 'LeftArm', 'Head')"
            if len(missing) == len(found)
            else "no " + "; no ".join(missing.values())
        )
        raise BodyMapError(
            f"cannot find the body map: by name, {by_name}; by geometry, {error}. "
            "Give a mapping file (see docs/skeletons.md)."
        ) from None
    filled = {key: geometric[key] for key in missing}
    uppers = [{**found, **filled}[limb].upper for limb in LIMBS]
    if len(set(uppers)) < len(uppers):
        raise BodyMapError(
            "cannot find the body map: the parts found by name and by geometry disagree (two limbs start at "
            "one joint). Give a mapping file (see docs/skeletons.md)."
        )
    return filled


def _find_head(skeleton: Skeleton, names) -> int | None:
    heads = [j for j, (_, p) in enumerate(names) if p.endswith("head") and not re.search(r"end|top|nub", p)]
    return min(heads, key=lambda j: _depth(skeleton, j)) if heads else None


def _depth(skeleton: Skeleton, joint: int) -> int:
    depth = 0
    while skeleton.parents[joint] >= 0:
        joint = skeleton.parents[joint]
        depth += 1
    return depth


def _is_below(skeleton: Skeleton, joint: int, ancestor: int) -> bool:
    while joint >= 0:
        if joint == ancestor:
            return True
        joint = skeleton.parents[joint]
    return False


def _common_ancestor(skeleton: Skeleton, a: int, b: int) -> int:
    ancestors = set()
    while a >= 0:
        ancestors.add(a)
        a = skeleton.parents[a]
    while b not in ancestors:
        b = skeleton.parents[b]
        if b < 0:
            raise BodyMapError("the limbs do not hang from one body (no common ancestor)")
    return int(b)


def _head_top(skeleton: Skeleton, head: int) -> int | None:
    """The first End Site of the head that lies away from it (Bandai's sits on the head joint: no top)."""
    scale = np.abs(skeleton.offsets).max(initial=0.0)
    for site in np.flatnonzero(skeleton.end_site_parents == head):
        if np.linalg.norm(skeleton.end_site_offsets[site]) > 1e-6 * scale:
            return skeleton.num_joints + int(site)
    return None


def _first_end_site(skeleton: Skeleton, joint: int) -> int | None:
    sites = np.flatnonzero(skeleton.end_site_parents == joint)
    return skeleton.num_joints + int(sites[0]) if len(sites) else None


def _candidates(skeleton: Skeleton, parts, side: str, names: set[str]) -> list[int]:
    found = [j for j, (s, p) in enumerate(parts) if s == side and p in names]
    return sorted(found, key=lambda j: (_depth(skeleton, j), j))


def _climb(skeleton: Skeleton, parts, joint: int, names: set[str]) -> int | None:
    """From the parent of ``joint`` up past helper bones, the topmost of consecutive joints whose part is in ``names``."""
    parent = skeleton.parents[joint]
    while parent >= 0 and _HELPER.search(skeleton.names[parent]):
        parent = skeleton.parents[parent]
    if parent < 0 or parts[parent][1] not in names:
        return None
    while skeleton.parents[parent] >= 0 and parts[skeleton.parents[parent]][1] == parts[parent][1]:
        parent = skeleton.parents[parent]
    return int(parent)


def _find_leg(skeleton: Skeleton, parts, side: str) -> Limb | None:
    for foot in _candidates(skeleton, parts, side, _FOOT):
        knee = _climb(skeleton, parts, foot, _KNEE)
        hip = _climb(skeleton, parts, knee, _THIGH) if knee is not None else None
        if hip is None:
            continue
        toes = [j for j in _candidates(skeleton, parts, side, _TOE) if _is_below(skeleton, j, foot)]
        tip = toes[0] if toes else _first_end_site(skeleton, foot)
        return Limb(hip, knee, foot, tip)
    return None


def _find_arm(skeleton: Skeleton, parts, side: str) -> Limb | None:
    for hand in _candidates(skeleton, parts, side, _HAND):
        elbow = _climb(skeleton, parts, hand, _ELBOW)
        if elbow is not None:
            return _arm_from(skeleton, parts, elbow, hand, _first_end_site(skeleton, hand))
    # No hand joint (Bandai): the forearm's End Site is the wrist.
    for elbow in _candidates(skeleton, parts, side, _ELBOW):
        wrist = _first_end_site(skeleton, elbow)
        if wrist is not None and not skeleton.children[elbow]:
            return _arm_from(skeleton, parts, elbow, wrist, None)
    return None


def _arm_from(skeleton: Skeleton, parts, elbow: int, wrist: int, tip: int | None) -> Limb | None:
    upper = _climb(skeleton, parts, elbow, _UPPER_ARM)
    if upper is None:
        return None
    parent = skeleton.parents[upper]
    girdle = parent if parent >= 0 and re.search(r"shoulder|collar|clavicle", parts[parent][1]) else None
    return Limb(upper, elbow, wrist, tip, None if girdle is None else int(girdle))


def _mapping_points(skeleton: Skeleton, mapping: dict | str | os.PathLike | None) -> dict:
    """Mapping overrides (:func:`segue.io.mapping.read_mapping`) as point indices (limbs as :class:`Limb`)."""
    if mapping is None:
        return {}
    try:
        points = read_mapping(mapping, lambda name: point_index(skeleton, name))
    except ValueError as error:
        raise BodyMapError(str(error)) from None
    return {key: Limb(**value) if key in LIMBS else tuple(value) if key in ("spine", "neck") else value
            for key, value in points.items() if key != "method"}  # the map's method is how it is found now


def find_by_geometry(skeleton: Skeleton, motion: Motion | None = None, *,
                     settings: BodyMapSettings | None = None) -> dict:
    """The limbs and the head of a skeleton from its tree and its geometry alone, whatever the joints are called.

    Looks at ``settings.geometry_frames`` frames of ``motion`` (or the zero pose when it is None):

    1. *Limbs* are mirrored pairs of sibling chains: two children of one joint whose subtrees have about the
       same size and reach (the longest path to a leaf). The two pairs with the longest reach that do not
       contain each other are the legs and the arms; they must hang from two different joints, the pelvis
       and the chest. The legs are the pair that reaches farthest away from the other pair's joint.
    2. Along each limb's main path (from its top, always into the child with the longest reach), the upper,
       middle and end joints are the ends of two consecutive straight stretches (straight within
       ``settings.straight`` in every frame, so twist and split bones in between are passed over), long and even:
       the split with the largest ``shorter² / longer``. A stretch does not run through a joint where
       something other than helper bones branches off (fingers at the hand), and the upper joint is not at
       the place of the joint the limb hangs from (CMU's ``LeftShoulder`` and ``LHipJoint``). The joint
       before an arm's upper joint is its clavicle; the point after a leg's end is its toe.
    3. *Left and right*: up is from the pelvis to the chest, forward the way the knees bend (else the way the
       feet point), left = up × forward.
    4. The *head* is on the longest branch of the chest that is not an arm: the last joint of its chain that
       has anything below it, before the chain first branches (face bones), passing back over joints at the
       same place as their parent.

    Parameters
    ----------
    skeleton : Skeleton
        The skeleton.
    motion : Motion, optional
        A motion of it, whose frames show its geometry better than the zero pose.
    settings : BodyMapSettings, optional
        How straight a limb segment must be, and how many frames are looked at (default
        :class:`segue.character.settings.BodyMapSettings`).

    Returns
    -------
    dict
        ``{"left_leg": Limb, "right_leg": Limb, "left_arm": Limb, "right_arm": Limb, "head": int}``.

    Raises
    ------
    BodyMapError
        Saying what was not found.
    """
    settings = BodyMapSettings() if settings is None else settings
    tree = _Tree(skeleton, _sample_poses(skeleton, motion, settings.geometry_frames), settings.straight)
    pairs = tree.limb_pairs()
    if len(pairs) < 2:
        raise BodyMapError(
            f"found {len(pairs)} of the two pairs of limbs it needs (mirrored chains of joints hanging from "
            "one joint, as the legs from the pelvis and the arms from the chest)"
        )
    (pa, a1, a2), (pb, b1, b2) = pairs
    if pa == pb:
        raise BodyMapError(f"both pairs of limbs hang from the joint {skeleton.names[pa]!r}: no spine between them")
    if tree.outreach(pa, (a1, a2), pb) < tree.outreach(pb, (b1, b2), pa):
        (pa, a1, a2), (pb, b1, b2) = (pb, b1, b2), (pa, a1, a2)
    legs = [tree.limb(top, arm=False) for top in (a1, a2)]
    arms = [tree.limb(top, arm=True) for top in (b1, b2)]
    left = tree.left_direction(pa, pb, legs)
    result = {}
    for kind, (first, second) in (("leg", legs), ("arm", arms)):
        apart = tree.limb_centre(first) - tree.limb_centre(second)
        side = np.median(np.einsum("fi,fi->f", apart, left))
        result[f"left_{kind}"], result[f"right_{kind}"] = (first, second) if side > 0 else (second, first)
    result["head"] = tree.head(pb, (b1, b2))
    return result


def _sample_poses(skeleton: Skeleton, motion: Motion | None, count: int) -> np.ndarray:
    """World positions ``(S, J + E, 3)`` of the points of ``count`` evenly spaced frames (or of the zero pose)."""
    if motion is None:
        rotations, translations = quat_identity((1, skeleton.num_joints)), skeleton.offsets[None]
    else:
        frames = np.unique(np.linspace(0, motion.num_frames - 1, min(count, motion.num_frames)).astype(int))
        rotations, translations = motion.rotations[frames], motion.translations[frames]
    return WorldPose.compute(skeleton, rotations, translations).points


class _Tree:
    """The points of a skeleton (joints, then End Sites) as a tree, with their positions in some frames."""

    def __init__(self, skeleton: Skeleton, points: np.ndarray, straight: float):
        self.skeleton = skeleton
        self.points = points
        self.straight = straight  # BodyMapSettings.straight
        self.joints = skeleton.num_joints
        self.parent = np.concatenate((skeleton.parents, skeleton.end_site_parents))
        self.children: list[list[int]] = [[] for _ in self.parent]
        for point, parent in enumerate(self.parent):
            if parent >= 0:
                self.children[parent].append(point)
        has_parent = self.parent >= 0
        self.bone = np.zeros(len(self.parent))  # length of the bone into each point
        self.bone[has_parent] = np.median(
            np.linalg.norm(points[:, has_parent] - points[:, self.parent[has_parent]], axis=-1), axis=0
        )
        self.reach = np.zeros(len(self.parent))  # longest path from a point down to a leaf
        self.size = np.ones(len(self.parent), dtype=int)  # points in the subtree
        for point in range(len(self.parent) - 1, -1, -1):  # children come after their parents
            parent = self.parent[point]
            if parent >= 0:
                self.reach[parent] = max(self.reach[parent], self.bone[point] + self.reach[point])
                self.size[parent] += self.size[point]
        self.scale = max(float(self.reach.max()), 1e-300)

    def below(self, point: int, ancestor: int) -> bool:
        while point >= 0:
            if point == ancestor:
                return True
            point = self.parent[point]
        return False

    def limb_pairs(self) -> list[tuple[int, int, int]]:
        """The two longest mirrored pairs of sibling chains ``(joint, child, child)``, longest first."""
        candidates = []
        for joint in range(self.joints):
            kids = [c for c in self.children[joint] if c < self.joints]
            for a, b in combinations(kids, 2):
                reach_a, reach_b = self.bone[a] + self.reach[a], self.bone[b] + self.reach[b]
                shorter = min(reach_a, reach_b)
                if (
                    shorter > 1e-6 * self.scale
                    and shorter >= 0.9 * max(reach_a, reach_b)
                    and min(self.size[a], self.size[b]) >= 0.75 * max(self.size[a], self.size[b])
                ):
                    candidates.append((shorter, joint, a, b))
        chosen: list[tuple[int, int, int]] = []
        for _, joint, a, b in sorted(candidates, reverse=True):
            tops = (a, b)
            if all(not self.below(x, y) and not self.below(y, x) for _, *other in chosen for x in tops for y in other):
                chosen.append((joint, a, b))
            if len(chosen) == 2:
                break
        return chosen

    def main_path(self, top: int) -> list[int]:
        """From ``top`` down, always into the child with the longest reach, to a leaf."""
        path = [top]
        while self.children[path[-1]]:
            path.append(max(self.children[path[-1]], key=lambda c: (self.bone[c] + self.reach[c], -c)))
        return path

    def outreach(self, joint: int, tops: tuple[int, int], other: int) -> float:
        """How far the ends of a pair of limbs reach beyond ``joint``, away from ``other`` (median over frames)."""
        away = self.points[:, joint] - self.points[:, other]
        away /= np.maximum(np.linalg.norm(away, axis=-1, keepdims=True), 1e-300)
        ends = [self.main_path(top)[-1] for top in tops]
        reach = (self.points[:, ends] - self.points[:, joint, None]) @ away[..., None]
        return float(np.median(reach))

    def deviation(self, path: list[int], start: int, stop: int) -> float:
        """Largest distance, over frames, of the points of ``path`` between indices ``start`` and ``stop`` from
        the segment between them, as a fraction of its length (``inf`` when the segment has no length)."""
        if stop - start < 2:
            return 0.0
        first, last = self.points[:, path[start]], self.points[:, path[stop]]
        chord = last - first
        length = np.linalg.norm(chord, axis=-1)
        if np.any(length <= 1e-9 * self.scale):
            return np.inf
        inner = self.points[:, path[start + 1 : stop]] - first[:, None]
        along = np.einsum("fni,fi->fn", inner, chord) / length[:, None] ** 2
        off = np.linalg.norm(np.cross(inner, chord[:, None]), axis=-1) / length[:, None] ** 2
        outside = np.maximum(np.maximum(-along, along - 1.0), 0.0)
        return float(np.max(np.maximum(off, outside)))

    def limb(self, top: int, arm: bool) -> Limb:
        """The upper, middle and end points of the limb whose chain starts at ``top`` (see find_by_geometry)."""
        path = self.main_path(top)
        branching = [self.branches(path, i) for i in range(len(path))]
        splits = []
        for upper, middle, end in combinations(range(len(path)), 3):
            if path[middle] >= self.joints or self.bone[path[upper]] <= 1e-6 * self.scale:
                continue
            if max(self.deviation(path, upper, middle), self.deviation(path, middle, end)) > self.straight:
                continue
            if any(branching[upper + 1 : middle]) or any(branching[middle + 1 : end]):
                continue  # a stretch runs through the hand (fingers branch off), not along one limb segment
            lengths = [
                float(np.median(np.linalg.norm(self.points[:, path[b]] - self.points[:, path[a]], axis=-1)))
                for a, b in ((upper, middle), (middle, end))
            ]
            # Long and even: the shorter stretch times the evenness (shorter / longer). Ties (joints at one
            # place) go to the upper joint farthest down the chain and the middle and end nearest it.
            splits.append((min(lengths) ** 2 / max(max(lengths), 1e-300), upper, -middle, -end))
        if not splits:
            raise BodyMapError(
                f"the chain from {self.skeleton.names[top]!r} has no {'elbow' if arm else 'knee'}: it needs two "
                "straight stretches"
            )
        best = max(s[0] for s in splits)
        _, upper, middle, end = max(s for s in splits if s[0] >= best * (1 - 1e-9))
        middle, end = -middle, -end
        end_point = path[end]
        if arm:
            tip = _first_end_site(self.skeleton, end_point) if end_point < self.joints else None
            girdle = path[upper - 1] if upper > 0 else None
            return Limb(path[upper], path[middle], end_point, tip, girdle)
        return Limb(path[upper], path[middle], end_point, path[end + 1] if end + 1 < len(path) else None)

    def subtree(self, point: int) -> list[int]:
        """``point`` and every point below it."""
        found, todo = [], [point]
        while todo:
            found.append(todo.pop())
            todo.extend(self.children[found[-1]])
        return found

    def branches(self, path: list[int], index: int) -> bool:
        """Whether something other than helper bones branches off ``path`` at ``path[index]``.

        A helper lies on the path's next segment (twist bones) or has no length (share bones); fingers and
        toes do not.
        """
        joint = path[index]
        if index + 1 >= len(path):
            return False
        ahead = next((p for p in path[index + 1 :] if self.bone[p] > 1e-6 * self.scale), None)
        for child in self.children[joint]:
            if child == path[index + 1] or self.bone[child] + self.reach[child] <= 1e-6 * self.scale:
                continue
            if ahead is None:
                return True
            line = [joint, *self.subtree(child), ahead]
            if self.deviation(line, 0, len(line) - 1) > self.straight:
                return True
        return False

    def limb_centre(self, limb: Limb) -> np.ndarray:
        """Mean position ``(S, 3)`` of a limb's upper, middle and end points."""
        return self.points[:, [limb.upper, limb.middle, limb.end]].mean(axis=1)

    def left_direction(self, pelvis: int, chest: int, legs: list[Limb]) -> np.ndarray:
        """Per frame, the body's left ``(S, 3)``: up (pelvis to chest) × forward (knees, else toes)."""
        up = self.points[:, chest] - self.points[:, pelvis]
        up /= np.maximum(np.linalg.norm(up, axis=-1, keepdims=True), 1e-300)

        def horizontal(vectors: np.ndarray) -> np.ndarray:
            return vectors - np.einsum("fi,fi->f", vectors, up)[:, None] * up

        knees = horizontal(
            sum(self.points[:, leg.middle] - 0.5 * (self.points[:, leg.upper] + self.points[:, leg.end]) for leg in legs)
        )
        leg_length = sum(np.linalg.norm(self.points[:, leg.end] - self.points[:, leg.upper], axis=-1) for leg in legs)
        if np.median(np.linalg.norm(knees, axis=-1)) > 0.05 * np.median(leg_length):
            return np.cross(up, knees)  # bent knees point forward
        toes = [self.points[:, leg.tip] - self.points[:, leg.end] for leg in legs if leg.tip is not None]
        if toes:
            forward = horizontal(sum(toes))
            if np.median(np.linalg.norm(forward, axis=-1)) > 0.2 * np.median(np.linalg.norm(sum(toes), axis=-1)):
                return np.cross(up, forward)  # feet pointing forward, not down along the shin
        raise BodyMapError("cannot tell left from right: neither the knees nor the feet show which way the body faces")

    def head(self, chest: int, arm_tops: tuple[int, int]) -> int:
        """The head joint: along the longest branch of the chest that is not an arm (see find_by_geometry)."""
        branches = [c for c in self.children[chest] if c < self.joints and c not in arm_tops]
        if not branches:
            raise BodyMapError(f"no head: nothing but the arms hangs from the chest joint {self.skeleton.names[chest]!r}")
        joint = max(branches, key=lambda c: (self.bone[c] + self.reach[c], -c))
        chain = [joint]
        while True:
            kids = [c for c in self.children[joint] if c < self.joints]
            if len(kids) != 1 or not self.children[kids[0]]:
                break
            joint = kids[0]
            chain.append(joint)
        # A last bone much longer than those of the neck before it runs to the top of the skull (HeadTop_End).
        inner = [self.bone[j] for j in chain[1:-1]]
        if inner and self.bone[chain[-1]] >= 1.5 * max(inner):
            joint = chain[-2]
        while joint != chest and self.bone[joint] <= 1e-6 * self.scale:
            joint = int(self.parent[joint])
        return int(joint)


def foot_points(body: BodyMap) -> dict[str, int | None]:
    """The point index of each contact point: heels are ankles (``Limb.end``), toes are ``Limb.tip``.

    Parameters
    ----------
    body : BodyMap
        The body map whose legs hold the points.

    Returns
    -------
    dict
        ``{point: index or None}`` in :data:`segue.model.contacts.CONTACT_POINTS` order.
    """
    left, right = body.legs
    return {"left_heel": left.end, "left_toe": left.tip, "right_heel": right.end, "right_toe": right.tip}


def contact_point_indices(body: BodyMap) -> list[int]:
    """The four contact points as point indices; a leg without a toe point stands in its heel (its toe mask is
    then always empty).

    Parameters
    ----------
    body : BodyMap
        The body map whose legs hold the points (:func:`foot_points`).

    Returns
    -------
    list of int
        Four indices in :data:`segue.model.contacts.CONTACT_POINTS` order.
    """
    points = foot_points(body)
    return [points[n] if points[n] is not None else points[n.split("_")[0] + "_heel"] for n in CONTACT_POINTS]
