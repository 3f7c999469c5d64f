"""A catalogue of malformed BVH files: each raises BVHError naming the file, the line and what was expected."""

from __future__ import annotations

import warnings

import pytest

from segue import read_bvh
from segue.io.bvh import BVHError, BVHWarning, parse_bvh

from .conftest import MALFORMED, shared

GOOD = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 5 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.033333
0 90 0 1 2 3 4 5 6
1 91 0 1 2 3 4 5 6
"""
LINES = GOOD.splitlines(keepends=True)


def lines(*keep: slice) -> str:
    return "".join(line for part in keep for line in LINES[part])


# (id, file text, expected line (None: no line), phrase of the message)
CASES = [
    ("empty", "", None, "the file is empty"),
    ("blank", "  \n\n\t\n", None, "the file is empty"),
    ("binary", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", None, "binary data"),
    ("control-bytes", b"HIERARCHY\nROOT \x01\x02\x03\n", None, "binary data"),
    ("not-bvh", "hello world\n", 1, "expected HIERARCHY, found 'hello world'"),
    ("no-hierarchy-keyword", GOOD.replace("HIERARCHY\n", ""), 1, "expected 'HIERARCHY', found ROOT 'Hips'"),
    ("truncated-in-hierarchy", lines(slice(0, 9)), 9, "the hierarchy ends early: expected JOINT, End Site or '}' in joint 'Spine'"),
    ("truncated-after-root-line", lines(slice(0, 2)), 2, "the hierarchy ends early: expected '{'"),
    ("truncated-after-root-line-blank-lines", lines(slice(0, 2)) + "\n\n\n", 2, "the hierarchy ends early: expected '{'"),
    ("truncated-in-offset", "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0", 4, "the hierarchy ends early: expected an OFFSET value of joint 'Hips'"),
    ("truncated-in-motion-row", GOOD[:-8], 20, "expected 9 values (one per channel of the hierarchy), found 5 (the file looks truncated)"),
    ("truncated-after-motion", lines(slice(0, 16)), 16, "the file ends early: expected 'Frames: <count>'"),
    ("truncated-after-frames", lines(slice(0, 17)), 17, "the file ends early: expected 'Frame Time: <seconds>'"),
    ("missing-closing-brace", GOOD.replace("  }\n}\nMOTION", "  }\nMOTION"), 14, "the hierarchy ends early: expected JOINT, End Site or '}' in joint 'Hips'"),
    ("missing-opening-brace", GOOD.replace("ROOT Hips\n{", "ROOT Hips"), 3, "expected '{', found 'OFFSET'"),
    ("extra-closing-brace", GOOD.replace("}\nMOTION", "}\n}\nMOTION"), 16, "expected ROOT or MOTION, found '}'"),
    ("channel-count-too-high", GOOD.replace("CHANNELS 3 Zrotation", "CHANNELS 4 Zrotation"), 9, "CHANNELS 4 but 3 channel names follow"),
    ("channel-count-too-low", GOOD.replace("CHANNELS 3 Zrotation", "CHANNELS 2 Zrotation"), 9, "more channel names than the 2 its CHANNELS line declares"),
    ("channel-count-impossible", GOOD.replace("CHANNELS 3", "CHANNELS 12"), 9, "a joint has at most 6"),
    ("channel-count-not-a-number", GOOD.replace("CHANNELS 3", "CHANNELS three"), 9, "expected the number of channels of 'Spine', found 'three'"),
    ("channel-count-negative", GOOD.replace("CHANNELS 3", "CHANNELS -3"), 9, "found '-3'"),
    ("unknown-channel", GOOD.replace("Xrotation Yrotation\n    End", "Xrotation Wrotation\n    End"), 9, "'Wrotation' is not a channel"),
    ("channel-twice", GOOD.replace("Zrotation Xrotation Yrotation\n    End", "Zrotation Zrotation Yrotation\n    End"), 9, "channel Zrotation listed twice"),
    ("row-too-long", GOOD.replace("1 91 0 1 2 3 4 5 6", "1 91 0 1 2 3 4 5 6 7"), 20, "expected 9 values (one per channel of the hierarchy), found 10"),
    ("row-too-short-inside", GOOD.replace("0 90 0 1 2 3 4 5 6", "0 90 0 1 2 3 4 5"), 19, "expected 9 values (one per channel of the hierarchy), found 8"),
    ("non-numeric-value", GOOD.replace("1 91 0", "1 abc 0"), 20, "value 2 is 'abc': expected a number"),
    ("decimal-comma", GOOD.replace("1 91 0", "1 91,5 0"), 20, "value 2 is '91,5': expected a number"),
    ("nan-value", GOOD.replace("1 91 0", "1 nan 0"), 20, "value 2 is 'nan': expected a finite number"),
    ("inf-value", GOOD.replace("0 90 0", "0 -inf 0"), 19, "value 2 is '-inf': expected a finite number"),
    ("nan-offset", GOOD.replace("OFFSET 0 10 0", "OFFSET 0 nan 0"), 8, "an OFFSET value of joint 'Spine' is 'nan': expected a finite number"),
    ("text-offset", GOOD.replace("OFFSET 0 10 0", "OFFSET 0 ten 0"), 8, "expected an OFFSET value of joint 'Spine', found 'ten'"),
    ("short-offset", GOOD.replace("OFFSET 0 10 0", "OFFSET 0 10"), 9, "expected an OFFSET value of joint 'Spine', found 'CHANNELS'"),
    ("missing-offset", GOOD.replace("    OFFSET 0 10 0\n", ""), 8, "expected 'OFFSET', found 'CHANNELS'"),
    ("end-site-without-offset", GOOD.replace("      OFFSET 0 5 0\n", ""), 12, "expected 'OFFSET', found '}'"),
    ("end-without-site", GOOD.replace("End Site", "End"), 10, "expected 'End Site', found 'End'"),
    ("end-site-with-channels", GOOD.replace("      OFFSET 0 5 0\n", "      OFFSET 0 5 0\n      CHANNELS 1 Xrotation\n"), 13, "expected '}', found 'CHANNELS'"),
    ("second-offset", GOOD.replace("    CHANNELS 3 Zrotation Xrotation Yrotation\n", "    CHANNELS 3 Zrotation Xrotation Yrotation\n    OFFSET 1 1 1\n"), 10, "a second OFFSET line in joint 'Spine'"),
    ("joint-without-name", GOOD.replace("JOINT Spine", "JOINT"), 6, "JOINT without a name"),
    ("duplicate-names", GOOD.replace("JOINT Spine", "JOINT Hips"), 6, "joint name 'Hips' appears twice (first on line 2)"),
    ("junk-between-roots", GOOD.replace("}\nMOTION", "}\nfoo\nMOTION"), 16, "expected ROOT or MOTION, found 'foo'"),
    ("no-joints", "HIERARCHY\nMOTION\nFrames: 1\nFrame Time: 0.1\n0\n", 1, "the hierarchy has no joints: expected ROOT"),
    ("no-channels", GOOD.replace("  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n", "").replace("    CHANNELS 3 Zrotation Xrotation Yrotation\n", ""), 14, "the hierarchy has no channels"),
    ("missing-motion", lines(slice(0, 15)), 15, "no MOTION section after the hierarchy"),
    ("missing-frames-line", GOOD.replace("Frames: 2\n", ""), 17, "expected 'Frames: <count>', found 'Frame Time: 0.033333'"),
    ("missing-frame-time", GOOD.replace("Frame Time: 0.033333\n", ""), 18, "expected 'Frame Time: <seconds>', found '0 90 0 1 2 3 4 5 6'"),
    ("fractional-frames", GOOD.replace("Frames: 2", "Frames: 2.5"), 17, "expected a whole number of frames, found '2.5'"),
    ("zero-frames", lines(slice(0, 16)) + "Frames: 0\nFrame Time: 0.033333\n", 18, "no motion rows after the header (it says Frames: 0)"),
    ("zero-frame-time", GOOD.replace("0.033333", "0"), 18, "the frame time must be a positive number of seconds, found '0'"),
    ("negative-frame-time", GOOD.replace("0.033333", "-0.033333"), 18, "the frame time must be a positive number of seconds, found '-0.033333'"),
    ("nan-frame-time", GOOD.replace("0.033333", "nan"), 18, "the frame time must be a positive number of seconds, found 'nan'"),
    ("text-frame-time", GOOD.replace("0.033333", "fast"), 18, "expected the frame time in seconds, found 'fast'"),
    ("tiny-frame-time", GOOD.replace("0.033333", "1e-320"), 18, "too small to give a frame rate"),
    # found by fuzzing (issue 17): digits str.isdigit takes and int refuses, counts int refuses, float's extras
    ("channel-count-superscript", GOOD.replace("CHANNELS 3", "CHANNELS ³"), 9, "expected the number of channels of 'Spine', found '³'"),
    ("channel-count-arabic-digit", GOOD.replace("CHANNELS 3", "CHANNELS ٣"), 9, "expected the number of channels of 'Spine', found '٣'"),
    ("channel-count-5000-digits", GOOD.replace("CHANNELS 3", "CHANNELS " + "9" * 5000), 9, "CHANNELS 9999999999999999999999999999999999999999… (5000 characters), but a joint has at most 6"),
    ("frames-superscript", GOOD.replace("Frames: 2", "Frames: ²"), 17, "expected a whole number of frames, found '²'"),
    ("offset-underscore", GOOD.replace("OFFSET 0 10 0", "OFFSET 0 1_0 0"), 8, "expected an OFFSET value of joint 'Spine', found '1_0'"),
    ("offset-arabic-digits", GOOD.replace("OFFSET 0 10 0", "OFFSET 0 ١٠ 0"), 8, "expected an OFFSET value of joint 'Spine', found '١٠'"),
    ("row-arabic-digit", GOOD.replace("1 91 0", "1 ٩1 0"), 20, "value 2 is '٩1': expected a number"),
    ("row-underscore", GOOD.replace("1 91 0", "1 9_1 0"), 20, "value 2 is '9_1': expected a number"),
    ("row-cut-in-two-among-blank-lines", GOOD.replace("0 90 0 1 2 3", "\n\n0 90 0\n 1 2 3"), 21, "expected 9 values (one per channel of the hierarchy), found 3"),
    ("row-no-break-space", GOOD.replace("1 91 0", "1 91\u00a00"), 20, "the row is not 9 numbers separated by spaces or tabs"),
    ("row-no-break-space-before-a-bad-value", GOOD.replace("0 90 0", "0 90\u00a00").replace("1 91 0", "1 abc 0"), 19, "the row is not 9 numbers"),
    ("row-fullwidth-digit", GOOD.replace("0 90 0", "0 ９0 0"), 19, "value 2 is '９0': expected a number"),
    ("long-word-cut-short", GOOD.replace("OFFSET 0 10 0", "OFFSET 0 " + "x" * 100000 + " 0"), 8, "found 'xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx'… (100000 characters)"),
    ("long-name-cut-short", GOOD.replace("JOINT Spine", "JOINT " + "S" * 100000).replace("OFFSET 0 10 0", "OFFSET 0 ten 0"), 8, "… (100000 characters), found 'ten'"),
]


@pytest.mark.parametrize("text, line, phrase", [pytest.param(t, n, p, id=i) for i, t, n, p in CASES])
def test_malformed_file_raises_bvh_error(tmp_path, text, line, phrase):
    path = tmp_path / "clip.bvh"
    path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
    with pytest.raises(BVHError) as caught, warnings.catch_warnings():
        warnings.simplefilter("error")  # the error alone: no warning of numpy's on the way
        read_bvh(path)
    error = caught.value
    assert isinstance(error, ValueError)
    assert error.line == line
    assert error.path == str(path)
    assert phrase in error.reason
    message = str(error)
    assert message.startswith(f"{path}, line {line}: " if line else f"{path}: ")


def test_error_messages_stay_short_whatever_the_file_holds(tmp_path):
    path = tmp_path / "clip.bvh"
    for text in (GOOD.replace("1 91 0", "1 " + "9" * 5000 + "e999 0"), GOOD.replace("JOINT Spine", "JOINT " + "é" * 10**5 + " {{")):
        path.write_text(text, encoding="utf-8")
        with pytest.raises(BVHError) as caught:
            read_bvh(path)
        assert len(caught.value.reason) < 200 and "\n" not in str(caught.value)


def test_a_huge_frame_count_is_a_short_warning(tmp_path):
    path = tmp_path / "clip.bvh"
    path.write_text(GOOD.replace("Frames: 2", "Frames: " + "9" * 5000))
    with pytest.warns(BVHWarning, match=r"line 17: the header says Frames: 9{40}… \(5000 characters\) but 2 rows follow"):
        assert read_bvh(path).num_frames == 2


def test_a_frame_time_with_thousands_of_digits_in_its_exponent_reads():
    motion = parse_bvh(GOOD.replace("0.033333", "3.3333e-" + "0" * 5000 + "2"))
    assert motion.fps == 30


@pytest.mark.parametrize("variant", ["\n", "\r\n", "\r"])
def test_line_numbers_count_every_line_ending(variant):
    text = GOOD.replace("1 91 0", "1 abc 0").replace("\n", variant)
    with pytest.raises(BVHError) as caught:
        parse_bvh(text)
    assert caught.value.line == 20


def test_line_numbers_count_blank_lines_and_crlf_in_the_hierarchy():
    text = GOOD.replace("JOINT Spine", "\n\nJOINT Spine").replace("JOINT Spine", "JOINT Hips").replace("\n", "\r\n")
    with pytest.raises(BVHError) as caught:
        parse_bvh(text, "x.bvh")
    assert caught.value.line == 8
    assert str(caught.value).startswith("x.bvh, line 8: ")


def test_missing_file_is_a_bvh_error(tmp_path):
    with pytest.raises(BVHError, match="cannot read the file"):
        read_bvh(tmp_path / "absent.bvh")


def test_folder_is_a_bvh_error(tmp_path):
    with pytest.raises(BVHError, match="cannot read the file"):
        read_bvh(tmp_path)


def test_shared_malformed_file_names_its_line():
    with pytest.raises(BVHError) as caught:
        read_bvh(shared(f"odd/{MALFORMED}"))
    assert caught.value.line == 7
    assert "a second OFFSET line in joint 'head'" in caught.value.reason
