//! Step 5 of the loader: the plane the robot moves in, and its planar frame.
//!
//! 1. a forced plane (`PlaneChoice::Xz`, `Xy`, `Yz` or a normal) is taken as given;
//! 2. with `PlaneChoice::Auto`, the world axes of the unlocked revolute (and planar) joints and
//!    of the unlocked prismatic joints at the reference configuration go to `detect_normal`:
//!    the direction shared by the most revolute axes among the planes that contain gravity
//!    (ties: sagittal x-z first, then y-z, then x-y), else the plane of the prismatic axes;
//! 3. the frame: unit vectors `e_x`, `e_y` in the plane with `e_x x e_y = n`, `e_y` the
//!    projection of the world's up direction (+z) when it has one (`Plane::from_normal`).
//!
//! Cost: O(joints).

use super::fmt3;
use super::read::Robot;
use crate::error::{Error, Result};
use crate::spatial::Real;
use nalgebra::{Rotation3, Vector3};
use std::collections::HashMap;

/// Which plane the robot moves in.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum PlaneChoice {
    /// Detected from the joint axes.
    #[default]
    Auto,
    /// The world x-z plane (sagittal for a ROS robot: x forward, z up); normal -y.
    Xz,
    /// The world x-y plane (horizontal); normal +z, no gravity in the plane.
    Xy,
    /// The world y-z plane (frontal); normal +x.
    Yz,
    /// A plane through the origin with this normal (world coordinates).
    Normal([Real; 3]),
}

impl std::str::FromStr for PlaneChoice {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "auto" => Ok(PlaneChoice::Auto),
            "xz" | "zx" => Ok(PlaneChoice::Xz),
            "xy" | "yx" => Ok(PlaneChoice::Xy),
            "yz" | "zy" => Ok(PlaneChoice::Yz),
            other => {
                let v: Vec<Real> = other
                    .split(',')
                    .map(|p| p.trim().parse::<Real>())
                    .collect::<std::result::Result<_, _>>()
                    .map_err(|_| format!("plane `{s}`: expected xz, xy, yz, auto or a normal `nx,ny,nz`"))?;
                if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
                    return Err(format!("plane `{s}`: a normal needs three finite numbers"));
                }
                if (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() < 1e-12 {
                    return Err(format!("plane `{s}`: zero normal"));
                }
                Ok(PlaneChoice::Normal([v[0], v[1], v[2]]))
            }
        }
    }
}

/// The plane a robot was reduced to, in URDF world coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct Plane {
    /// `xz`, `xy`, `yz` or `normal`.
    pub name: String,
    /// Unit normal `n` (out of the page).
    pub normal: [Real; 3],
    /// `e_x` (right).
    pub x_axis: [Real; 3],
    /// `e_y` (up).
    pub y_axis: [Real; 3],
    /// Whether it was detected (else forced by the user).
    pub detected: bool,
}

impl Plane {
    /// The plane with unit normal `n` (normalised here) and its frame: the fixed axes of `xz`,
    /// `yz` and `xy` for their normals, else `e_y` the projection of +z (or `e_x` that of +x
    /// when `n` is vertical).
    pub(super) fn from_normal(n: Vector3<Real>, detected: bool) -> Plane {
        let n = n.normalize();
        let close = |v: Vector3<Real>| (n - v).norm() < 1e-12;
        let (name, ex, ey) = if close(-Vector3::y()) {
            ("xz", Vector3::x(), Vector3::z())
        } else if close(Vector3::x()) {
            ("yz", Vector3::y(), Vector3::z())
        } else if close(Vector3::z()) {
            ("xy", Vector3::x(), Vector3::y())
        } else {
            let up = Vector3::z() - n * n.z;
            if up.norm() > 1e-9 {
                let ey = up.normalize();
                ("normal", ey.cross(&n), ey)
            } else {
                let xs = Vector3::x() - n * n.x;
                let ex = if xs.norm() > 1e-9 { xs.normalize() } else { (Vector3::y() - n * n.y).normalize() };
                ("normal", ex, n.cross(&ex))
            }
        };
        // `+ 0.0` turns the negative zeros of `-y` into positive ones for printing
        let clean = |v: Vector3<Real>| -> [Real; 3] { [v.x + 0.0, v.y + 0.0, v.z + 0.0] };
        Plane { name: name.into(), normal: clean(n), x_axis: clean(ex), y_axis: clean(ey), detected }
    }

