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

The balance controller: ``Controller(system, p=7.0, ...)`` with the settings as keywords, and
``controller.step(t, q, qd, Reference(y2, y3))`` gives the torques and what the controller
computed as a dict. ``run_scenario(path_or_toml)`` runs a balance experiment described in TOML
(``scenarios/*.toml``) and returns its summary and its trace as numpy arrays (or a pandas
DataFrame). Models, balance systems, controllers, references and scenario results pickle, so
they go to process pools and Ray tasks.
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
    frame_poses,
    gravity_forces,
    kinetic_energy,
    potential_energy,
    rnea,
    rnea_batch,
)

# the balance controller and scenarios
from ._planar import Controller, Reference, ScenarioError
from .scenario import ScenarioResult, run_scenario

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
    "frame_poses",
    "gravity_forces",
    "kinetic_energy",
    "models",
    "potential_energy",
    "rnea",
    "rnea_batch",
    # the balance controller and scenarios
    "Controller",
    "Reference",
    "ScenarioError",
    "ScenarioResult",
    "run_scenario",
]
