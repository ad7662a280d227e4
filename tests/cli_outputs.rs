//! `planar simulate`'s outputs are safe: nothing is created before the inputs are checked, a
//! directory is owned by one run at a time, old outputs do not linger beside new ones, a
//! symlink is replaced and never written through, a run too large for its trace cap is refused
//! up front, Ctrl-C leaves a readable trace and a summary marked interrupted, a closed stdout
//! ends the program quietly, and any finite trace renders.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A fresh scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("planar-outputs-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A double-pendulum scenario of `duration` seconds with extra TOML appended.
fn scenario(dir: &Path, duration: f64, extra: &str) -> PathBuf {
    let p = dir.join("s.toml");
    std::fs::write(
        &p,
        format!(
            "name = \"short\"\n[robot]\nmodel = \"double-pendulum\"\n[[commands.y2.segment]]\nkind = \"ramp\"\n\
             start = 0.1\nend = 0.5\nfrom = 0.0\nto = 0.2\n[simulation]\nduration = {duration}\n{extra}"
        ),
    )
    .unwrap();
    p
}

fn simulate(scenario: &Path, out: &Path) -> (i32, String, String) {
    common::run(&["simulate", scenario.to_str().unwrap(), "--out", out.to_str().unwrap()])
}

/// Waits until `f` holds (at most 60 s).
fn wait_for(mut f: impl FnMut() -> bool) {
    let start = Instant::now();
    while !f() {
        assert!(start.elapsed() < Duration::from_secs(60), "timed out");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn interrupt(pid: u32) {
    let ok = Command::new("kill").args(["-INT", &pid.to_string()]).status().unwrap().success();
    assert!(ok, "kill -INT {pid}");
}

/// The files of a directory, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Every line of a CSV has the header's number of fields and only numbers after it.
fn check_csv(text: &str) -> usize {
    let mut lines = text.lines();
    let cols = lines.next().unwrap().split(',').count();
    let mut rows = 0;
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f.len(), cols, "row {rows}: {l}");
        for x in f {
            let v: f64 = x.parse().unwrap_or_else(|_| panic!("`{x}` in row {rows}"));
            assert!(v.is_finite());
        }
        rows += 1;
    }
    rows
}

