//! `planar inspect ROBOT.urdf`: the planar model reduced from a URDF file.

use planar::multibody::urdf::{self, JointRole, LoadOptions, PlaneChoice, Report};
use planar::multibody::{JointType, Model};
use serde_json::{Value, json};

/// The options that say how a URDF file is reduced (shared by `inspect` and `dynamics`); the
/// default is the command line's (`--plane auto`, nothing else).
#[derive(clap::Args, Debug, Clone)]
pub struct ModelArgs {
    /// The plane: xz (sagittal), xy, yz, auto, or a normal `nx,ny,nz` (world coordinates; it
    /// may start with a minus sign).
    #[arg(long, default_value = "auto", value_name = "P", allow_hyphen_values = true)]
    pub plane: String,
    /// Lock a joint at a value (rad or m); repeatable.
    #[arg(long = "lock", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub locks: Vec<String>,
    /// Lock every joint that does not move in the plane (at 0, or at its --lock value).
    #[arg(long)]
    pub lock_nonplanar: bool,
    /// Give the root link a 3-DoF planar floating base.
    #[arg(long)]
    pub floating: bool,
    /// Areal density (kg/m^2) for links without an inertial (mass from their shapes).
    #[arg(long, value_name = "RHO", allow_negative_numbers = true)]
    pub density: Option<f64>,
    /// Repair an inertia tensor that is slightly not positive semi-definite (nearest positive
    /// semi-definite tensor, with a warning).
    #[arg(long)]
    pub repair_inertia: bool,
    /// Weld every moving joint whose subtree has no mass (with a warning listing them).
    #[arg(long)]
    pub lock_massless: bool,
    /// The deepest nesting of XML elements accepted [default: 100].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub max_depth: Option<usize>,
    /// The largest URDF file accepted, in bytes (suffixes K, M, G: powers of 1024) [default: 64M].
    #[arg(long, value_name = "BYTES", value_parser = parse_bytes, allow_negative_numbers = true)]
    pub max_file_size: Option<u64>,
    /// The largest mesh file read, in bytes (suffixes K, M, G) [default: 128M]; larger meshes
    /// are skipped with a warning.
    #[arg(long, value_name = "BYTES", value_parser = parse_bytes, allow_negative_numbers = true)]
    pub max_mesh_size: Option<u64>,
}

impl Default for ModelArgs {
    fn default() -> Self {
        ModelArgs {
            plane: "auto".into(),
            locks: Vec::new(),
            lock_nonplanar: false,
            floating: false,
            density: None,
            repair_inertia: false,
            lock_massless: false,
            max_depth: None,
            max_file_size: None,
            max_mesh_size: None,
        }
    }
}

/// A byte count with an optional binary suffix: `4096`, `64K`, `64M`, `1G` (also `KiB`, `MB`...).
pub fn parse_bytes(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let digits = t.find(|c: char| !c.is_ascii_digit()).unwrap_or(t.len());
    let (n, unit) = t.split_at(digits);
    let n: u64 =
        n.parse().map_err(|_| format!("`{s}`: expected a number of bytes like 4096, 64K, 64M or 1G"))?;
    let shift = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 0,
        "k" | "kb" | "kib" => 10,
        "m" | "mb" | "mib" => 20,
        "g" | "gb" | "gib" => 30,
        _ => return Err(format!("`{s}`: unknown unit `{unit}` (expected K, M or G)")),
    };
    n.checked_mul(1u64 << shift).ok_or_else(|| format!("`{s}`: too large"))
}

impl ModelArgs {
    /// The loader options these arguments describe.
    pub fn options(&self) -> Result<LoadOptions, String> {
        let plane: PlaneChoice = self.plane.parse()?;
        let mut locks = Vec::new();
        for l in &self.locks {
            let (name, value) =
                l.split_once('=').ok_or_else(|| format!("--lock `{l}`: expected NAME=VALUE"))?;
            let v: f64 =
                value.trim().parse().map_err(|_| format!("--lock `{l}`: `{value}` is not a number"))?;
            locks.push((name.trim().to_string(), v));
        }
        let d = LoadOptions::default();
        Ok(LoadOptions {
            plane,
            locks,
            lock_nonplanar: self.lock_nonplanar,
            floating_base: self.floating,
            density: self.density,
            repair_inertia: self.repair_inertia,
            lock_massless: self.lock_massless,
            max_depth: self.max_depth.unwrap_or(d.max_depth),
            max_file_size: self.max_file_size.unwrap_or(d.max_file_size),
            max_mesh_size: self.max_mesh_size.unwrap_or(d.max_mesh_size),
            ..d
        })
    }
}

