"""The headline numbers of a metrics report, labelled for people: what ``segue metrics`` prints by default and
what the HTML reports show first.

:func:`key_metric_rows` picks them from a :func:`segue.metrics.measure.measure` report as :class:`KeyMetric`
rows (label, unit, value, where in the report); :func:`key_metrics` gives the same as ``{label, unit: value}``.
Lengths are the report's ``_cm`` keys (centimetres for a person of
:data:`~segue.character.scene.REFERENCE_HEIGHT_M`), shares lie in ``[0, 1]``.
"""

from __future__ import annotations

from dataclasses import dataclass

from .settings import MeasureSettings
from .skating import SKATE_SPEED_M_S, SKATING_HEIGHT_M

#: unit of a share (a fraction in [0, 1] of some frames) and of a ratio (a jump over its typical value).
SHARE, RATIO = "share", "ratio"


@dataclass(frozen=True)
class KeyMetric:
    """One headline number of a report.

    Attributes
    ----------
    label : str
        What it measures, in words (``"foot skate during contacts"``).
    unit : str
        ``"cm/s"``, ``"cm"``, ``"cm/s³"`` (lengths for a 1.7 m person), :data:`SHARE` or :data:`RATIO`.
    value : float
        The number, as in the report.
    path : tuple of str
        Its keys in the report (``("foot_skate", "all", "mean_per_s_cm")``).
    """

    label: str
    unit: str
    value: float
    path: tuple[str, ...]

    @property
    def title(self) -> str:
        """The label with its unit (``"mean jerk, cm/s³"``; shares and ratios say what they are in the label)."""
        return self.label if self.unit in (SHARE, RATIO) else f"{self.label}, {self.unit}"


def _headlines(report: dict) -> list[tuple[str, str, tuple[str, ...]]]:
    """``(label, unit, path)`` of every headline a report of these sections can hold, in reading order."""
    rows = [
        ("foot skate during contacts", "cm/s", ("foot_skate", "all", "mean_per_s_cm")),
        ("foot skate of contact points resting on the floor", "cm/s", ("foot_skate", "resting", "mean_per_s_cm")),
        ("largest foot slide in one frame", "cm", ("foot_skate", "all", "max_cm")),
        (f"share of contact frames skating faster than {SKATE_SPEED_M_S:g} m/s", SHARE,
         ("foot_skate", "skate_ratio")),
        ("feet sliding flat on the floor outside contacts", "cm", ("foot_skate", "floor_slide", "all", "total_cm")),
        (f"skating ratio: share of steps with a toe below {100 * SKATING_HEIGHT_M:g} cm faster than "
         f"{SKATE_SPEED_M_S:g} m/s", SHARE, ("skating", "ratio")),
        ("skating ratio of the new frames", SHARE, ("skating", "new_frames", "ratio")),
        ("share of the new frames with a foot in contact", SHARE, ("skating", "new_frames", "contact_share")),
        ("share of frames with a foot below the floor", SHARE, ("ground", "penetration", "share")),
        ("deepest foot below the floor", "cm", ("ground", "penetration", "max_cm")),
        ("mean jerk", "cm/s³", ("jerk", "mean_per_s3_cm")),
    ]
    for seam in report.get("seams") or {}:
        rows += [
            (f"velocity jump at the seam into frame {seam}", "cm/s", ("seams", seam, "velocity_jump", "per_s_cm")),
            (f"velocity jump at the seam into frame {seam} / typical", RATIO, ("seams", seam, "velocity_jump", "ratio")),
        ]
    tolerance = MeasureSettings().balance_tolerance
    for point in ("com", "zmp"):
        name = point.upper()
        rows += [
            (f"share of supported frames with the {name} more than {100 * tolerance:g} % H outside the support "
             "polygon (the validated tolerance)", SHARE, ("balance", point, "beyond", f"{tolerance:g}")),
            (f"share of supported frames with the {name} outside the support polygon", SHARE,
             ("balance", point, "share_outside")),
            (f"mean distance of the {name} outside the support polygon", "cm", ("balance", point, "mean_outside_cm")),
        ]
    rows.append(("largest bone-length change, share of the bone", RATIO, ("bones", "max_relative_drift")))
    return rows


def _lookup(report: dict, path: tuple[str, ...]):
    """The value at ``path`` in a nested report, or None where the report lacks it."""
    entry = report
    for key in path:
        if not isinstance(entry, dict) or key not in entry:
            return None
        entry = entry[key]
    return entry


def key_metric_rows(report: dict) -> list[KeyMetric]:
    """The headline numbers of a :func:`segue.metrics.measure.measure` report.

    Parameters
    ----------
    report : dict
        ``{section: {...}}`` as :func:`segue.metrics.measure.measure` returns it (or its JSON).

    Returns
    -------
    list of KeyMetric
        One row per headline the report holds, in reading order: foot skate (all contact frames, resting points),
        floor slide, skating ratio (and
        over the new frames, with their share in contact, where the seams bound gaps), ground, jerk, one
        velocity jump and its ratio per seam, COM and ZMP against the support polygon, bone lengths.
        Sections missing from ``report`` give no rows.
    """
    rows = []
    for label, unit, path in _headlines(report):
        value = _lookup(report, path)
        if value is not None:
            rows.append(KeyMetric(label, unit, value, path))
    return rows


def key_metrics(report: dict) -> dict[str, float]:
    """The headline numbers of a report as ``{title: value}`` (:attr:`KeyMetric.title`: label and unit).

    Parameters
    ----------
    report : dict
        A :func:`segue.metrics.measure.measure` report; a report of other numbers gives an empty dict.

    Returns
    -------
    dict of str to float
        :func:`key_metric_rows` by title, in the same order.
    """
    return {row.title: row.value for row in key_metric_rows(report)}
