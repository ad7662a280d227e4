from collections.abc import Sequence
from typing import Optional

import numpy as np
import numpy.typing as npt

from ._planar import Model

def triple_pendulum() -> Model:
    """The paper's triple pendulum: links 0.2, 0.25, 0.35 m, point masses 0.7, 0.5, 0.3 kg."""

def double_pendulum() -> Model:
    """The paper's double pendulum: links 0.2, 0.25 m, point masses 0.7, 0.8 kg."""

def upright_chain(lengths: Sequence[float], masses: Sequence[float]) -> Model:
    """An upright revolute chain with a point mass at the far end of each link."""

def revolute_chain(n: int) -> Model:
    """n revolute joints, 0.3 m links along x, 1 kg each (1 <= n <= 10000)."""

def sagittal_biped() -> Model:
    """A planar floating torso, two 3-link legs and two 2-link arms (13 DoF)."""

def four_bar(a: float = 1.0, b: float = 3.0, c: float = 2.5, d: float = 2.8, density: float = 1.0) -> Model:
    """The four-bar linkage: joints crank, coupler, rocker; revolute loop joint "loop"."""

def four_bar_closed_form(
    theta2: float, open: bool = True, a: float = 1.0, b: float = 3.0, c: float = 2.5, d: float = 2.8
) -> Optional[npt.NDArray[np.float64]]:
    """q = [crank, coupler, rocker] at crank angle theta2 on one branch, or None."""

def slider_crank(r: float = 0.3, l: float = 1.0, e: float = 0.1) -> Model:
    """A slider-crank: joints crank, rod, slider (along x at height e); loop joint "wrist_pin"."""

def slider_crank_closed_form(
    theta: float, r: float = 0.3, l: float = 1.0, e: float = 0.1
) -> Optional[tuple[float, float]]:
    """(s, rod_angle) at crank angle theta: q = [theta, rod_angle - theta, s], or None."""

def five_bar(s: float = 0.4, l1: float = 0.3, l2: float = 0.4) -> Model:
    """A five-bar parallel robot: motors motor_left, motor_right; loop joint "end_effector"."""
