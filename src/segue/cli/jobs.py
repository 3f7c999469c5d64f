"""The work of the commands on their files, between reading the inputs and writing the outputs: one function per
command, which ``segue COMMAND`` calls on its file and ``segue batch COMMAND`` (:mod:`segue.cli.batch`) on each
input alike. Their keyword arguments are the command's options, by the names of its parameters.

Each returns what the command writes and prints: :class:`Cleanup`, :class:`Balancing`, the converted
:class:`~segue.model.motion.Motion`, a metrics report, :class:`Transitioning`. Option files (contacts, support
points, joint limits, motion libraries) are read here, from their paths.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Optional

from ..balance.settings import BalanceSettings
from ..character.character import Character, character_of
from ..feet.settings import PlantSettings
from ..io.bvh import read_bvh
from ..model.motion import Motion, resample
from ..synthesis.checks import DEFAULT_BALANCE_TARGET, DEFAULT_METHOD

if TYPE_CHECKING:
    from ..balance.pose import BalanceModel
    from ..balance.report import BalanceReport
    from ..model.contacts import Contacts
    from ..synthesis.matching import MotionLibrary
    from ..synthesis.transition import TransitionResult


def parse_frames(text: str | None, count: int) -> slice:
    """The frames ``--frames`` selects.

    Parameters
    ----------
    text : str or None
        ``A:B``, ``A:B:STEP`` or ``A`` (0-based, ``B`` excluded, Python-style negatives and empty ends
        allowed); None selects every frame.
    count : int
        The clip's frame count ``F``.

    Returns
    -------
    slice
        The selection, as Python slicing reads it.

    Raises
    ------
    ValueError
        For text of another form, a step that is not positive, or a selection without frames.
    """
    if text is None:
        return slice(None)
    pieces = text.split(":")
    if not 1 <= len(pieces) <= 3:
        raise ValueError(f"frames {text!r}: expected A:B or A:B:STEP")
    try:
        values = [int(p) if p.strip() else None for p in pieces]
    except ValueError:
        raise ValueError(f"frames {text!r}: expected whole numbers, as in 10:200 or 0:100:5") from None
    if len(values) == 1:
        values = [values[0], None if values[0] is None else values[0] + 1]
    frames = slice(*values)
    if frames.step is not None and frames.step <= 0:
        raise ValueError(f"frames {text!r}: the step must be positive")
    start, stop, step = frames.indices(count)
    if not len(range(start, stop, step)):
        raise ValueError(f"frames {text!r}: no frames selected (the clip has frames 0 to {count - 1})")
    return frames


def support_points_of(path: Path | None) -> list:
    """The support points of ``--support-points`` (:func:`segue.balance.support.read_support_points`); none
    without a file."""
    from ..balance.support import read_support_points

    return read_support_points(path) if path is not None else []


def contacts_of(path: Path | None, motion: Motion, character: Character, soles: bool = False) -> Contacts:
    """The contacts of ``motion``: read from ``path`` (``--contacts``), else detected with ``character`` (the
    ankle and toe points', or with ``soles`` the sole parts', :func:`segue.feet.detection.sole_contacts`)."""
    from ..feet.detection import detect_contacts, sole_contacts
    from ..io.contact_files import read_contacts

    if path is not None:
        return read_contacts(path, motion.num_frames)
    return (sole_contacts if soles else detect_contacts)(motion, character=character)


@dataclass(frozen=True, eq=False)
class Cleanup:
    """What ``segue cleanup`` made of a clip.

    Attributes
    ----------
    source, result : Motion
        The clip and the cleaned clip.
    contacts : Contacts
        The contacts held.
    character : Character
        The clip's.
    report : dict
        The metrics before and after (:func:`segue.metrics.measure.measure_before_after`).
    """

    source: Motion
    result: Motion
    contacts: Contacts
    character: Character
    report: dict


def clean_up(motion: Motion, *, contacts_file: Optional[Path] = None,
             blend: float = PlantSettings().blend_seconds) -> Cleanup:
    """``segue cleanup``: the clip with each contact holding its foot still (:func:`segue.feet.cleanup.cleanup`),
    measured before and after with the same contacts."""
    from ..feet.cleanup import cleanup
    from ..metrics.measure import measure_before_after

    character = character_of(motion)
    found = contacts_of(contacts_file, motion, character)
    cleaned = cleanup(motion, found, character=character, blend=blend)
    return Cleanup(motion, cleaned, found, character, measure_before_after(motion, cleaned, found, character=character))


@dataclass(frozen=True, eq=False)
class Balancing:
    """What ``segue balance`` made of a clip.

    Attributes
    ----------
    source : Motion
        The clip.
    report : BalanceReport
        What the balance did (its ``motion`` is the result).
    contacts : Contacts
        The contacts balanced over.
    model : BalanceModel
        The balance model (its ``character``, joint limits, the joints that move).
    window : tuple of int
        The frames balanced, ``(start, stop)`` (``stop`` excluded).
    points : list
        The extra support points.
    """

    source: Motion
    report: BalanceReport
    contacts: Contacts
    model: BalanceModel
    window: tuple[int, int]
    points: list

    @property
    def result(self) -> Motion:
        """The balanced clip."""
        return self.report.motion


def balance_clip(motion: Motion, *, frames: Optional[str] = None, support_points: Optional[Path] = None,
                 key_frames: Optional[str] = None, target: str = "com", contacts_file: Optional[Path] = None,
                 limits_file: Optional[Path] = None, term: str = "distance", max_keys: Optional[int] = None,
                 arms: bool = False, jerk_tolerance: float = BalanceSettings().jerk_tolerance) -> Balancing:
    """``segue balance``: a window of the clip balanced (:func:`segue.balance.window.balance_window`)."""
    from ..balance.pose import balance_model
    from ..balance.window import balance_window
    from ..feet.ik import JointLimits

    window = parse_frames(frames, motion.num_frames)
    start, stop, step = window.indices(motion.num_frames)
    if step != 1:
        raise ValueError(f"frames {frames!r}: the balance window must be contiguous (no step)")
    keys = [int(k) for k in key_frames.split(",") if k.strip()] if key_frames else []
    limits = JointLimits.read(limits_file, motion.skeleton) if limits_file else "data"
    model = balance_model(motion, arms=arms, limits=limits)
    contacts = contacts_of(contacts_file, motion, model.character, soles=True)
    points = support_points_of(support_points)
    settings = BalanceSettings().with_options(max_keys=max_keys, term=term, jerk_tolerance=jerk_tolerance)
    report = balance_window(motion, contacts, start, stop - 1, model=model, support_points=points,
                            key_frames=keys, target=target, settings=settings)
    return Balancing(motion, report, contacts, model, (start, stop), points)


def convert_clip(motion: Motion, *, frames: Optional[str] = None, fps: Optional[float] = None) -> Motion:
    """``segue convert``: the frames kept (``--frames``), resampled to ``fps`` if given."""
    motion = motion[parse_frames(frames, motion.num_frames)]
    return resample(motion, fps) if fps is not None else motion


def measure_clip(motion: Motion, *, seam: Sequence[int] = (), contacts_file: Optional[Path] = None,
                 support_points: Optional[Path] = None) -> dict:
    """``segue metrics``: the clip's metrics report (:func:`segue.metrics.measure.measure`)."""
    from ..io.contact_files import read_contacts
    from ..metrics.measure import measure

    given = read_contacts(contacts_file, motion.num_frames) if contacts_file is not None else None
    return measure(motion, contacts=given, seams=seam, support_points=support_points_of(support_points))


