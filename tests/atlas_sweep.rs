//! `planar atlas` sweeps: closed-loop scenarios over a grid of key values, against the runs of
//! the scenarios themselves, and their errors.

use planar::atlas::sweep::SweepSpec;
use planar::balance::experiment::run;
use planar::scenario::Scenario;
use std::path::Path;
use std::process::Command;

const SCENARIOS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios");

fn sweep(text: &str) -> Result<SweepSpec, String> {
    SweepSpec::parse(text, "sweep.toml", Path::new(SCENARIOS)).map_err(|e| e.to_string())
}

const GV: &str = r#"
name = "y3 ramp height"
[scenario]
file = "gv_near_zero.toml"
[[sweep.axis]]
key = "commands.y3[0].segment[0].to"
values = [0.5, 3.0]
"#;

#[test]
fn the_sweep_reproduces_the_fall_of_gv_near_zero() {
    let spec = sweep(GV).unwrap();
    assert_eq!(spec.runs.len(), 2);
    let rows = planar::atlas::sweep::run_all(&spec, 2, &|_| {}).unwrap();
    // the scenario file as it is: the fall, at the time of its own run
    let mut direct = Scenario::from_file(&Path::new(SCENARIOS).join("gv_near_zero.toml")).unwrap().spec;
    direct.compare_without_feedforward = false;
    let s = run(direct).unwrap().summary;
    assert!(s.fallen);
    let t = s.fall.as_ref().unwrap().t;
    assert!((t - 2.73).abs() < 0.01, "the documented lift-off at 2.73 s, got {t}");
    let fell = &rows[1];
    assert_eq!(fell[0], 3.0);
    assert_eq!(fell[1], 1.0, "fell");
    assert_eq!(fell[2], t);
    assert_eq!(fell[4], s.peak_torque);
    // a ramp to 0.5 keeps Gv(y2) away from zero: no fall over the whole run
    let kept = &rows[0];
    assert_eq!(kept[1], 0.0);
    assert_eq!(kept[2], 6.0, "the duration");
    assert!(kept[6] > 0.005, "gv_min_abs {}", kept[6]);
}

#[test]
fn sweep_errors_name_the_axis_and_the_scenario_key() {
    let e = sweep(&GV.replace(
        "key = \"commands.y3[0].segment[0].to\"\nvalues = [0.5, 3.0]",
        "key = \"controller.p\"\nvalues = [7.0, -1.0]",
    ))
    .unwrap_err();
    assert!(e.starts_with("sweep.toml: line 7: key `sweep.axis[0].values`"), "{e}");
    assert!(e.contains("controller.p = -1") && e.contains("key `controller.p`: must be positive"), "{e}");
    let e = sweep(&GV.replace("values = [0.5, 3.0]", "lo = 1.0\nhi = 0.0\ncount = 3")).unwrap_err();
    assert!(e.contains("sweep.axis[0].hi"), "{e}");
    let e = sweep(&GV.replace("values = [0.5, 3.0]", "values = [0.5]\nstep = 1")).unwrap_err();
    assert!(e.contains("line 8") && e.contains("step"), "{e}");
    let e = sweep(&GV.replace("gv_near_zero.toml", "missing.toml")).unwrap_err();
    assert!(e.contains("scenario.file") && e.contains("line 4"), "{e}");
    let e = sweep(&GV.replace("commands.y3[0].segment[0].to", "commands.y3[5].segment[0].to")).unwrap_err();
    assert!(e.contains("sweep.axis[0].key") && e.contains("no [5]"), "{e}");
}

#[test]
fn the_sweep_cli_writes_its_rows_and_map() {
    let dir = std::env::temp_dir().join(format!("planar-sweep-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("p.toml");
    let text = GV.replace("gv_near_zero.toml", &format!("{SCENARIOS}/section5.toml")).replace(
        "key = \"commands.y3[0].segment[0].to\"\nvalues = [0.5, 3.0]",
        "key = \"simulation.duration\"\nvalues = [0.2, 0.3]",
    );
    std::fs::write(&spec, text).unwrap();
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_planar"))
        .args(["atlas", spec.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "run,simulation.duration,fell,fall_time,max_tracking_error,peak_torque,peak_friction,gv_min_abs"
    );
    assert_eq!(lines.len(), 3);
    assert!(lines[1].starts_with("0,0.2,0,0.2,"), "{}", lines[1]);
    assert!(out.join("fall_map.png").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sweep_shards_merge_to_the_one_shot_run() {
    let dir = std::env::temp_dir().join(format!("planar-sweep-shards-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("d.toml");
    let text = GV.replace("gv_near_zero.toml", &format!("{SCENARIOS}/gv_near_zero.toml")).replace(
        "values = [0.5, 3.0]",
        "values = [0.5, 3.0]\n[[sweep.axis]]\nkey = \"simulation.duration\"\nvalues = [0.3, 3.0]",
    );
    std::fs::write(&spec, text).unwrap();
    let run = |args: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_planar")).arg("atlas").args(args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let p = |name: &str| dir.join(name).display().to_string();
    let s = spec.to_str().unwrap();
    run(&[s, "--out", &p("one"), "--threads", "2"]);
    run(&[s, "--out", &p("a"), "--shard", "1/3", "--threads", "1"]);
    run(&[s, "--out", &p("b"), "--shard", "2/3", "--threads", "2"]);
    run(&[s, "--out", &p("c"), "--shard", "3/3", "--threads", "1"]);
    run(&["merge", &p("c"), &p("a"), &p("b"), "--out", &p("merged")]);
    for f in ["sweep.csv", "summary.json"] {
        assert!(
            std::fs::read(dir.join("one").join(f)).unwrap()
                == std::fs::read(dir.join("merged").join(f)).unwrap(),
            "{f}"
        );
    }
    assert!(dir.join("merged/fall_map.png").is_file() && !dir.join("a/fall_map.png").exists());
    // four runs: only the ramp to 3.0 over the whole 3 s falls (at 2.73 s)
    let csv = std::fs::read_to_string(dir.join("one/sweep.csv")).unwrap();
    let fell: Vec<&str> = csv.lines().skip(1).map(|l| l.split(',').nth(3).unwrap()).collect();
    assert_eq!(fell, ["0", "0", "0", "1"]);
    let _ = std::fs::remove_dir_all(&dir);
}
