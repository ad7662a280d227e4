//! Trust at the edges of the URDF loader: bounded input, every number checked, the oddities of
//! published robots, and linear-time loading of long chains. Each test pins one way a URDF
//! loader can fail (a stack overflow, a hang, a silently dropped value, a refused robot).

use planar::multibody::urdf::{self, JointRole, LoadOptions, PlaneChoice};
use planar::multibody::{Data, Error, center_of_mass, forward_kinematics};

fn load(text: &str, o: &LoadOptions) -> Result<(planar::multibody::Model, urdf::Report), Error> {
    urdf::load(text, o)
}

fn defaults() -> LoadOptions {
    LoadOptions::default()
}

/// A one-link pendulum swinging in the x-z plane with `extra` inside its link and `outside`
/// after the joint.
fn pendulum(extra: &str, outside: &str) -> String {
    format!(
        r#"<robot name="p"><link name="base"/>
<link name="arm"><inertial><origin xyz="0 0 -0.5"/><mass value="2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
{extra}
</link>
<joint name="j" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 -1 0"/><limit lower="-1" upper="1" effort="5" velocity="3"/></joint>
{outside}
</robot>"#
    )
}

fn limit_error(e: Error) -> (u64, String, u64, &'static str) {
    match e {
        Error::UrdfLimit { line, what, limit, option, .. } => (line, what, limit, option),
        other => panic!("{other:?}"),
    }
}

/// 12,000 nested unknown elements would overflow the stack of urdf-rs's recursive descent;
/// the flat depth scan refuses them before any parser, naming the line and the option.
#[test]
fn nesting_bomb_is_refused_before_any_parser() {
    let bomb = format!(
        "<robot name=\"r\"><link name=\"a\"/>\n{}{}</robot>",
        "<foo>".repeat(12_000),
        "</foo>".repeat(12_000)
    );
    let (line, what, limit, option) = limit_error(load(&bomb, &defaults()).unwrap_err());
    assert_eq!((line, limit), (2, urdf::DEFAULT_MAX_DEPTH as u64));
    assert!(what.contains("nesting depth") && option.contains("--max-depth"), "{what} {option}");
    let msg = load(&bomb, &defaults()).unwrap_err().to_string();
    assert!(msg.starts_with("<string>: line 2:") && msg.contains("raise it with --max-depth"), "{msg}");
    // 150 levels of an element the loader does not use: refused at the default cap of 100,
    // loaded with the cap raised (urdf-rs never sees the unused element)
    let deep = pendulum("", &format!("{}{}", "<x>".repeat(150), "</x>".repeat(150)));
    assert_eq!(limit_error(load(&deep, &defaults()).unwrap_err()).0, 6);
    let (m, _) = load(&deep, &LoadOptions { max_depth: 200, ..defaults() }).unwrap();
    assert_eq!(m.nv(), 1);
}