def report_text(report: dict) -> str:
    """The text of ``segue metrics --json``: the report as indented JSON, one line end after it."""
    import json

    return json.dumps(report, indent=2) + "\n"


@dataclass(frozen=True, eq=False)
class Transitioning:
    """What ``segue transition`` made of two clips.

    Attributes
    ----------
    result : TransitionResult
        The transition.
    points : list
        The extra support points of its balance.
    """

    result: TransitionResult
    points: list


def transition_clips(a: Motion, b: Motion, *, from_frame: Optional[int] = None, to_frame: Optional[int] = None,
                     length: Optional[int] = None, method: str = DEFAULT_METHOD, support: Optional[str] = None,
                     steps: bool = True, balance: bool | None = None,
                     balance_target: str = DEFAULT_BALANCE_TARGET,
                     support_points: Optional[Path] = None, blend_time: Optional[float] = None,
                     library: Sequence[Path] = ()) -> Transitioning:
    """``segue transition``: ``a`` into ``b`` (:func:`segue.synthesis.transition.transition`), ``--support
    none`` read as no support feet, the library of ``--library`` (:func:`motion_library`)."""
    from ..synthesis.transition import transition

    points = support_points_of(support_points)
    result = transition(a, b, from_frame, to_frame, length, method, support_option(support), steps=steps,
                        balance=balance, balance_target=balance_target, support_points=points, blend_time=blend_time,
                        library=motion_library(library, a))
    return Transitioning(result, points)


def support_option(text: str | None):
    """``--support``: None (the default: the sources' contacts), False (``none``) or the intervals as written."""
    if text is None:
        return None
    return False if text.strip().lower() == "none" else text


def motion_library(paths: Sequence[Path], motion: Motion) -> MotionLibrary | list[Motion] | None:
    """The motion library ``--library`` gives a clip: a saved library (a folder ``segue library build`` wrote),
    or clips (BVH files and folders of them); None without paths.

    Raises
    ------
    ValueError
        For a saved library given with anything else, or of another skeleton than ``motion``'s (naming both).
    """
    from ..synthesis.library_files import is_saved_library, load_library

    saved = [path for path in paths if is_saved_library(path)]
    if saved and len(paths) > 1:
        raise ValueError(f"{saved[0]}: a saved motion library is given alone (--library once), not with other "
                         "libraries or clips")
    if saved:
        library = load_library(saved[0])
        skeleton = library.conventions.skeleton
        if not skeleton.same_hierarchy(motion.skeleton):
            theirs = motion.skeleton
            how = ("the same joints listed in another order: build the library with a clip of the query's order "
                   "first" if sorted(skeleton.names) == sorted(theirs.names) else
                   f"{skeleton.num_joints} joints, root {skeleton.names[0]!r}, against {theirs.num_joints}, root "
                   f"{theirs.names[0]!r}")
            raise ValueError(f"{saved[0]}: the motion library is of another skeleton than "
                             f"{motion.source or 'the clip'} ({how})")
        return library
    return [read_bvh(path) for path in clip_files(paths)] or None


def clip_files(paths: Sequence[Path]) -> list[Path]:
    """BVH files given as files or folders (the ``.bvh`` files of a folder, in name order, not those of its
    subfolders).

    Raises
    ------
    FileNotFoundError
        For a path that does not exist, or a folder without BVH files.
    """
    files = []
    for path in paths:
        if path.is_dir():
            found = sorted(p for p in path.iterdir() if p.suffix.lower() == ".bvh" and p.is_file())
            if not found:
                raise FileNotFoundError(f"{path}: no BVH files in the folder")
            files += found
        elif path.exists():
            files.append(path)
        else:
            raise FileNotFoundError(f"{path}: no such file or folder")
    return files
