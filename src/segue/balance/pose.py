"""The balance pose (paper eq. 10): bound-constrained quasi-Newton optimisation of a key frame's pose.

At a key frame, with ``P(θ)`` the ground projection of the COM (plus, for dynamic balance, the frame's ZMP
offset), ``θ_f`` the current pose and ``e`` the support feet's ankle and toe positions, minimise

    g(θ) = w1 · B(P(θ)) + w2 · |θ − θ_f|² + w3 · |e(θ) − e|²,    θ_lower ≤ θ ≤ θ_upper,

with scipy's L-BFGS-B (the bound-constrained quasi-Newton method standing for the paper's BFGS with Rosen's
gradient projection) and the analytic gradient (COM and point Jacobians of :mod:`segue.kinematics.com` and
:func:`segue.kinematics.dofs.point_jacobian`). Lengths enter in body heights, angles in radians. ``B`` is either

* ``'area'``, the paper's term ``Σ_i |(P − P_i) × (P − P_{i+1})|²`` over the polygon's edges (a sum of squared
  doubled triangle areas: it pulls P towards the polygon's middle everywhere, also inside, and does not see a
  one-point polygon); or
* ``'distance'`` (default), ``max(0, sd(P) + margin)²``: the squared distance of P outside the polygon shrunk
  by a safety margin, zero safely inside, so a pose that is balanced stays as it is.

Every term is a sum of squares, nearly linear in the pose for the small changes a balance pose makes, so
L-BFGS-B starts from a **Gauss–Newton estimate**: up to
:attr:`~segue.balance.settings.SolverSettings.gauss_newton_steps` steps
``(JᵀJ + w2 I) δ = −(Jᵀ r + w2 (θ − θ_f))`` from the residuals ``r`` and their Jacobian ``J``, each projected
on the bounds and kept only if it lowers ``g``; L-BFGS-B then confirms the optimum in a few evaluations.

The free variables are the root translation and orientation (the position channels of the body root,
:attr:`segue.character.Character.mover`, and the pelvis's rotation channels), the spine and the legs,
optionally the arms. They are the **Euler angles of each joint's own channels**, in the channel order: the
joint limits (per channel Euler ranges, as :class:`segue.feet.ik.JointLimits` states them) are then plain box
bounds, which L-BFGS-B handles exactly, and each channel is one of the paper's 1-DOF joints (eq. 11–13). Near
gimbal lock two channels share an axis; the closeness term keeps the step well defined there.

The support term is a penalty, so the held points drift in proportion to how far P has to go; where that is
more than :attr:`~segue.balance.settings.PoseSettings.max_drift`, the pose is solved again from its solution
with w3 :attr:`~segue.balance.settings.SolverSettings.support_stiffening` times larger (a penalty
continuation), so a large correction is not refused only because the penalty was soft. A result is accepted
only if it puts P inside the polygon with the support points held; otherwise the pose is left as it was.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from ..character.bodymap import BodyMap
from ..character.character import Character, character_of
from ..character.scene import Scene
from ..feet.ik import JointLimits
from ..kinematics.com import BodyModel, center_of_mass, com_jacobian
from ..kinematics.dofs import (
    DofKinematics,
    EulerDofs,
    ReducedTree,
    euler_angles,
    euler_rotations,
    point_jacobian,
    reduce_tree,
)
from ..model.contacts import Contacts
from ..model.motion import Motion
from ..model.rotation import quat_angle
from ..model.skeleton import Skeleton
from .settings import BalanceWeights, PoseSettings, SolverSettings
from .support import SupportPolygons, polygon_depth, signed_distance


@dataclass(frozen=True, eq=False)
class BalanceModel:
    """What stays fixed while balancing poses of one skeleton (the model half of a model/data split).

    Attributes
    ----------
    character : Character
        The skeleton's character: body map, scene, degrees of freedom.
    body : BodyModel
        Segment masses (:meth:`segue.character.Character.segments`).
    free : ndarray, shape (n,)
        Indices of the rotation channels the optimiser may change.
    lower, upper : ndarray, shape (D,)
        Bounds of every rotation channel, radians (infinite where unbounded).
    max_translation : float
        How far the translation joint may move, body heights.
    """

    character: Character
    body: BodyModel
    free: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    max_translation: float = 0.1

    @property
    def body_map(self) -> BodyMap:
        """The body map of the skeleton."""
        return self.character.body("balance")

    @property
    def scene(self) -> Scene:
        """Up axis, floor, body height and units."""
        return self.character.scene

    @property
    def dofs(self) -> EulerDofs:
        """The skeleton's Euler channels and the translation of the body root (:attr:`Character.mover
        <segue.character.Character.mover>`; the first root when no joint carries the body, whose translation
        then stays fixed)."""
        return self.character.dofs

    @property
    def skeleton(self) -> Skeleton:
        """The skeleton the model was built for."""
        return self.character.skeleton

    @property
    def free_joints(self) -> np.ndarray:
        """Joints with at least one free channel, in skeleton order."""
        return np.unique(self.dofs.joint[self.free])


def balance_model(
    motion: Motion,
    body_map: BodyMap | None = None,
    scene: Scene | None = None,
    *,
    character: Character | None = None,
    arms: bool = False,
    limits="data",
    sex: str = "male",
    mass: float = 1.0,
) -> BalanceModel:
    """The balance model of ``motion``'s skeleton: body model, channels, free channels and their bounds.

    Parameters
    ----------
    motion : Motion
        Gives the skeleton and the ``'data'`` joint limits; without ``character``, also the scene and the
        reference translations the segment masses are placed on (their median over the frames).
    body_map, scene : BodyMap, Scene, optional
        Build the character (:func:`segue.character.character_of`) when ``character`` is None: found from
        the motion when None.
    character : Character, optional
        The skeleton's character; ``body_map`` and ``scene`` are not used with it.
    arms : bool
        Also free the arms (clavicle to wrist).
    limits : str, JointLimits, tuple of ndarray or None
        Joint limits in degrees: ``'data'`` for the ranges seen in ``motion`` widened by 10°
        (:meth:`segue.feet.ik.JointLimits.from_motions`), a :class:`segue.feet.ik.JointLimits` (per joint
        ``(J, 3)`` ranges in each joint's channel order), ``(lower, upper)`` arrays ``(D,)`` over the rotation
        channels in :class:`segue.kinematics.dofs.EulerDofs` order, or None (unbounded).
    sex : str
        ``'male'`` or ``'female'``, de Leva's table (:func:`segue.character.segments.body_model`).
    mass : float
        Total body mass, kilograms (1 gives fractions).

    Returns
    -------
    BalanceModel
    """
    character = character_of(motion, character, body_map, scene)
    body = character.segments(sex, mass)
    lower, upper = channel_limits(character.dofs, _joint_limits(motion, limits))
    # Without position channels to carry it, the body keeps its place (the root's translation stays fixed).
    fixed = {} if character.mover is not None else {"max_translation": 0.0}
    return BalanceModel(character, body, free_channels(character, arms), lower, upper, **fixed)


def free_channels(character: Character, arms: bool = False) -> np.ndarray:
    """The rotation channels a balance pose may change: the pelvis, the spine and the legs (hip to ankle), and
    with ``arms`` the arms (clavicle to wrist).

    Parameters
    ----------
    character : Character
        The skeleton's character (its body map and degrees of freedom).
    arms : bool
        Also free the arms.

    Returns
    -------
    ndarray, shape (n,)
        Indices of rotation channels in :class:`segue.kinematics.dofs.EulerDofs` order.
    """
    skeleton, body_map = character.skeleton, character.body("balance")
    joints = {body_map.pelvis, *body_map.spine}
    limbs = list(body_map.legs) + (list(body_map.arms) if arms else [])
    for limb in limbs:
        end = limb.end
        if end >= skeleton.num_joints:
            end = int(skeleton.end_site_parents[end - skeleton.num_joints])
        joints.update(skeleton.chain(limb.girdle if limb.girdle is not None else limb.upper, end))
    return character.dofs.of_joints(sorted(joints))


def _joint_limits(motion: Motion, limits):
    """The joint limits ``balance_model`` was given, with ``'data'`` turned into the motion's own ranges."""
    if not isinstance(limits, str):
        return limits
    if limits != "data":
        raise ValueError(f"limits {limits!r}: expected 'data', JointLimits, (lower, upper) or None")
    return JointLimits.from_motions(motion)


def channel_limits(dofs: EulerDofs, limits) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of every rotation channel from joint limits in degrees.

    Parameters
    ----------
    dofs : EulerDofs
        The channels.
    limits : JointLimits-like, tuple of ndarray or None
        An object with ``lower``, ``upper`` shaped ``(J, 3)`` (column ``k`` the joint's ``k``-th channel),
        degrees; a pair of ``(D,)`` arrays, degrees; or None (unbounded).

    Returns
    -------
    lower, upper : ndarray, shape (D,)
        Radians, infinite where unbounded.
    """
    if limits is None:
        return np.full(dofs.num_rotations, -np.inf), np.full(dofs.num_rotations, np.inf)
    if hasattr(limits, "lower") and hasattr(limits, "upper"):
        per_joint = [np.asarray(v, dtype=float) for v in (limits.lower, limits.upper)]
        if per_joint[0].shape != (dofs.skeleton.num_joints, 3):
            raise ValueError(f"joint limits for {per_joint[0].shape[0]} joints, "
                             f"the skeleton has {dofs.skeleton.num_joints}")
        lower, upper = (np.radians(v[dofs.joint, dofs.slot]) for v in per_joint)
    else:
        lower, upper = (np.radians(np.asarray(v, dtype=float)) for v in limits)
    if lower.shape != (dofs.num_rotations,) or upper.shape != (dofs.num_rotations,):
        raise ValueError(f"limits must be two arrays of {dofs.num_rotations} angles (one per rotation channel)")
    return lower, upper


@dataclass(frozen=True, eq=False)
class BalanceResult:
    """A balance pose, or the pose left as it was.

    Attributes
    ----------
    rotations : ndarray, shape (J, 4)
        Local rotations of the result, quaternions ``(w, x, y, z)``.
    translations : ndarray, shape (J, 3)
        Local translations of the result, file units.
    accepted : bool
        True when the result is the optimised pose.
    reason : str
        Why it was not accepted (or ``'balanced'``, ``'already balanced'``).
    distance_before, distance_after : float
        Signed distance of the target to the polygon, body heights (negative inside).
    drift : float
        Largest displacement of a held support point, body heights.
    evaluations : int
        Objective evaluations used.
    limits : tuple of str
        Where the target stays outside: the channels held at a bound of their range that the balance term
        pushes against (``'lHip Z'``: joint and rotation axis; ``'translation'``: the root's), which stop the
        balance.
    """

    rotations: np.ndarray
    translations: np.ndarray
    accepted: bool
    reason: str
    distance_before: float
    distance_after: float
    drift: float
    evaluations: int
    limits: tuple[str, ...] = ()


def held_points(model: BalanceModel, feet: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The support points a balance pose holds: the ankle and toe points of each supporting foot.

    Parameters
    ----------
    model : BalanceModel
        The balance model (its legs).
    feet : array_like, shape (2,)
        Bool: the left and the right foot support (a row of :attr:`segue.model.contacts.Contacts.feet`).

    Returns
    -------
    joints : ndarray, shape (P,)
        The joint each point is fixed to.
    offsets : ndarray, shape (P, 3)
        The point in that joint's frame, file units (zero for a joint, the End Site's offset for a toe end).
    """
    skeleton = model.skeleton
    joints, offsets = [], []
    for side, leg in enumerate(model.body_map.legs):
        if not feet[side]:
            continue
        for point in (leg.end, leg.tip):
            if point is None:
                continue
            if point < skeleton.num_joints:
                joints.append(point)
                offsets.append(np.zeros(3))
            else:
                site = point - skeleton.num_joints
                joints.append(int(skeleton.end_site_parents[site]))
                offsets.append(skeleton.end_site_offsets[site])
    return np.array(joints, dtype=np.intp), np.reshape(offsets, (-1, 3))


@dataclass(frozen=True, eq=False)
class _PoseProblem:
    """What stays fixed while one pose is balanced, in scaled variables ``x = (free angles [rad], translation / H)``.

    Evaluated on the skeleton reduced to the free joints (:func:`segue.kinematics.dofs.reduce_tree`): the rest of
    the body rides on them rigidly, as it does when only the free channels change. ``body`` lumps the segments
    riding on one kept joint into one point mass at their centre (same COM, same Jacobian); ``hold_joints``,
    ``hold_offsets`` are the held points in the reduced tree, ``targets (P, 3)`` where they are now; ``polygon``
    the frame's support polygon; ``cross_slope (n, 2)``, ``cross_constant (n,)`` make the paper's cross
    products affine in P (``'area'`` only).
    """

    model: BalanceModel
    rotations: np.ndarray
    angles: np.ndarray
    translations: np.ndarray
    polygon: SupportPolygons
    target_offset: np.ndarray
    term: str
    margin: float
    tree: ReducedTree
    body: BodyModel
    hold_joints: np.ndarray
    hold_offsets: np.ndarray
    targets: np.ndarray
    x0: np.ndarray
    cross_slope: np.ndarray | None
    cross_constant: np.ndarray | None

    @property
    def height(self) -> float:
        return self.model.scene.height

    @property
    def num_free(self) -> int:
        return len(self.model.free)

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Full channel angles ``(D,)`` and local translations ``(J, 3)`` of the scaled variables."""
        angles = self.angles.copy()
        angles[self.model.free] = x[: self.num_free]
        translations = self.translations.copy()
        translations[self.model.dofs.translation_joint] = x[self.num_free :] * self.height
        return angles, translations

    def kinematics(self, x: np.ndarray) -> DofKinematics:
        return self.tree.kinematics(x[: self.num_free], x[self.num_free :] * self.height)

    def hold_positions(self, kinematics: DofKinematics) -> np.ndarray:
        rot = kinematics.world_rot[self.hold_joints]
        return kinematics.world_pos[self.hold_joints] + np.einsum("pij,pj->pi", rot, self.hold_offsets)

    def unchanged(self, reason: str, before: float, after: float, drift: float, evaluations: int,
                  limits: tuple[str, ...] = ()) -> BalanceResult:
        """The pose left as it was, and why."""
        return BalanceResult(self.rotations, self.translations, False, reason, before, after, drift, evaluations,
                             limits)


def _pose_problem(
    model: BalanceModel,
    rotations: np.ndarray,
    translations: np.ndarray,
    polygon: np.ndarray,
    feet: np.ndarray,
    target_offset: np.ndarray | None,
    term: str,
    margin: float,
) -> _PoseProblem:
    """The :class:`_PoseProblem` of a pose ``(J, 4)``, ``(J, 3)`` on its polygon ``(n, 2)`` with its supporting
    ``feet (2,)``; ``margin`` (body heights) capped at half the polygon's depth."""
    polygon = np.asarray(polygon, dtype=float)
    height = model.scene.height
    margin = min(margin, 0.5 * polygon_depth(polygon) / height)
    rotations = np.asarray(rotations, dtype=float)
    angles = euler_angles(model.dofs, rotations[None], model.free_joints)[0]
    translations = np.asarray(translations, dtype=float)
    offset = np.zeros(2) if target_offset is None else np.asarray(target_offset, dtype=float)
    hold_joints, hold_offsets = held_points(model, feet)
    tree = reduce_tree(model.dofs, model.free_joints, rotations, translations)
    joint, centre = tree.attach(model.body.joint, model.body.offset)
    kept, owner = np.unique(joint, return_inverse=True)
    mass = np.bincount(owner, weights=model.body.mass)
    moment = np.stack([np.bincount(owner, weights=model.body.mass * centre[:, c]) for c in range(3)], axis=1)
    names = tuple(tree.dofs.skeleton.names[k] for k in kept)
    body = BodyModel(names, mass, kept, moment / mass[:, None], model.body.sex)
    x0 = np.concatenate((angles[model.free], translations[model.dofs.translation_joint] / height))
    # Where the held points are now: from the pose's own world transforms, which the reduced tree keeps.
    targets = tree.world_pos[hold_joints] + np.einsum("pij,pj->pi", tree.world_rot[hold_joints], hold_offsets)
    slope = constant = None
    if term == "area":
        # The paper's term: Σ_i ((P − P_i) × (P − P_{i+1}))², each cross product affine in P.
        a, b = polygon, np.roll(polygon, -1, axis=0)
        slope = np.stack((a[:, 1] - b[:, 1], b[:, 0] - a[:, 0]), axis=1)
        constant = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    one = SupportPolygons(polygon[None], np.array([len(polygon)]))
    return _PoseProblem(model, rotations, angles, translations, one, offset, term, margin, tree, body,
                        *tree.attach(hold_joints, hold_offsets), targets, x0, slope, constant)


@dataclass(frozen=True, eq=False)
class _Evaluation:
    """Eq. 10's residuals at one point ``x``: the objective is ``|balance|² + w2 |x − x0|² + |support|²``.

    ``balance (B,)``, ``balance_jacobian (B, n)``: the balance term's residuals and their Jacobian (per scaled
    variable); ``support (3P,)``, ``support_jacobian (3P, n)``: the held points' residuals and Jacobian;
    ``distance``: signed distance of the target to the polygon, body heights; ``drift``: the largest move of a
    held point, body heights.
    """

    balance: np.ndarray
    balance_jacobian: np.ndarray
    support: np.ndarray
    support_jacobian: np.ndarray
    distance: float
    drift: float


class _PoseObjective:
    """Eq. 10 for one :class:`_PoseProblem` and weights, as a sum of squared residuals: ``√w1 · max(0, sd(P)/H +
    margin)`` (or ``√w1 · cross_i / H²`` for the paper's term), ``√w2 · (x − x0)`` and ``√w3 · (e(x) − e) / H``
    per held point and axis.

    Calling it gives the value and the exact gradient for L-BFGS-B; :meth:`gauss_newton` takes Gauss–Newton
    steps from the residuals' Jacobians (analytic, or forward differences of ``finite_difference_step``). The
    last evaluation is kept, so asking again at the same point costs nothing.
    """

    def __init__(
        self, problem: _PoseProblem, weights: BalanceWeights, solver: SolverSettings = SolverSettings()
    ) -> None:
        self.problem = problem
        self.weights = weights
        self.analytic = solver.gradient == "analytic"
        self.finite_difference_step = solver.finite_difference_step
        self.ground_axes = list(problem.model.scene.ground_axes)
        self.x0 = problem.x0
        self.evaluations = 0
        self._last: tuple[np.ndarray, _Evaluation] | None = None

    def evaluate(self, x: np.ndarray) -> _Evaluation:
        """The residuals, the distance and the drift at ``x``, with the residuals' Jacobians when the objective
        is analytic (kept for the next call)."""
        if self._last is not None and np.array_equal(self._last[0], x):
            return self._last[1]
        self.evaluations += 1
        problem, w, n = self.problem, self.weights, len(x)
        h, free = problem.height, problem.num_free
        kinematics = problem.kinematics(x)
        if self.analytic:
            com, jacobian = com_jacobian(problem.body, kinematics)
            point_jacobian_ = jacobian[self.ground_axes]
            point_jacobian_[:, free:] *= h
        else:
            com = center_of_mass(problem.body, kinematics.world_rot, kinematics.world_pos)
        point = com[self.ground_axes] + problem.target_offset
        distance, direction = signed_distance(problem.polygon, point[None])
        distance = float(distance[0]) / h
        if problem.term == "distance":
            excess = distance + problem.margin
            root = np.sqrt(w.balance)
            balance = np.array([root * max(excess, 0.0)])
            slope = (root / h) * direction if excess > 0.0 else np.zeros((1, 2))
        else:
            scale = np.sqrt(w.balance) / h**2
            balance = scale * (problem.cross_slope @ point + problem.cross_constant)
            slope = scale * problem.cross_slope
        balance_jacobian = slope @ point_jacobian_ if self.analytic else None
        support, support_jacobian, drift = np.zeros(0), np.zeros((0, n)), 0.0
        if len(problem.hold_joints):
            held = problem.hold_positions(kinematics)
            moved = held - problem.targets
            drift = float(np.sqrt(np.max(np.sum(moved**2, axis=1)))) / h
            support = (np.sqrt(w.support) / h) * moved.ravel()
            if self.analytic:
                support_jacobian = point_jacobian(kinematics, problem.hold_joints, held)
                support_jacobian[..., free:] *= h
                support_jacobian = (np.sqrt(w.support) / h) * support_jacobian.reshape(-1, n)
        evaluation = _Evaluation(balance, balance_jacobian, support, support_jacobian if self.analytic else None,
                                 distance, drift)
        self._last = (np.array(x, dtype=float), evaluation)
        return evaluation

    def residual_jacobian(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """All residuals ``(R,)`` and their Jacobian ``(R, n)`` at ``x``: analytic, or by forward differences
        (one evaluation per variable)."""
        from scipy.optimize import approx_fprime

        evaluation = self.evaluate(x)
        residual = np.concatenate((evaluation.balance, evaluation.support))
        if self.analytic:
            return residual, np.concatenate((evaluation.balance_jacobian, evaluation.support_jacobian))

        def residuals(y: np.ndarray) -> np.ndarray:
            at = self.evaluate(y)
            return np.concatenate((at.balance, at.support))

        return residual, approx_fprime(x, residuals, self.finite_difference_step)

    def value(self, evaluation: _Evaluation, x: np.ndarray) -> float:
        step = x - self.x0
        balance, support = evaluation.balance, evaluation.support
        return float(balance @ balance + self.weights.closeness * (step @ step) + support @ support)

    def __call__(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """The objective and its exact gradient at ``x`` (for L-BFGS-B; an analytic objective only)."""
        evaluation = self.evaluate(x)
        gradient = 2.0 * (
            evaluation.balance @ evaluation.balance_jacobian
            + self.weights.closeness * (x - self.x0)
            + evaluation.support @ evaluation.support_jacobian
        )
        return self.value(evaluation, x), gradient

    def objective(self, x: np.ndarray) -> float:
        """The objective alone at ``x``."""
        return self.value(self.evaluate(x), x)

    def gauss_newton(self, x: np.ndarray, lower: np.ndarray, upper: np.ndarray, steps: int) -> np.ndarray:
        """Up to ``steps`` Gauss–Newton steps from ``x``, each projected on the bounds and kept only if it lowers
        the objective: ``(JᵀJ + w2 I) δ = −(Jᵀ r + w2 (x − x0))`` over the balance and support residuals."""
        closeness = self.weights.closeness
        value = self.objective(x)
        for _ in range(steps):
            residual, jacobian = self.residual_jacobian(x)
            normal = jacobian.T @ jacobian
            normal[np.diag_indices_from(normal)] += closeness
            step = np.linalg.solve(normal, -(jacobian.T @ residual + closeness * (x - self.x0)))
            trial = np.clip(x + step, lower, upper)
            trial_value = self.objective(trial)
            if not trial_value < value:
                break
            x, value = trial, trial_value
        return x


def balance_pose(
    model: BalanceModel,
    rotations: np.ndarray,
    translations: np.ndarray,
    polygon: np.ndarray,
    contacts_row: np.ndarray,
    *,
    target_offset: np.ndarray | None = None,
    settings: PoseSettings = PoseSettings(),
    **options,
) -> BalanceResult:
    """A balance pose near a pose (paper eq. 10, module docstring).

    Parameters
    ----------
    model : BalanceModel
        The balance model of the skeleton.
    rotations : array_like, shape (J, 4)
        Local rotations of the pose, quaternions ``(w, x, y, z)``.
    translations : array_like, shape (J, 3)
        Local translations of the pose, file units.
    polygon : array_like, shape (n, 2)
        The frame's support polygon, ground-plane coordinates (file units), counter-clockwise.
    contacts_row : array_like, shape (4,)
        The frame's contacts (bool, :data:`segue.model.contacts.CONTACT_POINTS` order; or a one-frame
        :class:`segue.model.contacts.Contacts`): the ankle and toe of every contacting foot are held.
    target_offset : array_like, shape (2,), optional
        Added to the COM's ground projection to give the balance target (the ZMP's dynamic offset), file units.
    settings : PoseSettings
        Term, margin, weights, acceptance and solver.
    **options
        Fields of :class:`PoseSettings` or :class:`SolverSettings` that override ``settings`` (``term``,
        ``margin``, ``weights``, ``max_drift``, ``max_turn``, ``max_iterations``, ``gradient``, …).

    Returns
    -------
    BalanceResult
        The optimised pose, or the pose as it was with the reason.
    """
    settings = settings.with_options(**options)
    row = np.asarray(getattr(contacts_row, "array", contacts_row), dtype=bool).reshape(1, -1)
    return solve_balance_pose(model, rotations, translations, polygon, Contacts.from_array(row).feet[0], target_offset,
                              settings)


def solve_balance_pose(
    model: BalanceModel,
    rotations: np.ndarray,
    translations: np.ndarray,
    polygon: np.ndarray,
    feet: np.ndarray,
    target_offset: np.ndarray | None = None,
    settings: PoseSettings = PoseSettings(),
) -> BalanceResult:
    """:func:`balance_pose` with the supporting feet given as such.

    Parameters
    ----------
    model, rotations, translations, polygon, target_offset
        As for :func:`balance_pose`.
    feet : array_like, shape (2,)
        Bool: the left and the right foot support (a row of :attr:`segue.model.contacts.Contacts.feet`); their
        ankle and toe points are held.
    settings : PoseSettings
        Term, margin, weights, acceptance and solver.

    Returns
    -------
    BalanceResult
    """
    problem = _pose_problem(model, rotations, translations, polygon, feet, target_offset, settings.term,
                            settings.margin)
    objective = _PoseObjective(problem, settings.weights, settings.solver)
    before = objective.evaluate(problem.x0).distance
    if problem.term == "distance" and before <= -problem.margin:
        return problem.unchanged("already balanced", before, before, 0.0, objective.evaluations)
    x, final, evaluations = _stiffened_solve(objective, settings)
    return _accepted(problem, x, before, final, evaluations, settings)


def _stiffened_solve(objective: _PoseObjective, settings: PoseSettings) -> tuple[np.ndarray, _Evaluation, int]:
    """Solve from the pose; where the held points drift more than ``max_drift``, solve again from the solution
    with the support weight ``support_stiffening`` times larger, up to ``support_stiffening_steps`` times.
    Returns the solution ``(n,)``, its evaluation and the evaluations used."""
    problem, solver = objective.problem, settings.solver
    lower, upper = _bounds(problem.model, problem.x0)
    x, used = problem.x0, 0
    for stiffening in range(solver.support_stiffening_steps + 1):
        if stiffening:
            used += objective.evaluations
            weights = replace(objective.weights, support=objective.weights.support * solver.support_stiffening)
            objective = _PoseObjective(problem, weights, solver)
        x = _minimize(objective, x, lower, upper, solver)
        final = objective.evaluate(x)
        if final.distance > 0.0 or final.drift <= settings.max_drift:
            break
    return x, final, used + objective.evaluations


def _minimize(
    objective: _PoseObjective, x: np.ndarray, lower: np.ndarray, upper: np.ndarray, solver: SolverSettings
) -> np.ndarray:
    """Gauss–Newton steps from ``x``, then L-BFGS-B within the bounds: the solution ``(n,)``."""
    from scipy.optimize import Bounds, minimize

    options = {"maxiter": solver.max_iterations, "maxcor": solver.lbfgs_memory, "ftol": solver.lbfgs_ftol}
    # scipy's L-BFGS-B calls BLAS on vectors of a few dozen numbers: extra BLAS threads only wait for each other
    # (several times slower on a busy machine), so one thread does it.
    with _blas_threads().limit(limits=1, user_api="blas"):
        start = objective.gauss_newton(x, lower, upper, solver.gauss_newton_steps)
        function, gradient = (objective, True) if objective.analytic else (objective.objective, "2-point")
        solution = minimize(function, start, jac=gradient, method="L-BFGS-B", bounds=Bounds(lower, upper),
                            options=options)
    return solution.x


def _accepted(
    problem: _PoseProblem, x: np.ndarray, before: float, final: _Evaluation, evaluations: int, settings: PoseSettings
) -> BalanceResult:
    """The pose at ``x`` if it is balanced with the feet held and no joint turned too far, else the pose as it
    was with the reason."""
    after, drift = final.distance, final.drift
    if after > 0.0:
        limits = _blocking_limits(problem, x, final)
        reason = f"infeasible: the target stays {after:.3g} body heights outside the support polygon"
        if limits:
            reason += f" (held back by the joint limits of {', '.join(limits)})"
        return problem.unchanged(reason, before, after, drift, evaluations, limits)
    if drift > settings.max_drift:
        reason = f"infeasible: the support feet would move {drift:.3g} body heights"
        return problem.unchanged(reason, before, after, drift, evaluations)
    model, rotations = problem.model, problem.rotations
    new_angles, new_translations = problem.unpack(x)
    new_rotations = euler_rotations(model.dofs, new_angles[None], rotations[None], model.free_joints)[0]
    turn = float(np.degrees(quat_angle(new_rotations, rotations).max()))
    if turn > settings.max_turn:
        reason = f"infeasible: a joint would turn by {turn:.0f} degrees"
        return problem.unchanged(reason, before, after, drift, evaluations)
    return BalanceResult(new_rotations, new_translations, True, "balanced", before, after, drift, evaluations)


def _blocking_limits(problem: _PoseProblem, x: np.ndarray, final: _Evaluation) -> tuple[str, ...]:
    """The free channels at a bound that the balance term would move past it (its gradient points out of the
    box there): ``'<joint> <axis>'`` (``'lHip Z'``), or ``'translation'`` for the root's, in channel order."""
    if final.balance_jacobian is None:
        return ()
    lower, upper = _bounds(problem.model, problem.x0)
    slope = final.balance @ final.balance_jacobian  # half the balance term's gradient (n,)
    scale = np.maximum(np.abs(x), 1.0) * 1e-9
    blocked = ((x <= lower + scale) & (slope > 0.0)) | ((x >= upper - scale) & (slope < 0.0))
    model, free = problem.model, problem.num_free
    dofs, skeleton = model.dofs, model.skeleton
    names = []
    for k in np.flatnonzero(blocked):
        if k >= free:
            names.append("translation")
        else:
            d = model.free[k]
            names.append(f"{skeleton.names[int(dofs.joint[d])]} {'XYZ'[int(dofs.axis[d])]}")
    return tuple(dict.fromkeys(names))


@lru_cache(maxsize=1)
def _blas_threads():
    """The BLAS thread pools of the process (a :class:`threadpoolctl.ThreadpoolController`, found once: looking
    them up takes a millisecond or so)."""
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def _bounds(model: BalanceModel, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Box bounds ``(n,)`` of the scaled variables (lower, upper; infinite where free): joint limits, then the
    translation.

    A range is taken at the multiple of 360° nearest the current angle (limits compare outer Euler angles
    modulo 360°) and widened to contain it, so a pose outside its limits is never thrown back into them."""
    free = len(model.free)
    angles = x0[:free]
    lower, upper = model.lower[model.free], model.upper[model.free]
    finite = np.isfinite(lower) & np.isfinite(upper)
    middle = 0.5 * (np.where(finite, lower, 0.0) + np.where(finite, upper, 0.0))
    turns = np.where(finite, np.round((angles - middle) / (2 * np.pi)), 0.0)
    step = model.max_translation
    return (
        np.concatenate((np.minimum(lower + turns * 2 * np.pi, angles), x0[free:] - step)),
        np.concatenate((np.maximum(upper + turns * 2 * np.pi, angles), x0[free:] + step)),
    )
