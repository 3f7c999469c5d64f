"""Golden cases: the outputs of segue's main jobs on the bundled clips, saved before a refactor.

Each case is a function of no arguments returning what it made: a :class:`segue.Motion` (compared array by
array with ``np.array_equal`` and byte by byte as BVH), or a JSON-ready dict (compared exactly). Only the
public API (``segue.*``) is used, so the cases run unchanged across refactors. ``python -m
tests.golden.regenerate`` writes the saved outputs into ``tests/golden/data``; ``tests/test_golden.py``
compares.
"""

from __future__ import annotations

import json
import tempfile
import warnings
from pathlib import Path

import segue
from segue.data import bundled_path


def clip(name: str) -> segue.Motion:
    return segue.read_bvh(bundled_path(name))


def _quiet(function, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return function(*args, **kwargs)


def transition_searched() -> segue.Motion:
    """Idle into walk: cut and length searched, the default method, support feet carried from the clips."""
    return segue.transition(clip("games105__idle"), clip("games105__walk60")).motion


def transition_searched_no_balance() -> segue.Motion:
    """``transition_searched`` with ``balance=False``: the frames before dynamic balance became the default."""
    return segue.transition(clip("games105__idle"), clip("games105__walk60"), balance=False).motion


def transition_interp_no_support() -> segue.Motion:
    return segue.transition(clip("games105__walk60"), clip("games105__idle"), 30, 150, 24, method="interp",
                            support=False).motion


def transition_hermite_given_cut() -> segue.Motion:
    return segue.transition(clip("games105__walk60"), clip("games105__run_forward"), 60, 30, 20,
                            method="hermite").motion


def transition_balanced_com() -> segue.Motion:
    return segue.transition(clip("games105__walk60"), clip("games105__idle"), length=60, balance=True,
                            balance_target="com").motion


def transition_match() -> segue.Motion:
    return _quiet(segue.synthesis.transition, clip("games105__walk60"), clip("games105__walk_and_turn_left"), 50, 60, 30,
                  method="match").motion


def transition_crossfade_given_support_zmp() -> segue.Motion:
    return segue.transition(clip("games105__idle"), clip("games105__walk60"), 100, 60, 30, method="crossfade",
                            support="left:0-12,right:18-31", balance=True, balance_target="zmp").motion


def inbetween_default() -> segue.Motion:
    return segue.inbetween(clip("games105__walk60"), gaps=[(40, 70)])


def inbetween_default_no_balance() -> segue.Motion:
    """``inbetween_default`` with ``balance=False``: the frames before dynamic balance became the default."""
    return segue.inbetween(clip("games105__walk60"), gaps=[(40, 70)], balance=False)


def inbetween_inertialize() -> segue.Motion:
    return segue.inbetween(clip("games105__walk60"), gaps=[(40, 70)], method="inertialize")


def inbetween_two_gaps_interp_no_support() -> segue.Motion:
    return segue.inbetween(clip("cmu-cgspeed__walk"), gaps=[(30, 60), (90, 130)], method="interp", support=False)


def inbetween_hermite_given_support() -> segue.Motion:
    return segue.inbetween(clip("games105__run_forward"), gaps=[(10, 34)], method="hermite",
                           support="left:14-20,right:24-30")


def inbetween_balanced_zmp() -> segue.Motion:
    return segue.inbetween(clip("games105__walk_and_turn_left"), gaps=[(60, 110)], method="crossfade",
                           balance=True, balance_target="zmp")


def inbetween_match_long() -> segue.Motion:
    return segue.inbetween(clip("games105__walk60"), gaps=[(40, 131)])


def inbetween_match_found() -> segue.Motion:
    return segue.inbetween(clip("games105__walk_and_turn_left"), gaps=[(100, 150), (200, 230)])


def cleanup_cmu_walk() -> segue.Motion:
    return segue.cleanup(clip("cmu-cgspeed__walk"))


def cleanup_walk60() -> segue.Motion:
    return segue.cleanup(clip("games105__walk60"))


def cleanup_run() -> segue.Motion:
    return segue.cleanup(clip("games105__run_forward"))


def _one_foot_contacts(motion: segue.Motion) -> segue.Contacts:
    """The idle's detected contacts with the right foot off the ground over frames 60..139."""
    contacts = segue.detect_contacts(motion).array.copy()
    contacts[60:140, 2:] = False
    return segue.Contacts.from_array(contacts)


def balance_one_foot_com() -> segue.Motion:
    idle = clip("games105__idle")
    return _quiet(segue.balance, idle, _one_foot_contacts(idle), frames=slice(30, 171))


def balance_one_foot_zmp() -> segue.Motion:
    idle = clip("games105__idle")
    return _quiet(segue.balance, idle, _one_foot_contacts(idle), frames=slice(30, 171), target="zmp")


def balance_cmu_jumps() -> segue.Motion:
    return _quiet(segue.balance, clip("cmu-cgspeed__01_01")[:600], target="zmp")


def measure_walk() -> dict:
    return json.loads(json.dumps(segue.measure(clip("games105__walk60"))))


def measure_cmu() -> dict:
    return json.loads(json.dumps(segue.measure(clip("cmu-cgspeed__01_01"))))


def demo_report() -> dict:
    from segue.cli.demo import run_demo

    with tempfile.TemporaryDirectory() as folder:
        run_demo(folder)
        return json.loads((Path(folder) / "report" / "report.json").read_text())


MOTIONS = {
    function.__name__: function
    for function in (
        transition_searched, transition_searched_no_balance, transition_interp_no_support, transition_hermite_given_cut, transition_balanced_com,
        transition_match, transition_crossfade_given_support_zmp, inbetween_default, inbetween_default_no_balance,
        inbetween_inertialize,
        inbetween_two_gaps_interp_no_support, inbetween_hermite_given_support, inbetween_balanced_zmp,
        inbetween_match_long, inbetween_match_found, cleanup_cmu_walk, cleanup_walk60, cleanup_run, balance_one_foot_com, balance_one_foot_zmp,
        balance_cmu_jumps,
    )
}
DOCUMENTS = {function.__name__: function for function in (measure_walk, measure_cmu, demo_report)}
