//! `planar balance`: the balance plant gains, the controller's gains and its torques at one
//! state, for a built-in model or a URDF robot.
//!
//! ```text
//! planar balance (ROBOT.urdf (--support JOINT | --stance LINK --contact X,Y)
//!                 | --model triple-pendulum | --model double-pendulum)
//!                --q V --qd V [--G ROWS] [--p P] [--y2c POS,VEL,ACC,JERK] [--y3c POS,VEL,ACC]
//!                [--feedforward none|ramp|parabola|paper] [--y1dot exact|neglect]
//!                [--y3-poles A,B] [--json]
//!                [--plane P] [--lock NAME=VALUE]... [--lock-nonplanar] [--floating] [--density RHO]
//! ```
//!
//! Vectors are in the order of the model's joints (the support joint first); `ROWS` are the
//! rows of G over the actuated joints in model order, like `"1,0;-1,1"`; commands are in y
//! coordinates (`y = G^-1 q_a`), and default to holding the current y. A URDF robot is reduced
//! with the options of `planar inspect` (the plane, locks, a floating root, a density).

use planar::balance::{
    BalanceSystem, Controller, FeedForward, Mapping, Output, PlantGains, Poles, Reference, Settings,
    TimeConstant, Y1Dot,
};
use planar::multibody::{Model, Real, models};
use serde_json::{Value, json};
use std::path::PathBuf;

/// Built-in models.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum BuiltIn {
    /// The paper's section 5 triple pendulum (joints q1, q2, q3).
    TriplePendulum,
    /// A double pendulum (joints q1, q2), the paper's sections 2-3.
    DoublePendulum,
}

/// Feed-forward choices (see `planar_balance::FeedForward`).
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FeedForwardArg {
    /// `Lc = Lc dot = Lc ddot = 0`.
    None,
    /// Eq. 31 alone.
    Ramp,
    /// Eqs. 31 and 32.
    Parabola,
    /// Eqs. 41 and 32 with `Lc ddot = y2c jerk / Y1` (section 5).
    #[default]
    Paper,
}

/// How dY1/dt enters eq. 32.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Y1DotArg {
    /// Exact derivative along the motion.
    #[default]
    Exact,
    /// Neglected.
    Neglect,
}

/// Arguments of `planar balance`.
#[derive(clap::Args, Debug, Default)]
pub struct Args {
    /// A URDF robot (instead of --model).
    #[arg(conflicts_with = "model")]
    pub robot: Option<PathBuf>,
    /// A built-in model.
    #[arg(long, value_enum)]
    pub model: Option<BuiltIn>,
    /// The passive support joint (a revolute joint on the base, ancestor of every body);
    /// default: the model's first joint.
    #[arg(long, conflicts_with = "stance")]
    pub support: Option<String>,
    /// Re-root the robot at this link, standing on a pin at --contact.
    #[arg(long, requires = "contact")]
    pub stance: Option<String>,
    /// The contact point `X,Y` in the stance link's coordinates.
    #[arg(long, allow_hyphen_values = true, requires = "stance")]
    pub contact: Option<String>,
    /// Joint positions, comma-separated, support joint first.
    #[arg(long, allow_hyphen_values = true)]
    pub q: String,
    /// Joint velocities, comma-separated, support joint first.
    #[arg(long, allow_hyphen_values = true)]
    pub qd: String,
    /// Rows of G over the actuated joints, `;`-separated (default: the identity).
    #[arg(long = "G", allow_hyphen_values = true)]
    pub g: Option<String>,
    /// The balance controller's four poles at -P (rad/s; positive).
    #[arg(long, default_value_t = 7.0, allow_negative_numbers = true)]
    pub p: Real,
    /// The command for y2: `POS,VEL,ACC,JERK` (default: hold the current y2).
    #[arg(long, allow_hyphen_values = true)]
    pub y2c: Option<String>,
    /// The commands for y3: `POS,VEL,ACC` per coordinate, `;`-separated (default: hold).
    #[arg(long, allow_hyphen_values = true)]
    pub y3c: Option<String>,
    /// Feed-forward terms.
    #[arg(long, value_enum, default_value_t = FeedForwardArg::Paper)]
    pub feedforward: FeedForwardArg,
    /// dY1/dt in eq. 32.
    #[arg(long, value_enum, default_value_t = Y1DotArg::Exact)]
    pub y1dot: Y1DotArg,
    /// The poles -A, -B of the y3 PD law.
    #[arg(long = "y3-poles", default_value = "14,14", allow_hyphen_values = true)]
    pub y3_poles: String,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// How a URDF robot is reduced to its plane (as for `planar inspect`).
    #[command(flatten)]
    pub reduce: super::inspect::ModelArgs,
}

