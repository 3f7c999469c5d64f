"""segue: motion transitions with balance control, for motion-capture clips (BVH)."""

from .bvh import BVHError, BVHWarning, read_bvh, write_bvh
from .ik import IKResult, JointLimits, LimbChain, limb_chain, solve_limb
from .kinematics import fk, forward_kinematics, world_positions
from .motion import Motion, concatenate, resample
from .skeleton import Skeleton
from .transition import TransitionResult, inbetween, transition

__version__ = "0.1.0"

__all__ = [
    "BVHError",
    "BVHWarning",
    "IKResult",
    "JointLimits",
    "LimbChain",
    "Motion",
    "Skeleton",
    "TransitionResult",
    "concatenate",
    "fk",
    "inbetween",
    "forward_kinematics",
    "limb_chain",
    "read_bvh",
    "resample",
    "transition",
    "solve_limb",
    "world_positions",
    "write_bvh",
]