#[test]
fn nothing_is_created_before_the_inputs_are_checked() {
    let d = scratch("setup");
    let out = d.join("never");
    // an unknown support joint is found by the experiment's setup, before the directory exists
    let s = scenario(&d, 1.0, "");
    let text = std::fs::read_to_string(&s).unwrap().replace("[robot]\n", "[robot]\nsupport = \"nope\"\n");
    std::fs::write(&s, text).unwrap();
    let (code, _, err) = simulate(&s, &out);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("nope"), "{err}");
    assert!(!out.exists(), "no directory for a run that cannot start");
    // a file where the directory should be
    let s = scenario(&d, 1.0, "");
    std::fs::write(d.join("file"), "x").unwrap();
    let (code, _, err) = simulate(&s, &d.join("file").join("sub"));
    assert_eq!(code, 2);
    assert!(err.contains("not a directory"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_trace_larger_than_the_cap_is_refused_up_front() {
    let d = scratch("cap");
    let out = d.join("out");
    let s = scenario(&d, 1e5, "");
    let (code, _, err) = simulate(&s, &out);
    assert_eq!(code, 2, "{err}");
    // 1e8 steps of 19 columns at 25 bytes each at most: 47.5 GB
    assert!(err.contains("47.5 GB") && err.contains("record_every") && err.contains("1000 MB"), "{err}");
    assert!(!out.exists());
    // the suggested record_every fits
    let every: f64 = err.split("record_every = ").nth(1).unwrap().split(')').next().unwrap().parse().unwrap();
    let (rows, cols) = (1e8 / every + 2.0, 19.0);
    assert!(rows * cols * 25.0 <= 1000e6, "{every}");
    // the cap is settable: a small one refuses a short run
    let s = scenario(&d, 2.0, "[output]\nmax_trace_mb = 0.01\n");
    let (code, _, err) = simulate(&s, &out);
    assert_eq!(code, 2);
    assert!(err.contains("0.01 MB"), "{err}");
    let (code, _, err) = common::run(&[
        "simulate",
        s.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--max-trace-mb",
        "-3",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("--max-trace-mb") && err.contains("-3"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn old_outputs_do_not_linger_and_other_files_stay() {
    let d = scratch("stale");
    let out = d.join("out");
    let (code, _, err) = simulate(&scenario(&d, 0.5, ""), &out);
    assert_eq!(code, 0, "{err}");
    assert!(out.join("commands.png").exists() && out.join("robot.gif").exists());
    // a figure of an earlier version of planar, under its former name: stale too
    std::fs::write(out.join("fig5a.png"), "old").unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    // a run without plots: the earlier figures and GIF go, the user's file stays
    let (code, _, err) = simulate(&scenario(&d, 0.5, "[output]\nplots = false\ngif = false\n"), &out);
    assert_eq!(code, 0, "{err}");
    assert_eq!(listing(&out), [".planar.lock", "notes.txt", "summary.json", "trace.csv"]);
    assert_eq!(std::fs::read_to_string(out.join("notes.txt")).unwrap(), "mine");
    let _ = std::fs::remove_dir_all(&d);
}

#[cfg(unix)]
#[test]
fn a_symlinked_output_is_replaced_not_followed() {
    let d = scratch("symlink");
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let target = d.join("precious.csv");
    std::fs::write(&target, "keep me").unwrap();
    std::os::unix::fs::symlink(&target, out.join("trace.csv")).unwrap();
    std::os::unix::fs::symlink(&target, out.join("summary.json")).unwrap();
    let (code, _, err) = simulate(&scenario(&d, 0.3, "[output]\nplots = false\ngif = false\n"), &out);
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep me");
    for f in ["trace.csv", "summary.json"] {
        let m = std::fs::symlink_metadata(out.join(f)).unwrap();
        assert!(m.file_type().is_file(), "{f} is a file of its own now");
    }
    assert_eq!(check_csv(&std::fs::read_to_string(out.join("trace.csv")).unwrap()), 301);
    let _ = std::fs::remove_dir_all(&d);
}

#[cfg(unix)]
#[test]
fn one_run_at_a_time_and_ctrl_c_leaves_a_readable_trace() {
    let d = scratch("lock");
    let out = d.join("out");
    // long enough to be interrupted (a debug build runs it far slower than real time)
    let s = scenario(&d, 2000.0, "[simulation.noise]\nseed = 1\n[output]\nplots = false\ngif = false\n");
    let first = Command::new(env!("CARGO_BIN_EXE_planar"))
        .args(["simulate", s.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = first.id();
    // the lock file names the process once the run owns the directory
    wait_for(|| std::fs::read_to_string(out.join(".planar.lock")).is_ok_and(|t| t.trim() == pid.to_string()));
    let (code, _, err) = simulate(&s, &out);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("in use by another planar run") && err.contains(&format!("process {pid}")), "{err}");
    std::thread::sleep(Duration::from_millis(300));
    interrupt(pid);
    let res = first.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&res.stderr);
    assert_eq!(res.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted at t ="), "{err}");
    let csv = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let rows = check_csv(&csv);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["interrupted"], true);
    assert_eq!(json["fallen"], false);
    // the summary covers the rows written: its duration is the last row's time
    let last_t: f64 = csv.lines().last().unwrap().split(',').next().unwrap().parse().unwrap();
    assert_eq!(json["duration"].as_f64().unwrap(), last_t);
    assert!(rows > 1 && last_t < 2000.0);
    assert!(!listing(&out).iter().any(|f| f.starts_with(".planar-tmp")), "{:?}", listing(&out));
    // the directory is free again
    let (code, _, err) = simulate(&scenario(&d, 0.2, "[output]\nplots = false\ngif = false\n"), &out);
    assert_eq!(code, 0, "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_closed_stdout_ends_quietly() {
    let d = scratch("pipe");
    let s = scenario(&d, 0.3, "[output]\nplots = false\ngif = false\n");
    let out = d.join("out");
    for args in [
        vec!["simulate", s.to_str().unwrap(), "--out", out.to_str().unwrap()],
        vec!["balance", "--model", "triple-pendulum", "--q", "0.05,0,0", "--qd", "0,0,0"],
        vec!["balance", "--model", "triple-pendulum", "--q", "0.05,0,0", "--qd", "0,0,0", "--json"],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_planar"))
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let res = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&res.stderr);
        assert_eq!(res.status.code(), Some(0), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    // simulate wrote everything before it printed
    assert_eq!(check_csv(&std::fs::read_to_string(out.join("trace.csv")).unwrap()), 301);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_huge_command_renders_in_bounded_time() {
    // y2c = 1e20 throws the robot away at once: the GIF and the plots of that trace (links
    // 1e20 m long on the canvas) must still finish, whole
    let d = scratch("huge");
    let out = d.join("out");
    let s = d.join("huge.toml");
    std::fs::write(
        &s,
        "[robot]\nmodel = \"double-pendulum\"\n[commands.y2]\ninitial = 1e20\n[simulation]\nduration = 1.0\n\
         [output]\ngif = true\nplots = true\n",
    )
    .unwrap();
    let start = Instant::now();
    let (code, stdout, err) = simulate(&s, &out);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("FELL"), "{stdout}");
    assert!(start.elapsed() < Duration::from_secs(120));
    let mut dec =
        gif::DecodeOptions::new().read_info(std::fs::File::open(out.join("robot.gif")).unwrap()).unwrap();
    let mut frames = 0;
    while dec.read_next_frame().unwrap().is_some() {
        frames += 1;
    }
    assert!(frames >= 1);
    for f in ["commands.png", "panels.png"] {
        assert!(std::fs::metadata(out.join(f)).unwrap().len() > 1000, "{f}");
    }
    check_csv(&std::fs::read_to_string(out.join("trace.csv")).unwrap());
    let _ = std::fs::remove_dir_all(&d);
}