fn numbers(what: &str, s: &str) -> Result<Vec<Real>, String> {
    s.split(',')
        .map(|t| t.trim())
        .filter(|t| !t.is_empty())
        .map(|t| {
            let v: Real = t.parse().map_err(|_| format!("--{what}: `{t}` is not a number"))?;
            if v.is_finite() { Ok(v) } else { Err(format!("--{what}: `{t}` is not finite")) }
        })
        .collect()
}

fn sized(what: &str, s: &str, n: usize) -> Result<Vec<Real>, String> {
    let v = numbers(what, s)?;
    if v.len() != n {
        return Err(format!("--{what}: expected {n} values, got {}", v.len()));
    }
    Ok(v)
}

fn load_model(args: &Args) -> Result<(Model, String), String> {
    let model = match (&args.robot, args.model) {
        (Some(path), None) => super::inspect::load(&path.to_string_lossy(), &args.reduce)?.0,
        (None, Some(BuiltIn::TriplePendulum)) => models::triple_pendulum(),
        (None, Some(BuiltIn::DoublePendulum)) => models::double_pendulum(),
        (None, None) => return Err("give a URDF file or --model triple-pendulum|double-pendulum".into()),
        (Some(_), Some(_)) => return Err("give either a URDF file or --model, not both".into()),
    };
    if let Some(link) = &args.stance {
        let c = sized("contact", args.contact.as_deref().unwrap_or(""), 2)?;
        let r = planar::multibody::reroot::reroot(&model, link, [c[0], c[1]], &Default::default())
            .map_err(|e| e.to_string())?;
        let support = r.model.joint_names()[1].clone();
        return Ok((r.model, support));
    }
    let support = match &args.support {
        Some(s) => s.clone(),
        None => model.joint_names().get(1).cloned().ok_or("the model has no joints")?,
    };
    Ok((model, support))
}

