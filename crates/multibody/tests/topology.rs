//! The model's topology, decided once at build, and the builder's edits of an existing model:
//! each against its definition (the parent array, the joints, the dynamics it implies).

mod common;

use planar_multibody::*;

/// The ancestor relation by walking the parents, the definition `Model::is_ancestor` may take a
/// short cut from.
fn walks_to(model: &Model, a: usize, b: usize) -> bool {
    let mut j = b;
    while j > a {
        j = model.parent(j);
    }
    j == a
}

#[test]
fn topology_of_chains_and_trees() {
    let chain = models::triple_pendulum();
    let t = chain.topology();
    assert!(t.is_chain() && t.is_unrotated_revolute());
    assert_eq!(t.signs(), [1.0, 1.0, 1.0]);
    assert_eq!((t.depth(0), t.depth(3), t.max_depth()), (0, 3, 3));
    assert_eq!(t.subtree(1), Some(1..4));
    assert_eq!(t.subtree(3), Some(3..4));
    // the biped: a tree numbered depth first (each subtree a range)
    let biped = models::sagittal_biped();
    let t = biped.topology();
    assert!(!t.is_chain());
    for i in 0..biped.nb() {
        let r = t.subtree(i).expect("depth-first numbering");
        for b in 0..biped.nb() {
            assert_eq!(r.contains(&b), walks_to(&biped, i, b), "{i} {b}");
        }
        let depth = (0..)
            .scan(i, |j, _| {
                (*j != 0).then(|| {
                    *j = biped.parent(*j);
                })
            })
            .count();
        assert_eq!(t.depth(i), depth, "depth of {i}");
    }
    // a tree numbered breadth first: body 1's subtree {1, 3} is not a range
    let mut b = ModelBuilder::new();
    let m = Inertia::point_mass(1.0, [0.0, 0.3]);
    b.add_body("a", "world", JointSpec::revolute("ja"), m).unwrap();
    b.add_body("b", "world", JointSpec::prismatic("jb", [1.0, 0.0]), m).unwrap();
    b.add_body("c", "a", JointSpec::revolute_cw("jc").at_pose(0.0, 0.3, 0.2), m).unwrap();
    let bf = b.build().unwrap();
    let t = bf.topology();
    assert_eq!(t.subtree(1), None);
    assert_eq!(t.subtree(2), Some(2..3));
    assert_eq!(t.signs(), [1.0, 0.0, -1.0]);
    assert!(!t.is_unrotated_revolute());
    for a in 0..bf.nb() {
        for c in 0..bf.nb() {
            assert_eq!(bf.is_ancestor(a, c), walks_to(&bf, a, c), "{a} {c}");
        }
    }
    assert_eq!(bf.subtree_mass(1), 2.0);
}

#[test]
fn a_model_built_again_is_the_same_model() {
    for model in [models::triple_pendulum(), models::sagittal_biped(), common::random_tree(7, 9)] {
        let again = ModelBuilder::from_model(&model).build().unwrap();
        assert_eq!(format!("{model:?}"), format!("{again:?}"));
    }
}

#[test]
fn edits_are_checked_like_additions() {
    let model = models::triple_pendulum();
    let mut b = ModelBuilder::from_model(&model);
    let e = b.update_joint_limits("q2", |l| (l.lower, l.upper) = (1.0, -1.0)).unwrap_err();
    assert!(e.to_string().contains("q2") && e.to_string().contains("above"), "{e}");
    assert!(matches!(b.set_joint_limits("nope", JointLimits::default()), Err(Error::UnknownName { .. })));
    let e = b.set_inertia("link2", Inertia { m: -1.0, h: [0.0, 0.0], i_o: 1.0 }).unwrap_err();
    assert!(e.to_string().contains("link2"), "{e}");
    // a frame (here the welded tip) is not a body whose inertia can be set
    assert!(matches!(b.set_inertia("tip", Inertia::ZERO), Err(Error::UnknownName { .. })));
    assert!(b.scale_lengths(0.0).is_err() && b.scale_lengths(Real::NAN).is_err());
    // the edits that passed leave a valid model: the limits of q2 unchanged
    let m = b.build().unwrap();
    assert_eq!(m.limits()[2], model.limits()[2]);
}

#[test]
fn scaled_lengths_scale_the_inertia_matrix() {
    // every joint revolute: with the masses kept, lengths times s give H times s^2
    let model = models::triple_pendulum();
    let s = 1.7;
    let mut b = ModelBuilder::from_model(&model);
    b.scale_lengths(s).unwrap();
    let scaled = b.build().unwrap();
    let q = [0.3, -0.4, 0.9];
    let h = crba(&model, &mut Data::new(&model), &q).unwrap().clone();
    let hs = crba(&scaled, &mut Data::new(&scaled), &q).unwrap().clone();
    assert!((hs - h * (s * s)).amax() < 1e-12);
}

#[test]
fn a_base_joint_under_the_whole_robot() {
    // a prismatic carriage along x under the triple pendulum: the old joints keep their
    // dynamics (the lower-right block of H is the old H), and the carriage's row is the
    // horizontal momentum of each joint's unit rate
    let model = models::triple_pendulum();
    let mut b = ModelBuilder::from_model(&model);
    b.insert_base_joint("cart", JointSpec::prismatic("x", [1.0, 0.0])).unwrap();
    let aug = b.build().unwrap();
    assert_eq!(aug.nv(), 4);
    assert_eq!(aug.joint_names_in_order(), ["x", "q1", "q2", "q3"]);
    assert_eq!(aug.parents(), [0, 0, 1, 2, 3]);
    assert_eq!(aug.frames()[aug.frame_id("tip").unwrap()].body, 4);
    let q = [0.25, 0.3, -0.4, 0.9];
    let h = crba(&model, &mut Data::new(&model), &q[1..]).unwrap().clone();
    let mut data = Data::new(&aug);
    let ha = crba(&aug, &mut data, &q).unwrap().clone();
    assert!((ha.view((1, 1), (3, 3)) - &h).amax() < 1e-14);
    assert!((ha[(0, 0)] - model.total_mass()).abs() < 1e-14);
    for j in 0..3 {
        let mut qd = [0.0; 4];
        qd[j + 1] = 1.0;
        let p = momentum(&aug, &mut Data::new(&aug), &q, &qd).unwrap();
        assert!((ha[(0, j + 1)] - p.fx).abs() < 1e-14, "joint {j}");
    }
    // names stay unique
    let mut b = ModelBuilder::from_model(&aug);
    assert!(matches!(
        b.insert_base_joint("cart", JointSpec::revolute("r")),
        Err(Error::DuplicateName { .. })
    ));
    assert!(matches!(b.insert_base_joint("c2", JointSpec::revolute("q1")), Err(Error::DuplicateName { .. })));
}
