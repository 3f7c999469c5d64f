"""The body map: which joints are the legs, arms, spine, neck and head of a skeleton.

Found from joint names (the rules below cover CMU, LaFAN1, Mixamo with any ``prefix:``, Bandai, GAMES-105,
Arena, mocapbank, iClone / Character Creator, MakeHuman, DAZ and similar rigs) and the hierarchy, or given by
a mapping file that overrides what was found.

Points
------
Limb members are *point indices*: ``0 .. J-1`` are joints, ``J .. J+E-1`` are End Sites in skeleton order,
the same order as :func:`segue.kinematics.world_positions` with ``end_sites=True``. An End Site stands in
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

import json
import os
import re
from dataclasses import asdict, dataclass

import numpy as np

from .skeleton import Skeleton

LIMBS = ("left_leg", "right_leg", "left_arm", "right_arm")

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

    Attributes:
        upper: hip (upper leg) or upper arm joint — the limb's 3-DOF root ``S1``.
        middle: knee or elbow joint ``F``.
        end: ankle or wrist point ``S2`` (a joint, or an End Site where the rig has none).
        tip: toe or hand-end point, or None.
        girdle: clavicle joint of an arm, or None.
    """

    upper: int
    middle: int
    end: int
    tip: int | None = None
    girdle: int | None = None


