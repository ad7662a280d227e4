//! The algorithms. Each takes `(&Model, &mut Data, inputs)`, writes into `Data`, returns a borrow
//! of its result and allocates nothing.

pub mod aba;
pub mod crba;
pub mod derivatives;
pub mod energy;
pub mod kinematics;
pub mod ltdl;
pub mod momentum;
pub mod rnea;
pub(crate) mod short_chain;
