"""Balance control (issue 5): balance poses, analytic against finite-difference gradients, the COM Jacobian
against pinocchio, and balance before/after on real clips.

* **Balance pose** (paper eq. 10, :func:`segue.balance.balance_pose`): standing frames of a 22-joint
  skeleton (Bandai bow), a 20-joint (GAMES-105 idle) and a 31-joint one (CMU 01_01), each made unbalanced
  by turning the upper body 30° forward at every spine joint and standing on the left foot only. Time per
  pose as a user calls it (Euler angles, reduced tree, L-BFGS-B to the end); goal at most 10 ms on 22 joints.
* **Gradient**: the same problems solved by L-BFGS-B with the analytic gradient and with scipy's
  finite-difference gradient (``jac='2-point'``, one objective evaluation per variable and step); goal: the
  analytic gradient at least 10× faster.
* **COM and Jacobian**: :func:`segue.com.motion_com_jacobian` on every frame of a clip (vectorised over
  frames, 3 × (D + 3) per frame) against pinocchio's ``jacobianCenterOfMass`` on the same tree (one
  revolute joint per Euler channel, a translation joint, the same point masses), frame by frame, and one
  pose each; the largest difference between the two.
* **Clips**: :func:`segue.balance.balance_window` over whole clips with contacts detected from the data
  (:func:`segue.contacts.detect_contacts`): the share of supported frames whose COM (and ZMP) lies
  outside the support polygon, and the mean distance outside, before and after.

Run alone: ``python benchmarks/bench_balance.py`` (also writes ``docs/benchmarks-balance.md``).
"""

from __future__ import annotations

import gc
import os
import platform
import statistics
import sys
import time
import warnings
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT / "src") not in sys.path:
    sys.path.insert(0, str(ROOT / "src"))

import numpy as np

from segue import read_bvh
from segue.balance import BalanceWarning, SupportPoint, balance_model, balance_pose, balance_window, support_polygons
from segue.contacts import detect_contacts, intervals
from segue.com import com_jacobian, motion_com_jacobian, pinocchio_model
from segue.data import bundled_path
from segue.files import atomic_write
from segue.kinematics import dof_forward_kinematics, euler_angles, fk, world_positions
from segue.rotation import quat_conj, quat_from_axis_angle, quat_mul, quat_rotate
from segue.scene import REFERENCE_HEIGHT_M

ORDER = 50
POSE_GOAL_MS = 10.0
GRADIENT_GOAL = 10.0
POSES = (
    ("bandai__dataset-1_bow_normal_001.bvh", (0, 10, 20, 120, 130)),
    ("bundled:games105__idle", (20, 60, 100, 140, 180)),
    ("bundled:cmu-cgspeed__01_01", (0, 100, 200, 300, 400)),
)
#: (clip, description, balance target, seat): a seat support point follows the pelvis on the frames where it
#: is lower than SEAT_HEIGHT body heights (the chair is not in the data; the paper's user names it).
CLIPS = (
    ("mixamo-mia__standToSit.bvh", "stand → sit", "com", False),
    ("mixamo-mia__standToSit.bvh", "stand → sit, seat given", "com", True),
    ("mocapbank__test_mocapbank.bvh", "stand → sit → stand", "com", False),
    ("mocapbank__test_mocapbank.bvh", "stand → sit → stand, seat given", "com", True),
    ("bandai__dataset-1_kick_normal_001.bvh", "kick", "com", False),
    ("bandai__dataset-1_kick_normal_001.bvh", "kick", "zmp", False),
    ("bandai__dataset-1_bow_normal_001.bvh", "bow", "com", False),
    ("bundled:games105__walk60", "walk", "com", False),
    ("bundled:games105__walk60", "walk", "zmp", False),
)
SEAT_HEIGHT = 0.4
NOTE = (
    "Static balance suits slow motions (standing, sitting, bowing). Walking and kicking leave the support\n"
    "polygon by design (they are dynamically balanced): most of their key frames cannot be balanced within the\n"
    "joint limits while holding the feet and are kept as they were. The ZMP target takes each key frame's\n"
    "dynamic offset as fixed and does not account for the accelerations the displacement itself adds, so on\n"
    "fast motions it can leave the ZMP worse than it was.\n"
)
DOCUMENT = ROOT / "docs" / "benchmarks-balance.md"
SHARED = Path(os.environ.get("SEGUE_SHARED_MOCAP", ROOT.parent / "shared" / "mocap"))