@dataclass(frozen=True)
class BodyMap:
    """The parts of a human skeleton as point indices.

    Attributes:
        pelvis: the joint both legs and the spine hang from.
        chest: the joint both arms hang from.
        spine: joints from just above the pelvis up to the chest (inclusive).
        neck: joints between the chest and the head.
        head: the head joint.
        head_top: the End Site above the head, or None.
        left_leg, right_leg, left_arm, right_arm: the limbs.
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

    def limb(self, name: str) -> Limb:
        """The limb called ``left_leg``, ``right_leg``, ``left_arm`` or ``right_arm``."""
        if name not in LIMBS:
            raise KeyError(f"no limb {name!r}: expected one of {', '.join(LIMBS)}")
        return getattr(self, name)

    @property
    def legs(self) -> tuple[Limb, Limb]:
        return self.left_leg, self.right_leg

    @property
    def arms(self) -> tuple[Limb, Limb]:
        return self.left_arm, self.right_arm

    def named(self, skeleton: Skeleton) -> dict:
        """The map with names instead of indices (End Sites as ``'<joint>/End Site'``), e.g. for JSON."""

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
        return result


def point_name(skeleton: Skeleton, point: int) -> str:
    """Name of a point index: the joint name, or ``'<parent joint>/End Site'`` for an End Site."""
    if point < skeleton.num_joints:
        return skeleton.names[point]
    parent = skeleton.end_site_parents[point - skeleton.num_joints]
    return f"{skeleton.names[parent]}/End Site"


def point_index(skeleton: Skeleton, name: str) -> int:
    """Point index of a joint name or of ``'<joint>/End Site'`` (the first End Site of that joint)."""
    if name.endswith("/End Site"):
        joint = skeleton.index(name[: -len("/End Site")])
        sites = np.flatnonzero(skeleton.end_site_parents == joint)
        if not len(sites):
            raise KeyError(f"joint {skeleton.names[joint]!r} has no End Site")
        return skeleton.num_joints + int(sites[0])
    return skeleton.index(name)


def split_name(name: str) -> tuple[str | None, str]:
    """``(side, part)`` of a joint name: side ``'left'``, ``'right'`` or None; part in lower-case letters."""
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


def find_body_map(skeleton: Skeleton, mapping: dict | str | os.PathLike | None = None) -> BodyMap:
    """Find the body map of ``skeleton`` by the name rules; ``mapping`` (dict or JSON file) overrides parts.

    A mapping names joints (or ``'<joint>/End Site'``) for any of the fields of :class:`BodyMap`; limbs are
    dicts with the fields of :class:`Limb`, e.g. ``{"left_leg": {"upper": "LThigh", "middle": "LShin",
    "end": "LFoot", "tip": "LToe"}, "head": "Head"}``. Raises :class:`BodyMapError` naming what was not found.
    """
    overrides = _load_mapping(skeleton, mapping)
    parts = [split_name(n) for n in skeleton.names]
    missing: list[str] = []
    limbs: dict[str, Limb | None] = {}
    for side in ("left", "right"):
        limbs[f"{side}_leg"] = overrides.get(f"{side}_leg") or _find_leg(skeleton, parts, side, missing)
        limbs[f"{side}_arm"] = overrides.get(f"{side}_arm") or _find_arm(skeleton, parts, side, missing)
    head = overrides.get("head")
    if head is None:
        heads = [j for j, (_, p) in enumerate(parts) if p.endswith("head") and not re.search(r"end|top|nub", p)]
        head = min(heads, key=lambda j: _depth(skeleton, j)) if heads else None
        if head is None:
            missing.append("head (a joint named like 'Head')")
    if missing:
        raise BodyMapError(
            "cannot find the body map: no " + "; no ".join(missing)
            + ". Give a mapping file (see docs/skeletons.md)."
        )
    legs = (limbs["left_leg"], limbs["right_leg"])
    arms = (limbs["left_arm"], limbs["right_arm"])
    chest = overrides.get(
        "chest", _common_ancestor(skeleton, arms[0].girdle or arms[0].upper, arms[1].girdle or arms[1].upper)
    )
    pelvis = overrides.get(
        "pelvis",
        _common_ancestor(skeleton, _common_ancestor(skeleton, legs[0].upper, legs[1].upper), chest),
    )
    spine = overrides.get("spine", tuple(skeleton.chain(pelvis, chest)[1:]) if _is_below(skeleton, chest, pelvis) else ())
    neck = overrides.get("neck", tuple(skeleton.chain(chest, head)[1:-1]) if _is_below(skeleton, head, chest) else ())
    head_top = overrides.get("head_top", _first_end_site(skeleton, head))
    return BodyMap(pelvis, chest, tuple(spine), tuple(neck), head, head_top, *legs, *arms)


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


def _find_leg(skeleton: Skeleton, parts, side: str, missing: list[str]) -> Limb | None:
    for foot in _candidates(skeleton, parts, side, _FOOT):
        knee = _climb(skeleton, parts, foot, _KNEE)
        hip = _climb(skeleton, parts, knee, _THIGH) if knee is not None else None
        if hip is None:
            continue
        toes = [j for j in _candidates(skeleton, parts, side, _TOE) if _is_below(skeleton, j, foot)]
        tip = toes[0] if toes else _first_end_site(skeleton, foot)
        return Limb(hip, knee, foot, tip)
    missing.append(f"{side} leg (hip, knee and foot joints named like '{side.title()}UpLeg', '{side.title()}Leg', '{side.title()}Foot')")
    return None


def _find_arm(skeleton: Skeleton, parts, side: str, missing: list[str]) -> Limb | None:
    for hand in _candidates(skeleton, parts, side, _HAND):
        elbow = _climb(skeleton, parts, hand, _ELBOW)
        if elbow is not None:
            return _arm_from(skeleton, parts, elbow, hand, _first_end_site(skeleton, hand))
    # No hand joint (Bandai): the forearm's End Site is the wrist.
    for elbow in _candidates(skeleton, parts, side, _ELBOW):
        wrist = _first_end_site(skeleton, elbow)
        if wrist is not None and not skeleton.children[elbow]:
            return _arm_from(skeleton, parts, elbow, wrist, None)
    missing.append(f"{side} arm (upper arm, forearm and hand joints named like '{side.title()}Arm', '{side.title()}ForeArm', '{side.title()}Hand')")
    return None


def _arm_from(skeleton: Skeleton, parts, elbow: int, wrist: int, tip: int | None) -> Limb | None:
    upper = _climb(skeleton, parts, elbow, _UPPER_ARM)
    if upper is None:
        return None
    parent = skeleton.parents[upper]
    girdle = parent if parent >= 0 and re.search(r"shoulder|collar|clavicle", parts[parent][1]) else None
    return Limb(upper, elbow, wrist, tip, None if girdle is None else int(girdle))


def _load_mapping(skeleton: Skeleton, mapping: dict | str | os.PathLike | None) -> dict:
    """Mapping overrides as point indices (limbs as :class:`Limb`)."""
    if mapping is None:
        return {}
    source = "the mapping"
    if not isinstance(mapping, dict):
        source = os.fspath(mapping)
        try:
            with open(mapping, encoding="utf-8") as handle:
                mapping = json.load(handle)
        except (OSError, json.JSONDecodeError) as error:
            raise BodyMapError(f"{source}: cannot read the mapping file ({error})") from None
    result: dict = {}
    fields = {f for f in BodyMap.__dataclass_fields__}
    for key, value in mapping.items():
        if key not in fields:
            raise BodyMapError(f"{source}: unknown field {key!r} (expected {', '.join(sorted(fields))})")
        try:
            if key in LIMBS:
                if not isinstance(value, dict) or not {"upper", "middle", "end"} <= set(value):
                    raise BodyMapError(f"{source}: {key} needs 'upper', 'middle' and 'end'")
                result[key] = Limb(**{k: None if v is None else point_index(skeleton, v) for k, v in value.items()})
            elif key in ("spine", "neck"):
                result[key] = tuple(point_index(skeleton, v) for v in value)
            else:
                result[key] = None if value is None else point_index(skeleton, value)
        except (KeyError, TypeError) as error:
            raise BodyMapError(f"{source}: {key}: {error}") from None
    return result