/// A text or a file over the size cap is refused with the line where reading stopped; the cap
/// can be raised.
#[test]
fn file_size_cap_for_text_and_files() {
    let text = pendulum("", &"<!-- padding -->\n".repeat(1000));
    let cap = 1000;
    let (line, what, limit, option) =
        limit_error(load(&text, &LoadOptions { max_file_size: cap, ..defaults() }).unwrap_err());
    let expected_line = 1 + text[..cap as usize].matches('\n').count() as u64;
    assert_eq!((line, limit), (expected_line, cap));
    assert!(what.contains("file size") && option.contains("--max-file-size"), "{what}");
    let dir = std::env::temp_dir().join(format!("planar-edges-size-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("big.urdf");
    std::fs::write(&file, &text).unwrap();
    let path = file.to_string_lossy().to_string();
    match urdf::load(&path, &LoadOptions { max_file_size: cap, ..defaults() }) {
        Err(Error::UrdfLimit { file: f, line, .. }) => assert_eq!((f, line), (path.clone(), expected_line)),
        other => panic!("{other:?}"),
    }
    assert_eq!(urdf::load(&path, &defaults()).unwrap().0.nv(), 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// An endless source is read through `take(cap + 1)`: `/dev/zero` and a FIFO whose writer never
/// stops are refused after the cap, instead of filling the memory.
#[cfg(unix)]
#[test]
fn endless_sources_are_refused_at_the_cap() {
    let o = LoadOptions { max_file_size: 1 << 16, ..defaults() };
    let (_, what, limit, _) = limit_error(urdf::load("/dev/zero", &o).unwrap_err());
    assert!(what.contains("file size") && limit == 1 << 16);
    // the default cap (64 MiB of zeros) is reached as well
    assert!(matches!(urdf::load("/dev/zero", &defaults()), Err(Error::UrdfLimit { .. })));
    let dir = std::env::temp_dir().join(format!("planar-edges-fifo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fifo = dir.join("endless.urdf");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if made.is_ok_and(|s| s.success()) {
        let target = fifo.clone();
        let writer = std::thread::spawn(move || {
            use std::io::Write;
            let mut f = std::fs::OpenOptions::new().write(true).open(&target).unwrap();
            let chunk = [b' '; 4096];
            // stops when the reader closes its end (a broken pipe)
            while f.write_all(&chunk).is_ok() {}
        });
        let e = urdf::load(&fifo.to_string_lossy(), &o).unwrap_err();
        assert!(matches!(e, Error::UrdfLimit { .. }), "{e}");
        writer.join().unwrap();
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A chain of `n` uniform 1 kg, 1 m rods along z, each on a continuous joint about -y.
fn chain_text(n: usize) -> String {
    let mut s = String::from("<robot name=\"chain\"><link name=\"world\"/>\n");
    for k in 0..n {
        let parent = if k == 0 { "world".to_string() } else { format!("l{}", k - 1) };
        let z = if k == 0 { 0.0 } else { 1.0 };
        s.push_str(&format!(
            "<link name=\"l{k}\"><inertial><origin xyz=\"0 0 0.5\"/><mass value=\"1\"/>\
             <inertia ixx=\"0.0833\" ixy=\"0\" ixz=\"0\" iyy=\"0.0833\" iyz=\"0\" izz=\"0\"/></inertial></link>\n\
             <joint name=\"j{k}\" type=\"continuous\"><parent link=\"{parent}\"/><child link=\"l{k}\"/>\
             <origin xyz=\"0 0 {z}\"/><axis xyz=\"0 -1 0\"/></joint>\n"
        ));
    }
    s.push_str("</robot>");
    s
}

/// Chains of 3,000 and 10,000 links load and build (a singularity test against H's diagonal would
/// refuse them, a dense H would make the build cubic); the upright chain's centre of mass is at half
/// its height.
#[test]
fn long_urdf_chains_load_and_build() {
    for n in [3000, 10_000] {
        let (m, report) = load(&chain_text(n), &defaults()).unwrap();
        assert_eq!(m.nv(), n);
        assert_eq!(report.plane.name, "xz");
        assert!((m.total_mass() - n as f64).abs() < 1e-9 * n as f64);
        let c = center_of_mass(&m, &mut Data::new(&m), &vec![0.0; n]).unwrap();
        assert!(c[0].abs() < 1e-9 && (c[1] - n as f64 / 2.0).abs() < 1e-9 * n as f64, "{c:?}");
    }
}

/// Materials play no role in dynamics: an empty `<texture/>`, a material without a name or a
/// `<safety_controller>` without its required attribute do not stop the loader, and the line
/// numbers of later errors are those of the file.
#[test]
fn harmless_oddities_are_accepted() {
    let visual = r#"<visual><geometry><sphere radius="0.1"/></geometry>
  <material name="skin"><texture /></material></visual>
<visual><geometry><sphere radius="0.05"/></geometry><material><color rgba="1 0 0"/></material></visual>"#;
    let outside = r#"<material name="top"><texture/></material><transmission name="t"><joint/></transmission>
<gazebo reference="arm"><mu1>0.5</mu1></gazebo>"#;
    let text = pendulum(visual, outside).replace(
        r#"<limit lower="-1" upper="1" effort="5" velocity="3"/>"#,
        r#"<limit lower="-1" upper="1" effort="5" velocity="3"/><safety_controller soft_lower_limit="0"/><calibration/>"#,
    );
    let (m, report) = load(&text, &defaults()).unwrap();
    assert_eq!(m.nv(), 1);
    assert_eq!(report.geometry.shapes.len(), 2);
    // an error after the cut-out elements names its own line (7: the joint's <axis>)
    let bad = text.replace(r#"<axis xyz="0 -1 0"/>"#, "<axis/>");
    match load(&bad, &defaults()) {
        Err(Error::UrdfJoint { joint, reason, .. }) => {
            assert_eq!(joint, "j");
            assert!(reason.contains("line 7") && reason.contains("<axis> without xyz"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

/// What urdf-rs would report as a missing field without a place is caught first, with the
/// element and the line; an XML error shows its line too.
#[test]
fn xml_layer_errors_name_element_and_line() {
    let cases = [
        (pendulum("<visual><origin xyz=\"0 0 0\"/></visual>", ""), "arm", "no <geometry> element", 3),
        (pendulum("<collision><geometry><mesh/></geometry></collision>", ""), "arm", "no filename", 3),
        (
            pendulum("<visual><geometry><cone radius=\"1\"/></geometry></visual>", ""),
            "arm",
            "unknown shape <cone>",
            3,
        ),
        (
            pendulum("<collision><geometry><cylinder radius=\"0.1\"/></geometry></collision>", ""),
            "arm",
            "no length",
            3,
        ),
    ];
    for (text, link, needle, line) in cases {
        match load(&text, &defaults()) {
            Err(Error::UrdfLink { link: l, reason, .. }) => {
                assert_eq!(l, link);
                assert!(reason.contains(needle) && reason.contains(&format!("line {line}")), "{reason}");
            }
            other => panic!("{needle}: {other:?}"),
        }
    }
    let text = pendulum("", "").replace("<mass value=\"2\"/>", "<mass value=\"2\"/><mass value=\"3\"/>");
    let e = load(&text, &defaults()).unwrap_err().to_string();
    assert!(e.contains("a second <mass>") && e.contains("line 2"), "{e}");
    match load("<robot name=\"x\">\n<link name=\"a\">\n</robot>", &defaults()) {
        Err(Error::UrdfSyntax { reason, .. }) => assert!(reason.contains("line 3"), "{reason}"),
        other => panic!("{other:?}"),
    }
}

/// NaN, infinite or negative shape sizes are errors naming the link, the element and the
/// line; a zero size is a warning naming the link (the shape has no area and is skipped); a
/// negative mesh scale mirrors the mesh and is kept.
#[test]
fn shape_sizes_are_checked() {
    let shape = |g: &str| pendulum(&format!("<collision><geometry>{g}</geometry></collision>"), "");
    for (g, needle) in [
        (r#"<box size="0.1 nan 0.1"/>"#, "<box size=\"0.1 nan 0.1\">: non-finite"),
        (r#"<box size="0.1 -0.2 0.1"/>"#, "negative size -0.2"),
        (r#"<cylinder radius="-0.1" length="1"/>"#, "negative radius -0.1"),
        (r#"<sphere radius="inf"/>"#, "non-finite radius"),
        (r#"<capsule radius="0.1" length="nan"/>"#, "non-finite length"),
        (r#"<mesh filename="m.stl" scale="1 inf 1"/>"#, "<mesh scale=\"1 inf 1\">: non-finite"),
    ] {
        match load(&shape(g), &defaults()) {
            Err(Error::UrdfLink { link, reason, .. }) => {
                assert_eq!(link, "arm");
                assert!(reason.contains(needle) && reason.contains("line 3"), "{g}: {reason}");
            }
            other => panic!("{g}: {other:?}"),
        }
    }
    for g in
        [r#"<sphere radius="0"/>"#, r#"<box size="0.1 0 0.1"/>"#, r#"<cylinder radius="0.1" length="0"/>"#]
    {
        let (_, report) = load(&shape(g), &defaults()).unwrap();
        assert!(report.geometry.shapes.is_empty(), "{g}");
        assert!(
            report
                .warnings
                .iter()
                .any(|w| w.contains("link `arm`") && w.contains("zero size") && w.contains("line 3")),
            "{g}: {:?}",
            report.warnings
        );
    }
    let (_, report) = load(&shape(r#"<mesh filename="nowhere.stl" scale="1 -1 1"/>"#), &defaults()).unwrap();
    assert!(report.warnings.iter().any(|w| w.contains("not found")));
}

/// Every option is checked by the loader itself: density, tolerance, gravity, caps, locks.
#[test]
fn options_are_validated() {
    let text = pendulum("", "");
    let option = |o: LoadOptions| match load(&text, &o) {
        Err(Error::InvalidOption { option, reason }) => (option, reason),
        other => panic!("{other:?}"),
    };
    for d in [f64::NAN, 0.0, -1.0, f64::INFINITY] {
        assert_eq!(option(LoadOptions { density: Some(d), ..defaults() }).0, "density");
    }
    for t in [0.0, -1e-3, 0.5, f64::NAN] {
        assert_eq!(option(LoadOptions { tolerance: t, ..defaults() }).0, "tolerance");
    }
    assert_eq!(option(LoadOptions { gravity: [0.0, f64::NAN, -9.81], ..defaults() }).0, "gravity");
    assert_eq!(option(LoadOptions { max_depth: 0, ..defaults() }).0, "max_depth");
    assert_eq!(option(LoadOptions { max_file_size: 0, ..defaults() }).0, "max_file_size");
    assert_eq!(option(LoadOptions { max_mesh_size: 0, ..defaults() }).0, "max_mesh_size");
    assert_eq!(
        option(LoadOptions { plane: PlaneChoice::Normal([f64::NAN, 0.0, 1.0]), ..defaults() }).0,
        "plane"
    );
    assert_eq!(option(LoadOptions { locks: vec![("j".into(), f64::INFINITY)], ..defaults() }).0, "locks");
    let (o, reason) = option(LoadOptions { locks: vec![("j".into(), 0.0), ("j".into(), 0.3)], ..defaults() });
    assert_eq!(o, "locks");
    assert!(reason.contains("`j` is locked twice"), "{reason}");
    // a lock outside the joint's position limits [-1, 1]
    match load(&text, &LoadOptions { locks: vec![("j".into(), 1.5)], ..defaults() }) {
        Err(Error::UrdfJoint { joint, reason, .. }) => {
            assert_eq!(joint, "j");
            assert!(reason.contains("outside its position limits [-1, 1]"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    let (m, _) = load(&text, &LoadOptions { locks: vec![("j".into(), 1.0)], ..defaults() }).unwrap();
    assert_eq!(m.nv(), 0);
}

/// The mesh path `package:///pkg/rest` (an empty package name) is found like `package://pkg/rest`.
#[test]
fn package_with_three_slashes_is_resolved() {
    let dir = std::env::temp_dir().join(format!("planar-edges-pkg-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("robots/my_robot/meshes")).unwrap();
    std::fs::create_dir_all(dir.join("robots/my_robot/urdf")).unwrap();
    std::fs::write(dir.join("robots/my_robot/meshes/tri.obj"), "v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 3\n")
        .unwrap();
    let text = pendulum(
        r#"<collision><geometry><mesh filename="package:///example-data/robots/my_robot/meshes/tri.obj"/></geometry></collision>"#,
        "",
    );
    let file = dir.join("robots/my_robot/urdf/r.urdf");
    std::fs::write(&file, text).unwrap();
    let (_, report) = urdf::load(&file.to_string_lossy(), &defaults()).unwrap();
    assert_eq!(report.geometry.shapes.len(), 1, "{:?}", report.warnings);
    assert_eq!(report.geometry.shapes[0].kind.name(), "convex hull");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A COLLADA mesh (written by hand: centimetres, a translated node) is read with its unit and
/// node transform: the wedge seen along y is the triangle (0.2, 0.1), (1.2, 0.1), (0.2, 0.6).
#[test]
fn collada_mesh_is_read_with_unit_and_node_transform() {
    let dae = format!("{}/tests/data/meshes/wedge.dae", env!("CARGO_MANIFEST_DIR"));
    let text =
        pendulum(&format!(r#"<collision><geometry><mesh filename="{dae}"/></geometry></collision>"#), "");
    let (m, report) = load(&text, &LoadOptions { density: None, ..defaults() }).unwrap();
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    let s = &report.geometry.shapes[0];
    assert_eq!(s.kind.name(), "convex hull");
    assert!((s.shape.mass_properties(1.0).mass() - 0.25).abs() < 1e-6, "area of the triangle");
    let mut d = Data::new(&m);
    forward_kinematics(&m, &mut d, &[0.0]).unwrap();
    let b = s.shape.compute_aabb(&s.world_pose(&d));
    for (got, want) in [b.mins.x, b.mins.y, b.maxs.x, b.maxs.y].into_iter().zip([0.2, 0.1, 1.2, 0.6]) {
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
    }
    // over the mesh size cap: skipped with a warning naming the link, the file, its size and the cap
    let (_, report) = load(&text, &LoadOptions { max_mesh_size: 100, ..defaults() }).unwrap();
    assert!(report.geometry.shapes.is_empty());
    let size = std::fs::metadata(&dae).unwrap().len();
    assert!(
        report.warnings.iter().any(|w| w.contains("link `arm`")
            && w.contains("wedge.dae")
            && w.contains(&format!("{size} bytes"))
            && w.contains("cap of 100 bytes")),
        "{:?}",
        report.warnings
    );
}

/// A slightly indefinite inertia tensor (as a 1e-6 kg antenna in a published robot): an error
/// that names `repair_inertia`; with it, the nearest positive semi-definite tensor and a warning;
/// a tensor far from any physical body stays an error.
#[test]
fn indefinite_inertia_is_repaired_on_request() {
    // xy block [[0.01, 0.013], [0.013, 0.01]]: eigenvalues 0.023 along (1, 1) and -0.003 along
    // (1, -1); clipped: 0.023 (1, 1)(1, 1)^T / 2, so iyy becomes 0.0115
    let text = |ixy: f64| {
        format!(
            r#"<robot name="a"><link name="base"/>
<link name="antenna"><inertial><mass value="1"/><inertia ixx="0.01" ixy="{ixy}" ixz="0" iyy="0.01" iyz="0" izz="0.02"/></inertial></link>
<joint name="j" type="continuous"><parent link="base"/><child link="antenna"/><axis xyz="0 -1 0"/></joint></robot>"#
        )
    };
    let e = load(&text(0.013), &defaults()).unwrap_err();
    match &e {
        Error::UrdfLink { link, reason, .. } => {
            assert_eq!(link, "antenna");
            assert!(
                reason.contains("not positive semi-definite") && reason.contains("--repair-inertia"),
                "{reason}"
            );
        }
        other => panic!("{other:?}"),
    }
    let (m, report) = load(&text(0.013), &LoadOptions { repair_inertia: true, ..defaults() }).unwrap();
    assert!((m.inertias()[1].i_com() - 0.0115).abs() < 1e-15, "{}", m.inertias()[1].i_com());
    assert!(
        report.warnings.iter().any(|w| w.contains("link `antenna`") && w.contains("repaired")),
        "{:?}",
        report.warnings
    );
    // -0.04 against 0.06: more than half the largest moment, not a slip
    let e = load(&text(0.05), &LoadOptions { repair_inertia: true, ..defaults() }).unwrap_err().to_string();
    assert!(e.contains("too far from a physical body"), "{e}");
}

/// A robot whose hands are massless subtrees on several joints: one error lists them all with
/// the `--lock` arguments that weld them; `lock_massless` welds them (the same model as the
/// suggested locks), at 0 or at the nearest position limit.
#[test]
fn massless_subtrees_are_all_reported_and_welded_on_request() {
    let finger = |name: &str, parent: &str, limits: &str| {
        format!(
            r#"<link name="{name}_link"/>
<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{name}_link"/><origin xyz="0 0 0.1"/><axis xyz="0 -1 0"/>{limits}</joint>"#
        )
    };
    let outside = [
        finger("f1", "arm", r#"<limit lower="-1" upper="1" effort="1" velocity="1"/>"#),
        finger("f2", "f1_link", ""),
        finger("g1", "arm", r#"<limit lower="0.2" upper="1" effort="1" velocity="1"/>"#),
    ]
    .join("\n");
    let text = pendulum("", &outside)
        .replace(r#"type="revolute"><parent link="f2"#, r#"type="continuous"><parent link="f2"#);
    let e = load(&text, &defaults()).unwrap_err();
    match &e {
        Error::UrdfMasslessSubtrees { joints, .. } => {
            let names: Vec<&str> = joints.iter().map(|(j, _)| j.as_str()).collect();
            assert_eq!(names, ["f1", "f2", "g1"]);
            assert_eq!(joints[2].1, 0.2, "0 is outside g1's limits: its lower limit");
        }
        other => panic!("{other:?}"),
    }
    let msg = e.to_string();
    assert!(
        msg.contains("--lock f1=0 --lock f2=0 --lock g1=0.2") && msg.contains("--lock-massless"),
        "{msg}"
    );
    let (a, ra) = load(&text, &LoadOptions { lock_massless: true, ..defaults() }).unwrap();
    assert_eq!(a.nv(), 1);
    assert!(ra.warnings.iter().any(|w| w.contains("f1, f2, g1")), "{:?}", ra.warnings);
    let locks = vec![("f1".into(), 0.0), ("f2".into(), 0.0), ("g1".into(), 0.2)];
    let (b, rb) = load(&text, &LoadOptions { locks, ..defaults() }).unwrap();
    assert_eq!((a.nv(), a.total_mass(), a.frames().len()), (b.nv(), b.total_mass(), b.frames().len()));
    let role = |r: &urdf::Report, j: &str| r.joints.iter().find(|x| x.name == j).unwrap().role.clone();
    assert_eq!(role(&ra, "g1"), JointRole::Locked { value: 0.2, nonplanar: false });
    assert_eq!(role(&ra, "g1"), role(&rb, "g1"));
}

/// A humanoid-like tree with more yaw joints (axes along gravity) than pitch joints: detection
/// takes the sagittal plane of the pitch joints (locking the yaws) rather than the horizontal
/// x-y plane without gravity, and a robot whose every axis is vertical needs an
/// explicit plane.
#[test]
fn auto_plane_keeps_gravity() {
    let joint = |name: &str, parent: &str, child: &str, axis: &str, z: f64| {
        format!(
            r#"<link name="{child}"><inertial><origin xyz="0 0 -0.2"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
<joint name="{name}" type="continuous"><parent link="{parent}"/><child link="{child}"/><origin xyz="0 0 {z}"/><axis xyz="{axis}"/></joint>"#
        )
    };
    let mut text = String::from(
        r#"<robot name="h"><link name="pelvis"><inertial><mass value="10"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>"#,
    );
    for side in ["l", "r"] {
        text += &joint(&format!("{side}_hip_yaw"), "pelvis", &format!("{side}_yaw"), "0 0 1", -0.1);
        text += &joint(
            &format!("{side}_hip_pitch"),
            &format!("{side}_yaw"),
            &format!("{side}_thigh"),
            "0 1 0",
            -0.05,
        );
        text += &joint(
            &format!("{side}_ankle_yaw"),
            &format!("{side}_thigh"),
            &format!("{side}_foot"),
            "0 0 1",
            -0.4,
        );
    }
    text += &joint("neck_yaw", "pelvis", "head", "0 0 1", 0.5);
    text += "</robot>";
    let (m, r) = load(&text, &LoadOptions { lock_nonplanar: true, ..defaults() }).unwrap();
    assert_eq!((r.plane.name.as_str(), r.plane.detected), ("xz", true));
    assert_eq!(m.gravity(), [0.0, -9.81]);
    assert_eq!(m.nv(), 2, "the two hip pitch joints");
    // every axis vertical: an error that asks for the plane; forced, the warning says where
    // gravity went
    let flat = text.replace("0 1 0", "0 0 1");
    match load(&flat, &LoadOptions { lock_nonplanar: true, ..defaults() }) {
        Err(Error::UrdfTree { reason, .. }) => assert!(reason.contains("--plane"), "{reason}"),
        other => panic!("{other:?}"),
    }
    let (m, r) = load(&flat, &LoadOptions { plane: PlaneChoice::Xy, ..defaults() }).unwrap();
    assert_eq!((m.nv(), m.gravity()), (7, [0.0, 0.0]));
    assert!(r.warnings.iter().any(|w| w.contains("no gravity")));
}

/// The scenario keys of the new loader options reach the loader and are checked.
#[test]
fn scenario_reduction_keys() {
    use planar::scenario::{Scenario, ScenarioError};
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/triple_pendulum_pos_y.urdf");
    let key = |reduction: &str| match Scenario::from_str_named(
        &format!("[robot]\nurdf = \"{urdf}\"\nsupport = \"q1\"\nreduction = {{ {reduction} }}\n"),
        "t.toml",
    ) {
        Err(ScenarioError::Invalid { key, .. }) => key,
        Ok(_) => "ok".into(),
        Err(e) => panic!("{e:?}"),
    };
    assert_eq!(key("max_file_size = 0"), "robot.reduction.max_file_size");
    assert_eq!(key("max_depth = 0"), "robot.reduction.max_depth");
    assert_eq!(key("tolerance = 0.5"), "robot.reduction.tolerance");
    // a depth cap below the file's nesting: the loader's error, under robot.urdf
    assert_eq!(key("max_depth = 2"), "robot.urdf");
    assert_eq!(key("max_file_size = 100"), "robot.urdf");
    assert_ne!(
        key(
            "max_depth = 50, max_file_size = 1000000, max_mesh_size = 1000, repair_inertia = true, lock_massless = true"
        ),
        "robot.reduction"
    );
}
