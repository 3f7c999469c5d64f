"""Malformed contact files: each raises ContactFileError naming the file, the line and what was expected.

(The formats' round trips and the first catalogue of bad files are in test_contacts.py; these are the lines,
and the inputs fuzzing found, issue 17.)
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from segue.io.contact_files import ContactFileError, contacts_from_dict, read_contacts

#: "frames" on line 2, "left" on 3 with its intervals on 4 and 8, "right_toe" on 13 with [1, 2] on 14.
INDENTED = json.dumps({"frames": 10, "left": [[0, 3], [5, 8]], "right_toe": [[1, 2]]}, indent=2)


# (id, file name, contents, expected line (None: no line), phrase of the reason)
CASES = [
    ("json-syntax", "c.json", '{"left": [[0, 3]],\n "right": [[1, 2]\n}', 3, "not valid JSON"),
    ("json-unknown-key", "c.json", INDENTED.replace('"right_toe"', '"right_knee"'), 13, "unknown contact point 'right_knee'"),
    ("json-bad-interval", "c.json", INDENTED.replace("5,\n      8", "8,\n      5"), 8, "left: interval [8, 5] must satisfy 0 <= start < stop <= 10"),
    ("json-float-interval", "c.json", INDENTED.replace("1,\n      2", "1.5,\n      2"), 14, "right_toe: interval [1.5, 2] is not [start, stop] in whole frames"),
    ("json-wrong-frames", "c.json", INDENTED.replace('"frames": 10', '"frames": 12'), 2, "written for 12 frames, the clip has 10"),
    ("json-not-a-list", "c.json", '{\n"left": 3\n}', 2, "left: expected a list of [start, stop] intervals, found 3"),
    ("json-not-an-object", "c.json", "\n\n[1, 2]", 3, "expected an object mapping contact points"),
    ("json-deep", "c.json", '{"left":\n' + "[" * 100000, 2, "nested deeper than a contacts file"),
    ("json-deep-valid", "c.json", '{"left": [[[0, 1]]]}', 1, "nested deeper than a contacts file"),
    ("json-5000-digits", "c.json", '{"left": [[0, ' + "9" * 5000 + "]]}", 1, "left: interval [0, inf] is not [start, stop] in whole frames"),
    ("json-long-string-cut-short", "c.json", '{"' + "k" * 100000 + '": []}', 1, "… (100000 characters)"),
    ("json-lone-surrogate", "c.json", '{"\\ud800": []}', 1, "unknown contact point '\\ud800'"),
    ("not-utf8", "c.json", b'{"left":\n [[0, 1]], \xff}', 2, "byte 0xff is not UTF-8 text"),
    ("csv-blank-lines-counted", "c.csv", "frame,left\n\n0,1\n\n1,x\n", 5, "left = 'x', expected 0 or 1"),
    ("csv-quoted-newline-counted", "c.csv", 'frame,left\n0,"1\n"\n1,x\n', 4, "left = 'x', expected 0 or 1"),
    ("csv-field-too-large", "c.csv", "frame,left\n0," + "1" * 200000 + "\n", 2, "not valid CSV (field larger than field limit"),
    ("csv-superscript-frame", "c.csv", "frame,left\n0,1\n¹,0\n", 3, "frame '¹' is not a whole number"),
    ("csv-arabic-frame", "c.csv", "frame,left\n0,1\n١,0\n", 3, "frame '١' is not a whole number"),
    ("csv-huge-frame", "c.csv", "frame,left\n0,1\n" + "9" * 5000 + ",0\n", 3, "is out of range 0..1"),
    ("csv-repeated-frame", "c.csv", "frame,left\n0,1\n\n0,1\n", 4, "frame 0 is repeated (first on line 2)"),
    ("csv-missing-rows", "c.csv", "frame,left\n0,1\n", 2, "the file ends after 1 frame rows, the clip has 2 frames (no row for frame 1)"),
    ("csv-unknown-column", "c.csv", "\nframe,ankle\n0,1\n1,1\n", 2, "unknown column 'ankle'"),
    ("csv-short-row", "c.csv", "frame,left\n0,1\n1\n", 3, "1 values, the header has 2"),
    ("csv-empty", "c.csv", "\n\n", None, "empty contacts file"),
]


@pytest.mark.parametrize("name, contents, line, phrase", [pytest.param(*case[1:], id=case[0]) for case in CASES])
def test_malformed_contact_file_names_its_line(tmp_path, name, contents, line, phrase):
    path = tmp_path / name
    path.write_bytes(contents if isinstance(contents, bytes) else contents.encode("utf-8"))
    frames = 10 if name.endswith(".json") else 2
    with pytest.raises(ContactFileError) as caught:
        read_contacts(path, frames)
    error = caught.value
    assert isinstance(error, ValueError)
    assert (error.path, error.line) == (str(path), line)
    assert phrase in error.reason
    assert str(error).startswith(f"{path}, line {line}: " if line else f"{path}: ")
    assert len(error.reason) < 200 and "\n" not in str(error)


def test_a_byte_order_mark_is_read_past(tmp_path):
    path = tmp_path / "c.csv"
    path.write_bytes(b"\xef\xbb\xbfframe,left\r\n0,1\r\n1,0\r\n")
    assert read_contacts(path, 2).left_heel.tolist() == [True, False]
    path = tmp_path / "c.json"
    path.write_bytes(b'\xef\xbb\xbf{"right": [[1, 2]]}')
    assert read_contacts(path, 2).right_toe.tolist() == [False, True]


def test_the_last_of_a_repeated_key_counts_as_in_a_decoded_dict(tmp_path):
    path = tmp_path / "c.json"
    path.write_text('{"left": [[0, 1]],\n"left": [[1, 2]]}')
    contacts = read_contacts(path, 3)
    assert np.array_equal(contacts.left_heel, contacts_from_dict(json.loads(path.read_text()), 3).left_heel)
    assert contacts.left_heel.tolist() == [False, True, False]


def test_a_folder_is_a_contact_file_error(tmp_path):
    with pytest.raises(ContactFileError, match="cannot read the contacts file"):
        read_contacts(tmp_path, 2)
