//! Link shapes cut from the URDF geometry, mass from geometry and density, and the ground query.

use planar::multibody::geometry::{self, Ground, ground_contacts, ground_distances};
use planar::multibody::urdf::{self, LoadOptions};
use planar::multibody::{Data, forward_kinematics};

fn biped() -> (planar::multibody::Model, urdf::Report) {
    let p = format!("{}/tests/data/biped.urdf", env!("CARGO_MANIFEST_DIR"));
    urdf::load(&p, &LoadOptions { lock_nonplanar: true, ..LoadOptions::default() }).unwrap()
}

#[test]
fn feet_penetrate_and_shanks_touch_the_ground() {
    let (m, report) = biped();
    // q = 0: hips at z = 1.0, knees at 0.6, ankles at 0.2; foot box 0.06 high centred 0.03
    // below the ankle -> its sole at 0.14; the shank capsule reaches 0.6 - 0.2 - 0.16 - 0.04 = 0.2.
    // Lower the floating base by 0.2: soles at -0.06 (0.06 deep), shanks exactly on the ground.
    let mut q = vec![0.0; m.nv()];
    q[m.joint_index("base_y").unwrap()] = -0.2;
    let mut d = Data::new(&m);
    forward_kinematics(&m, &mut d, &q).unwrap();
    let contacts = ground_contacts(&report.geometry, &d, &Ground::default(), 1e-9);
    let feet: Vec<_> = contacts.iter().filter(|c| c.link.ends_with("_foot")).collect();
    assert_eq!(feet.len(), 2, "{contacts:?}");
    for f in &feet {
        assert!((f.penetration - 0.06).abs() < 1e-9, "{f:?}");
        assert!((f.point[1] + 0.06).abs() < 1e-9);
    }
    let shanks: Vec<_> = contacts.iter().filter(|c| c.link.ends_with("_shank")).collect();
    assert_eq!(shanks.len(), 2);
    assert!(shanks.iter().all(|c| c.distance.abs() < 1e-9));
    assert!(!contacts.iter().any(|c| c.link == "torso" || c.link.ends_with("_thigh")));
    // the AABB distances say the same for the lowest points
    let dist = ground_distances(&report.geometry, &d, &Ground::default());
    let foot = dist.iter().find(|(l, _)| l == "left_foot").unwrap().1;
    assert!((foot + 0.06).abs() < 1e-9);
    // a raised ground at 0.1: the torso stays clear (its box bottom at 0.8 - 0.2 = 0.8)
    let torso = dist.iter().find(|(l, _)| l == "torso").unwrap().1;
    assert!((torso - 0.8).abs() < 1e-9, "{torso}");
}

#[test]
fn shapes_from_each_primitive() {
    let (_, report) = biped();
    let kind = |link: &str| report.geometry.shapes.iter().find(|s| s.link == link).unwrap();
    assert_eq!(kind("torso").kind.name(), "rectangle"); // box with an edge along the normal
    assert_eq!(kind("left_thigh").kind.name(), "rectangle"); // cylinder seen from its side
    assert_eq!(kind("left_shank").kind.name(), "capsule");
    assert_eq!(kind("arm").kind.name(), "disc");
    let thigh = kind("left_thigh").shape.as_cuboid().unwrap();
    assert!((thigh.half_extents.x - 0.2).abs() < 1e-15 && (thigh.half_extents.y - 0.05).abs() < 1e-15);
}

#[test]
fn mass_from_geometry_and_density() {
    // a 0.3 (x) by 0.1 (z) box seen in the x-z plane, density 50 kg/m^2, centred 0.4 along x
    let text = r#"<robot name="g"><link name="base"/>
      <link name="bar"><collision><origin xyz="0.4 0 0"/><geometry><box size="0.3 0.2 0.1"/></geometry></collision></link>
      <joint name="j" type="continuous"><parent link="base"/><child link="bar"/><axis xyz="0 -1 0"/></joint>
    </robot>"#;
    let (m, report) =
        urdf::load(text, &LoadOptions { density: Some(50.0), ..LoadOptions::default() }).unwrap();
    let mass = 50.0 * 0.3 * 0.1;
    let i = m.inertias()[1];
    assert!((i.m - mass).abs() < 1e-12);
    assert!((i.com()[0] - 0.4).abs() < 1e-12 && i.com()[1].abs() < 1e-12);
    assert!((i.i_com() - mass * (0.09 + 0.01) / 12.0).abs() < 1e-12);
    assert_eq!(report.links[1].inertia_source, "geometry");
    // without a density the massless link cannot move: a typed error naming the joint
    let err = urdf::load(text, &LoadOptions::default()).unwrap_err();
    assert!(err.to_string().contains("`j`"), "{err}");
}

