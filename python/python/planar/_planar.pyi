"""Type stubs of the native module (re-exported by ``planar``)."""

import os
from collections.abc import Mapping, Sequence
from typing import Any, Optional, Union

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
    def reroot(self, stance: str, contact: tuple[float, float] = (0.0, 0.0)) -> Model:
        """The robot standing on link `stance` at `contact` (its planar coordinates): a new model on
        a passive revolute support joint "support", first in q; a floating base is dropped."""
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

def frame_poses(model: Model, data: Data, q: ArrayLike) -> Array:
    """Named frame poses, shape (n_frames, 3): [angle, x, y] in the order of model.frame_names."""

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
    def balanced(self, q: ArrayLike) -> npt.NDArray[np.float64]:
        """A copy of q with the support angle that puts the centre of mass over the support."""

# ---- composing models in code, and kinematic loops ----

Vec2 = Union[Sequence[float], npt.NDArray[np.float64]]

class JointSpec:
    """The joint of a new body: type, placement on the parent link, limits and losses."""

    @staticmethod
    def revolute(
        name: str,
        *,
        at: Vec2 = (0.0, 0.0),
        theta: float = 0.0,
        lower: float = ...,
        upper: float = ...,
        effort: float = ...,
        velocity: float = ...,
        damping: float = 0.0,
        friction: float = 0.0,
        armature: float = 0.0,
    ) -> JointSpec:
        """A revolute joint (counter-clockwise positive); limits default to infinite."""
    @staticmethod
    def revolute_cw(
        name: str,
        *,
        at: Vec2 = (0.0, 0.0),
        theta: float = 0.0,
        lower: float = ...,
        upper: float = ...,
        effort: float = ...,
        velocity: float = ...,
        damping: float = 0.0,
        friction: float = 0.0,
        armature: float = 0.0,
    ) -> JointSpec:
        """A revolute joint turning clockwise for positive q."""
    @staticmethod
    def prismatic(
        name: str,
        axis: Vec2,
        *,
        at: Vec2 = (0.0, 0.0),
        theta: float = 0.0,
        lower: float = ...,
        upper: float = ...,
        effort: float = ...,
        velocity: float = ...,
        damping: float = 0.0,
        friction: float = 0.0,
        armature: float = 0.0,
    ) -> JointSpec:
        """A prismatic joint along axis (in the joint frame)."""
    @staticmethod
    def fixed(name: str, *, at: Vec2 = (0.0, 0.0), theta: float = 0.0) -> JointSpec:
        """A weld: the new link joins its parent's body and becomes a frame."""
    def at(self, x: float, y: float) -> JointSpec:
        """A copy with the joint frame moved to (x, y), its rotation kept."""
    def at_pose(self, x: float, y: float, theta: float) -> JointSpec:
        """A copy with the joint frame at (x, y) rotated by theta."""
    @property
    def name(self) -> str: ...
    @property
    def kind(self) -> str:
        """"revolute", "revolute_cw", "prismatic" or "fixed"."""
    @property
    def axis(self) -> Optional[list[float]]: ...
    @property
    def origin(self) -> tuple[float, float, float]:
        """(x, y, theta) on the parent link."""
    @property
    def lower(self) -> float: ...
    @property
    def upper(self) -> float: ...
    @property
    def effort(self) -> float: ...
    @property
    def velocity(self) -> float: ...
    @property
    def damping(self) -> float: ...
    @property
    def friction(self) -> float: ...
    @property
    def armature(self) -> float: ...