    /// The unit normal.
    pub(super) fn n(&self) -> Vector3<Real> {
        Vector3::from(self.normal)
    }

    /// Planar coordinates `[v . e_x, v . e_y]` of a world vector or point.
    pub fn project(&self, v: [Real; 3]) -> [Real; 2] {
        let v = Vector3::from(v);
        [v.dot(&Vector3::from(self.x_axis)), v.dot(&Vector3::from(self.y_axis))]
    }

    /// The planar angle of a 3-D frame: the direction of its projected x axis (its y axis turned
    /// by -90 degrees when x is along the normal).
    pub(super) fn angle_of(&self, r: &Rotation3<Real>) -> Real {
        let x = self.project((r * Vector3::x()).into());
        if x[0].hypot(x[1]) > 1e-6 {
            x[1].atan2(x[0])
        } else {
            let y = self.project((r * Vector3::y()).into());
            y[1].atan2(y[0]) - std::f64::consts::FRAC_PI_2
        }
    }
}

/// Step 5: the forced plane, or the one detected from the joint axes.
pub(super) fn choose(robot: &Robot<'_>, plane: &PlaneChoice, gravity: [Real; 3], tol: Real) -> Result<Plane> {
    Ok(match plane {
        PlaneChoice::Xz => Plane::from_normal(-Vector3::y(), false),
        PlaneChoice::Xy => Plane::from_normal(Vector3::z(), false),
        PlaneChoice::Yz => Plane::from_normal(Vector3::x(), false),
        PlaneChoice::Normal(n) => Plane::from_normal(Vector3::from(*n), false),
        PlaneChoice::Auto => {
            let joints = &robot.urdf.joints;
            let axes: Vec<Vector3<Real>> = (0..joints.len())
                .filter(|&j| robot.is_free(j))
                .filter(|&j| {
                    matches!(
                        joints[j].joint_type,
                        urdf_rs::JointType::Revolute
                            | urdf_rs::JointType::Continuous
                            | urdf_rs::JointType::Planar
                    )
                })
                .map(|j| robot.axis_w(j))
                .collect();
            let prismatic: Vec<Vector3<Real>> = (0..joints.len())
                .filter(|&j| robot.is_free(j) && joints[j].joint_type == urdf_rs::JointType::Prismatic)
                .map(|j| robot.axis_w(j))
                .collect();
            let n = detect_normal(&axes, &prismatic, Vector3::from(gravity), tol)
                .map_err(|reason| Error::UrdfTree { file: robot.file.to_string(), reason })?;
            Plane::from_normal(n, true)
        }
    })
}

