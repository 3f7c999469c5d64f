"""Public API arguments are checked at the door (issue 17): a wrong type raises TypeError, a value out of range
or of the wrong shape ValueError, and the message names the argument and what it accepts.

A table drives every public function of ``segue.__all__`` with bad arguments; a test checks that none is left
out of it.
"""

from __future__ import annotations

import inspect
import warnings

import numpy as np
import pytest

import segue
from segue.character.bodymap import find_body_map
from segue.data import bundled_path

WALK = bundled_path("games105__walk60")


@pytest.fixture(scope="module")
def clip():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return segue.read_bvh(WALK)[:40]


def table(m, tmp):
    """The rows: ``(function name, call, exception type, message start, words the message holds)``."""
    sk = m.skeleton
    out = tmp / "out.bvh"
    contacts = tmp / "contacts.json"
    contacts.write_text("{}")
    return [
        ("balance", lambda: segue.balance("m"), TypeError, "motion: expected a Motion", ()),
        ("balance", lambda: segue.balance(m, frames=(1, 2)), TypeError, "frames: expected slice(A, B)", ()),
        ("balance", lambda: segue.balance(m, target="foo"), ValueError, "balance target 'foo'", ("'com'", "'zmp'")),
        ("balance", lambda: segue.balance(m, np.zeros((3, 4), bool)), ValueError, "contacts must be shaped (40, 4)",
         ()),
        ("cleanup", lambda: segue.cleanup("m"), TypeError, "motion: expected a Motion", ()),
        ("cleanup", lambda: segue.cleanup(m, np.zeros(3)), TypeError, "contacts: expected Contacts", ("None",)),
        ("cleanup", lambda: segue.cleanup(m, blend=-1), ValueError, "blend must be >= 0", ()),
        ("concatenate", lambda: segue.concatenate([m, "x"]), TypeError, "motions[1]: expected a Motion", ()),
        ("concatenate", lambda: segue.concatenate([]), ValueError, "nothing to concatenate", ()),
        ("detect_contacts", lambda: segue.detect_contacts("m"), TypeError, "motion: expected a Motion", ()),
        ("detect_contacts", lambda: segue.detect_contacts(m, height=-1), ValueError, "contact thresholds",
         ("height",)),
        ("fk", lambda: segue.fk(np.zeros((3, 4))), TypeError, "motion: expected a Motion", ("array of shape (3, 4)",)),
        ("forward_kinematics", lambda: segue.forward_kinematics("sk", np.zeros((1, 2, 4)), np.zeros((1, 2, 3))),
         TypeError, "skeleton: expected a Skeleton", ()),
        ("forward_kinematics", lambda: segue.forward_kinematics(sk, np.zeros((3, 2, 4)), np.zeros((3, 2, 3))),
         ValueError, "rotations: expected an array shaped", (f"(..., {sk.num_joints}, 4)", "(3, 2, 4)")),
        ("forward_kinematics", lambda: segue.forward_kinematics(sk, np.zeros((3, sk.num_joints, 4)), "t"),
         TypeError, "translations: expected an array shaped", ()),
        ("inbetween", lambda: segue.inbetween("m", [(5, 20)]), TypeError, "motion: expected a Motion", ()),
        ("inbetween", lambda: segue.inbetween(m, [(5, 2)]), ValueError, "gap (5, 2)", ()),
        ("inbetween", lambda: segue.inbetween(m, [(5, 20)], method="foo"), ValueError, "method 'foo'",
         ("interp", "inertialize")),
        ("inbetween", lambda: segue.inbetween(m, [(5, 20)], support="foo"), ValueError, "support 'foo'", ()),
        ("limb_chain", lambda: segue.limb_chain(sk, "left_foot"), ValueError, "limb 'left_foot'",
         ("left_leg", "right_arm", "(upper, middle, end)")),
        ("limb_chain", lambda: segue.limb_chain(sk, (1, 2)), ValueError, "limb (1, 2)", ("(upper, middle, end)",)),
        ("limb_chain", lambda: segue.limb_chain(sk, (1, 2, "x")), TypeError, "limb (1, 2, 'x')", ("whole number",)),
        ("limb_chain", lambda: segue.limb_chain(sk, (1, 2, 999)), ValueError, "limb (1, 2, 999)", ("out of range",)),
        ("limb_chain", lambda: segue.limb_chain("sk", "left_leg"), TypeError, "skeleton: expected a Skeleton", ()),
        ("match_inbetween", lambda: segue.match_inbetween("m", [(5, 20)]), TypeError, "motion: expected a Motion", ()),
        ("match_inbetween", lambda: segue.match_inbetween(m, [(30, 10)]), ValueError, "gap (30, 10)", ()),
        ("measure", lambda: segue.measure(m, contacts="x"), TypeError, "contacts: expected Contacts", ()),
        ("measure", lambda: segue.measure(m, sections=["nope"]), ValueError, "unknown metrics section(s) nope",
         ("foot_skate",)),
        ("measure", lambda: segue.measure(m, seams=[999]), ValueError, "seam frame 999", ()),
        ("plant_feet", lambda: segue.plant_feet("m"), TypeError, "motion: expected a Motion", ()),
        ("plant_feet", lambda: segue.plant_feet(m, np.zeros(3)), TypeError, "contacts: expected Contacts", ()),
        ("plant_feet", lambda: segue.plant_feet(m, segue.Contacts.none(10)), ValueError, "contacts cover 10 frames",
         ("40",)),
        ("plant_feet", lambda: segue.plant_feet(m, blend_frames=-2), ValueError, "blend_frames must be >= 0", ()),
        ("read_bvh", lambda: segue.read_bvh(3), TypeError, "path: expected a file path", ()),
        ("read_contacts", lambda: segue.read_contacts(contacts, -1), ValueError, "num_frames: expected a whole number",
         ("at least 1",)),
        ("read_contacts", lambda: segue.read_contacts(contacts, "40"), TypeError, "num_frames: expected a whole number",
         ()),
        ("read_contacts", lambda: segue.read_contacts(None, 40), TypeError, "path: expected a file path", ()),
        ("resample", lambda: segue.resample(m, "30"), TypeError, "fps: expected a number", ()),
        ("resample", lambda: segue.resample(m, 0), ValueError, "fps: expected a finite number > 0", ()),
        ("resample", lambda: segue.resample("m", 30), TypeError, "motion: expected a Motion", ()),
        ("solve_limb", lambda: segue.solve_limb("m", None, np.zeros((40, 3))), TypeError, "motion: expected a Motion",
         ()),
        ("solve_limb", lambda: segue.solve_limb(m, (1, 2, 3), np.zeros((40, 3))), TypeError,
         "chain: expected a LimbChain", ()),
        ("solve_limb", lambda: segue.solve_limb(m, segue.limb_chain(sk, "left_leg"), np.zeros((3, 3))), ValueError,
         "targets", ("(40, 3)",)),
        ("transition", lambda: segue.transition(m, "b"), TypeError, "b: expected a Motion", ()),
        ("transition", lambda: segue.transition(None, m), TypeError, "a: expected a Motion", ()),
        ("transition", lambda: segue.transition(m, m, from_frame=999), ValueError, "from_frame: expected a whole number",
         ("0 to 39", "999")),
        ("transition", lambda: segue.transition(m, m, length=-3), ValueError, "length: expected a whole number", ("at least 1", "-3")),
        ("transition", lambda: segue.transition(m, m, method="foo"), ValueError, "method 'foo'", ("crossfade",)),
        ("transition", lambda: segue.transition(m, m, balance=True, balance_target="x"), ValueError,
         "balance target 'x'", ("'com'",)),
        ("world_positions", lambda: segue.world_positions(m, end_sites="yes"), TypeError,
         "end_sites: expected True or False", ()),
        ("world_positions", lambda: segue.world_positions(sk), TypeError, "motion: expected a Motion", ()),
        ("write_bvh", lambda: segue.write_bvh("m", out), TypeError, "motion: expected a Motion", ()),
        ("write_bvh", lambda: segue.write_bvh(m, out, precision=40), ValueError, "precision (decimals)",
         ("0 to 17",)),
        ("write_bvh", lambda: segue.write_bvh(m, out, precision="6"), TypeError, "precision (decimals)", ()),
        ("write_bvh", lambda: segue.write_bvh(m, 5), TypeError, "path: expected a file path", ()),
        ("write_contacts", lambda: segue.write_contacts(np.zeros((3, 4)), tmp / "c.json"), TypeError,
         "contacts: expected Contacts", ()),
        ("write_contacts", lambda: segue.write_contacts(segue.Contacts.none(3), 3.5), TypeError,
         "path: expected a file path", ()),
    ]


