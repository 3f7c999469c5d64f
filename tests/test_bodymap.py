"""The body map on every shared skeleton, by name and by geometry alone, and the mapping-file override."""

from __future__ import annotations

import json
import re
import warnings
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from segue import Motion, read_bvh
from segue.character.bodymap import (
    LIMBS,
    BodyMapError,
    body_root,
    find_body_map,
    find_by_geometry,
    point_name,
    split_name,
)
from segue.character.settings import BodyMapSettings
from segue.data import bundled_path
from segue.kinematics.forward import fk
from segue.model.skeleton import Skeleton

from .conftest import NOT_HUMAN, SHARED, corpus_params, shared

DOCS = Path(__file__).resolve().parents[1] / "docs" / "skeletons.md"


def mirror_words(left: str, right: str):
    return lambda name: name.replace(left, right)


def mirror_first_letter(name: str) -> str:
    return name.replace("l", "r", 1) if name[0] == "l" else name


# Per rig: the left leg (upper, middle, end, tip), the left arm (girdle, upper, middle, end, tip), head,
# pelvis, chest, and how a left name becomes the right one. End Sites are '<joint>/End Site'.
CMU = dict(
    leg=("LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase"),
    arm=("LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", None),
    head="Head", pelvis="Hips", chest="Spine1", mirror=mirror_words("Left", "Right"),
)
MIXAMO = dict(CMU, chest="Spine2")
MIXAMO_BETA = dict(
    leg=("Beta:LeftUpLeg", "Beta:LeftLeg", "Beta:LeftFoot", "Beta:LeftToeBase"),
    arm=("Beta:LeftShoulder", "Beta:LeftArm", "Beta:LeftForeArm", "Beta:LeftHand", None),
    head="Beta:Head", pelvis="Beta:Hips", chest="Beta:Spine2", mirror=mirror_words("Left", "Right"),
)
RIGS = {
    "cmu-cgspeed__": CMU,
    "odd/dme__rest": CMU,
    "odd/npybvh__": CMU,
    "odd/fairmotion__pfnn_hierarchy": CMU,
    "bandai__": dict(
        leg=("UpperLeg_L", "LowerLeg_L", "Foot_L", "Toes_L"),
        arm=("Shoulder_L", "UpperArm_L", "LowerArm_L", "Hand_L", "Hand_L/End Site"),
        head="Head", pelvis="Hips", chest="Chest", mirror=mirror_words("_L", "_R"),
    ),
    "games105__": dict(
        leg=("lHip", "lKnee", "lAnkle", "lToeJoint"),
        arm=("lTorso_Clavicle", "lShoulder", "lElbow", "lWrist", "lWrist/End Site"),
        head="torso_head", pelvis="RootJoint", chest="lowerback_torso", mirror=mirror_first_letter,
    ),
    "arena__": dict(
        leg=("LeftHip", "LeftKnee", "LeftAnkle", "LeftAnkle/End Site"),
        arm=("LeftCollar", "LeftShoulder", "LeftElbow", "LeftWrist", "LeftWrist/End Site"),
        head="Head", pelvis="Hips", chest="Chest", mirror=mirror_words("Left", "Right"),
    ),
    "mocapbank__": dict(
        leg=("LeftHip", "LeftKnee", "LeftAnkle", "LeftAnkle/End Site"),
        arm=("LeftCollar", "LeftShoulder", "LeftElbow", "LeftWrist", "LeftWrist/End Site"),
        head="Head", pelvis="Hips", chest="Chest2", mirror=mirror_words("Left", "Right"),
    ),
    "mixamo-beta__": MIXAMO_BETA,
    "odd/bvh-python-alinen__t-pose": MIXAMO_BETA,
    "mixamo-mia__": dict(CMU, chest="Spine4"),
    "odd/mixamo-warrok__": MIXAMO,
    "iclone-cmu__": dict(
        leg=("CC_Base_L_Thigh", "CC_Base_L_Calf", "CC_Base_L_Foot", "CC_Base_L_ToeBase"),
        arm=("CC_Base_L_Clavicle", "CC_Base_L_Upperarm", "CC_Base_L_Forearm", "CC_Base_L_Hand", None),
        head="CC_Base_Head", pelvis="CC_Base_Hip", chest="CC_Base_Spine02", mirror=mirror_words("_L_", "_R_"),
    ),
    "lafan1-skeleton__": dict(
        leg=("LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToe"),
        arm=("LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "LeftHand/End Site"),
        head="Head", pelvis="Hips", chest="Spine2", mirror=mirror_words("Left", "Right"),
    ),
    "odd/lafan1-resolved__": dict(CMU, chest="Spine3"),
    "odd/rgbd__makehuman": dict(
        leg=("upperleg01.L", "lowerleg01.L", "foot.L", "toe1-1.L"),
        arm=("shoulder01.L", "upperarm01.L", "lowerarm01.L", "wrist.L", None),
        head="head", pelvis="root", chest="spine01", mirror=mirror_words(".L", ".R"),
    ),
    "odd/rgbd__blenderDAZ": dict(
        leg=("lhip", "lknee", "lfoot", "LeftToeBase"),
        arm=("lcollar", "lshoulder", "lelbow", "lhand", None),
        head="Head", pelvis="hip", chest="chest",
        mirror=lambda n: n.replace("Left", "Right") if n.startswith("Left") else mirror_first_letter(n),
    ),
    "odd/anim_utils__": dict(
        leg=("L_upLeg_jnt", "L_lowLeg_jnt", "L_foot_jnt", "L_toe_jnt"),
        arm=("L_shoulder_jnt", "L_upArm_jnt", "L_lowArm_jnt", "L_hand_jnt", None),
        head="head_jnt", pelvis="FK_back1_jnt", chest="FK_back3_jnt", mirror=mirror_words("L_", "R_"),
    ),
    "odd/bvhio__": dict(
        leg=("LeftUpLeg", "LeftLowLeg", "LeftFoot", "LeftFoot/End Site"),
        arm=("LeftCollar", "LeftUpArm", "LeftLowArm", "LeftHand", "LeftHand/End Site"),
        head="Head", pelvis="Hips", chest="Chest", mirror=mirror_words("Left", "Right"),
    ),
}
#: not bodies (conftest.NOT_HUMAN): what the message must say the geometry found.
NOT_BODIES = {
    "odd/mocapnet__lhand.bvh": "both pairs of limbs hang from the joint 'lHand'",
    "odd/bvh_anim__test_simple.bvh": "found 0 of the two pairs of limbs",
    "odd/fairmotion__sinusoidal.bvh": "found 0 of the two pairs of limbs",
}


def test_the_non_human_files_are_the_ones_conftest_leaves_out():
    assert set(NOT_BODIES) == set(NOT_HUMAN)


def load(path: Path) -> Motion:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_bvh(path)


def expected_limbs(rig: dict) -> dict[str, dict[str, str | None]]:
    flip = rig["mirror"]

    def side(names: tuple, mirror: bool) -> tuple:
        return tuple(None if n is None else flip(n) if mirror else n for n in names)

    result = {}
    for mirror, prefix in ((False, "left"), (True, "right")):
        upper, middle, end, tip = side(rig["leg"], mirror)
        result[f"{prefix}_leg"] = dict(upper=upper, middle=middle, end=end, tip=tip, girdle=None)
        girdle, upper, middle, end, tip = side(rig["arm"], mirror)
        result[f"{prefix}_arm"] = dict(upper=upper, middle=middle, end=end, tip=tip, girdle=girdle)
    return result


def rig_of(path: Path) -> dict | None:
    name = path.relative_to(SHARED).as_posix()
    return next((rig for prefix, rig in RIGS.items() if name.startswith(prefix)), None)


@pytest.mark.parametrize("path", corpus_params())
def test_body_map_of_every_shared_skeleton(path):
    name = path.relative_to(SHARED).as_posix()
    motion = load(path)
    if name in NOT_BODIES:
        with pytest.raises(BodyMapError) as caught:
            find_body_map(motion)
        assert "by name, no legs, arms or head" in str(caught.value)
        assert NOT_BODIES[name] in str(caught.value)
        assert "docs/skeletons.md" in str(caught.value)
        return
    rig = rig_of(path)
    assert rig is not None, f"no expectation for {name}"
    body = find_body_map(motion)
    assert body.method == "names"
    named = body.named(motion.skeleton)
    for limb, parts in expected_limbs(rig).items():
        assert named[limb] == parts, limb
    assert (named["head"], named["pelvis"], named["chest"]) == (rig["head"], rig["pelvis"], rig["chest"])
    # The spine runs from the pelvis to the chest, the neck from the chest to the head.
    skeleton = motion.skeleton
    assert list(body.spine) == skeleton.chain(body.pelvis, body.chest)[1:]
    assert list(body.neck) == skeleton.chain(body.chest, body.head)[1:-1]


#: the body root of some rigs: Bandai's joint_Root stays at the origin above Hips, iClone's hip has no
#: position channels below RL_BoneRoot.
BODY_ROOTS = {"bandai__": "Hips", "iclone-cmu__": "RL_BoneRoot", "cmu-cgspeed__": "Hips", "games105__": "RootJoint"}


@pytest.mark.parametrize("path", corpus_params(humans_only=True))
def test_body_root_carries_the_body_on_every_shared_skeleton(path):
    name = path.relative_to(SHARED).as_posix()
    motion = load(path)
    skeleton = motion.skeleton
    body = find_body_map(motion)
    root = body_root(skeleton, body)
    expected = next((joint for prefix, joint in BODY_ROOTS.items() if name.startswith(prefix)), None)
    if expected is not None:
        assert skeleton.names[root] == expected
    # On the way from the root to the pelvis, with three position channels, none nearer the pelvis.
    path_down = skeleton.chain(int(skeleton.roots[0]), body.pelvis)
    assert root in path_down and len(skeleton.position_axes(root)) == 3
    assert all(len(skeleton.position_axes(j)) < 3 for j in path_down[path_down.index(root) + 1 :])
    # Independent check: a world offset put on it (in its parent's frame) moves the pelvis, the ankles, the
    # wrists and the head by that offset, and no joint above it.
    pose = motion[:3]
    world_rot, world_pos = fk(pose)
    offset = np.array([0.1, -0.2, 0.3]) * np.ptp(world_pos[0], axis=0).max()
    parent = skeleton.parents[root]
    translations = pose.translations.copy()
    translations[:, root] += offset if parent < 0 else Rotation.from_quat(world_rot[:, parent], scalar_first=True).inv().apply(offset)
    moved = fk(pose.with_arrays(translations=translations))[1]
    joints = [body.pelvis, body.head] + [limb.end for limb in body.legs + body.arms if limb.end < skeleton.num_joints]
    assert np.allclose(moved[:, joints] - world_pos[:, joints], offset, atol=1e-9 * np.abs(world_pos).max())
    above = path_down[: path_down.index(root)]
    assert np.array_equal(moved[:, above], world_pos[:, above])


def test_mixamo_prefix_is_any_namespace():
    assert split_name("mixamorig:LeftUpLeg") == split_name("Beta:LeftUpLeg") == ("left", "upleg")
    assert split_name("CC_Base_R_Thigh") == ("right", "thigh")
    assert split_name("upperleg01.L") == ("left", "upperleg")
    assert split_name("lToeJoint") == ("left", "toejoint")
    assert split_name("L_lowArm_jnt") == ("left", "lowarm")


def renamed(motion: Motion) -> Motion:
    """The same motion with every joint called ``j<index>`` (names say nothing any more)."""
    skeleton = motion.skeleton
    meaningless = Skeleton(
        tuple(f"j{index}" for index in range(skeleton.num_joints)),
        skeleton.parents,
        skeleton.offsets,
        skeleton.channels,
        skeleton.end_site_parents,
        skeleton.end_site_offsets,
        skeleton.end_site_headers,
    )
    return Motion(meaningless, motion.rotations, motion.translations, motion.fps)


GEOMETRY_CLIPS = [
    "cmu-cgspeed__01_01.bvh",
    "cmu-cgspeed__walk.bvh",
    "bandai__dataset-1_walk_normal_001.bvh",
    "bandai__dataset-1_kick_normal_001.bvh",
    "bandai__dataset-1_dance-short_normal_001.bvh",
    "games105__walk60.bvh",
    "games105__idle.bvh",
    "arena__louise.bvh",
    "mocapbank__test_mocapbank.bvh",
    "mixamo-beta__jump.bvh",
    "mixamo-beta__idle.bvh",
    "mixamo-mia__sitToStand.bvh",
    "iclone-cmu__002_01.bvh",
    "lafan1-skeleton__bvhTools_test2.bvh",
    "odd/mixamo-warrok__WarrokRun.bvh",
    "odd/anim_utils__custom_skeleton_walk_example.bvh",
]


@pytest.mark.parametrize("name", GEOMETRY_CLIPS)
def test_geometry_finds_the_same_joints_without_names(name):
    motion = load(shared(name))
    by_name = find_body_map(motion)
    anonymous = renamed(motion)
    by_geometry = find_body_map(anonymous)
    assert by_geometry.method == "geometry"
    for limb in LIMBS:
        assert asdict(by_geometry.limb(limb)) == asdict(by_name.limb(limb)), limb
    assert (by_geometry.head, by_geometry.pelvis, by_geometry.chest) == (by_name.head, by_name.pelvis, by_name.chest)
    assert by_geometry.spine == by_name.spine and by_geometry.neck == by_name.neck


def test_geometry_fills_in_what_the_names_miss():
    motion = load(bundled_path("games105__walk60"))
    skeleton = motion.skeleton
    names = list(skeleton.names)
    names[names.index("torso_head")] = "skull"  # no longer a 'head'
    names[names.index("rElbow")] = "rMid"  # the right arm loses its elbow
    changed = Motion(
        Skeleton(tuple(names), skeleton.parents, skeleton.offsets, skeleton.channels, skeleton.end_site_parents,
                 skeleton.end_site_offsets),
        motion.rotations, motion.translations, motion.fps,
    )
    body = find_body_map(changed)
    assert body.method == "names and geometry"
    assert changed.skeleton.names[body.head] == "skull"
    assert point_name(changed.skeleton, body.right_arm.middle) == "rMid"
    assert body.left_leg == find_body_map(motion).left_leg


def test_the_straightness_setting_keeps_the_wrist():
    """Only a stretch of joints that stays straight counts as one limb segment: with every stretch counted as
    straight, the arm runs on past the wrist to the fingertips (an End Site)."""
    motion = load(bundled_path("games105__walk60"))
    skeleton = motion.skeleton
    default = find_by_geometry(skeleton, motion)
    assert skeleton.names[default["left_arm"].end] == "lWrist"
    assert find_by_geometry(skeleton, motion, settings=BodyMapSettings(geometry_frames=2)) == default
    loose = find_by_geometry(skeleton, motion, settings=replace(BodyMapSettings(), straight=1.0))
    assert loose["left_arm"].end >= skeleton.num_joints and loose["left_leg"] == default["left_leg"]


def mapping_from_docs() -> dict:
    text = DOCS.read_text(encoding="utf-8")
    block = re.search(r"```json\n(.*?)```", text, flags=re.DOTALL)
    assert block, "docs/skeletons.md has no JSON example"
    return json.loads(block.group(1))


GERMAN = {
    "RootJoint": "Becken", "pelvis_lowerback": "Lende", "lowerback_torso": "Brust", "torso_head": "Kopf",
    "lHip": "Oberschenkel.L", "lKnee": "Knie.L", "lAnkle": "Sprunggelenk.L", "lToeJoint": "Zehen.L",
    "lTorso_Clavicle": "Schluesselbein.L", "lShoulder": "Oberarm.L", "lElbow": "Ellbogen.L", "lWrist": "Handgelenk.L",
}
GERMAN.update({k.replace("l", "r", 1): v.replace(".L", ".R") for k, v in list(GERMAN.items()) if v.endswith(".L")})


def german_rig(motion: Motion) -> Motion:
    skeleton = motion.skeleton
    german = Skeleton(
        tuple(GERMAN[n] for n in skeleton.names), skeleton.parents, skeleton.offsets, skeleton.channels,
        skeleton.end_site_parents, skeleton.end_site_offsets,
    )
    return Motion(german, motion.rotations, motion.translations, motion.fps)


def test_mapping_file_from_the_docs(tmp_path):
    motion = load(bundled_path("games105__walk60"))
    german = german_rig(motion)
    reference = find_body_map(motion)
    assert find_body_map(german).method == "geometry"
    mapping = tmp_path / "german_rig.json"
    mapping.write_text(json.dumps(mapping_from_docs()))
    body = find_body_map(german.skeleton, mapping)
    assert body.method == "a mapping"
    for limb in LIMBS:
        assert asdict(body.limb(limb)) == asdict(reference.limb(limb))
    assert (body.head, body.pelvis, body.chest, body.spine, body.neck) == (
        reference.head, reference.pelvis, reference.chest, reference.spine, reference.neck,
    )


def test_mapping_overrides_one_part():
    motion = load(bundled_path("cmu-cgspeed__walk"))
    body = find_body_map(motion, {"head": "Neck1", "left_leg": {"upper": "LeftUpLeg", "middle": "LeftLeg", "end": "LeftToeBase"}})
    skeleton = motion.skeleton
    assert skeleton.names[body.head] == "Neck1"
    assert skeleton.names[body.left_leg.end] == "LeftToeBase" and body.left_leg.tip is None
    assert skeleton.names[body.right_leg.end] == "RightFoot"
    assert body.method == "names and a mapping"


@pytest.mark.parametrize(
    "mapping, message",
    [
        ({"tail": "Hips"}, "unknown field 'tail'"),
        ({"left_leg": {"upper": "LeftUpLeg"}}, "left_leg needs 'upper', 'middle' and 'end'"),
        ({"head": "Kopf"}, "head: no joint named 'Kopf'"),
        ({"head_top": "Hips/End Site"}, "has no End Site"),
        ({"left_leg": {"upper": "LeftUpLeg", "middle": "LeftLeg", "end": "LeftFoot", "heel": "LeftFoot"}},
         "left_leg: unknown point 'heel'"),
        ({"spine": "Spine"}, "spine: expected a list of joint names"),
    ],
)
def test_bad_mappings_say_what_is_wrong(mapping, message):
    skeleton = load(bundled_path("cmu-cgspeed__walk")).skeleton
    with pytest.raises(BodyMapError) as caught:
        find_body_map(skeleton, mapping)
    assert message in str(caught.value)


def test_unreadable_mapping_file(tmp_path):
    skeleton = load(bundled_path("cmu-cgspeed__walk")).skeleton
    broken = tmp_path / "map.json"
    broken.write_text("{not json")
    with pytest.raises(BodyMapError, match=r"map.json, line 1: not valid JSON .*expected a body-map mapping"):
        find_body_map(skeleton, broken)
    with pytest.raises(FileNotFoundError, match="absent.json: no such mapping file"):
        find_body_map(skeleton, tmp_path / "absent.json")


def test_geometry_reports_what_it_cannot_find():
    chain = Skeleton(("a", "b", "c"), [-1, 0, 1], np.array([[0, 0, 0], [0, 1, 0], [0, 1, 0]]), ((), (), ()))
    with pytest.raises(BodyMapError, match="found 0 of the two pairs of limbs"):
        find_by_geometry(chain)


def test_a_body_map_written_by_name_reads_back_as_a_mapping(tmp_path):
    skeleton = load(bundled_path("cmu-cgspeed__walk")).skeleton
    body = find_body_map(skeleton)
    path = tmp_path / "map.json"
    path.write_text(json.dumps(body.named(skeleton), indent=2))
    again = find_body_map(skeleton, path)
    assert again.named(skeleton) | {"method": body.method} == body.named(skeleton)
    path.write_text(path.read_text().replace('"Head"', '"Kopf"'))
    line = next(number for number, text in enumerate(path.read_text().splitlines(), 1) if "Kopf" in text)
    with pytest.raises(BodyMapError, match=rf"map.json, line {line}: head: no joint named 'Kopf'"):
        find_body_map(skeleton, path)