/// Step 5 with `--plane auto`: the plane normal shared by the most revolute axes (up to sign)
/// among the normals perpendicular to gravity, so that the plane contains gravity and none of it
/// is dropped (ties: the x-z normal, then y-z, then the first axis); else from the prismatic
/// axes. With zero gravity every normal is a candidate (the x-y normal last). An error says why
/// when no plane that contains gravity fits: every revolute axis, or the plane of the prismatic
/// axes, is off the vertical (a robot that moves in the horizontal plane), which needs an
/// explicit plane.
///
/// Cost: O(axes): the axes are grouped by direction in a hash map and only the most populated
/// few directions are counted against every axis.
fn detect_normal(
    revolute: &[Vector3<Real>],
    prismatic: &[Vector3<Real>],
    gravity: Vector3<Real>,
    tol: Real,
) -> std::result::Result<Vector3<Real>, String> {
    const CLUSTERS: usize = 8;
    let canonical = [-Vector3::y(), Vector3::x(), Vector3::z()];
    let orient = |v: Vector3<Real>| -> Vector3<Real> {
        // the sign that matches the canonical normal of the dominant component
        let k = v.iamax();
        let c = canonical.iter().find(|c| c[k] != 0.0).expect("three canonical normals");
        if v.dot(c) < 0.0 { -v } else { v }
    };
    let g = gravity.try_normalize(0.0);
    let contains_gravity = |c: &Vector3<Real>| g.is_none_or(|g| c.dot(&g).abs() <= tol);
    // the oriented axes grouped by direction (rounded to 1e-9), the most populated first
    let mut groups: HashMap<[i64; 3], (usize, usize)> = HashMap::new();
    for (k, a) in revolute.iter().enumerate() {
        let o = orient(*a);
        let key = [o.x, o.y, o.z].map(|x| (x * 1e9).round() as i64);
        groups.entry(key).or_insert((0, k)).0 += 1;
    }
    let mut groups: Vec<(usize, usize)> = groups.into_values().collect();
    groups.sort_by_key(|&(count, first)| (std::cmp::Reverse(count), first));
    let mut candidates: Vec<Vector3<Real>> = canonical.to_vec();
    candidates.extend(groups.iter().take(CLUSTERS).map(|&(_, k)| orient(revolute[k])));
    let mut best: Option<(usize, Vector3<Real>)> = None;
    for c in candidates.into_iter().filter(|c| contains_gravity(c)) {
        let count = revolute.iter().filter(|a| a.cross(&c).norm() <= tol).count();
        if count > 0 && best.is_none_or(|(n, _)| count > n) {
            best = Some((count, c));
        }
    }
    if let Some((_, c)) = best {
        return Ok(c);
    }
    let horizontal = "the robot moves in a plane that does not contain gravity; choose the plane \
                      with --plane (xy for a robot that moves in the horizontal plane, where gravity \
                      has no component), or lock the joints that do not move in a vertical plane";
    if let Some(a) = revolute.first() {
        return Err(format!(
            "plane auto: no revolute axis is perpendicular to gravity (e.g. {}): {horizontal}",
            fmt3(a)
        ));
    }
    if let Some(a) = prismatic.first() {
        if let Some(c) = prismatic.iter().map(|b| a.cross(b)).find(|c| c.norm() > 1e-6) {
            let c = orient(c.normalize());
            if contains_gravity(&c) {
                return Ok(c);
            }
            return Err(format!(
                "plane auto: the prismatic axes span the plane with normal {}, which does not contain gravity: {horizontal}",
                fmt3(&c)
            ));
        }
        // one prismatic direction: a plane that contains it and gravity
        let along_gravity = g.map(|g| a.cross(&g)).filter(|c| c.norm() > 1e-6).map(|c| orient(c.normalize()));
        let found = canonical
            .iter()
            .copied()
            .chain(along_gravity)
            .find(|c| a.dot(c).abs() <= tol && contains_gravity(c));
        return Ok(found.unwrap_or(-Vector3::y()));
    }
    // nothing moves: the sagittal plane, or with another gravity a plane that contains it
    Ok(canonical.iter().copied().find(|c| contains_gravity(c)).unwrap_or_else(|| {
        let g = g.expect("a non-zero gravity");
        orient(
            g.cross(&Vector3::x()).try_normalize(1e-9).unwrap_or_else(|| g.cross(&Vector3::y()).normalize()),
        )
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(a: [Real; 3]) -> Vector3<Real> {
        Vector3::from(a)
    }

    #[test]
    fn urdf_plane_frames_are_right_handed_with_y_up() {
        // the named planes of the table in docs/urdf.md
        let cases = [
            (-Vector3::y(), "xz", [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
            (Vector3::x(), "yz", [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
            (Vector3::z(), "xy", [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ];
        for (n, name, ex, ey) in cases {
            let p = Plane::from_normal(n, true);
            assert_eq!((p.name.as_str(), p.x_axis, p.y_axis), (name, ex, ey));
        }
        // any other normal: e_x x e_y = n, unit and orthogonal, e_y the projection of +z
        for n in [[1.0, 1.0, 0.0], [0.3, -0.8, 0.5], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]] {
            let p = Plane::from_normal(v(n), false);
            let (ex, ey, nn) = (v(p.x_axis), v(p.y_axis), v(p.normal));
            assert_eq!(p.name, "normal");
            assert!((nn - v(n).normalize()).norm() < 1e-15);
            assert!((ex.cross(&ey) - nn).norm() < 1e-15, "{n:?}");
            assert!((ex.norm() - 1.0).abs() < 1e-15 && (ey.norm() - 1.0).abs() < 1e-15);
            if v(n).cross(&Vector3::z()).norm() > 1e-9 {
                let up = (Vector3::z() - nn * nn.z).normalize();
                assert!((ey - up).norm() < 1e-15, "{n:?}");
            }
            // planar coordinates of a world vector are its components along e_x and e_y
            let px = p.project(p.x_axis);
            let py = p.project(p.y_axis);
            assert!((px[0] - 1.0).abs() < 1e-15 && px[1].abs() < 1e-15 && py[0].abs() < 1e-15);
        }
    }

    #[test]
    fn urdf_plane_choice_parses_names_and_normals() {
        assert_eq!("xz".parse::<PlaneChoice>(), Ok(PlaneChoice::Xz));
        assert_eq!(" ZX ".parse::<PlaneChoice>(), Ok(PlaneChoice::Xz));
        assert_eq!("xy".parse::<PlaneChoice>(), Ok(PlaneChoice::Xy));
        assert_eq!("yz".parse::<PlaneChoice>(), Ok(PlaneChoice::Yz));
        assert_eq!("auto".parse::<PlaneChoice>(), Ok(PlaneChoice::Auto));
        assert_eq!("0.6, -0.8, 0".parse::<PlaneChoice>(), Ok(PlaneChoice::Normal([0.6, -0.8, 0.0])));
        for bad in ["0,0,0", "1,0", "1,0,0,0", "nan,0,1", "inf,0,0", "side", ""] {
            let e = bad.parse::<PlaneChoice>().unwrap_err();
            assert!(e.contains(bad), "{bad}: {e}");
        }
    }

    #[test]
    fn urdf_detection_takes_the_most_common_axis_then_the_canonical_order() {
        let tol = 1e-9;
        let down = -Vector3::z() * 9.81;
        let detect = |r: &[Vector3<Real>], p: &[Vector3<Real>], g: Vector3<Real>| detect_normal(r, p, g, tol);
        // two axes along +-y, one along x: the sagittal normal -y, whatever the signs
        let n = detect(&[Vector3::y(), -Vector3::y(), Vector3::x()], &[], down).unwrap();
        assert_eq!(n, -Vector3::y());
        // a tie between x and z: the x-y plane does not contain gravity, y-z (normal +x) wins;
        // without gravity the order x-z, y-z, x-y puts y-z first as well
        assert_eq!(detect(&[-Vector3::x(), Vector3::z()], &[], down).unwrap(), Vector3::x());
        assert_eq!(detect(&[-Vector3::x(), Vector3::z()], &[], Vector3::zeros()).unwrap(), Vector3::x());
        // more vertical axes than horizontal ones: still the vertical plane of the horizontal axes
        let z = Vector3::z();
        assert_eq!(detect(&[z, z, z, Vector3::y()], &[], down).unwrap(), -Vector3::y());
        // ... and the x-y plane only without gravity
        assert_eq!(detect(&[z, z, z, Vector3::y()], &[], Vector3::zeros()).unwrap(), z);
        // only vertical axes: no plane that contains gravity, an error that asks for --plane
        let e = detect(&[z, -z], &[], down).unwrap_err();
        assert!(e.contains("--plane") && e.contains("perpendicular to gravity"), "{e}");
        // an oblique horizontal common axis, oriented like the canonical normal of its largest
        // component; an oblique axis off the vertical planes is not a candidate
        let a = Vector3::new(0.6, 0.8, 0.0);
        let n = detect(&[a, a], &[Vector3::z()], down).unwrap();
        assert!((n + a).norm() < 1e-15, "{n}");
        let tilted = Vector3::new(0.0, 0.8, 0.6);
        assert_eq!(detect(&[tilted, tilted, Vector3::x()], &[], down).unwrap(), Vector3::x());
        // prismatic axes only: their cross product (x and z span the sagittal plane); x and y
        // span the horizontal plane, which does not contain gravity
        assert_eq!(detect(&[], &[Vector3::x(), Vector3::z()], down).unwrap(), -Vector3::y());
        assert!(detect(&[], &[Vector3::x(), Vector3::y()], down).unwrap_err().contains("--plane"));
        // one prismatic axis out of the sagittal plane: a vertical plane that contains it
        let n = detect(&[], &[Vector3::y()], down).unwrap();
        assert!(n.dot(&Vector3::y()).abs() < 1e-15 && n.z.abs() < 1e-15, "{n}");
        // nothing moves: the sagittal plane
        assert_eq!(detect(&[], &[], down).unwrap(), -Vector3::y());
        // many axes in many directions: linear time, and the most common direction wins
        let mut many: Vec<Vector3<Real>> =
            (0..5000).map(|k| Vector3::new((k as Real).cos(), (k as Real).sin(), 0.0)).collect();
        many.extend(std::iter::repeat_n(Vector3::x(), 10));
        assert_eq!(detect(&many, &[], down).unwrap(), Vector3::x());
    }
}