def _times(cases: dict, repeats: int = 5) -> dict[str, tuple[float, float]]:
    """``{name: (best, median)}`` wall seconds of each case over ``repeats`` interleaved rounds (after one
    untimed call each; the garbage collector off while timing). The machine is shared: the best run is the
    least disturbed one."""
    for function in cases.values():
        function()
    runs: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(repeats):
        for name, function in cases.items():
            gc.collect()
            gc.disable()
            begin = time.perf_counter()
            function()
            runs[name].append(time.perf_counter() - begin)
            gc.enable()
    return {name: (min(values), statistics.median(values)) for name, values in runs.items()}


def _ms(seconds: float) -> str:
    return f"{seconds * 1e3:.3g}"


def _table(headers, rows) -> str:
    lines = [headers, ["---"] + ["---:"] * (len(headers) - 1), *rows]
    return "\n".join("| " + " | ".join(str(cell) for cell in line) + " |" for line in lines)


def _version(distribution: str) -> str | None:
    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return None


def _machine() -> str:
    cpu = platform.machine()
    if Path("/proc/cpuinfo").exists():
        names = [line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("model name")]
        cpu = names[0] if names else cpu
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg()) if hasattr(os, "getloadavg") else "unknown"
    return (
        f"{cpu}, {os.cpu_count()} logical cores shared with other jobs (load average {load} when the run began); "
        f"Python {platform.python_version()}, numpy {np.__version__}, scipy {_version('scipy')}"
    )


def _load(name: str):
    path = bundled_path(name.split(":", 1)[1]) if name.startswith("bundled:") else SHARED / name
    if not path.exists():
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_bvh(path)


def _unbalanced(motion, model, frame: int):
    """The frame with the upper body turned 30° forward at every spine joint, standing on the left foot."""
    lateral = np.cross(model.scene.up, model.scene.forward)
    rotations = motion.rotations[frame : frame + 1].copy()
    pose = motion[frame : frame + 1]
    for joint in model.body_map.spine:
        world_rot = fk(pose.with_arrays(rotations=rotations))[0][0]
        axis = quat_rotate(quat_conj(world_rot[motion.skeleton.parents[joint]]), lateral)
        rotations[0, joint] = quat_mul(quat_from_axis_angle(axis, np.radians(30.0)), rotations[0, joint])
    pose = pose.with_arrays(rotations=rotations)
    contacts = np.array([[True, True, False, False]])
    polygon = support_polygons(pose, contacts, model.body_map, model.scene).polygon(0)
    return pose, contacts[0], polygon


def _pose_problems():
    """(clip label, joints, model, [(pose, contacts, polygon), ...]) for each skeleton available."""
    problems = []
    for name, frames in POSES:
        motion = _load(name)
        if motion is None:
            continue
        model = balance_model(motion)
        cases = [_unbalanced(motion, model, frame) for frame in frames if frame < motion.num_frames]
        problems.append((name.split(":")[-1].removesuffix(".bvh"), motion.skeleton.num_joints, model, cases))
    return problems


