//! Scenario files: every example parses, invalid files give errors that name the key and the
//! line, and the CLI writes its outputs.

use planar::scenario::{Scenario, ScenarioError};

const HEAD: &str = "[robot]\nmodel = \"triple-pendulum\"\n";

fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::from_str_named(text, "test.toml")
}

#[test]
fn every_example_scenario_parses() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios");
    let mut n = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        // atlas specs (`*atlas*.toml`) are read by `planar atlas`
        let atlas = p.file_name().is_some_and(|f| f.to_string_lossy().contains("atlas"));
        if p.extension().is_some_and(|e| e == "toml") && atlas {
            planar::atlas::spec::AtlasSpec::from_file(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        } else if p.extension().is_some_and(|e| e == "toml") {
            Scenario::from_file(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            n += 1;
        }
    }
    assert!(n >= 4, "found {n} scenarios");
}

#[test]
fn unknown_key_names_key_and_line() {
    let text = format!("{HEAD}[simulation]\ndt = 0.001\ndurration = 3.0\n");
    match parse(&text) {
        Err(ScenarioError::Parse { line, message, .. }) => {
            assert_eq!(line, 5, "{message}");
            assert!(message.contains("durration"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    // an unknown key inside a segment table
    let text = format!(
        "{HEAD}[[commands.y2.segment]]\nkind = \"ramp\"\nstart = 0\nend = 1\nfrom = 0\nto = 1\nslope = 2\n"
    );
    let e = parse(&text).unwrap_err();
    assert_eq!(e.line(), 9, "{e}");
    assert!(e.to_string().contains("slope"), "{e}");
}

#[test]
fn wrong_type_and_bad_syntax() {
    let e = parse(&format!("{HEAD}[simulation]\ndt = \"fast\"\n")).unwrap_err();
    assert!(matches!(e, ScenarioError::Parse { line: 4, .. }), "{e}");
    let e = parse(&format!("{HEAD}[simulation\n")).unwrap_err();
    assert!(matches!(e, ScenarioError::Parse { line: 3, .. }), "{e}");
    let e = parse(&format!("{HEAD}[[commands.y2.segment]]\nkind = \"zigzag\"\nstart = 0\n")).unwrap_err();
    assert!(e.to_string().contains("zigzag"), "{e}");
}

#[test]
fn invalid_values_name_key_and_line() {
    let cases: &[(&str, &str, usize)] = &[
        ("[simulation]\ndt = -0.001\n", "simulation.dt", 4),
        ("[simulation]\nduration = 0.0\n", "simulation.duration", 4),
        ("[simulation]\ncontrol_rate = 300.0\n", "simulation.control_rate", 4),
        ("[controller]\np = -7.0\n", "controller.p", 4),
        (
            "[controller]\npoles = [[-1.0, 1.0], [-2.0, 0.0], [-3.0, 0.0], [-4.0, 0.0]]\n",
            "controller.poles",
            4,
        ),
        ("[mapping]\ng = [[1.0, 0.0]]\n", "mapping.g", 4),
        ("[mapping]\ng = [[1.0, 1.0], [1.0, 1.0]]\n", "mapping.g", 4),
        ("[[mapping.switch]]\nt = 2.0\ng = [[1.0]]\n", "mapping.switch[0].g", 5),
        ("[robot.model_error]\nmass_scale = [1.0, 2.0]\n", "robot.model_error.mass_scale", 4),
        ("[falls]\nfriction = -0.5\n", "falls.friction", 4),
        ("[output]\nmax_trace_mb = 0.0\n", "output.max_trace_mb", 4),
        ("[simulation]\nrecord_every = 0\n", "simulation.record_every", 4),
    ];
    for (tail, key, line) in cases {
        match parse(&format!("{HEAD}{tail}")) {
            Err(ScenarioError::Invalid { key: k, line: l, reason, .. }) => {
                assert_eq!(&k, key, "{tail}: {reason}");
                assert_eq!(l, *line, "{tail}: {reason}");
            }
            other => panic!("{tail}: {other:?}"),
        }
    }
    // G's regularity does not depend on its scale: 1e-7 I is as good as I
    let s = parse(&format!("{HEAD}[mapping]\ng = [[1e-7, 0.0], [0.0, 1e-7]]\n")).unwrap();
    assert_eq!(s.spec.g[(0, 0)], 1e-7);
    // robot-level errors
    let e = parse("[robot]\nmodel = \"quadruped\"\n").unwrap_err();
    assert!(matches!(&e, ScenarioError::Invalid { key, line: 2, .. } if key == "robot.model"), "{e}");
    let e = parse("[robot]\nmodel = \"triple-pendulum\"\nq0 = [0.0, 0.1]\n").unwrap_err();
    assert!(matches!(&e, ScenarioError::Invalid { key, line: 3, .. } if key == "robot.q0"), "{e}");
    assert!(e.to_string().contains("(q1, q2, q3)"), "the joints expected: {e}");
    let e = parse("[robot]\nmodel = \"double-pendulum\"\n[[commands.y3]]\ninitial = 1.0\n").unwrap_err();
    assert!(matches!(&e, ScenarioError::Invalid { key, .. } if key == "commands.y3"), "{e}");
}

#[test]
fn overlapping_segments_name_the_segment() {
    let text = format!(
        "{HEAD}[[commands.y2.segment]]\nkind = \"ramp\"\nstart = 0.0\nend = 2.0\nfrom = 0\nto = 1\n\
         [[commands.y2.segment]]\nkind = \"ramp\"\nstart = 1.0\nend = 3.0\nfrom = 1\nto = 0\n"
    );
    match parse(&text) {
        Err(ScenarioError::Invalid { key, line, reason, .. }) => {
            assert_eq!(key, "commands.y2.segment[1]");
            assert!((9..=10).contains(&line), "line {line}: {reason}");
            assert!(reason.contains("before the previous segment ends"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    let text = format!(
        "{HEAD}[[commands.y2.segment]]\nkind = \"sine\"\nstart = 0.0\nend = 2.0\namplitude = 1\nperiod = 0\n"
    );
    let e = parse(&text).unwrap_err();
    assert!(matches!(&e, ScenarioError::Invalid { key, .. } if key == "commands.y2.segment[0]"), "{e}");
}

#[cfg(unix)]
#[test]
fn endless_and_binary_files_are_refused_with_their_line() {
    // /dev/zero never ends: the reader stops at the cap instead of filling the memory
    let e = Scenario::from_file(std::path::Path::new("/dev/zero")).unwrap_err();
    assert!(
        matches!(&e, ScenarioError::Parse { line: 1, message, .. } if message.contains("larger than")),
        "{e}"
    );
    let p = std::env::temp_dir().join(format!("planar-binary-{}.toml", std::process::id()));
    std::fs::write(&p, b"name = \"a\"\n[robot]\nmodel = \"\xff\"\n").unwrap();
    let e = Scenario::from_file(&p).unwrap_err();
    assert!(matches!(&e, ScenarioError::Parse { line: 3, message, .. } if message.contains("UTF-8")), "{e}");
    let _ = std::fs::remove_file(&p);
}

#[test]
fn missing_file_is_an_io_error() {
    let e = Scenario::from_file(std::path::Path::new("/nonexistent/scenario.toml")).unwrap_err();
    assert!(matches!(e, ScenarioError::Io { .. }), "{e}");
}

#[test]
fn cli_writes_all_outputs() {
    let dir = std::env::temp_dir().join(format!("planar-exp-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let scenario = dir.join("short.toml");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        &scenario,
        "name = \"short\"\n[robot]\nmodel = \"double-pendulum\"\n[[commands.y2.segment]]\nkind = \"ramp\"\n\
         start = 0.2\nend = 1.0\nfrom = 0.0\nto = 0.3\n[simulation]\nduration = 1.5\n",
    )
    .unwrap();
    let out = dir.join("out");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_planar"))
        .args(["simulate", scenario.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
    for f in planar::cli::simulate::OUTPUT_NAMES.iter().take(9) {
        let m = std::fs::metadata(out.join(f)).unwrap_or_else(|_| panic!("{f} written"));
        assert!(m.len() > 100, "{f} is not empty");
    }
    let csv = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for c in [
        "t",
        "y2c",
        "y2",
        "y2o",
        "y3c",
        "y3",
        "q1",
        "q2",
        "Tc",
        "Y1",
        "Gv_y2",
        "Gv_q2",
        "tau_q2",
        "reaction_x",
        "reaction_y",
    ] {
        assert!(header.split(',').any(|h| h == c), "column {c} in {header}");
    }
    assert_eq!(csv.lines().count(), 1 + 1501);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for k in ["tc_min", "tc_max", "fallen", "interrupted", "peak_torque", "peak_friction", "segments"] {
        assert!(json.get(k).is_some(), "summary key {k}");
    }
    assert_eq!(json["fallen"], false);
    assert_eq!(json["interrupted"], false);
    // no fall: no fall time, and no null anywhere
    assert!(json.get("fall_time").is_none());
    assert!(!serde_json::to_string(&json).unwrap().contains("null"));
    let seg = &json["segments"][0];
    for k in ["t_start", "t_end", "y1_min", "y1_max", "y1_start", "max_tracking_error"] {
        assert!(seg[k].is_number(), "segment key {k}");
    }
    // the GIF: 20 frames per simulated second, each showing the links (palette index 2), the
    // centre of mass (3) and the support reaction (4) on white (0)
    let mut dec =
        gif::DecodeOptions::new().read_info(std::fs::File::open(out.join("robot.gif")).unwrap()).unwrap();
    let mut frames = 0;
    while let Some(f) = dec.read_next_frame().unwrap() {
        for c in [0u8, 1, 2, 3, 4] {
            assert!(f.buffer.contains(&c), "frame {frames} lacks colour {c}");
        }
        frames += 1;
    }
    assert_eq!(frames, 31, "1.5 s at 20 frames per second, both ends included");
    // an invalid scenario fails with the key and line on stderr, exit status 2
    std::fs::write(&scenario, "[robot]\nmodel = \"double-pendulum\"\n[simulation]\ndt = -1.0\n").unwrap();
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_planar"))
        .args(["simulate", scenario.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(status.status.code(), Some(2));
    let err = String::from_utf8_lossy(&status.stderr);
    assert!(err.contains("line 4") && err.contains("simulation.dt"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn looped_robot_keys_name_key_and_line() {
    const LOOP: &str = "[robot]\nmodel = \"four-bar-knee\"\n";
    let ok = parse(&format!("{LOOP}independent = [\"knee\", \"hip\"]\n")).unwrap();
    assert_eq!(ok.spec.independent, ["knee", "hip"]);
    assert_eq!(ok.spec.g.nrows(), 2, "G over the two independent actuated joints");
    assert_eq!(ok.spec.y3c.len(), 1);
    let cases: &[(&str, usize, &str)] = &[
        // missing: the error points at the robot table
        (LOOP, 1, "name its 2 independent"),
        (&format!("{LOOP}independent = [\"knee\"]\n"), 3, "expected 2"),
        (&format!("{LOOP}independent = [\"knee\", \"elbow\"]\n"), 3, "no joint `elbow`"),
        (&format!("{LOOP}independent = [\"ankle\", \"hip\"]\n"), 3, "support"),
        (&format!("{LOOP}independent = [\"hip\", \"hip\"]\n"), 3, "twice"),
        (&format!("{HEAD}independent = [\"q2\", \"q3\"]\n"), 3, "kinematic tree"),
    ];
    for (text, line, needle) in cases {
        match parse(text) {
            Err(ScenarioError::Invalid { key, line: l, reason, .. }) => {
                assert_eq!(key, "robot.independent", "{text}: {reason}");
                assert_eq!(l, *line, "{text}: {reason}");
                assert!(reason.contains(needle), "{text}: {reason}");
            }
            other => panic!("{text}: {other:?}"),
        }
    }
    // G, effort limits and y3 commands are sized by the independent joints (2), not nv - 1 (4)
    let base = format!("{LOOP}independent = [\"knee\", \"hip\"]\n");
    for (tail, key, line) in [
        ("effort_limits = [10.0, 10.0, 10.0, 10.0]\n", "robot.effort_limits", 4),
        ("[mapping]\ng = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n", "mapping.g", 5),
        ("[[commands.y3]]\n[[commands.y3]]\n", "commands.y3", 4),
    ] {
        match parse(&format!("{base}{tail}")) {
            Err(ScenarioError::Invalid { key: k, line: l, reason, .. }) => {
                assert_eq!(k, key, "{tail}: {reason}");
                assert_eq!(l, line, "{tail}: {reason}");
            }
            other => panic!("{tail}: {other:?}"),
        }
    }
    assert!(parse(&format!("{base}effort_limits = [10.0, 20.0]\n")).is_ok());
}

#[test]
fn cli_runs_the_looped_robot() {
    let dir = std::env::temp_dir().join(format!("planar-exp-cli-loop-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // the example scenario, shortened to its first hip motion
    let full = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/four_bar_knee.toml"))
        .unwrap()
        .replace("duration = 7.0", "duration = 1.0")
        .replace("compare_without_feedforward = true", "compare_without_feedforward = false");
    let scenario = dir.join("loop.toml");
    std::fs::write(&scenario, full).unwrap();
    let out = dir.join("out");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_planar"))
        .args(["simulate", scenario.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&status.stdout);
    assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
    assert!(stdout.contains("balanced throughout") && stdout.contains("loop closure"), "{stdout}");
    for f in ["trace.csv", "summary.json", "panels.png", "robot.gif"] {
        let m = std::fs::metadata(out.join(f)).unwrap_or_else(|_| panic!("{f} written"));
        assert!(m.len() > 100, "{f} is not empty");
    }
    let csv = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for c in ["ankle", "knee", "knee_follow", "knee_rear", "hip", "tau_knee", "tau_hip", "reaction_y"] {
        assert!(header.contains(&c), "column {c} in {header:?}");
    }
    assert!(!header.contains(&"tau_knee_follow") && !header.contains(&"tau_ankle"), "{header:?}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["fallen"], false);
    assert!(json["loop_residual"].as_f64().unwrap() < 1e-9, "{}", json["loop_residual"]);
    let _ = std::fs::remove_dir_all(&dir);
}
