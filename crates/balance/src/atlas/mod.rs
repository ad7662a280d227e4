//! Balance-ability atlases: the plant model's numbers (Tc, Y1, Y2, Y3, D, E, the velocity gain
//! Gv of every column of G and of every joint) over a robot's poses and over designs, each pose
//! balanced with its centre of mass over the support.
//!
//! - [`sampling`]: the poses, a grid or a Halton sequence, sample `k` a pure function of `k`;
//! - [`eval`]: one sample ([`Atlas::evaluate`]), a range of samples on rayon's threads
//!   ([`Atlas::evaluate_range`]) and the shards of a run ([`Atlas::shard`]);
//! - [`stats`]: per-design statistics and the Pareto set of the designs.
//!
//! A design is the robot with its masses, inertias and lengths scaled and its own G
//! ([`design_model`] builds its model). See `docs/atlas.md`.

pub mod eval;
pub mod sampling;
pub mod stats;

pub use eval::{Atlas, AtlasWorkspace, Design, Layout, Status, shard_range};
pub use sampling::{Axis, Sampling};
pub use stats::{DesignStats, Spread, design_stats, pareto_front};

use crate::error::{Error, Result};
use planar_multibody::{Inertia, Model, ModelBuilder, Real};

/// A design's model: every body's mass (and first moment, so its centre of mass stays) scaled
/// by its `mass_scale` factor, its rotational inertia about its centre of mass by its
/// `inertia_scale` factor, then every length of the model by `length_scale`
/// ([`ModelBuilder::scale_lengths`]). A list of one factor applies to every body.
pub fn design_model(
    model: &Model,
    mass_scale: &[Real],
    inertia_scale: &[Real],
    length_scale: Real,
) -> Result<Model> {
    let nb = model.nb() - 1;
    let invalid = |reason: String| Err(Error::ExperimentSetting { what: "design", reason });
    for (what, v) in [("mass_scale", mass_scale), ("inertia_scale", inertia_scale)] {
        if !(v.len() == 1 || v.len() == nb) {
            return invalid(format!("{what}: expected 1 or {nb} factors (one per body), got {}", v.len()));
        }
        if v.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
            return invalid(format!("{what}: factors must be positive and finite"));
        }
    }
    if !(length_scale.is_finite() && length_scale > 0.0) {
        return invalid("length_scale must be positive and finite".into());
    }
    let pick = |v: &[Real], i: usize| if v.len() == 1 { v[0] } else { v[i - 1] };
    let mut b = ModelBuilder::from_model(model);
    for i in 1..model.nb() {
        let (sm, si) = (pick(mass_scale, i), pick(inertia_scale, i));
        let inertia = model.inertia(i);
        let c = inertia.com();
        let c2 = c[0] * c[0] + c[1] * c[1];
        // rotational inertia about the centre of mass, `i_o = i_c + m |c|^2`
        let i_c = (inertia.i_o - inertia.m * c2).max(0.0);
        let m = inertia.m * sm;
        let scaled = Inertia { m, h: [m * c[0], m * c[1]], i_o: sm * si * i_c + m * c2 };
        b.set_inertia(&model.body_names()[i], scaled)?;
    }
    if length_scale != 1.0 {
        b.scale_lengths(length_scale)?;
    }
    Ok(b.build()?)
}
