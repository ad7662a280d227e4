//! Ready-made planar linkages for examples, tests and benches: the four-bar, the slider-crank,
//! the five-bar parallel robot and a ladder of stacked four-bars.
//!
//! Each is composed with [`ModelBuilder`] exactly as a user would (see `docs/linkages.md`): a
//! spanning tree of revolute joints plus one loop joint per loop. Links are uniform bars
//! (mass `m`, length `l`, centre of mass mid-bar, `m l^2 / 12` about it) lying along their
//! body x axis.

use crate::builder::{JointSpec, ModelBuilder};
use crate::error::Result;
use crate::model::{LoopJointType, Model};
use crate::spatial::{Inertia, Real, Transform};

/// A uniform bar of mass `m` and length `l` along body x from the origin.
pub fn bar(m: Real, l: Real) -> Inertia {
    Inertia::new(m, [0.5 * l, 0.0], m * l * l / 12.0)
}

/// Link lengths and masses of a four-bar: crank `a` (pivot at the origin), coupler `b`,
/// rocker `c` (pivot at `(d, 0)`), ground `d`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FourBar {
    /// Crank length.
    pub a: Real,
    /// Coupler length.
    pub b: Real,
    /// Rocker (follower) length.
    pub c: Real,
    /// Ground length (distance between the fixed pivots).
    pub d: Real,
    /// Mass per unit length of the bars (kg/m).
    pub density: Real,
}

impl Default for FourBar {
    /// A Grashof crank-rocker: a = 1, b = 3, c = 2.5, d = 2.8 (s + l = 4 < p + q = 5.3).
    fn default() -> Self {
        FourBar { a: 1.0, b: 3.0, c: 2.5, d: 2.8, density: 1.0 }
    }
}

/// The four-bar linkage: joints `crank` (q0, the crank's absolute angle), `coupler` (q1, the
/// coupler relative to the crank), `rocker` (q2, the rocker's absolute angle, pivot at
/// `(d, 0)`), closed by the revolute loop joint `loop` between the coupler's far end and the
/// rocker's far end.
pub fn four_bar(p: &FourBar) -> Result<Model> {
    four_bar_builder(p)?.build()
}

/// The builder of [`four_bar`] before `build()`, for variants: a motor in the loop joint
/// ([`ModelBuilder::set_loop_joint_actuated`]), a redundant second loop joint, more bodies.
pub fn four_bar_builder(p: &FourBar) -> Result<ModelBuilder> {
    let mut b = ModelBuilder::new();
    add_four_bar(&mut b, p, "", "world", Transform::IDENTITY)?;
    Ok(b)
}

/// Adds a four-bar on `ground` (a link, with the pivots' frame `ground_x` on it) with names
/// suffixed by `suffix`; returns the coupler's link name.
fn add_four_bar(
    b: &mut ModelBuilder,
    p: &FourBar,
    suffix: &str,
    ground: &str,
    ground_x: Transform,
) -> Result<String> {
    let crank = format!("crank{suffix}");
    let coupler = format!("coupler{suffix}");
    let rocker = format!("rocker{suffix}");
    let o = ground_x.inverse();
    let o4 = o.inv_apply_point([p.d, 0.0]);
    let ang = o.angle();
    b.add_body(
        &crank,
        ground,
        JointSpec::revolute(&crank).at_pose(o.r[0], o.r[1], ang),
        bar(p.density * p.a, p.a),
    )?;
    b.add_body(&coupler, &crank, JointSpec::revolute(&coupler).at(p.a, 0.0), bar(p.density * p.b, p.b))?;
    b.add_body(
        &rocker,
        ground,
        JointSpec::revolute(&rocker).at_pose(o4[0], o4[1], ang),
        bar(p.density * p.c, p.c),
    )?;
    b.add_loop_joint(
        &format!("loop{suffix}"),
        LoopJointType::Revolute,
        &rocker,
        Transform::translation([p.c, 0.0]),
        &coupler,
        Transform::translation([p.b, 0.0]),
    )?;
    Ok(coupler)
}

/// A ladder of `n` four-bars: loop 1 on the ground; loop k+1 uses loop k's coupler as its
/// ground link (pivots at the coupler's ends), so the mechanism has `3 n` joints, `2 n`
/// constraint rows and `n` degrees of freedom. Gravity along -y.
pub fn four_bar_ladder(n: usize, p: &FourBar) -> Result<Model> {
    let mut b = ModelBuilder::new();
    let mut ground = "world".to_string();
    // the next loop's pivots: crank at the coupler's origin, rocker at distance d along it.
    // A coupler of length b = d makes the stacked loops identical.
    let p_k = FourBar { b: p.d, ..*p };
    for k in 0..n {
        ground = add_four_bar(&mut b, &p_k, &format!("{}", k + 1), &ground, Transform::IDENTITY)?;
    }
    b.build()
}