class ModelBuilder:
    """Composes a planar tree in code; every changing method returns the builder."""

    def __init__(self, gravity: Vec2 = (0.0, -9.81)) -> None: ...
    @staticmethod
    def from_model(model: Model) -> ModelBuilder:
        """A builder holding model, to change it and build it again."""
    gravity: list[float]
    def add_body(
        self, name: str, parent: str, joint: JointSpec, *, mass: float = 0.0, com: Vec2 = (0.0, 0.0), inertia: float = 0.0
    ) -> ModelBuilder:
        """Link name on joint to parent; mass, centre of mass and inertia about it, in the link's coordinates."""
    def add_floating_base(
        self, name: str, parent: str = "world", *, mass: float = 0.0, com: Vec2 = (0.0, 0.0), inertia: float = 0.0
    ) -> ModelBuilder:
        """Joints {name}_x, {name}_y (prismatic) and {name}_theta to body name."""
    def add_frame(self, name: str, link: str, *, at: Vec2 = (0.0, 0.0), theta: float = 0.0) -> ModelBuilder: ...
    def add_loop_joint(
        self,
        name: str,
        kind: str,
        link_a: str,
        link_b: str,
        *,
        at_a: Vec2 = (0.0, 0.0),
        theta_a: float = 0.0,
        at_b: Vec2 = (0.0, 0.0),
        theta_b: float = 0.0,
        axis: Optional[Vec2] = None,
    ) -> ModelBuilder:
        """A "revolute", "prismatic" (with axis) or "weld" loop joint between two links."""
    def set_loop_joint_actuated(self, name: str, actuated: bool = True, *, effort: float = ...) -> ModelBuilder: ...
    def add_coupling(self, joint: str, source: str, multiplier: float = 1.0, offset: float = 0.0) -> ModelBuilder:
        """q[joint] = multiplier * q[source] + offset."""
    def set_joint_limits(
        self,
        joint: str,
        *,
        lower: Optional[float] = None,
        upper: Optional[float] = None,
        velocity: Optional[float] = None,
        effort: Optional[float] = None,
    ) -> ModelBuilder:
        """Replaces the limits given; those left None stay."""
    def set_joint_type(self, joint: str, kind: str, axis: Optional[Vec2] = None) -> ModelBuilder: ...
    def set_inertia(self, body: str, *, mass: float, com: Vec2 = (0.0, 0.0), inertia: float = 0.0) -> ModelBuilder: ...
    def scale_lengths(self, factor: float) -> ModelBuilder: ...
    def insert_base_joint(self, body: str, joint: JointSpec) -> ModelBuilder:
        """A massless body on joint under everything on the base; it becomes q[0]."""
    def has_link(self, name: str) -> bool: ...
    def copy(self) -> ModelBuilder: ...
    def build(self) -> Model:
        """Validates the tree and returns the Model; raises ModelError."""

class Loops:
    """The kinematic loops of a model, with their buffers and independent coordinates."""

    def __init__(
        self,
        model: Model,
        independent: Optional[Sequence[str]] = None,
        *,
        rank_tol: float = 1e-9,
        repartition_tol: float = 1e-3,
        singular_tol: float = 1e-9,
        allow_redundant: bool = False,
    ) -> None: ...
    @property
    def model(self) -> Model: ...
    @property
    def n_constraints(self) -> int: ...
    @property
    def row_names(self) -> list[str]: ...
    @property
    def dof(self) -> int: ...
    @property
    def independent(self) -> list[str]: ...
    def residual(self, q: ArrayLike) -> Array:
        """phi(q), shape (m,)."""
    def jacobian(self, q: ArrayLike) -> Array:
        """K(q), shape (m, nq)."""
    def assemble(self, q: ArrayLike, *, tol: float = 1e-12, max_iterations: int = 100) -> Array:
        """A consistent q from a guess, the independent coordinates held; raises LoopError."""
    def project_positions(self, q: ArrayLike, *, tol: float = 1e-12, max_iterations: int = 100) -> Array:
        """The nearest consistent q (every coordinate moves)."""
    def assemble_velocities(self, q: ArrayLike, qd: ArrayLike) -> Array:
        """qd = G qd_y: the independent rates held."""
    def project_velocities(self, q: ArrayLike, qd: ArrayLike) -> Array:
        """The orthogonal projection of qd onto K qd = 0."""
    def projection(self, q: ArrayLike, qd: ArrayLike) -> tuple[Array, Array]:
        """(G, g): qd = G yd, qdd = G ydd + g."""
    def forward_dynamics(
        self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, tau_loop: Optional[ArrayLike] = None, *, method: str = "projection"
    ) -> tuple[Array, Array]:
        """(qdd, lambda) with H qdd + C = tau + K^T lambda; method "projection" or "kkt"."""
    def inverse_dynamics(
        self, q: ArrayLike, qd: ArrayLike, ydd: ArrayLike, actuated: Sequence[str], actuated_loops: Sequence[str] = ()
    ) -> dict[str, Any]:
        """The motor efforts for ydd: {"u", "qdd", "lambda", "rank", "residual", "feasible"}."""
    @property
    def model(self) -> Model:
        """The model the system was made from."""
    @property
    def G(self) -> Array:
        """The mapping G of eq. 43, (n_a, n_a)."""
    def __reduce__(self) -> tuple[Any, tuple[Model, str, Array]]: ...

