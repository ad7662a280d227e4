"""Ready-made models: the paper's triple and double pendulums, upright and revolute chains,
and a 13-DoF sagittal biped. Each returns a new ``planar.Model``."""

from ._planar import models as _native

triple_pendulum = _native.triple_pendulum
double_pendulum = _native.double_pendulum
upright_chain = _native.upright_chain
revolute_chain = _native.revolute_chain
sagittal_biped = _native.sagittal_biped

__all__ = ["double_pendulum", "revolute_chain", "sagittal_biped", "triple_pendulum", "upright_chain"]
