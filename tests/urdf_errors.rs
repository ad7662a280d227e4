//! Every malformed URDF gives its own typed error naming the link or joint, and no panic.

use planar::multibody::Error;
use planar::multibody::urdf::{self, LoadOptions};

fn load(name: &str) -> Result<(), Error> {
    let p = format!("{}/tests/data/malformed/{name}", env!("CARGO_MANIFEST_DIR"));
    urdf::load(&p, &LoadOptions::default()).map(|_| ())
}

#[test]
fn malformed_xml() {
    match load("bad_xml.urdf") {
        Err(Error::UrdfSyntax { file, reason }) => {
            assert!(file.ends_with("bad_xml.urdf"));
            assert!(reason.contains("XML"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn bad_number_names_the_joint() {
    match load("bad_number.urdf") {
        Err(Error::UrdfJoint { joint, reason, .. }) => {
            assert_eq!(joint, "j1");
            assert!(reason.contains("one"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn missing_parent_link() {
    match load("missing_parent.urdf") {
        Err(Error::UrdfJoint { joint, reason, .. }) => {
            assert_eq!(joint, "j1");
            assert!(reason.contains("parent link `nowhere` does not exist"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn missing_child_element() {
    match load("missing_child.urdf") {
        Err(Error::UrdfJoint { joint, reason, .. }) => {
            assert_eq!(joint, "j1");
            assert!(reason.contains("<child"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn missing_child_link() {
    match load("missing_child_link.urdf") {
        Err(Error::UrdfJoint { joint, reason, .. }) => {
            assert_eq!(joint, "j2");
            assert!(reason.contains("child link `finger` does not exist"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_link_outside_the_tree_is_a_second_root() {
    match load("two_roots.urdf") {
        Err(Error::UrdfTree { reason, .. }) => {
            assert!(reason.contains("several root links (base, stray)"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn link_with_two_parents() {
    match load("two_parents.urdf") {
        Err(Error::UrdfLink { link, reason, .. }) => {
            assert_eq!(link, "link2");
            assert!(
                reason.contains("two parents") && reason.contains("j2") && reason.contains("j3"),
                "{reason}"
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn cycle() {
    match load("cycle.urdf") {
        Err(Error::UrdfLink { link, reason, .. }) => {
            assert!(link == "link2" || link == "link3", "{link}");
            assert!(reason.contains("cycle"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn negative_mass() {
    match load("negative_mass.urdf") {
        Err(Error::UrdfLink { link, reason, .. }) => {
            assert_eq!(link, "link1");
            assert!(reason.contains("negative mass -1"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn non_finite_mass() {
    match load("nan_mass.urdf") {
        Err(Error::UrdfLink { link, reason, .. }) => {
            assert_eq!(link, "link1");
            assert!(reason.contains("non-finite mass"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn negative_inertia() {
    match load("negative_inertia.urdf") {
        Err(Error::UrdfLink { link, reason, .. }) => {
            assert_eq!(link, "link1");
            assert!(reason.contains("negative inertia iyy"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn non_finite_inertia() {
    match load("infinite_inertia.urdf") {
        Err(Error::UrdfLink { link, reason, .. }) => {
            assert_eq!(link, "link1");
            assert!(reason.contains("non-finite inertia iyy"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn inertia_not_positive_semidefinite() {
    // ixx = iyy = izz = 0.01 with ixy = 0.05: eigenvalues 0.01 +- 0.05 -> one is -0.04
    match load("not_psd.urdf") {
        Err(Error::UrdfLink { link, reason, .. }) => {
            assert_eq!(link, "link1");
            assert!(reason.contains("not positive semi-definite"), "{reason}");
            assert!(reason.contains("-4.0000e-2"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn zero_length_axis() {
    match load("zero_axis.urdf") {
        Err(Error::UrdfJoint { joint, reason, .. }) => {
            assert_eq!(joint, "j1");
            assert!(reason.contains("zero-length axis"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn xacro_by_extension_and_by_content() {
    assert!(matches!(load("robot.urdf.xacro"), Err(Error::UrdfXacro { .. })));
    match load("xacro_in_urdf.urdf") {
        Err(Error::UrdfXacro { reason, .. }) => assert!(reason.contains("xacro:property"), "{reason}"),
        other => panic!("{other:?}"),
    }
    let e = load("robot.urdf.xacro").unwrap_err().to_string();
    assert!(e.contains("expand it first"), "{e}");
}

#[test]
fn duplicate_link() {
    match load("duplicate_link.urdf") {
        Err(Error::UrdfLink { link, reason, .. }) => {
            assert_eq!(link, "link1");
            assert!(reason.contains("defined twice"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn nonplanar_joint_is_named_and_locking_fixes_it() {
    match load("nonplanar.urdf") {
        Err(Error::NotPlanar { joint, reason }) => {
            assert_eq!(joint, "roll");
            assert!(reason.contains("not parallel"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    let p = format!("{}/tests/data/malformed/nonplanar.urdf", env!("CARGO_MANIFEST_DIR"));
    let opts = LoadOptions { lock_nonplanar: true, ..LoadOptions::default() };
    let (m, _) = urdf::load(&p, &opts).unwrap();
    assert_eq!(m.nv(), 1);
    assert!((m.total_mass() - 2.0).abs() < 1e-15);
    let opts = LoadOptions { locks: vec![("roll".into(), 0.3)], ..LoadOptions::default() };
    let (m, report) = urdf::load(&p, &opts).unwrap();
    assert_eq!(m.nv(), 1);
    assert!(
        report
            .joints
            .iter()
            .any(|j| j.name == "roll" && j.role == urdf::JointRole::Locked { value: 0.3, nonplanar: false })
    );
}

#[test]
fn unknown_lock_and_missing_file() {
    let p = format!("{}/tests/data/triple_pendulum_neg_y.urdf", env!("CARGO_MANIFEST_DIR"));
    let opts = LoadOptions { locks: vec![("elbow".into(), 0.0)], ..LoadOptions::default() };
    match urdf::load(&p, &opts) {
        Err(Error::UrdfJoint { joint, .. }) => assert_eq!(joint, "elbow"),
        other => panic!("{other:?}"),
    }
    assert!(matches!(urdf::load("/nonexistent/robot.urdf", &LoadOptions::default()), Err(Error::Io { .. })));
}

#[test]
fn limit_without_velocity() {
    let text = |version: &str| {
        format!(
            r#"<robot name="v" {version}><link name="base"/>
            <link name="l"><inertial><origin xyz="0 0 0.5"/><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
            <joint name="j" type="revolute"><parent link="base"/><child link="l"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="3"/></joint></robot>"#
        )
    };
    match urdf::load(&text(""), &LoadOptions::default()) {
        Err(Error::UrdfJoint { joint, reason, .. }) => {
            assert_eq!(joint, "j");
            assert!(reason.contains("velocity"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    // URDF 1.2: velocity is optional and unlimited
    let (m, _) = urdf::load(&text(r#"version="1.2""#), &LoadOptions::default()).unwrap();
    assert_eq!(m.limits()[1].effort, 3.0);
    assert!(m.limits()[1].velocity.is_infinite());
}
