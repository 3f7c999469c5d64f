"""segue: motion transitions with balance control, for motion-capture clips (BVH)."""

from .bvh import BVHError, BVHWarning, read_bvh, write_bvh
from .kinematics import fk, forward_kinematics, world_positions
from .motion import Motion, concatenate, resample
from .skeleton import Skeleton
from .transition import TransitionResult, inbetween, transition

__version__ = "0.1.0"

__all__ = [
    "BVHError",
    "BVHWarning",
    "Motion",
    "Skeleton",
    "TransitionResult",
    "concatenate",
    "fk",
    "inbetween",
    "forward_kinematics",
    "read_bvh",
    "resample",
    "transition",
    "world_positions",
    "write_bvh",
]