#[test]
fn tilted_cylinder_becomes_a_hull_of_its_silhouette() {
    // cylinder along z pitched by 45 degrees about y (the normal of x-z): still a rectangle
    // (axis in the plane); rolled by 45 degrees about x: a hull whose height is
    // l cos45 + 2 r sin45 (the silhouette of the tilted cylinder)
    let (r, l) = (0.05, 0.4);
    let text = |rpy: &str| {
        format!(
            r#"<robot name="c"><link name="base"/>
      <link name="bar"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
        <collision><origin rpy="{rpy}"/><geometry><cylinder radius="{r}" length="{l}"/></geometry></collision></link>
      <joint name="j" type="continuous"><parent link="base"/><child link="bar"/><axis xyz="0 1 0"/></joint></robot>"#
        )
    };
    let (_, rep) = urdf::load(&text("0 0.7853981633974483 0"), &LoadOptions::default()).unwrap();
    assert_eq!(rep.geometry.shapes[0].kind.name(), "rectangle");
    let (m, rep) = urdf::load(&text("0.7853981633974483 0 0"), &LoadOptions::default()).unwrap();
    let s = &rep.geometry.shapes[0];
    assert_eq!(s.kind.name(), "convex hull");
    let mut d = Data::new(&m);
    forward_kinematics(&m, &mut d, &[0.0]).unwrap();
    let aabb = s.shape.compute_aabb(&s.world_pose(&d));
    let h = l * std::f64::consts::FRAC_1_SQRT_2 + 2.0 * r * std::f64::consts::FRAC_1_SQRT_2;
    // sampled end circles: the hull is inside the exact silhouette and within 0.3 % of it
    let got = aabb.maxs.y - aabb.mins.y;
    assert!(got <= h + 1e-12 && got > h * 0.997, "{got} vs {h}");
    assert!(((aabb.maxs.x - aabb.mins.x) - 2.0 * r).abs() < 1e-12);
}

/// The biped on a floating base, re-rooted to stand on its right foot: at the same physical
/// configuration every re-rooted shape sits where the original one does (world poses through
/// the old model, with the torso placed from the new one).
#[test]
fn rerooted_shapes_stay_on_their_links() {
    use planar::multibody::reroot::{JointOrigin, reroot};
    let p = format!("{}/tests/data/biped.urdf", env!("CARGO_MANIFEST_DIR"));
    let (old, report) =
        urdf::load(&p, &LoadOptions { lock_nonplanar: true, ..LoadOptions::default() }).unwrap();
    let rr = reroot(&old, "right_foot", [0.05, -0.06], &Default::default()).unwrap();
    let new = &rr.model;
    let shapes = report.geometry.rerooted(&rr.old_body, &rr.new_x_old);
    assert_eq!(shapes.shapes.len(), report.geometry.shapes.len(), "every shape is on a kept body");
    let q: Vec<f64> = (0..new.nv()).map(|k| 0.3 * ((k as f64) * 1.7).sin()).collect();
    let mut dn = Data::new(new);
    forward_kinematics(new, &mut dn, &q).unwrap();
    let torso = new.body_id("torso").unwrap();
    let xw = rr.new_x_old[torso].inverse().compose(&dn.x_world()[torso]);
    let pos = xw.inv_apply_point([0.0, 0.0]);
    // the URDF's floating joint has an origin: the base x, y, theta move the torso from there
    let mut d_old = Data::new(&old);
    forward_kinematics(&old, &mut d_old, &vec![0.0; old.nv()]).unwrap();
    let t_old = old.body_id("torso").unwrap();
    let (o, a0) = (d_old.x_world()[t_old].inv_apply_point([0.0, 0.0]), d_old.x_world()[t_old].angle());
    let mut q_old = vec![0.0; old.nv()];
    q_old[..3].copy_from_slice(&[pos[0] - o[0], pos[1] - o[1], xw.angle() - a0]);
    for (k, j) in rr.joints.iter().enumerate() {
        if let JointOrigin::Joint { old: o, sign } = *j {
            q_old[o] = sign * q[k];
        }
    }
    forward_kinematics(&old, &mut d_old, &q_old).unwrap();
    for (a, b) in report.geometry.shapes.iter().zip(&shapes.shapes) {
        assert_eq!(a.link, b.link);
        let (pa, pb) = (a.world_pose(&d_old), b.world_pose(&dn));
        let d = (pa.translation - pb.translation).length();
        let angle = (pa.rotation.angle() - pb.rotation.angle()).sin().abs();
        assert!(d < 1e-12 && angle < 1e-12, "{}: {d:e} {angle:e}", a.link);
    }
    // standing upright on the sole point: the stance foot is excluded, the other sole is level
    // with it (q = 0: both soles at the support's height)
    let mut d0 = Data::new(new);
    forward_kinematics(new, &mut d0, &vec![0.0; new.nv()]).unwrap();
    let contact = shapes.for_contact(new, 0.0);
    let ground = Ground { height: 0.0 };
    let (k, dist) = geometry::nearest_to_ground(&contact, &d0, &ground, &[1]).unwrap();
    assert_eq!(contact.shapes[k].link, "left_foot");
    assert!(dist.abs() < 1e-9, "{dist}");
    let (k, _) = geometry::nearest_to_ground(&contact, &d0, &ground, &[]).unwrap();
    assert!(contact.shapes[k].link.ends_with("_foot"));
}

