"""Value types of an IK query: the search's settings and a target in the robot's base frame.

They sit in the model layer so that a task can carry them without importing the solver
(:mod:`synth.physics.ik`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class IKSettings:
    """Settings of the IK search.

    Attributes:
        tolerance: Largest accepted TCP position error [m].
        orientation_tolerance: Largest accepted orientation error [rad] for targets with an
            orientation.
        seeds: Seeds per composition and target: the mid-range configuration, then uniform
            random configurations within the limits.
        max_iterations: Iteration cap per seed.
        patience: Iterations without 1 % improvement before a seed is abandoned.
        max_solutions: Distinct solutions kept per target (later stages try them in turn).
    """

    tolerance: float = 1e-4
    orientation_tolerance: float = 1e-3
    seeds: int = 8
    max_iterations: int = 100
    patience: int = 3
    max_solutions: int = 8


@dataclass(frozen=True)
class Target:
    """An IK target in the robot's base frame.

    Attributes:
        position: p_base_target [m], shape (3,).
        rotation: R_base_target (3, 3), or None for a position-only target.
    """

    position: np.ndarray
    rotation: np.ndarray | None = field(default=None)
