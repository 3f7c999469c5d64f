"""Measures of a motion's quality: foot skate, skating ratio, ground, jerk, seams, bones, balance; LaFAN1's
protocol."""

from ..character.scene import (
    CM_PER_BODY_HEIGHT,
)
from ..kinematics.derivatives import (
    joint_differences,
    joint_jerk,
)
from .measure import (
    SECTIONS,
    BalanceSignals,
    Clip,
    balance_section,
    balance_signals,
    bones_section,
    clip_section,
    contact_point_positions,
    contacts_section,
    floor_slide_steps,
    foot_region_points,
    foot_skate_section,
    gap_spans,
    ground_section,
    jerk_section,
    lowest_foot_heights,
    measure,
    measure_before_after,
    outside_summary,
    prepare,
    seam_jumps,
    seams_section,
    skate_steps,
    skating_section,
)
from .settings import MeasureSettings
from .skating import (
    SKATE_SPEED_M_S,
    SKATING_HEIGHT_M,
    SKATING_STEP_S,
    SKATING_WINDOW_S,
    skating_ratio,
    skating_steps,
)
from .summary import KeyMetric, key_metric_rows, key_metrics