/// The skeleton of the triple pendulum: its lowest point is the lowest joint or point mass, at
/// any configuration; `for_contact` keeps collision shapes over visual ones.
#[test]
fn skeleton_lowest_point_is_the_lowest_joint_or_mass() {
    use planar::multibody::models::triple_pendulum;
    let m = triple_pendulum();
    let sk = geometry::skeleton(&m, 0.0);
    let mut d = Data::new(&m);
    for case in 0..20 {
        let q: Vec<f64> = (0..3).map(|k| 2.5 * ((case * 3 + k) as f64 * 0.913).sin()).collect();
        forward_kinematics(&m, &mut d, &q).unwrap();
        let mut lowest = f64::INFINITY;
        for i in 1..m.nb() {
            let o = d.x_world()[i].inv_apply_point([0.0, 0.0]);
            let c = d.x_world()[i].inv_apply_point(m.inertias()[i].com());
            if i >= 2 {
                lowest = lowest.min(o[1]);
            }
            lowest = lowest.min(c[1]);
        }
        let (_, dist) = geometry::nearest_to_ground(&sk, &d, &Ground { height: 0.0 }, &[1]).unwrap();
        // body 1's point mass is the joint origin of body 2, so skipping body 1 loses nothing
        assert!((dist - lowest).abs() < 1e-12, "case {case}: {dist} vs {lowest}");
    }
    let (m, report) = biped();
    let c = report.geometry.for_contact(&m, 0.0);
    assert!(c.shapes.iter().all(
        |s| s.source != "visual" || !c.shapes.iter().any(|o| o.link == s.link && o.source == "collision")
    ));
    assert!(c.shapes.iter().any(|s| s.source == "collision"));
}

/// The bounding-box bottom of `nearest_to_ground` is parry's signed contact distance to the
/// ground half-space, shape by shape, above and below the ground and at tilted poses.
#[test]
fn nearest_to_ground_equals_parry_contact_distance() {
    let (m, report) = biped();
    let mut d = Data::new(&m);
    for case in 0..12 {
        let q: Vec<f64> = (0..m.nv()).map(|k| 0.6 * ((case * 5 + k) as f64 * 0.77).sin()).collect();
        forward_kinematics(&m, &mut d, &q).unwrap();
        let ground = Ground { height: 0.3 * (case as f64 * 0.5).cos() };
        let contacts = ground_contacts(&report.geometry, &d, &ground, 10.0);
        assert_eq!(contacts.len(), report.geometry.shapes.len());
        let parry_min = contacts.iter().map(|c| c.distance).fold(f64::INFINITY, f64::min);
        let (k, dist) = geometry::nearest_to_ground(&report.geometry, &d, &ground, &[]).unwrap();
        assert!((dist - parry_min).abs() < 1e-9, "case {case}: {dist} vs {parry_min}");
        let c = contacts.iter().find(|c| (c.distance - dist).abs() < 1e-9).unwrap();
        assert_eq!(c.link, report.geometry.shapes[k].link);
    }
}

fn mesh_shapes(density: Option<f64>) -> (planar::multibody::Model, urdf::Report) {
    let p = format!("{}/tests/data/mesh_shapes.urdf", env!("CARGO_MANIFEST_DIR"));
    urdf::load(&p, &LoadOptions { density, ..LoadOptions::default() }).unwrap()
}

/// World bounding box `[xmin, ymin, xmax, ymax]` of a link's only shape at q = 0.
fn aabb_of(m: &planar::multibody::Model, report: &urdf::Report, link: &str) -> [f64; 4] {
    let shapes: Vec<_> = report.geometry.shapes.iter().filter(|s| s.link == link).collect();
    assert_eq!(shapes.len(), 1, "{link}");
    let mut d = Data::new(m);
    forward_kinematics(m, &mut d, &vec![0.0; m.nv()]).unwrap();
    let b = shapes[0].shape.compute_aabb(&shapes[0].world_pose(&d));
    [b.mins.x, b.mins.y, b.maxs.x, b.maxs.y]
}

fn close4(a: [f64; 4], b: [f64; 4], tol: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() < tol)
}

