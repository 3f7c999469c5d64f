"""Balance (paper §2): support polygons, the zero moment point, balance poses, windows and displacement maps.

The tunable values are fields of the frozen dataclasses of :mod:`segue.balance.settings`; segue 0.1's module
constants (``JERK_TOLERANCE``, ``LBFGS_MEMORY``, …) and ``plant_support_feet`` still resolve here, with a
:class:`DeprecationWarning` naming their successor.
"""

import warnings
from functools import reduce

from ..character.character import character_of
from .acceptance import (
    balance_targets,
    outside_integral,
    outside_stats,
    quasi_static,
    refusal,
    window_balance,
    window_jerk,
)
from .displacement import (
    CLAMPED,
    DEGREE,
    MIN_SPACING,
    DisplacementMap,
    apply_rotation_offsets,
    fit_displacement,
    rotation_offsets,
)
from .feet import (
    loose_feet,
    restore_support_feet,
    restore_support_feet_from,
    sliding_frames,
)
from .keys import key_spacing, select_key_frames
from .pose import (
    BalanceModel,
    BalanceResult,
    balance_model,
    balance_pose,
    channel_limits,
    free_channels,
    held_points,
    solve_balance_pose,
)
from .report import BalancePass, BalanceReport, BalanceWarning
from .settings import (
    GRADIENTS,
    TARGETS,
    TERMS,
    BalanceSettings,
    BalanceWeights,
    PoseSettings,
    SolverSettings,
    ZmpSettings,
    check_target,
    check_term,
)
from .support import (
    SupportPoint,
    SupportPolygons,
    all_support_points,
    as_contacts,
    convex_polygons,
    foot_support_points,
    pose_support_polygons,
    read_support_points,
    signed_distance,
    support_polygons,
    user_support_points,
    within_frames,
)
from .window import (
    apply_displacement,
    balance,
    balance_window,
)
from .zmp import (
    GRAVITY,
    ZmpResult,
    cart_table_zmp,
    pose_zmp,
    whole_body_zmp,
    zmp,
)

#: segue 0.1's module constants, now fields of :class:`BalanceSettings` (a path of attributes from it), or
#: of the character's :class:`segue.character.settings.SoleSettings` (a path starting ``character.``).
MOVED_CONSTANTS = {
    "MAX_FOOT_SLIDE": "max_foot_slide",
    "FOOT_GUARD_TRIES": "foot_guard_tries",
    "SCALES": "scales",
    "PASSES": "passes",
    "MIN_GAIN": "min_gain",
    "JERK_TOLERANCE": "jerk_tolerance",
    "JERK_FLOOR": "jerk_floor",
    "CROSS_TOLERANCE": "cross_tolerance",
    "CROSS_FLOOR": "cross_floor",
    "STATIC_SPEED": "static_speed",
    "STATIC_ZMP_OFFSET": "static_zmp_offset",
    "EDGE_SECONDS": "edge_seconds",
    "FOOT_EXACT": "foot_exact",
    "FOOT_WIDTH": "character.width",
    "LBFGS_MEMORY": "pose.solver.lbfgs_memory",
    "LBFGS_FTOL": "pose.solver.lbfgs_ftol",
    "GAUSS_NEWTON_STEPS": "pose.solver.gauss_newton_steps",
    "SUPPORT_STIFFENING": "pose.solver.support_stiffening",
    "SUPPORT_STIFFENING_STEPS": "pose.solver.support_stiffening_steps",
    "FINITE_DIFFERENCE_STEP": "pose.solver.finite_difference_step",
}


def _plant_support_feet(source, motion, contacts, body, start, stop, held=(True, True)):
    """segue 0.1's ``plant_support_feet(source, motion, contacts, body, start, stop, held)``."""
    return restore_support_feet(source, motion, contacts, character_of(source, None, body), start, stop, held)


#: segue 0.1's constants whose meaning is gone, with what replaced them.
REMOVED_CONSTANTS = {
    "ZMP_WINDOW": "the zero moment point's derivatives go through a Butterworth filter, ZmpSettings().cutoff "
                  "(segue.balance.settings)",
    "HEEL_BACK": "the heel is the character's sole, SoleSettings().heel_back of the foot length behind the ankle "
                 "(segue.character.settings)",
}


def __getattr__(name: str):
    if name in MOVED_CONSTANTS:
        path = MOVED_CONSTANTS[name]
        if path.startswith("character."):
            from ..character.settings import SoleSettings

            warnings.warn(f"segue.balance.{name} is deprecated: use SoleSettings().{path[10:]} "
                          "(segue.character.settings)", DeprecationWarning, stacklevel=2)
            return getattr(SoleSettings(), path[10:])
        warnings.warn(f"segue.balance.{name} is deprecated: use BalanceSettings().{path} (segue.balance.settings)",
                      DeprecationWarning, stacklevel=2)
        return reduce(getattr, path.split("."), BalanceSettings())
    if name in REMOVED_CONSTANTS:
        raise AttributeError(f"segue.balance.{name} was removed: {REMOVED_CONSTANTS[name]}")
    if name == "plant_support_feet":
        warnings.warn("segue.balance.plant_support_feet is deprecated: use segue.balance.feet.restore_support_feet",
                      DeprecationWarning, stacklevel=2)
        return _plant_support_feet
    raise AttributeError(f"module 'segue.balance' has no attribute {name!r}")