/// Arguments of `planar inspect`.
#[derive(clap::Args, Debug, Default)]
pub struct Args {
    /// The URDF file.
    pub robot: String,
    /// How to reduce it.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Re-root the model on this link (a body or a welded link), standing on a passive
    /// revolute support joint at the --contact point, and show the re-rooted joint order.
    #[arg(long, value_name = "LINK", requires = "contact")]
    pub stance: Option<String>,
    /// The contact point `x,y` in the stance link's planar frame (metres).
    #[arg(long, value_name = "X,Y", requires = "stance", allow_hyphen_values = true, value_parser = parse_point)]
    pub contact: Option<[f64; 2]>,
}

/// A planar point `x,y` of two finite numbers.
fn parse_point(s: &str) -> Result<[f64; 2], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("`{s}`: expected two numbers `x,y`"))?;
    match v[..] {
        [x, y] if x.is_finite() && y.is_finite() => Ok([x, y]),
        _ => Err(format!("`{s}`: expected two finite numbers `x,y`")),
    }
}

/// The model re-rooted on a stance link, as `planar inspect --stance` shows it.
pub struct Stance {
    /// The stance link.
    pub link: String,
    /// The contact point in its planar frame.
    pub contact: [f64; 2],
    /// The re-rooted model and how its joints relate to the URDF model's.
    pub rerooted: planar::multibody::reroot::Rerooted,
}

/// Re-roots `model` as `--stance LINK --contact X,Y` ask (as a scenario's `robot.stance` does).
pub fn stance(file: &str, model: &Model, link: &str, contact: [f64; 2]) -> Result<Stance, String> {
    let rerooted = planar::multibody::reroot::reroot(model, link, contact, &Default::default())
        .map_err(|e| format!("{file}: --stance {link}: {e}"))?;
    Ok(Stance { link: link.to_string(), contact, rerooted })
}

/// Each joint of the re-rooted model: its name, type, and where it comes from.
fn stance_joints(s: &Stance) -> Vec<(String, &'static str, String)> {
    use planar::multibody::reroot::JointOrigin;
    let m = &s.rerooted.model;
    (1..m.nb())
        .map(|i| {
            let from = match s.rerooted.joints[i - 1] {
                JointOrigin::Support => "support at the contact".to_string(),
                JointOrigin::Joint { sign, .. } if sign < 0.0 => "reversed (q' = -q)".to_string(),
                JointOrigin::Joint { .. } => "kept".to_string(),
            };
            (m.joint_names()[i].clone(), joint_type_name(&m.joint_types()[i]), from)
        })
        .collect()
}

/// The JSON of a re-rooted model.
pub fn describe_stance(s: &Stance) -> Value {
    let m = &s.rerooted.model;
    let joints: Vec<Value> = stance_joints(s)
        .into_iter()
        .enumerate()
        .map(|(i, (name, ty, from))| {
            json!({"index": i, "name": name, "type": ty, "parent": m.body_names()[m.parents()[i + 1]],
                   "body": m.body_names()[i + 1], "origin": from})
        })
        .collect();
    json!({"link": s.link, "contact": s.contact, "dof": m.nv(), "joints": joints, "dropped": s.rerooted.dropped})
}

/// Loads a URDF file and turns every error into one line that names the file.
pub fn load(file: &str, args: &ModelArgs) -> Result<(Model, Report), String> {
    let options = args.options().map_err(|e| format!("{file}: {e}"))?;
    urdf::load(file, &options).map_err(|e| {
        let msg = e.to_string().replace('\n', " ");
        if msg.starts_with(file) { msg } else { format!("{file}: {msg}") }
    })
}

fn joint_type_name(t: &JointType) -> &'static str {
    match t {
        JointType::Revolute => "revolute",
        JointType::RevoluteCw => "revolute (clockwise)",
        JointType::Prismatic { .. } => "prismatic",
    }
}