# the balance controller and scenarios

class ScenarioError(PlanarError):
    """A scenario that cannot be read: its file, its TOML (the message has the line) or a value."""

class Reference:
    """The commanded motion in y coordinates (y = G^-1 q_a)."""

    def __init__(self, y2: Union[float, ArrayLike, None] = None, y3: Union[ArrayLike, None] = None) -> None:
        """y2: a position held still, or [pos, vel, acc, jerk]; y3: positions held still, shape
        (n_a - 1,), or [pos, vel, acc] rows, shape (n_a - 1, 3). Raises InputError."""
    @staticmethod
    def hold(y: ArrayLike) -> Reference:
        """Hold the positions y = [y2, y3...] still."""
    @staticmethod
    def zero(n_a: int) -> Reference:
        """Hold everything at zero, for n_a actuated joints."""
    @property
    def y2(self) -> Array:
        """[pos, vel, acc, jerk] of y2, shape (4,)."""
    @property
    def y3(self) -> Array:
        """[pos, vel, acc] per y3 coordinate, shape (n_a - 1, 3)."""
    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]: ...

class Controller:
    """The balance controller of eqs. 26, 30-33, 41-43 around a copy of a BalanceSystem."""

    def __init__(
        self,
        system: BalanceSystem,
        *,
        p: Union[float, None] = None,
        poles: Union[Sequence[complex], None] = None,
        polynomial: Union[ArrayLike, None] = None,
        feedforward: str = "paper",
        y1dot: str = "exact",
        y3_poles: Union[ArrayLike, None] = None,
        y3_filter: Union[ArrayLike, None] = None,
        friction: Union[float, None] = None,
    ) -> None:
        """p: four poles at -p (7.0 when none of p, poles, polynomial is given); poles: four
        roots; polynomial: [a3, a2, a1, a0]; feedforward: "none" | "ramp" | "parabola" |
        "paper"; y1dot: "exact" | "neglect"; y3_poles: (a, b), default (14.0, 14.0);
        y3_filter: None or (time constant, sample period); friction: None or the coefficient
        for the slip warning. Raises BalanceError (a setting's value) or InputError."""
    def step(
        self, t: float, q: ArrayLike, qd: ArrayLike, reference: Union[Reference, None] = None
    ) -> dict[str, Any]:
        """One control step; reference None holds the current y. Returns tau, qdd, u, ydd, tau0,
        Lddd, Lc, y3_signal, gains, polynomial, ground_reaction, diagnostics, warnings."""
    @property
    def plant_gains(self) -> dict[str, Any]:
        """The plant gains of the last step."""
    def set_mapping(self, G: ArrayLike) -> None:
        """Redefines y2 and y3 by a new G while running."""
    @property
    def G(self) -> Array:
        """The mapping G in use."""
    @property
    def system(self) -> BalanceSystem:
        """A copy of the controller's balance system, with its current G."""
    @property
    def p(self) -> Union[float, None]: ...
    @property
    def poles(self) -> Union[list[complex], None]: ...
    @property
    def polynomial(self) -> Array:
        """[a3, a2, a1, a0] of the closed-loop polynomial (eq. 28)."""
    @property
    def feedforward(self) -> str: ...
    @property
    def y1dot(self) -> str: ...
    @property
    def y3_poles(self) -> tuple[float, float]: ...
    @property
    def y3_filter(self) -> Union[tuple[float, float], None]: ...
    @property
    def friction(self) -> Union[float, None]: ...
    @property
    def settings(self) -> dict[str, Any]:
        """The keyword arguments that make this controller again."""
    def __reduce__(self) -> tuple[Any, tuple[BalanceSystem, dict[str, Any]]]: ...
    @classmethod
    def _from_state(cls, system: BalanceSystem, settings: dict[str, Any]) -> Controller: ...

def _run_scenario_file(path: str, trace: bool = True) -> tuple[str, str, list[str], Array]: ...
def _run_scenario_text(text: str, trace: bool = True) -> tuple[str, str, list[str], Array]: ...