def _pose_section(problems) -> str:
    rows, gradient_rows = [], []
    for label, joints, model, cases in problems:
        timings = _times(
            {
                f"pose {k}": (lambda case=case: balance_pose(model, case[0].rotations[0], case[0].translations[0], case[2], case[1]))
                for k, case in enumerate(cases)
            },
            repeats=7,
        )
        results = [balance_pose(model, c[0].rotations[0], c[0].translations[0], c[2], c[1]) for c in cases]
        best = np.array([t[0] for t in timings.values()])
        median = np.array([t[1] for t in timings.values()])
        evaluations = np.array([r.evaluations for r in results])
        rows.append(
            (
                label,
                joints,
                len(model.free) + 3,
                f"{sum(r.accepted for r in results)}/{len(results)}",
                f"{np.median(evaluations):.0f}",
                _ms(float(np.median(best))),
                _ms(float(np.median(median))),
                f"{np.median(best / evaluations) * 1e6:.0f}",
                f"{max(r.distance_after for r in results):+.4f}",
                f"{max(r.drift for r in results):.1e}",
            )
        )
        pose, contacts, polygon = cases[0]

        def solve(gradient: str):
            return balance_pose(model, pose.rotations[0], pose.translations[0], polygon, contacts, gradient=gradient)

        compared = _times({"analytic": lambda: solve("analytic"), "finite differences": lambda: solve("finite-differences")}, 3)
        analytic, numeric = solve("analytic"), solve("finite-differences")
        gradient_rows.append(
            (
                label,
                len(model.free) + 3,
                _ms(compared["analytic"][0]),
                _ms(compared["finite differences"][0]),
                f"{compared['finite differences'][0] / compared['analytic'][0]:.1f}×",
                f"{analytic.evaluations} / {numeric.evaluations}",
                f"{analytic.distance_after:+.4f} / {numeric.distance_after:+.4f}",
            )
        )
    bandai = next((row for row in rows if row[1] == 22), None)
    verdict = (
        f"On the 22-joint skeleton a balance pose takes {bandai[5]} ms (median over the poses of their best runs; "
        f"goal ≤ {POSE_GOAL_MS:g} ms: {'met' if float(bandai[5]) <= POSE_GOAL_MS else 'not met'})."
        if bandai
        else "The 22-joint clip (Bandai bow) is not in the shared corpus here."
    )
    ratios = [float(r[4].rstrip("×")) for r in gradient_rows]
    return (
        "### Balance pose (eq. 10)\n\n"
        "Standing frames made unbalanced (upper body 30° forward, on the left foot only); L-BFGS-B with the\n"
        "analytic gradient on the skeleton reduced to the free joints. *best ms*: the median over the poses of\n"
        "each pose's best run; *median ms*: of each pose's median run; *distance after* the largest signed distance of the\n"
        "COM projection to the support polygon after balancing (body heights, negative inside), *drift* the\n"
        "largest move of a held support point (body heights).\n\n"
        + _table(
            ("skeleton", "joints", "variables", "balanced", "evaluations", "best ms", "median ms", "µs / evaluation",
             "distance after", "drift"),
            rows,
        )
        + f"\n\n{verdict}\n\n"
        "### Analytic against finite-difference gradient\n\n"
        "The first pose of each skeleton, solved to the same tolerances by L-BFGS-B with the analytic gradient\n"
        "and with scipy's two-point finite differences (best run).\n\n"
        + _table(
            ("skeleton", "variables", "analytic ms", "finite differences ms", "ratio", "evaluations", "distance after"),
            gradient_rows,
        )
        + f"\n\nThe analytic gradient is {min(ratios):.0f}–{max(ratios):.0f}× faster (goal ≥ {GRADIENT_GOAL:g}×: "
        + ("met" if min(ratios) >= GRADIENT_GOAL else "not met")
        + ").\n"
    )