/// The JSON description of a reduced model.
pub fn describe(model: &Model, report: &Report) -> Value {
    let joints: Vec<Value> = (1..model.nb())
        .map(|i| {
            let l = &model.limits()[i];
            let mut j = json!({
                "name": model.joint_names()[i],
                "index": i - 1,
                "type": joint_type_name(&model.joint_types()[i]),
                "parent": model.body_names()[model.parents()[i]],
                "body": model.body_names()[i],
                "damping": model.damping()[i],
                "friction": model.friction()[i],
            });
            // a limit that does not exist (infinite) is left out: JSON has no infinity, and
            // no `null` stands in for one
            for (key, v) in
                [("lower", l.lower), ("upper", l.upper), ("velocity", l.velocity), ("effort", l.effort)]
            {
                if v.is_finite() {
                    j[key] = json!(v);
                }
            }
            if let JointType::Prismatic { axis } = model.joint_types()[i] {
                j["axis"] = json!(axis);
            }
            j
        })
        .collect();
    let bodies: Vec<Value> = (1..model.nb())
        .map(|i| {
            let ine = &model.inertias()[i];
            json!({
                "name": model.body_names()[i],
                "mass": ine.m,
                "com": ine.com(),
                "inertia": ine.i_com(),
            })
        })
        .collect();
    let urdf_joints: Vec<Value> = report
        .joints
        .iter()
        .map(|j| {
            let role = match &j.role {
                JointRole::Moving { index } => json!({"moving": index}),
                JointRole::Fixed => json!("fixed"),
                JointRole::Locked { value, nonplanar } => json!({"locked": value, "nonplanar": nonplanar}),
                JointRole::Planar { indices } => json!({"planar": indices}),
            };
            json!({"name": j.name, "urdf_type": j.urdf_type, "parent": j.parent, "child": j.child,
                   "axis_world": j.axis_world, "role": role})
        })
        .collect();
    let links: Vec<Value> = report
        .links
        .iter()
        .map(|l| {
            json!({"name": l.name, "body": model.body_names()[l.body], "mass": l.mass, "com": l.com,
                   "inertia": l.i_com, "inertia_source": l.inertia_source, "pose": l.pose_world})
        })
        .collect();
    let shapes: Vec<Value> = report
        .geometry
        .shapes
        .iter()
        .map(|s| json!({"link": s.link, "kind": s.kind.name(), "source": s.source}))
        .collect();
    let mimics: Vec<Value> = report
        .mimics
        .iter()
        .map(
            |m| json!({"joint": m.joint, "leader": m.leader, "multiplier": m.multiplier, "offset": m.offset}),
        )
        .collect();
    let loops: Vec<Value> = report
        .loop_joints
        .iter()
        .map(|l| {
            json!({"name": l.raw.name, "type": format!("{:?}", l.raw.kind).to_lowercase(),
                        "parent": l.raw.parent, "child": l.raw.child})
        })
        .collect();
    json!({
        "robot": report.robot,
        "file": report.file,
        "plane": {
            "name": report.plane.name,
            "normal": report.plane.normal,
            "x_axis": report.plane.x_axis,
            "y_axis": report.plane.y_axis,
            "detected": report.plane.detected,
        },
        "gravity": report.gravity,
        "root": report.root,
        "floating_base": report.floating_base,
        "dof": model.nv(),
        "total_mass": model.total_mass(),
        "joints": joints,
        "bodies": bodies,
        "frames": model.frames().iter().map(|f| f.name.clone()).collect::<Vec<_>>(),
        "urdf_joints": urdf_joints,
        "links": links,
        "shapes": shapes,
        "mimic": mimics,
        "loop_joints": loops,
        "warnings": report.warnings,
    })
}

fn fmt_bound(x: f64) -> String {
    if x.is_finite() { format!("{x}") } else { "unlimited".into() }
}

fn fmt_limit(lo: f64, hi: f64) -> String {
    if lo.is_finite() || hi.is_finite() { format!("[{lo:.4}, {hi:.4}]") } else { "unlimited".into() }
}

