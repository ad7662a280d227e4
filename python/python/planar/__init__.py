"""Planar multibody dynamics from Python, with numpy arrays in and out.

Make a model (``Model.from_urdf``, ``Model.from_urdf_string`` or ``planar.models``), make its
buffers once with ``model.data()``, then call the algorithms with ``(model, data, q, ...)``::

    import numpy as np
    import planar

    model = planar.models.triple_pendulum()
    data = model.data()
    H = planar.crba(model, data, np.zeros(model.nq))
    qdd = planar.aba(model, data, np.zeros(3), np.zeros(3), np.zeros(3))

Arrays are float64 (anything numpy converts is accepted; a non-contiguous array is copied).
A wrong shape raises ``InputError`` (a ``ValueError``) naming the argument and the shape it
needs; every error of the engine is a subclass of ``PlanarError``, itself a ``ValueError``.
The ``*_batch`` functions take one state per row, run on all cores without the GIL and give
what the loop of single calls gives. ``BalanceSystem(model, support, G).gains(q, qd)`` gives
the plant gains of the balance controller.

Models composed in code: ``ModelBuilder`` with ``JointSpec.revolute``, ``revolute_cw``,
``prismatic`` and ``fixed`` (``builder.add_body(...).add_body(...).build()``). Kinematic loops
(loop joints, couplings): ``Loops(model, independent)`` assembles a configuration from a guess,
projects velocities and gives the constrained forward dynamics (qdd and the constraint forces
lambda) and the inverse dynamics; ``planar.models`` has the four-bar, slider-crank and five-bar.
"""

from . import models
from ._planar import (
    BalanceError,
    BalanceSystem,
    Data,
    DynamicsError,
    InputError,
    JointSpec,
    LoopError,
    Loops,
    Model,
    ModelBuilder,
    ModelError,
    PlanarError,
    UrdfError,
    aba,
    aba_batch,
    bias_forces,
    center_of_mass,
    crba,
    crba_batch,
    forward_kinematics,
    gravity_forces,
    kinetic_energy,
    potential_energy,
    rnea,
    rnea_batch,
)

__all__ = [
    "BalanceError",
    "BalanceSystem",
    "Data",
    "DynamicsError",
    "InputError",
    "JointSpec",
    "LoopError",
    "Loops",
    "Model",
    "ModelBuilder",
    "ModelError",
    "PlanarError",
    "UrdfError",
    "aba",
    "aba_batch",
    "bias_forces",
    "center_of_mass",
    "crba",
    "crba_batch",
    "forward_kinematics",
    "gravity_forces",
    "kinetic_energy",
    "models",
    "potential_energy",
    "rnea",
    "rnea_batch",
]