/// Runs the subcommand.
pub fn run(args: Args) -> super::CliResult {
    let (model, support) = load_model(&args)?;
    let n = model.nv();
    // a vector over the joints: a wrong length lists them
    let joints = model.joint_names_in_order().join(", ");
    let over_joints =
        |what: &str, s: &str| sized(what, s, n).map_err(|e| format!("{e} (joints, support first: {joints})"));
    let q = over_joints("q", &args.q)?;
    let qd = over_joints("qd", &args.qd)?;
    let na = n.saturating_sub(1);
    let mapping = match &args.g {
        None => Mapping::identity(na.max(1)),
        Some(rows) => {
            let rows: Vec<Vec<Real>> = rows.split(';').map(|r| numbers("G", r)).collect::<Result<_, _>>()?;
            if rows.len() != na || rows.iter().any(|r| r.len() != na) {
                return Err(format!("--G: expected {na} rows of {na} values (the actuated joints)"));
            }
            Mapping::from_rows(&rows)
        }
    }
    .map_err(|e| e.to_string())?;
    let sys = BalanceSystem::new(&model, &support, mapping).map_err(|e| e.to_string())?;
    let poles = sized("y3-poles", &args.y3_poles, 2)?;
    let settings = Settings {
        poles: Poles::Repeated(args.p),
        feedforward: match args.feedforward {
            FeedForwardArg::None => FeedForward::None,
            FeedForwardArg::Ramp => FeedForward::Ramp,
            FeedForwardArg::Parabola => FeedForward::Parabola,
            FeedForwardArg::Paper => FeedForward::Paper,
        },
        y1_dot: match args.y1dot {
            Y1DotArg::Exact => Y1Dot::Exact,
            Y1DotArg::Neglect => Y1Dot::Neglect,
        },
        y3_poles: [poles[0], poles[1]],
        ..Default::default()
    };
    let mut y = vec![0.0; na];
    sys.y_from_q(&q, &mut y).map_err(|e| e.to_string())?;
    let mut reference = Reference::hold(&y);
    if let Some(s) = &args.y2c {
        let v = sized("y2c", s, 4)?;
        reference.y2 = [v[0], v[1], v[2], v[3]];
    }
    if let Some(s) = &args.y3c {
        let parts: Vec<&str> = s.split(';').collect();
        if parts.len() != na - 1 {
            return Err(format!("--y3c: expected {} triples POS,VEL,ACC separated by `;`", na - 1));
        }
        for (k, p) in parts.iter().enumerate() {
            let v = sized("y3c", p, 3)?;
            reference.y3[k] = [v[0], v[1], v[2]];
        }
    }
    if !(args.p.is_finite() && args.p > 0.0) {
        return Err(format!("--p: the poles sit at -P, so P must be positive and finite, got {}", args.p));
    }
    let mut ctrl = Controller::new(sys, settings).map_err(|e| e.to_string())?;
    let out = ctrl.step(0.0, &q, &qd, &reference).map_err(|e| e.to_string())?.clone();
    let pg = ctrl.plant_gains().clone();
    let report = to_json(&model, &support, ctrl.mapping(), &pg, &out, args.p);
    if let Some(path) = first_non_finite(&report, "") {
        return Err(format!(
            "`{path}` is not finite: the state is beyond what the balance model can be evaluated at"
        ));
    }
    if args.json {
        let text = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
        super::out(&format!("{text}\n"));
    } else {
        print_text(&model, &pg, &out);
    }
    Ok(())
}

/// The key path of the first value that is not a finite number (serde_json writes NaN and the
/// infinities as `null`), if any.
fn first_non_finite(v: &Value, path: &str) -> Option<String> {
    match v {
        Value::Null => Some(path.to_string()),
        Value::Number(n) => n.as_f64().is_some_and(|x| !x.is_finite()).then(|| path.to_string()),
        Value::Array(a) => {
            a.iter().enumerate().find_map(|(i, x)| first_non_finite(x, &format!("{path}[{i}]")))
        }
        Value::Object(o) => o.iter().find_map(|(k, x)| {
            first_non_finite(x, &if path.is_empty() { k.clone() } else { format!("{path}.{k}") })
        }),
        _ => None,
    }
}

/// Tc and its kind; an unbounded Tc has no value (the key is left out).
fn tc_value(tc: TimeConstant) -> (Option<Real>, &'static str) {
    match tc {
        TimeConstant::Real(t) => (Some(t), "real"),
        TimeConstant::Imaginary(t) => (Some(t), "imaginary"),
        TimeConstant::Unbounded => (None, "unbounded"),
    }
}

