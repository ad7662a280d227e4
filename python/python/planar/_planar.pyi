"""Type stubs of the native module (re-exported by ``planar``)."""

import os
from collections.abc import Mapping, Sequence
from typing import Any, Union

import numpy as np
import numpy.typing as npt

ArrayLike = npt.ArrayLike
Array = npt.NDArray[np.float64]
Plane = Union[str, Sequence[float]]
Lock = Union[None, Mapping[str, float], Sequence[str]]

class PlanarError(ValueError):
    """Anything the planar engine refuses."""

class ModelError(PlanarError):
    """A model that cannot be built."""

class UrdfError(ModelError):
    """A URDF robot that cannot be loaded or reduced to its plane."""

class InputError(PlanarError):
    """An argument of the wrong shape, with a non-finite entry, or of another model."""

class DynamicsError(PlanarError):
    """A singular inertia matrix, a diverged simulation or an unresolved limit stop."""

class LoopError(PlanarError):
    """A kinematic loop that cannot be closed or parametrised."""

class BalanceError(PlanarError):
    """A robot that cannot balance as asked: its support, mapping or state."""

class Model:
    """An immutable planar kinematic tree; pickles as the recipe it was made from."""

    @staticmethod
    def from_urdf(
        path: Union[str, os.PathLike[str]],
        plane: Plane = "auto",
        lock: Lock = None,
        lock_nonplanar: bool = False,
        floating: bool = False,
    ) -> Model:
        """Loads a URDF file and reduces the robot to its plane; raises UrdfError."""

    @staticmethod
    def from_urdf_string(
        text: str,
        plane: Plane = "auto",
        lock: Lock = None,
        lock_nonplanar: bool = False,
        floating: bool = False,
    ) -> Model:
        """Loads a robot from URDF text; raises UrdfError."""

    @property
    def nq(self) -> int:
        """Number of degrees of freedom."""
    @property
    def nb(self) -> int:
        """Number of bodies, the fixed base included (nq + 1)."""
    @property
    def joint_names(self) -> list[str]:
        """The joint names in the order of q."""
    @property
    def body_names(self) -> list[str]:
        """The body names, "world" first (the rows of forward_kinematics)."""
    @property
    def frame_names(self) -> list[str]:
        """The named frames, welded links included."""
    @property
    def parents(self) -> list[int]:
        """Each body's parent body."""
    @property
    def gravity(self) -> list[float]:
        """Gravity in the plane (m/s^2)."""
    @property
    def total_mass(self) -> float:
        """Total mass of the moving bodies (kg)."""
    def joint_index(self, name: str) -> int:
        """The index in q of a named joint; raises ModelError."""
    def data(self) -> Data:
        """New buffers for the algorithms, allocated once."""
    def __reduce__(self) -> tuple[Any, tuple[dict[str, Any]]]: ...
    @classmethod
    def _from_state(cls, state: dict[str, Any]) -> Model: ...

class Data:
    """The buffers the algorithms write for one model (from ``model.data()``)."""

def crba(model: Model, data: Data, q: ArrayLike) -> Array:
    """H(q), shape (nq, nq)."""

def rnea(model: Model, data: Data, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Array:
    """tau = H qdd + C, shape (nq,)."""

def aba(model: Model, data: Data, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> Array:
    """qdd = H^-1 (tau - C), shape (nq,)."""

def bias_forces(model: Model, data: Data, q: ArrayLike, qd: ArrayLike) -> Array:
    """C(q, qd), shape (nq,)."""

def gravity_forces(model: Model, data: Data, q: ArrayLike) -> Array:
    """G(q), shape (nq,)."""

def center_of_mass(model: Model, data: Data, q: ArrayLike) -> Array:
    """The centre of mass [x, y] in world coordinates."""

def forward_kinematics(model: Model, data: Data, q: ArrayLike) -> Array:
    """Body poses, shape (nb, 3): [angle, x, y] per body, row 0 the base."""

def kinetic_energy(model: Model, data: Data, q: ArrayLike, qd: ArrayLike) -> float:
    """Kinetic energy (J)."""

def potential_energy(model: Model, data: Data, q: ArrayLike) -> float:
    """Potential energy of gravity, zero at the world origin (J)."""

def crba_batch(model: Model, Q: ArrayLike) -> Array:
    """H per row of Q (N, nq): shape (N, nq, nq)."""

def rnea_batch(model: Model, Q: ArrayLike, QD: ArrayLike, QDD: ArrayLike) -> Array:
    """tau per row: shape (N, nq)."""

def aba_batch(model: Model, Q: ArrayLike, QD: ArrayLike, TAU: ArrayLike) -> Array:
    """qdd per row: shape (N, nq)."""

class BalanceSystem:
    """A robot balancing on its passive support joint, with the mapping G (n_a x n_a)."""

    def __init__(self, model: Model, support: str = "q1", G: Union[ArrayLike, None] = None) -> None: ...
    @property
    def support(self) -> str: ...
    @property
    def n_actuated(self) -> int: ...
    def gains(self, q: ArrayLike, qd: ArrayLike) -> dict[str, Any]:
        """The plant gains at (q, qd): Y1, Y2, Y3, D, E, Tc, Gv, Gv_joints, L, ..."""