def _com_section() -> str:
    try:
        import pinocchio as pin
    except ImportError:
        pin = None
    rows = []
    for name in ("bundled:cmu-cgspeed__01_01", "bandai__dataset-1_bow_normal_001.bvh", "mixamo-mia__standToSit.bvh"):
        motion = _load(name)
        if motion is None:
            continue
        model = balance_model(motion)
        dofs, body = model.dofs, model.body
        clip = motion[: min(motion.num_frames, 1000)]
        angles = euler_angles(dofs, clip.rotations)
        one_angles, one_translations = angles[0], clip.translations[0]
        cases = {
            "segue, all frames": lambda: motion_com_jacobian(clip, body, dofs),
            "segue, one pose": lambda: com_jacobian(body, dof_forward_kinematics(dofs, one_angles, one_translations)),
        }
        difference = "—"
        others = np.arange(motion.skeleton.num_joints) != dofs.translation_joint
        if pin is not None and np.allclose(clip.translations[:, others], clip.translations[:1, others]):
            pin_model, columns = pinocchio_model(body, dofs, clip.translations[0])
            data = pin_model.createData()
            q = np.zeros((len(clip), pin_model.nq))
            q[:, columns] = np.concatenate((angles, clip.translations[:, dofs.translation_joint]), axis=1)
            cases["pinocchio, all frames (loop)"] = lambda: [pin.jacobianCenterOfMass(pin_model, data, row) for row in q]
            cases["pinocchio, one pose"] = lambda: pin.jacobianCenterOfMass(pin_model, data, q[0])
            ours = motion_com_jacobian(clip, body, dofs)[1]
            theirs = np.stack([pin.jacobianCenterOfMass(pin_model, data, row)[:, columns] for row in q])
            difference = f"{np.abs(ours - theirs).max() / np.abs(ours).max():.1e}"
        timings = _times(cases, 5)
        frames = len(clip)
        per_frame = {k: t[0] / (frames if "all frames" in k else 1) for k, t in timings.items()}
        compared = "pinocchio, one pose" in per_frame
        rows.append(
            (
                name.split(":")[-1].removesuffix(".bvh"),
                motion.skeleton.num_joints,
                dofs.num_columns,
                frames,
                f"{per_frame['segue, all frames'] * 1e6:.1f}",
                f"{per_frame['segue, one pose'] * 1e6:.0f}",
                f"{per_frame['pinocchio, all frames (loop)'] * 1e6:.1f}" if compared else "—",
                f"{per_frame['pinocchio, one pose'] * 1e6:.1f}" if compared else "—",
                f"{per_frame['pinocchio, all frames (loop)'] / per_frame['segue, all frames']:.2f}×" if compared else "—",
                difference,
            )
        )
    note = (
        f"pinocchio {_version('pin')} (C++, one call per frame from Python)."
        if pin
        else "pinocchio is not installed (`pip install pin`): its columns are empty."
    )
    return (
        "### COM and its Jacobian\n\n"
        "COM and its 3 × (D + 3) Jacobian (every Euler channel and the root translation) per frame, in µs\n"
        "(best run): segue vectorised over up to 1000 frames, and for one pose; pinocchio's `jacobianCenterOfMass` on\n"
        "the same tree called frame by frame. *ratio* is pinocchio's time per frame over segue's vectorised one\n"
        "(above 1: segue faster); *difference* the largest difference of the two Jacobians relative to the\n"
        "largest entry (pinocchio is compared on clips whose joint offsets do not change over the frames).\n"
        f"{note}\n\n"
        + _table(
            ("clip", "joints", "columns", "frames", "segue µs/frame", "segue one pose µs", "pinocchio µs/frame",
             "pinocchio one pose µs", "ratio", "difference"),
            rows,
        )
        + "\n"
    )


def _seat(motion, model) -> list[SupportPoint]:
    """A support point on the pelvis over the frames where it is lower than SEAT_HEIGHT body heights."""
    pelvis = world_positions(motion)[:, model.body_map.pelvis]
    low = model.scene.height_of(pelvis) < SEAT_HEIGHT * model.scene.height
    name = motion.skeleton.names[model.body_map.pelvis]
    return [SupportPoint(None, name, tuple(intervals(low)))] if low.any() else []


