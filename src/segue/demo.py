"""``segue demo``: segue's main job on the bundled clips, written into a folder.

A transition from the GAMES-105 idle (standing) into the GAMES-105 walk with a left turn
(``games105__idle`` → ``games105__walk_and_turn_left``, both bundled, BSD 3-Clause): the cut searched with a
fixed length of :data:`LENGTH_SECONDS`, the support feet carried from the clips' contacts and held by the limb IK,
the new frames balanced (static COM). The pair and the length are chosen so that balance has work to do:
while the blend starts the walk from standing, the body leans out over the foot it stands on, and on most of
the supported new frames whose body moves slowly enough for static balance the COM projection lies outside
the support polygon. Balance moves the poses at key frames there and brings about half of those frames
inside (the numbers are printed; ``docs/balance.md``). (On the idle → straight-walk transition every new
frame near the polygon's edge moves too fast for static balance: it has nothing to do there.)

Written into the folder: the result as BVH, the report of the edit (:func:`segue.reports.write_edit_report`:
the blend without support feet and balance against the result) and a GIF of the result with its COM, support
polygon and contacts. The numbers printed — foot skate, seam jumps, balance — come from
:func:`segue.metrics.measure` on the new frames' contacts and from the balance report.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from .bvh import read_bvh, write_bvh
from .data import bundled_path
from .metrics import balance_signals, measure, prepare
from .render import Animation
from .reports import clip_overlays, write_edit_report
from .transition import TransitionResult, transition

CLIPS = ("games105__idle", "games105__walk_and_turn_left")
#: length of the transition, seconds: long enough for the lean to settle over the stance foot, where static
#: balance applies.
LENGTH_SECONDS = 2.0
#: the GIF: one panel of this size, at about this frame rate.
GIF_SIZE = (480, 360)
GIF_FPS = 20.0


@dataclass
class Demo:
    """What :func:`run_demo` made.

    Attributes:
        result: the transition.
        files: the files written, ``{what: path}``.
        metrics: ``{"blend": report, "result": report}`` of :func:`segue.metrics.measure`.
    """

    result: TransitionResult
    files: dict[str, Path] = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)


def run_demo(folder: str | os.PathLike, progress: Callable[[str, int, int], None] | None = None) -> Demo:
    """Make the demo transition and write the BVH, the report and the GIF into ``folder`` (created).

    ``progress(step, done, total)`` is called as the slow steps (report, GIF) advance.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    idle, walk = (read_bvh(bundled_path(name)) for name in CLIPS)
    length = round(LENGTH_SECONDS * idle.fps)
    result = transition(idle, walk, length=length, balance=True)
    cut = result.cut
    blend = transition(idle, walk, cut.from_frame, cut.to_frame, cut.length, support=False, balance=False)
    demo = Demo(result)
    bvh = folder / "idle_to_walk.bvh"
    write_bvh(result.motion, bvh)
    demo.files["BVH"] = bvh
    seams = (result.seams[0] + 1, result.seams[1])
    motions = {"blend": blend.motion, "result": result.motion}
    clips = {name: prepare(motion, contacts=result.contacts, seams=seams) for name, motion in motions.items()}
    demo.metrics = {name: measure(clip) for name, clip in clips.items()}

    def step(name: str):
        return None if progress is None else (lambda done, total: progress(name, done, total))

    page = write_edit_report(
        folder / "report",
        "segue demo: GAMES-105 idle → walk and turn left",
        motions,
        result.contacts,
        seams=seams,
        windows=[result.seams],
        balance=[result.balance],
        settings={"A": CLIPS[0], "B": CLIPS[1], "from": cut.from_frame, "to": cut.to_frame, "length": cut.length,
                  "cut": cut.reason, "method": result.method, "support": "detected", "balance": True,
                  "balance target": "com"},
        notes="blend: the method's new frames alone, without support feet and balance; result: with them.",
        progress=step("report"),
    )
    demo.files["report"] = page
    demo.files["report data"] = page.parent / "report.json"
    overlays = clip_overlays(clips["result"], balance_signals(clips["result"]))
    step_frames = max(1, round(result.motion.fps / GIF_FPS))
    animation = Animation({"idle → walk and turn": result.motion}, frames=slice(None, None, step_frames),
                          size=GIF_SIZE, overlays={"idle → walk and turn": overlays})
    gif = folder / "idle_to_walk.gif"
    animation.save(gif, progress=step("GIF"))
    demo.files["GIF"] = gif
    return demo

