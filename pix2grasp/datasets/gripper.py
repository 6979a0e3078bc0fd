"""The parallel-jaw gripper, as data: what the ground truth draws and what the feasibility check allows.

The scenes size their ground-truth rectangles with it (plates ``jaw_size``
wide, openings up to ``max_opening`` less the clearance), and the
feasibility check rejects a label whose opening in metres exceeds
``max_opening``: one definition for both.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Gripper", "BAXTER_GRIPPER"]


@dataclass(frozen=True)
class Gripper:
    """A parallel-jaw gripper, metres.

    Attributes
    ----------
    max_opening : float
        Largest distance between the plates.
    jaw_size : float
        Plate (finger) width, the rectangle's ``h``.
    clearance : float
        Gap left between each plate and the object when the rectangle is drawn.
    """

    max_opening: float = 0.10
    jaw_size: float = 0.02
    clearance: float = 0.008


#: The Baxter electric gripper with its wide finger slots: up to 10 cm open, 2 cm fingers.
BAXTER_GRIPPER = Gripper()