def _clips_section() -> str:
    rows = []
    for name, description, target, seat in CLIPS:
        motion = _load(name)
        if motion is None:
            continue
        model = balance_model(motion)
        contacts = detect_contacts(motion, model.body_map, model.scene)
        support = _seat(motion, model) if seat else []
        begin = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BalanceWarning)
            report = balance_window(motion, contacts, model=model, target=target, support_points=support)
        seconds = time.perf_counter() - begin
        cm = 100 * REFERENCE_HEIGHT_M  # body heights to cm for a 1.7 m person
        before, after = world_positions(motion, end_sites=True), world_positions(report.motion, end_sites=True)
        drift = max(
            float(np.linalg.norm(after[planted, leg.end] - before[planted, leg.end], axis=-1).max(initial=0.0))
            for leg, planted in zip(model.body_map.legs, (contacts.left, contacts.right))
        )

        def pair(key: str, stat: str, scale: float = 1.0, fmt: str = "{:.0%}") -> str:
            return f"{fmt.format(report.before[key][stat] * scale)} → {fmt.format(report.after[key][stat] * scale)}"

        dropped = {frame for frame, reason in report.skipped if reason.startswith("dropped")}
        accepted = sum(r.accepted and int(k) not in dropped for k, r in zip(report.key_frames, report.results))
        rows.append(
            (
                name.split(":")[-1].removesuffix(".bvh"),
                description,
                target.upper(),
                f"{motion.num_frames} @ {motion.fps:.4g}",
                f"{report.before['com']['frames']}",
                f"{len(report.key_frames)} ({accepted} moved)",
                pair("com", "share_outside"),
                pair("com", "mean_outside", cm, "{:.1f}"),
                pair("zmp", "share_outside"),
                pair("zmp", "mean_outside", cm, "{:.1f}"),
                f"{drift / model.scene.height * cm:.2f}",
                f"{seconds:.2f}",
            )
        )
    return (
        "### Balance before → after on clips\n\n"
        "`balance_window` over each whole clip, contacts detected from the data (`segue.contacts`), joint\n"
        "limits from the clip (its ranges widened by 10°), the COM or the ZMP as the balance target. The chair of\n"
        f"the sitting clips is not in the data: the *seat given* rows add a support point on the pelvis where it\n"
        f"is lower than {SEAT_HEIGHT:g} body heights, as the paper's user would. *outside*: share of the supported\n"
        "frames whose COM (ZMP) projection lies outside the support polygon; *mean cm*: mean distance outside\n"
        "over those frames, in cm for a 1.7 m person; *feet moved*: the largest move of a supporting ankle\n"
        "(after the leg IK put the feet back), cm. Key frames that cannot be balanced within the limits while\n"
        "holding the feet, or whose displacement would slide a foot, are left as they were (*moved* counts the\n"
        "others).\n\n"
        + _table(
            ("clip", "motion", "target", "frames @ fps", "supported", "key frames", "COM outside", "COM mean cm",
             "ZMP outside", "ZMP mean cm", "feet moved cm", "seconds"),
            rows,
        )
        + "\n\n"
        + NOTE
    )


def run() -> str:
    """The markdown section of the balance benchmarks."""
    return "## Balance\n\n" + _pose_section(_pose_problems()) + "\n" + _com_section() + "\n" + _clips_section()


if __name__ == "__main__":
    machine = _machine()
    section = run()
    with atomic_write(DOCUMENT, encoding="utf-8") as handle:
        handle.write(
            "# Benchmark: balance control\n\n"
            f"Machine: {machine}. Times are wall-clock, the best of a few interleaved runs; on this shared\n"
            "machine they vary by about 2× between runs.\n\n" + section.split("\n", 2)[2]
            + "\nRun: `python benchmarks/bench_balance.py` (writes this file).\n"
        )
    print(section)