def public_functions() -> list[str]:
    return [name for name in segue.__all__ if inspect.isfunction(getattr(segue, name))]


def test_the_table_drives_every_public_function(clip, tmp_path):
    driven = {row[0] for row in table(clip, tmp_path)}
    assert driven == set(public_functions())


def test_bad_arguments_raise_errors_naming_them(clip, tmp_path):
    wrong = []
    for name, call, kind, start, words in table(clip, tmp_path):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                call()
        except (TypeError, ValueError, AttributeError, KeyError, IndexError) as error:  # judged below
            message = str(error)
            if not isinstance(error, kind):
                wrong.append(f"{name}: {type(error).__name__} instead of {kind.__name__}: {message}")
            elif not message.startswith(start) or not all(word in message for word in words):
                wrong.append(f"{name}: {message!r} does not start with {start!r} or lacks {words}")
        else:
            wrong.append(f"{name}: no error for {start!r}")
    assert not wrong, "\n".join(wrong)
    assert not (tmp_path / "out.bvh").exists()


def test_limb_chain_takes_limb_names_as_the_body_map_says(clip):
    body = find_body_map(clip)
    for name in ("left_leg", "right_leg", "left_arm", "right_arm"):
        named, by_points = segue.limb_chain(clip.skeleton, name), segue.limb_chain(clip.skeleton, body.limb(name))
        assert (named.upper, named.middle, named.end) == (by_points.upper, by_points.middle, by_points.end)
        assert (named.upper_to_middle, named.middle_to_end) == (by_points.upper_to_middle, by_points.middle_to_end)
    estimated = segue.limb_chain(clip.skeleton, "left_leg", clip)
    assert np.array_equal(estimated.hinge_axis, segue.limb_chain(clip.skeleton, body.left_leg, clip).hinge_axis)