/// The text description of a reduced model.
pub fn text(model: &Model, report: &Report) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let p = &report.plane;
    let _ = writeln!(s, "robot `{}` from {}", report.robot, report.file);
    let _ = writeln!(
        s,
        "plane {} ({}): normal ({:.3}, {:.3}, {:.3}), x = ({:.3}, {:.3}, {:.3}), y = ({:.3}, {:.3}, {:.3}); gravity ({:.4}, {:.4})",
        p.name,
        if p.detected { "detected" } else { "forced" },
        p.normal[0],
        p.normal[1],
        p.normal[2],
        p.x_axis[0],
        p.x_axis[1],
        p.x_axis[2],
        p.y_axis[0],
        p.y_axis[1],
        p.y_axis[2],
        report.gravity[0],
        report.gravity[1]
    );
    let _ = writeln!(
        s,
        "root `{}`{}; {} degrees of freedom; total mass {:.6} kg",
        report.root,
        if report.floating_base { " (planar floating base)" } else { "" },
        model.nv(),
        model.total_mass()
    );
    let _ = writeln!(s, "\n  q  {:<24} {:<21} {:<40} limits", "joint", "type", "parent -> body");
    for i in 1..model.nb() {
        let l = &model.limits()[i];
        let _ = writeln!(
            s,
            "{:>3}  {:<24} {:<21} {:<40} {} effort {} velocity {}",
            i - 1,
            model.joint_names()[i],
            joint_type_name(&model.joint_types()[i]),
            format!("{} -> {}", model.body_names()[model.parents()[i]], model.body_names()[i]),
            fmt_limit(l.lower, l.upper),
            fmt_bound(l.effort),
            fmt_bound(l.velocity)
        );
    }
    let _ = writeln!(
        s,
        "\n  body                       mass [kg]   com [m] (body frame)      inertia about com [kg m^2]"
    );
    for i in 1..model.nb() {
        let ine = &model.inertias()[i];
        let c = ine.com();
        let _ = writeln!(
            s,
            "  {:<24} {:>10.6}   ({:>9.5}, {:>9.5})   {:>12.6e}",
            model.body_names()[i],
            ine.m,
            c[0],
            c[1],
            ine.i_com()
        );
    }
    let locked: Vec<String> = report
        .joints
        .iter()
        .filter_map(|j| match j.role {
            JointRole::Locked { value, nonplanar } => {
                Some(format!("{} = {value}{}", j.name, if nonplanar { " (not planar)" } else { "" }))
            }
            _ => None,
        })
        .collect();
    if !locked.is_empty() {
        let _ = writeln!(s, "\nlocked: {}", locked.join(", "));
    }
    let welded: Vec<&str> =
        report.joints.iter().filter(|j| j.role == JointRole::Fixed).map(|j| j.child.as_str()).collect();
    if !welded.is_empty() {
        let _ = writeln!(s, "welded links (frames): {}", welded.join(", "));
    }
    for m in &report.mimics {
        let _ = writeln!(s, "mimic: {} = {} * {} + {}", m.joint, m.multiplier, m.leader, m.offset);
    }
    for l in &report.loop_joints {
        let _ =
            writeln!(s, "loop joint: {} ({:?}) {} -- {}", l.raw.name, l.raw.kind, l.raw.parent, l.raw.child);
    }
    let _ = writeln!(s, "shapes: {}", report.geometry.shapes.len());
    if report.warnings.is_empty() {
        let _ = writeln!(s, "no warnings");
    } else {
        let _ = writeln!(s, "{} warnings:", report.warnings.len());
        for w in &report.warnings {
            let _ = writeln!(s, "  warning: {w}");
        }
    }
    s
}

/// Writes to stdout; a closed pipe (`planar inspect ... | head`) is not an error.
pub fn emit(s: &str) -> super::CliResult {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(s.as_bytes()).and_then(|_| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(format!("stdout: {e}")),
        _ => Ok(()),
    }
}

/// The text of a re-rooted model.
pub fn stance_text(s: &Stance) -> String {
    use std::fmt::Write;
    let m = &s.rerooted.model;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "\nre-rooted on `{}` at ({}, {}): {} degrees of freedom; dropped {}",
        s.link,
        s.contact[0],
        s.contact[1],
        m.nv(),
        s.rerooted.dropped.join(", ")
    );
    let _ = writeln!(out, "  q  {:<24} {:<21} {:<40} from", "joint", "type", "parent -> body");
    for (i, (name, ty, from)) in stance_joints(s).into_iter().enumerate() {
        let edge = format!("{} -> {}", m.body_names()[m.parents()[i + 1]], m.body_names()[i + 1]);
        let _ = writeln!(out, "{i:>3}  {name:<24} {ty:<21} {edge:<40} {from}");
    }
    out
}

/// Runs the subcommand.
pub fn run(args: Args) -> super::CliResult {
    let (model, report) = load(&args.robot, &args.model)?;
    let stance = match (&args.stance, args.contact) {
        (Some(link), Some(c)) => Some(stance(&args.robot, &model, link, c)?),
        _ => None,
    };
    if args.json {
        let mut v = describe(&model, &report);
        if let Some(s) = &stance {
            v["stance"] = describe_stance(s);
        }
        let s = serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?;
        emit(&format!("{s}\n"))
    } else {
        let mut t = text(&model, &report);
        if let Some(s) = &stance {
            t.push_str(&stance_text(s));
        }
        emit(&t)
    }
}
