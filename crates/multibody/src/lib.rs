//! # planar-multibody
//!
//! A planar multibody dynamics engine: planar spatial vectors (3-vectors, RBDA section 2.16),
//! kinematic trees in regular numbering, forward kinematics, RNEA, CRBA, ABA, a tree-sparse
//! LTDL factorisation, momentum and energy, and fixed-step simulation with joint limits as
//! hard stops.
//!
//! Data flows one way: a [`ModelBuilder`] describes the tree and builds an immutable [`Model`];
//! [`Data::new`] allocates every buffer once; the algorithms take `(&Model, &mut Data, ...)`,
//! write into `Data` and return borrows of their results, allocating nothing.
//!
//! Start with `use planar_multibody::prelude::*;` ([`prelude`]).
//!
//! Conventions: x right, y up, z out of the page, angles counter-clockwise positive; motion
//! vectors `[omega, vx, vy]`, force vectors `[n, fx, fy]`; SI units.
//!
//! Features, both on by default: `geometry` (the `geometry` module: link shapes, their mass
//! properties and ground contact, with parry2d-f64) and `urdf` (the `urdf` loader and the mesh
//! readers of `geometry`, with roxmltree, urdf-rs and mesh-loader; it implies `geometry`).
//! Without them the crate is the core alone, with no XML parser and no collision library.
#![warn(missing_docs)]

pub mod actuation;
pub mod algorithms;
pub mod builder;
pub mod check;
pub mod data;
pub mod error;
#[cfg(feature = "geometry")]
pub mod geometry;
pub mod integrate;
pub mod joint;
pub mod limits;
pub mod loops;
pub mod model;
pub mod models;
pub mod reroot;
pub mod simulate;
pub mod spatial;
#[cfg(feature = "urdf")]
pub mod urdf;

pub use actuation::{Actuation, joint_efforts};
pub use algorithms::aba::{aba, aba_with_base_force};
pub use algorithms::crba::{Composites, composites_at_poses, crba, crba_rows, crba_rows_at_poses};
pub use algorithms::derivatives::{AbaDerivatives, RneaDerivatives, aba_derivatives, rnea_derivatives};
pub use algorithms::energy::{kinetic_energy, potential_energy, total_energy};
pub use algorithms::kinematics::{
    body_point_jacobian, body_point_velocity, body_point_world, forward_kinematics, forward_kinematics_acc,
    forward_kinematics_vel, frame_jacobian, frame_pose, frame_velocity,
};
pub use algorithms::ltdl::{forward_dynamics_crba, ltdl_factor, ltdl_solve};
pub use algorithms::momentum::{
    angular_momentum_about, center_of_mass, center_of_mass_velocity, momentum, system_inertia_world,
};
pub use algorithms::rnea::{ExternalForces, bias_forces, gravity_torques, rnea, rnea_at_poses};
pub use builder::{BASE, JointSpec, ModelBuilder};
pub use data::{Data, Poses};
pub use error::{Error, IoSource, Location};
pub use integrate::{Rk4, SemiImplicitEuler, Stepper};
pub use joint::{JointLimits, JointType};
pub use limits::{LimitEvent, LimitKind, LimitMode, LimitStops};
pub use model::{Coupling, Frame, LoopJoint, LoopJointType, Model};
pub use simulate::{Integrator, SimOptions, Simulation, Simulator, Solver, Trace, simulate};
pub use spatial::{ArticulatedInertia, Force, Inertia, Motion, Real, Transform};

/// The linear algebra of the public signatures (`DMatrix`, `DVector`), re-exported so that a
/// user needs no nalgebra dependency of their own (nor its version).
pub use nalgebra;

/// The names most programs use, for one glob import: `use planar_multibody::prelude::*;`. It
/// holds the model, its builder and data, the algorithms, the spatial types and the matrices,
/// and not `Error` nor `Result` (a glob import of the crate root would shadow the standard
/// library's `Result`; the crate's own is `planar_multibody::error::Result`).
pub mod prelude {
    pub use crate::nalgebra::{DMatrix, DVector};
    pub use crate::{
        BASE, Data, ExternalForces, Force, Frame, Inertia, JointLimits, JointSpec, JointType, LimitMode,
        LoopJointType, Model, ModelBuilder, Motion, Poses, Real, SimOptions, Simulation, Simulator,
        Transform, aba, bias_forces, body_point_world, center_of_mass, center_of_mass_velocity, crba,
        crba_rows, forward_dynamics_crba, forward_kinematics, forward_kinematics_vel, frame_jacobian,
        frame_pose, frame_velocity, gravity_torques, kinetic_energy, models, momentum, potential_energy,
        rnea, simulate, total_energy,
    };
}