/// The consistent configuration of a four-bar at crank angle `theta2` on one branch
/// (`open = true`: the open / elbow-up branch with the rocker angle from the `+` root of
/// Freudenstein's equation). Returns `q = [theta2, theta3 - theta2, theta4]`, or `None` if the
/// loop cannot close at this crank angle.
pub fn four_bar_closed_form(p: &FourBar, theta2: Real, open: bool) -> Option<[Real; 3]> {
    // Freudenstein: K1 cos t4 - K2 cos t2 + K3 = cos(t2 - t4)
    let (a, b, c, d) = (p.a, p.b, p.c, p.d);
    let k1 = d / a;
    let k2 = d / c;
    let k3 = (a * a - b * b + c * c + d * d) / (2.0 * a * c);
    let (s2, c2) = theta2.sin_cos();
    let aa = c2 - k1 - k2 * c2 + k3;
    let bb = -2.0 * s2;
    let cc = k1 - (k2 + 1.0) * c2 + k3;
    let disc = bb * bb - 4.0 * aa * cc;
    if disc < 0.0 {
        return None;
    }
    let sign = if open { -1.0 } else { 1.0 };
    let t4 = 2.0 * (-bb + sign * disc.sqrt()).atan2(2.0 * aa);
    let pa = [a * c2, a * s2];
    let pb = [d + c * t4.cos(), c * t4.sin()];
    let t3 = (pb[1] - pa[1]).atan2(pb[0] - pa[0]);
    Some([theta2, wrap(t3 - theta2), wrap(t4)])
}

/// Wraps an angle to (-pi, pi].
pub fn wrap(x: Real) -> Real {
    let y = x.rem_euclid(2.0 * std::f64::consts::PI);
    if y > std::f64::consts::PI { y - 2.0 * std::f64::consts::PI } else { y }
}

/// A slider-crank: crank `crank` (q0) at the origin of length `r`, connecting rod `rod` (q1,
/// relative) of length `l`, and a slider body `slider` on a prismatic joint along x (q2) at
/// height `e` (the offset), closed by the revolute loop joint `wrist_pin` between the rod's
/// far end and the slider. Masses: bars of 1 kg/m and a 0.5 kg slider.
pub fn slider_crank(r: Real, l: Real, e: Real) -> Result<Model> {
    slider_crank_on(r, l, [0.0, e], [1.0, 0.0], Inertia::new(0.5, [0.0, 0.0], 0.01))
}

/// [`slider_crank`] with the slider's guide through `p0` along the unit direction `u` (q2 is
/// the slider's position `s` along it, from `p0`) and the slider's inertia `slider`.
pub fn slider_crank_on(r: Real, l: Real, p0: [Real; 2], u: [Real; 2], slider: Inertia) -> Result<Model> {
    let mut b = ModelBuilder::new();
    b.add_body("crank", "world", JointSpec::revolute("crank"), bar(r, r))?;
    b.add_body("rod", "crank", JointSpec::revolute("rod").at(r, 0.0), bar(l, l))?;
    b.add_body("slider", "world", JointSpec::prismatic("slider", u).at(p0[0], p0[1]), slider)?;
    b.add_loop_joint(
        "wrist_pin",
        LoopJointType::Revolute,
        "slider",
        Transform::IDENTITY,
        "rod",
        Transform::translation([l, 0.0]),
    )?;
    b.build()
}

/// The closed form of [`slider_crank_on`] at crank angle `theta`: the position `s` of the rod's
/// tip along the guide `p0 + s u` (unit `u`) at distance `l` from the crank tip, on the root
/// with the slider ahead of the crank, and the rod's absolute angle. `None` if the rod cannot
/// reach the guide.
pub fn slider_crank_closed_form(
    r: Real,
    l: Real,
    p0: [Real; 2],
    u: [Real; 2],
    theta: Real,
) -> Option<(Real, Real)> {
    let c = [r * theta.cos(), r * theta.sin()];
    let e = [p0[0] - c[0], p0[1] - c[1]];
    let (bq, cq) = (e[0] * u[0] + e[1] * u[1], e[0] * e[0] + e[1] * e[1] - l * l);
    let disc = bq * bq - cq;
    if disc < 0.0 {
        return None;
    }
    let s = -bq + disc.sqrt();
    let tip = [p0[0] + s * u[0], p0[1] + s * u[1]];
    Some((s, (tip[1] - c[1]).atan2(tip[0] - c[0])))
}

/// A planar five-bar parallel robot: two motors `motor_left` (q0) at `(-s/2, 0)` and
/// `motor_right` (q2) at `(s/2, 0)`, proximal links of length `l1`, distal links of length
/// `l2` (`elbow_left` q1, `elbow_right` q3, relative), closed at the end effector by the
/// revolute loop joint `end_effector`. Two degrees of freedom, both actuated.
pub fn five_bar(s: Real, l1: Real, l2: Real) -> Result<Model> {
    let mut b = ModelBuilder::new();
    b.add_body("proximal_left", "world", JointSpec::revolute("motor_left").at(-0.5 * s, 0.0), bar(l1, l1))?;
    b.add_body("distal_left", "proximal_left", JointSpec::revolute("elbow_left").at(l1, 0.0), bar(l2, l2))?;
    b.add_body("proximal_right", "world", JointSpec::revolute("motor_right").at(0.5 * s, 0.0), bar(l1, l1))?;
    b.add_body(
        "distal_right",
        "proximal_right",
        JointSpec::revolute("elbow_right").at(l1, 0.0),
        bar(l2, l2),
    )?;
    b.add_frame("tool", "distal_left", Transform::translation([l2, 0.0]))?;
    b.add_loop_joint(
        "end_effector",
        LoopJointType::Revolute,
        "distal_left",
        Transform::translation([l2, 0.0]),
        "distal_right",
        Transform::translation([l2, 0.0]),
    )?;
    b.build()
}

/// A consistent configuration of [`four_bar_ladder`]: every loop at the same crank angle
/// relative to its ground link, on the same branch. `None` if the loop cannot close there.
pub fn four_bar_ladder_configuration(n: usize, p: &FourBar, theta2: Real, open: bool) -> Option<Vec<Real>> {
    let p_k = FourBar { b: p.d, ..*p };
    let q = four_bar_closed_form(&p_k, theta2, open)?;
    Some((0..n).flat_map(|_| q).collect())
}
