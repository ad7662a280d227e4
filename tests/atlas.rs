//! `planar atlas`: rows against `planar balance` and an independent evaluation, the balanced
//! support angle, shards merged against the one-shot run (any thread count), spec errors with
//! their key and line, and the shipped spec.

use planar::atlas::spec::AtlasSpec;
use planar::balance::atlas::{AtlasWorkspace, Layout, Status};
use planar::balance::{Controller, Reference, Settings, TimeConstant};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn planar(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_planar")).args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("planar-atlas-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A small triple-pendulum atlas: a 5 x 4 grid, two designs of G and one of masses.
const SMALL: &str = r#"
name = "small"
[robot]
model = "triple-pendulum"
[sample]
kind = "grid"
[[sample.axis]]
joint = "q2"
lo = -1.5
hi = 2.0
count = 5
[[sample.axis]]
joint = "q3"
lo = -2.0
hi = 1.0
count = 4
[[design]]
name = "identity"
[[design]]
name = "q2 - q3"
g = [[1.0, 0.0], [-1.0, 1.0]]
[[design]]
name = "heavy tip"
mass_scale = [0.5, 1.0, 2.0]
"#;

fn small() -> AtlasSpec {
    AtlasSpec::parse(SMALL, "small.toml", Path::new("")).unwrap()
}

fn all_rows(spec: &AtlasSpec) -> Vec<f64> {
    planar::atlas::run_rows(&spec.atlas, 0..spec.atlas.len(), 1, &|_| {}).unwrap()
}

fn csv_list(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(",")
}

#[test]
fn rows_agree_with_planar_balance_at_the_same_state() {
    let spec = small();
    let lay = spec.atlas.layout();
    let rows = all_rows(&spec);
    let mut checked = 0;
    // designs 0 and 1 are the built-in triple pendulum with two G's: `planar balance` can run them
    for r in rows
        .chunks(lay.width())
        .filter(|r| r[Layout::DESIGN] < 2.0 && (r[Layout::POSE] as usize).is_multiple_of(3))
    {
        assert_eq!(Status::from_code(r[Layout::STATUS]), Some(Status::Ok));
        let q = csv_list(&r[Layout::Q..Layout::Q + 3]);
        let g = if r[Layout::DESIGN] == 0.0 { "1,0;0,1" } else { "1,0;-1,1" };
        let (code, out, err) = planar(&[
            "balance",
            "--model",
            "triple-pendulum",
            "--q",
            &q,
            "--qd",
            "0,0,0",
            "--G",
            g,
            "--json",
        ]);
        assert_eq!(code, 0, "{err}");
        let v: Value = serde_json::from_str(&out).unwrap();
        let f = |k: &str| v[k].as_f64().unwrap();
        let vec =
            |k: &str| -> Vec<f64> { v[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect() };
        // the same computation at the same state: the same numbers, up to the ulp that
        // serde_json's default float parsing may lose
        let same =
            |a: f64, b: f64| assert!((a - b).abs() <= 4.0 * f64::EPSILON * a.abs().max(b.abs()), "{a} {b}");
        same(r[lay.tc()], f("Tc"));
        same(r[lay.y1()], f("Y1"));
        same(r[lay.y2()], f("Y2"));
        same(r[lay.y3()], vec("Y3")[0]);
        same(r[lay.d()], f("D"));
        same(r[lay.e()], vec("E")[0]);
        same(r[lay.gv()], f("Gv"));
        same(r[lay.gv_joints()], vec("Gv_joints")[0]);
        same(r[lay.gv_joints() + 1], vec("Gv_joints")[1]);
        same(r[lay.mass()], f("mass"));
        same(r[lay.cy()], vec("com")[1]);
        assert!(r[lay.cx()].abs() <= 1e-12 && vec("com")[0].abs() <= 1e-12);
        checked += 1;
    }
    assert!(checked >= 10, "{checked} rows checked");
}

#[test]
fn rows_agree_with_the_controller_for_every_design_and_pose() {
    let spec = small();
    let lay = spec.atlas.layout();
    let rows = all_rows(&spec);
    for r in rows.chunks(lay.width()) {
        let d = &spec.atlas.designs()[r[Layout::DESIGN] as usize];
        let q = &r[Layout::Q..Layout::Q + 3];
        let mut ctrl = Controller::new(d.system.clone(), Settings::default()).unwrap();
        let mut y = vec![0.0; 2];
        d.system.y_from_q(q, &mut y).unwrap();
        ctrl.step(0.0, q, &[0.0; 3], &Reference::hold(&y)).unwrap();
        let pg = ctrl.plant_gains();
        let TimeConstant::Real(tc) = pg.tc else { panic!("balanced poses have c_y > 0") };
        assert_eq!(r[lay.tc()], tc);
        assert_eq!(r[lay.y2()], pg.y2);
        assert_eq!(r[lay.gv()], pg.gv);
        // Gv of the y3 column: eq. 23 with G's second column as y2, independently by G swapped
        let g = d.system.mapping().g();
        let swapped = planar::balance::Mapping::new(g.clone().select_columns(&[1, 0])).unwrap();
        let sys2 = planar::balance::BalanceSystem::new(d.system.model(), "q1", swapped).unwrap();
        let mut ws = planar::balance::Workspace::new(&sys2);
        let pg2 = planar::balance::plant_gains(&sys2, &mut ws, q, &[0.0; 3]).unwrap();
        assert!(
            (r[lay.gv() + 1] - pg2.gv).abs() <= 1e-12 * (1.0 + pg2.gv.abs()),
            "{} {}",
            r[lay.gv() + 1],
            pg2.gv
        );
        // Gv is linear in G's first column (docs/balance.md)
        let lin = g[(0, 0)] * pg.gv_joints[0] + g[(1, 0)] * pg.gv_joints[1];
        assert!((pg.gv - lin).abs() < 1e-12);
        let best = if pg.gv_joints[0].abs() >= pg.gv_joints[1].abs() { 0.0 } else { 1.0 };
        assert_eq!(r[lay.best_joint()], best);
    }
}

#[test]
fn the_support_angle_puts_the_centre_of_mass_over_the_support() {
    // Halton poses over a wide range, three designs
    let text = SMALL
        .replace("kind = \"grid\"", "kind = \"halton\"\ncount = 500\nseed = 7")
        .replace("count = 5\n", "\n")
        .replace("count = 4\n", "\n");
    let spec = AtlasSpec::parse(&text, "h.toml", Path::new("")).unwrap();
    let lay = spec.atlas.layout();
    let rows = all_rows(&spec);
    assert_eq!(rows.len(), 1500 * lay.width());
    for r in rows.chunks(lay.width()) {
        assert_eq!(Status::from_code(r[Layout::STATUS]), Some(Status::Ok));
        assert!(r[lay.cx()].abs() <= 1e-12, "c_x = {}", r[lay.cx()]);
        assert!(r[lay.cy()] > 0.0);
        // c_y is the distance of the centre of mass from the support: Tc^2 = I / (m g c_y)
        let d = &spec.atlas.designs()[r[Layout::DESIGN] as usize];
        let user = d.system.model();
        let mut data = planar::multibody::Data::new(user);
        let q = &r[Layout::Q..Layout::Q + 3];
        let c = planar::multibody::center_of_mass(user, &mut data, q).unwrap();
        assert!(c[0].abs() <= 1e-12, "independent c_x {}", c[0]);
        assert!((c[1] - r[lay.cy()]).abs() <= 1e-12);
        // the support shift is the angle that was added to the given support angle (0)
        assert_eq!(q[0], r[lay.shift()]);
    }
}

#[test]
fn a_pose_with_its_centre_of_mass_at_the_support_has_no_balanced_solution() {
    // a chain folded back: equal masses at 1 m above and 1 m below the support
    let text = r#"
[robot]
chain = { lengths = [1.0, 2.0], masses = [1.0, 1.0] }
[sample]
kind = "grid"
[[sample.axis]]
joint = "q2"
lo = 3.141592653589793
hi = 3.141592653589793
count = 1
"#;
    let spec = AtlasSpec::parse(text, "c.toml", Path::new("")).unwrap();
    let rows = all_rows(&spec);
    let lay = spec.atlas.layout();
    assert_eq!(Status::from_code(rows[Layout::STATUS]), Some(Status::NoBalance));
    assert!(rows.iter().all(|x| x.is_finite()));
    assert_eq!(rows[lay.tc()], 0.0);
}

#[test]
fn bad_y2_and_ground_flags_match_their_definitions() {
    let spec = small();
    let lay = spec.atlas.layout();
    let rows = all_rows(&spec);
    let mut ws = AtlasWorkspace::new(&spec.atlas);
    let mut any_ground = false;
    for r in rows.chunks(lay.width()) {
        assert_eq!(r[lay.bad_y2()] == 1.0, r[lay.gv()].abs() < spec.atlas.bad_gv());
        // the lowest joint or mass of the chain below the support: by the link end points
        let q = &r[Layout::Q..Layout::Q + 3];
        let d = &spec.atlas.designs()[r[Layout::DESIGN] as usize];
        let l: Vec<f64> = (1..4).map(|b| d.system.model().inertia(b).com()[1]).collect();
        let (mut a, mut y, mut low) = (0.0, 0.0, f64::INFINITY);
        for k in 0..3 {
            a += q[k];
            y += l[k] * a.cos();
            low = low.min(y);
        }
        assert_eq!(r[lay.ground()] == 1.0, low < -1e-9, "q {q:?} lowest end {low}");
        any_ground |= low < -1e-9;
        let mut again = vec![0.0; lay.width()];
        spec.atlas.evaluate(&mut ws, r[0] as usize, &mut again);
        assert_eq!(r, &again[..], "a sample is a pure function of its index");
    }
    assert!(any_ground);
}

#[test]
fn shards_merge_to_the_one_shot_run_bit_for_bit() {
    let dir = tmp("shards");
    std::fs::create_dir_all(&dir).unwrap();
    let spec_path = dir.join("small.toml");
    std::fs::write(&spec_path, SMALL).unwrap();
    let sp = spec_path.to_str().unwrap();
    let one = dir.join("one");
    let (code, _, err) = planar(&["atlas", sp, "--out", one.to_str().unwrap(), "--threads", "1"]);
    assert_eq!(code, 0, "{err}");
    let mut shards = Vec::new();
    for k in 1..=3 {
        let d = dir.join(format!("s{k}"));
        let threads = ["2", "1", "3"][k - 1];
        let (code, _, err) = planar(&[
            "atlas",
            sp,
            "--out",
            d.to_str().unwrap(),
            "--shard",
            &format!("{k}/3"),
            "--threads",
            threads,
        ]);
        assert_eq!(code, 0, "{err}");
        shards.push(d);
    }
    let merged = dir.join("merged");
    let mut args = vec!["atlas", "merge"];
    // the order of the directories does not matter
    let names: Vec<String> = shards.iter().rev().map(|d| d.display().to_string()).collect();
    args.extend(names.iter().map(String::as_str));
    args.extend(["--out", merged.to_str().unwrap()]);
    let (code, _, err) = planar(&args);
    assert_eq!(code, 0, "{err}");
    for f in ["atlas.csv", "summary.json"] {
        let a = std::fs::read(one.join(f)).unwrap();
        let b = std::fs::read(merged.join(f)).unwrap();
        assert!(a == b, "{f} differs");
    }
    for f in ["tc.png", "gv_y2.png", "bad_poses.png", "pareto.png"] {
        assert!(merged.join(f).is_file() && one.join(f).is_file(), "{f}");
        assert!(!shards[0].join(f).exists(), "a shard draws no maps");
    }
    // the shards' rows are the one-shot rows
    let one_csv = std::fs::read_to_string(one.join("atlas.csv")).unwrap();
    let parts: String = shards
        .iter()
        .map(|d| {
            std::fs::read_to_string(d.join("atlas.csv"))
                .unwrap()
                .lines()
                .skip(1)
                .map(|l| format!("{l}\n"))
                .collect::<String>()
        })
        .collect();
    assert_eq!(one_csv.lines().skip(1).map(|l| format!("{l}\n")).collect::<String>(), parts);
    // a missing shard is an error that creates nothing
    let bad = dir.join("bad");
    let (code, _, err) =
        planar(&["atlas", "merge", names[0].as_str(), names[1].as_str(), "--out", bad.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("in no shard"), "{err}");
    assert!(!bad.exists());
    // the summary's statistics: fractions in [0, 1], counts summing to the poses
    let s: Value = serde_json::from_str(&std::fs::read_to_string(one.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["samples"], 60);
    for d in s["design_stats"].as_array().unwrap() {
        let best: u64 = d["best_joint"].as_object().unwrap().values().map(|v| v.as_u64().unwrap()).sum();
        assert_eq!(best, 20);
        let tc = &d["tc"];
        assert!(tc["min"].as_f64().unwrap() <= tc["median"].as_f64().unwrap());
        assert!(tc["median"].as_f64().unwrap() <= tc["max"].as_f64().unwrap());
    }
    assert!(!std::fs::read_to_string(one.join("summary.json")).unwrap().contains("null"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_rows_do_not_depend_on_the_thread_count() {
    let spec = small();
    let a = planar::atlas::run_rows(&spec.atlas, 0..spec.atlas.len(), 1, &|_| {}).unwrap();
    let b = planar::atlas::run_rows(&spec.atlas, 0..spec.atlas.len(), 3, &|_| {}).unwrap();
    let c = planar::atlas::run_rows(&spec.atlas, 7..41, 2, &|_| {}).unwrap();
    assert_eq!(a, b);
    let w = spec.atlas.layout().width();
    assert_eq!(&a[7 * w..41 * w], &c[..]);
}

#[test]
fn spec_errors_name_the_key_and_the_line() {
    let cases: [(&str, &str, &str, usize); 7] = [
        ("count = 5\n", "count = 0\n", "sample.axis[0].count", 11),
        ("joint = \"q3\"", "joint = \"q9\"", "sample.axis[1].joint", 13),
        ("joint = \"q3\"", "joint = \"q1\"", "sample.axis[1].joint", 13),
        ("lo = -2.0", "lo = 2.0", "sample.axis[1].hi", 15),
        ("g = [[1.0, 0.0], [-1.0, 1.0]]", "g = [[1.0, 1.0], [1.0, 1.0]]", "design[1].g", 21),
        ("mass_scale = [0.5, 1.0, 2.0]", "mass_scale = [0.5, -1.0, 2.0]", "design[2].mass_scale", 24),
        ("model = \"triple-pendulum\"", "model = \"quadruple\"", "robot.model", 4),
    ];
    for (from, to, key, line) in cases {
        assert!(SMALL.contains(from), "{from}");
        let text = SMALL.replacen(from, to, 1);
        let e = AtlasSpec::parse(&text, "s.toml", Path::new("")).unwrap_err().to_string();
        assert!(e.contains(&format!("key `{key}`")), "{e}");
        assert!(e.starts_with(&format!("s.toml: line {line}:")), "{e}");
    }
    // an unknown key is the parser's error at its line
    let text = SMALL.replacen("hi = 2.0", "hi = 2.0\nhigh = 3.0", 1);
    let e = AtlasSpec::parse(&text, "s.toml", Path::new("")).unwrap_err().to_string();
    assert!(e.starts_with("s.toml: line 11:") && e.contains("high"), "{e}");
    // the CLI: exit code 2, nothing created
    let dir = tmp("errors");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("bad.toml");
    std::fs::write(&p, SMALL.replacen("count = 5\n", "count = 0\n", 1)).unwrap();
    let out = dir.join("out");
    let (code, _, err) = planar(&["atlas", p.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("sample.axis[0].count"), "{err}");
    assert!(!out.exists());
    let (code, _, err) = planar(&["atlas", p.to_str().unwrap(), "--shard", "4/3"]);
    assert_eq!(code, 2);
    assert!(err.contains("--shard"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_shipped_spec_parses_with_four_designs_of_equal_mass() {
    let spec = AtlasSpec::from_file(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/triple_pendulum_atlas.toml"
    )))
    .unwrap();
    assert_eq!(spec.atlas.designs().len(), 4);
    assert_eq!(spec.atlas.poses(), 101 * 101);
    for d in spec.atlas.designs() {
        assert!((d.mass() - 1.5).abs() < 1e-12, "{}: {}", d.name, d.mass());
    }
}

#[test]
fn a_urdf_robot_maps_like_the_built_in_one() {
    // the URDF triple pendulum's joint axes are mirrored (+y): its angles are the built-in
    // model's negated, and a mirrored pose has the same Tc, |Gv| and c_y
    let urdf = SMALL.replace(
        "model = \"triple-pendulum\"",
        "urdf = \"tests/data/triple_pendulum_pos_y.urdf\"\nsupport = \"q1\"",
    );
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let u = AtlasSpec::parse(&urdf, "u.toml", dir).unwrap();
    let b = small();
    let lay = b.atlas.layout();
    assert_eq!(u.atlas.layout(), lay);
    let (ru, rb) = (all_rows(&u), all_rows(&b));
    for (x, y) in ru.chunks(lay.width()).zip(rb.chunks(lay.width())) {
        assert_eq!(Status::from_code(x[Layout::STATUS]), Some(Status::Ok));
        let close = |a: f64, b: f64| assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()), "{a} {b}");
        close(x[lay.tc()], y[lay.tc()]);
        close(x[lay.cy()], y[lay.cy()]);
        close(x[lay.gv()].abs(), y[lay.gv()].abs());
        assert!(x[lay.cx()].abs() <= 1e-12);
    }
}
