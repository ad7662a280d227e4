"""Ready-made models: the paper's triple and double pendulums, upright and revolute chains,
a 13-DoF sagittal biped, and the linkages (four-bar, slider-crank, five-bar) with the closed
forms of the first two. Each model function returns a new ``planar.Model``."""

from ._planar import models as _native

triple_pendulum = _native.triple_pendulum
double_pendulum = _native.double_pendulum
upright_chain = _native.upright_chain
revolute_chain = _native.revolute_chain
sagittal_biped = _native.sagittal_biped
four_bar = _native.four_bar
four_bar_closed_form = _native.four_bar_closed_form
slider_crank = _native.slider_crank
slider_crank_closed_form = _native.slider_crank_closed_form
five_bar = _native.five_bar

__all__ = [
    "double_pendulum",
    "five_bar",
    "four_bar",
    "four_bar_closed_form",
    "revolute_chain",
    "sagittal_biped",
    "slider_crank",
    "slider_crank_closed_form",
    "triple_pendulum",
    "upright_chain",
]