#[test]
fn obj_mesh_cylinder_along_the_normal_rolled_box_and_visual_fallback() {
    let (m, report) = mesh_shapes(None);
    let kind = |link: &str| report.geometry.shapes.iter().find(|s| s.link == link).map(|s| s.kind.name());
    // the OBJ prism (scale 2, 3, 0.5; placed at x = 0.1, z = 0.2, its y offset is off the plane)
    // seen along -y: the triangle (0.1, 0.2), (2.1, 0.2), (0.1, 0.7)
    assert_eq!(kind("obj_link"), Some("convex hull"));
    assert!(close4(aabb_of(&m, &report, "obj_link"), [0.1, 0.2, 2.1, 0.7], 1e-12));
    let obj = report.geometry.shapes.iter().find(|s| s.link == "obj_link").unwrap();
    assert!((obj.shape.mass_properties(1.0).mass() - 0.5).abs() < 1e-12, "area of the triangle");
    // a cylinder whose axis is along the normal: a disc of its radius at its centre (1, 0)
    assert_eq!(kind("disc_link"), Some("disc"));
    assert!(close4(aabb_of(&m, &report, "disc_link"), [0.95, -0.05, 1.05, 0.05], 1e-12));
    // a cube of 0.2 rolled by 45 degrees about x: no edge along the normal, the hull of its
    // corners, 0.2 wide and 0.2 sqrt(2) high
    assert_eq!(kind("hull_link"), Some("convex hull"));
    let h = 0.1 * std::f64::consts::SQRT_2;
    assert!(close4(aabb_of(&m, &report, "hull_link"), [-0.6, -h, -0.4, h], 1e-12));
    // collision shapes win over visual ones; a link with only a visual shape uses it
    assert_eq!(report.geometry.shapes.iter().filter(|s| s.link == "disc_link").count(), 1);
    let vis = report.geometry.shapes.iter().find(|s| s.link == "visual_link").unwrap();
    assert_eq!((vis.kind.name(), vis.source), ("disc", "visual"));
    assert!(close4(aabb_of(&m, &report, "visual_link"), [-0.1, -1.1, 0.1, -0.9], 1e-12));
    // a missing mesh and an empty COLLADA document: skipped, each with a warning naming the link
    assert_eq!(kind("missing_link"), None);
    assert_eq!(kind("dae_link"), None);
    assert!(report.warnings.iter().any(|w| w.contains("`missing_link`") && w.contains("not found")));
    assert!(report.warnings.iter().any(|w| w.contains("`dae_link`") && w.contains("no vertices")));
    // dynamics does not need the shapes: one joint, the arm's mass only
    assert_eq!(m.nv(), 1);
    assert_eq!(m.total_mass(), 2.0);
}

#[test]
fn mass_properties_of_mesh_disc_and_hull_from_density() {
    let rho = 10.0;
    let (m, report) = mesh_shapes(Some(rho));
    let link = |name: &str| report.links.iter().find(|l| l.name == name).unwrap();
    // the triangle with legs 2 (x) and 0.5 (y): mass rho * 0.5, centroid at the mean of its
    // corners, inertia m (a^2 + b^2) / 18 about it
    let t = link("obj_link");
    let mt = rho * 0.5;
    assert_eq!(t.inertia_source, "geometry");
    assert!((t.mass - mt).abs() < 1e-12);
    assert!((t.com[0] - 2.3 / 3.0).abs() < 1e-12 && (t.com[1] - 1.1 / 3.0).abs() < 1e-12, "{:?}", t.com);
    assert!((t.i_com - mt * (4.0 + 0.25) / 18.0).abs() < 1e-12, "{}", t.i_com);
    // the disc: m = rho pi r^2, m r^2 / 2
    let d = link("disc_link");
    let md = rho * std::f64::consts::PI * 0.05 * 0.05;
    assert!((d.mass - md).abs() < 1e-12 && (d.i_com - md * 0.05 * 0.05 / 2.0).abs() < 1e-12);
    assert!((d.com[0] - 1.0).abs() < 1e-12 && d.com[1].abs() < 1e-12);
    // the rolled cube's silhouette: a 0.2 by 0.2 sqrt(2) rectangle
    let b = link("hull_link");
    let (w, h) = (0.2, 0.2 * std::f64::consts::SQRT_2);
    let mb = rho * w * h;
    assert!((b.mass - mb).abs() < 1e-12 && (b.i_com - mb * (w * w + h * h) / 12.0).abs() < 1e-12);
    // links without shapes keep no mass; the arm keeps its inertial
    assert_eq!((link("missing_link").mass, link("missing_link").inertia_source), (0.0, "none"));
    assert_eq!(link("arm").inertia_source, "inertial");
    // the welded links' masses are merged into the arm's body
    let mv = rho * std::f64::consts::PI * 0.1 * 0.1;
    assert!((m.total_mass() - (2.0 + mt + md + mb + mv)).abs() < 1e-12);
}