fn to_json(model: &Model, support: &str, mapping: &Mapping, pg: &PlantGains, out: &Output, p: Real) -> Value {
    let names = model.joint_names_in_order();
    let g = mapping.g();
    let g_rows: Vec<Vec<Real>> = (0..g.nrows()).map(|i| g.row(i).iter().copied().collect()).collect();
    let (tc, tc_kind) = tc_value(pg.tc);
    let mut first = json!({
        "joints": names,
        "support": support,
        "actuated": &names[1..],
        "G": g_rows,
        "mass": pg.mass,
        "com": pg.com,
        "support_point": pg.support,
        "L": pg.l,
        "Ldot": pg.l_dot,
        "Lddot": pg.l_ddot,
        "H01": pg.h01,
        "H11": pg.h11,
        "H02": pg.h02,
        "H12": pg.h12,
        "H03": pg.h03,
        "H13": pg.h13,
        "D": pg.d,
        "E": pg.e,
        "Y1": pg.y1,
        "Y2": pg.y2,
        "Y3": pg.y3,
        "Tc_kind": tc_kind,
    });
    if let Some(t) = tc {
        first["Tc"] = json!(t);
    }
    if let Some((a, b)) = pg.suggested_p() {
        first["suggested_p"] = json!([a, b]);
    }
    let mut second = json!({
        "Gv": pg.gv,
        "Gv_joints": pg.gv_joints,
        "Y1dot": pg.y1_dot,
        "y": pg.y,
        "yd": pg.yd,
        "p": p,
        "gains": { "kdd": out.gains.kdd, "kd": out.gains.kd, "kL": out.gains.kl, "kq": out.gains.kq },
        "Lc": out.l_ref,
        "Lddd": out.l_ddd,
        "tau0": out.tau0,
        "u": out.u,
        "ydd": out.ydd,
        "tau": &out.tau[1..],
        "qdd": out.qdd,
        "ground_reaction": {
            "fx": out.ground.fx,
            "fy": out.ground.fy,
            "moment": out.ground.moment,
            "lifts_off": out.diagnostics.lifts_off,
        },
        "warnings": out.diagnostics.messages(model),
    });
    // the friction a lifting foot would need is unbounded: left out
    if out.ground.friction_needed.is_finite() {
        second["ground_reaction"]["friction_needed"] = json!(out.ground.friction_needed);
    }
    if let (Value::Object(a), Value::Object(b)) = (&mut first, second) {
        a.extend(b);
    }
    first
}

fn print_text(model: &Model, pg: &PlantGains, out: &Output) {
    use crate::say as println;
    let names = model.joint_names_in_order();
    println!("support joint {}, actuated {}", names[0], names[1..].join(", "));
    println!(
        "mass {:.6} kg, centre of mass [{:.6}, {:.6}] m from the support",
        pg.mass, pg.com[0], pg.com[1]
    );
    println!("L {:.6}, L dot {:.6}, L ddot {:.6}", pg.l, pg.l_dot, pg.l_ddot);
    println!("H01 {:.6}, H11 {:.6}, H02 {:.6}, H12 {:.6}, D {:.6e}", pg.h01, pg.h11, pg.h02, pg.h12, pg.d);
    println!("Y1 {:.6}, Y2 {:.6}, Y3 {:?}, dY1/dt {:.6}", pg.y1, pg.y2, pg.y3, pg.y1_dot);
    match pg.tc {
        TimeConstant::Real(t) => {
            let (a, b) = pg.suggested_p().unwrap_or((0.0, 0.0));
            println!("Tc {t:.6} s (suggested p {a:.3} to {b:.3} rad/s)");
        }
        TimeConstant::Imaginary(t) => println!("Tc imaginary: i {t:.6} s (stable hanging equilibrium)"),
        TimeConstant::Unbounded => println!("Tc unbounded (c_y = 0)"),
    }
    println!("Gv(y2) {:.6} m; Gv per joint {:?}", pg.gv, pg.gv_joints);
    let k = out.gains;
    println!("gains kdd {:.6}, kd {:.6}, kL {:.6}, kq {:.6}", k.kdd, k.kd, k.kl, k.kq);
    println!("L ddd {:.6}, tau0 {:.6} N", out.l_ddd, out.tau0);
    for (i, name) in names.iter().enumerate().skip(1) {
        println!("  {name}: tau {:.6}, qdd {:.6}", out.tau[i], out.qdd[i]);
    }
    println!("  {}: qdd {:.6} (passive)", names[0], out.qdd[0]);
    let gr = out.ground;
    println!(
        "ground reaction fx {:.6} N, fy {:.6} N, friction needed {:.4}",
        gr.fx, gr.fy, gr.friction_needed
    );
    for w in out.diagnostics.messages(model) {
        println!("warning: {w}");
    }
}
