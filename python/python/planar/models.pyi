from collections.abc import Sequence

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
