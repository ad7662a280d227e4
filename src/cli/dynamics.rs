//! `planar dynamics ROBOT.urdf --q V [--qd V] [--qdd V | --tau V] [--derivatives]`: dynamics
//! quantities of a URDF robot reduced to its plane, at one state.

use super::inspect::{ModelArgs, emit, load};
use planar::multibody::loops;
use planar::multibody::{
    AbaDerivatives, Data, ExternalForces, Model, RneaDerivatives, aba, aba_derivatives, bias_forces,
    center_of_mass, crba, gravity_torques, kinetic_energy, potential_energy, rnea, rnea_derivatives,
};
use serde_json::{Value, json};

/// Tolerance on the loop-closure residual of a given state (m or rad).
const LOOP_TOL: f64 = 1e-9;

/// Arguments of `planar dynamics`.
#[derive(clap::Args, Debug, Default)]
pub struct Args {
    /// The URDF file.
    pub robot: String,
    /// Joint positions, comma separated, in the order of the `joints` list.
    #[arg(long, value_name = "V", allow_hyphen_values = true)]
    pub q: String,
    /// Joint velocities (default zeros).
    #[arg(long, value_name = "V", allow_hyphen_values = true)]
    pub qd: Option<String>,
    /// Joint accelerations: also print the inverse dynamics `tau` (of the spanning tree, without
    /// loop-closure forces, for a file with loop joints).
    #[arg(long, value_name = "V", allow_hyphen_values = true, conflicts_with = "tau")]
    pub qdd: Option<String>,
    /// Joint forces: also print the forward dynamics `qdd` (satisfying the loop constraints,
    /// with `constraint_residual` and `constraint_forces`, for a file with loop joints).
    #[arg(long, value_name = "V", allow_hyphen_values = true)]
    pub tau: Option<String>,
    /// For a file with loop joints: project q and qd onto the constraints instead of refusing
    /// an inconsistent state.
    #[arg(long)]
    pub assemble: bool,
    /// How to reduce the URDF.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Also print the partial derivatives (row-major, row i the output i, column j the variable
    /// j): with `--qdd`, `drnea_dq` and `drnea_dqd` of tau; with `--tau`, `daba_dq`, `daba_dqd`
    /// and `daba_dtau` of qdd. For a model without loop joints.
    #[arg(long)]
    pub derivatives: bool,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Parses a comma-separated vector of the model's length.
pub fn parse_vector(flag: &str, s: &str, model: &Model) -> Result<Vec<f64>, String> {
    let n = model.nv();
    let v: Vec<f64> = if s.trim().is_empty() {
        Vec::new()
    } else {
        s.split(',')
            .map(|x| x.trim().parse::<f64>().map_err(|_| format!("--{flag}: `{}` is not a number", x.trim())))
            .collect::<Result<_, _>>()?
    };
    if v.len() != n {
        return Err(format!(
            "--{flag}: expected {n} values (joints: {}), got {}",
            model.joint_names_in_order().join(", "),
            v.len()
        ));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(format!(
            "--{flag}: value {} (joint `{}`) is not finite",
            i,
            model.joint_names_in_order()[i]
        ));
    }
    Ok(v)
}

/// An error naming the first non-finite entry of a result, with its joint: what a state too
/// large for double precision gives (`--qd 1e155` squares to infinity in the bias forces).
fn check_finite(what: &str, values: &[f64], model: &Model) -> Result<(), String> {
    match values.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(i) => {
            let joints = model.joint_names_in_order();
            let at = joints.get(i).map_or(format!("entry {i}"), |j| format!("joint `{j}`"));
            Err(format!(
                "{what} is not finite at {at} ({}): the state is beyond what double precision can hold",
                values[i]
            ))
        }
    }
}

fn matrix_rows(h: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..h.nrows()).map(|r| (0..h.ncols()).map(|c| h[(r, c)]).collect()).collect()
}

/// Runs the subcommand.
pub fn run(args: Args) -> super::CliResult {
    let file = args.robot.clone();
    let (model, _report) = load(&file, &args.model)?;
    let err = |e: planar::multibody::Error| format!("{file}: {e}");
    let q = parse_vector("q", &args.q, &model).map_err(|e| format!("{file}: {e}"))?;
    let qd = match &args.qd {
        Some(s) => parse_vector("qd", s, &model).map_err(|e| format!("{file}: {e}"))?,
        None => vec![0.0; model.nv()],
    };
    let qdd = args
        .qdd
        .as_ref()
        .map(|s| parse_vector("qdd", s, &model))
        .transpose()
        .map_err(|e| format!("{file}: {e}"))?;
    let tau = args
        .tau
        .as_ref()
        .map(|s| parse_vector("tau", s, &model))
        .transpose()
        .map_err(|e| format!("{file}: {e}"))?;

    // a looped model: check (or assemble) the state, then the constrained forward dynamics
    let mut q = q;
    let mut qd = qd;
    let mut looped = None;
    if model.has_loops() {
        let tau_or_zero = tau.clone().unwrap_or_else(|| vec![0.0; model.nv()]);
        let r = loops::solve_looped_dynamics(&model, &q, &qd, &tau_or_zero, args.assemble, LOOP_TOL)
            .map_err(|e| {
                let hint = if args.assemble {
                    ""
                } else {
                    " (use --assemble to project the state onto the constraints)"
                };
                format!("{file}: {e}{hint}")
            })?;
        if r.assembled {
            eprintln!(
                "planar: warning: {file}: q and qd were projected onto the loop constraints (--assemble); \
                 the output shows the assembled state"
            );
        }
        q = r.q.clone();
        qd = r.qd.clone();
        looped = Some(r);
    }
    let mut data = Data::new(&model);
    let h = crba(&model, &mut data, &q).map_err(err)?.clone();
    let c = bias_forces(&model, &mut data, &q, &qd, ExternalForces::None).map_err(err)?.clone();
    let g = gravity_torques(&model, &mut data, &q).map_err(err)?.clone();
    let com = center_of_mass(&model, &mut data, &q).map_err(err)?;
    let ke = kinetic_energy(&model, &mut data, &q, &qd).map_err(err)?;
    let pe = potential_energy(&model, &mut data, &q).map_err(err)?;
    let named = |e: String| format!("{file}: {e}");
    for (j, col) in h.column_iter().enumerate() {
        let what = format!("column `{}` of H (joint-space inertia)", model.joint_names_in_order()[j]);
        check_finite(&what, col.as_slice(), &model).map_err(named)?;
    }
    check_finite("C (bias forces)", c.as_slice(), &model).map_err(named)?;
    check_finite("the gravity torques", g.as_slice(), &model).map_err(named)?;
    check_finite("the centre of mass", &com, &model).map_err(named)?;
    check_finite("the kinetic energy", &[ke], &model).map_err(named)?;
    check_finite("the potential energy", &[pe], &model).map_err(named)?;
    let mut out = json!({
        "joints": model.joint_names_in_order(),
        "q": q,
        "qd": qd,
        "H": matrix_rows(&h),
        "C": c.as_slice(),
        "gravity_torques": g.as_slice(),
        "mass": model.total_mass(),
        "com": com,
        "kinetic_energy": ke,
        "potential_energy": pe,
    });
    if let Some(qdd) = &qdd {
        let t = rnea(&model, &mut data, &q, &qd, qdd, ExternalForces::None).map_err(err)?;
        check_finite("tau (inverse dynamics)", t.as_slice(), &model).map_err(named)?;
        out["qdd"] = json!(qdd);
        out["tau"] = json!(t.as_slice());
    }
    if let Some(r) = &looped {
        check_finite("qdd (constrained forward dynamics)", &r.qdd, &model).map_err(named)?;
        let forces: Vec<f64> = r
            .constraint_forces
            .iter()
            .flat_map(|(_, f)| [f.n, f.fx, f.fy])
            .chain(r.coupling_forces.iter().map(|(_, f)| *f))
            .collect();
        if forces.iter().any(|x| !x.is_finite()) {
            return Err(format!("{file}: a loop-closure force is not finite"));
        }
        out["constraint_residual"] = json!(r.constraint_residual);
        out["velocity_residual"] = json!(r.velocity_residual);
        out["assembled"] = json!(r.assembled);
        if tau.is_some() {
            out["acceleration_residual"] = json!(r.acceleration_residual);
            out["constraint_forces"] = Value::Array(
                r.constraint_forces
                    .iter()
                    .map(|(name, f)| json!({"loop_joint": name, "n": f.n, "fx": f.fx, "fy": f.fy}))
                    .collect(),
            );
            out["coupling_forces"] = Value::Array(
                r.coupling_forces.iter().map(|(name, f)| json!({"joint": name, "force": f})).collect(),
            );
        }
    }
    if let (Some(tau), Some(r)) = (&tau, &looped) {
        out["tau"] = json!(tau);
        out["qdd"] = json!(r.qdd);
    } else if let Some(tau) = &tau {
        let a = aba(&model, &mut data, &q, &qd, tau, ExternalForces::None).map_err(err)?;
        check_finite("qdd (forward dynamics)", a.as_slice(), &model).map_err(named)?;
        out["tau"] = json!(tau);
        out["qdd"] = json!(a.as_slice());
    }
    if args.derivatives {
        derivatives(&model, &mut data, &mut out, (&q, &qd), qdd.as_deref(), tau.as_deref()).map_err(named)?;
    }
    if args.json {
        let s = serde_json::to_string_pretty(&out).map_err(|e| e.to_string())?;
        emit(&format!("{s}\n"))
    } else {
        emit(&text(&out))
    }
}

/// The derivatives of `--derivatives` into `out`, each matrix checked finite.
fn derivatives(
    model: &Model,
    data: &mut Data,
    out: &mut Value,
    (q, qd): (&[f64], &[f64]),
    qdd: Option<&[f64]>,
    tau: Option<&[f64]>,
) -> Result<(), String> {
    if model.has_loops() {
        return Err("--derivatives: not available for a model with loop joints".into());
    }
    if qdd.is_none() && tau.is_none() {
        return Err("--derivatives: give --qdd (inverse dynamics) or --tau (forward dynamics)".into());
    }
    let mut put = |key: &str, what: &str, m: &nalgebra::DMatrix<f64>| -> Result<(), String> {
        for (j, col) in m.column_iter().enumerate() {
            let what = format!("column `{}` of {what}", model.joint_names_in_order()[j]);
            check_finite(&what, col.as_slice(), model)?;
        }
        out[key] = json!(matrix_rows(m));
        Ok(())
    };
    let none = ExternalForces::None;
    if let Some(qdd) = qdd {
        let mut d = RneaDerivatives::new(model);
        rnea_derivatives(model, data, &mut d, q, qd, qdd, none).map_err(|e| e.to_string())?;
        put("drnea_dq", "d tau / d q", d.dtau_dq())?;
        put("drnea_dqd", "d tau / d qd", d.dtau_dqd())?;
    }
    if let Some(tau) = tau {
        let mut d = AbaDerivatives::new(model);
        aba_derivatives(model, data, &mut d, q, qd, tau, none).map_err(|e| e.to_string())?;
        put("daba_dq", "d qdd / d q", &d.dqdd_dq().clone_owned())?;
        put("daba_dqd", "d qdd / d qd", &d.dqdd_dqd().clone_owned())?;
        put("daba_dtau", "d qdd / d tau", &d.dqdd_dtau().clone_owned())?;
    }
    Ok(())
}

fn text(v: &Value) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let vec = |x: &Value| -> String {
        x.as_array()
            .map(|a| {
                a.iter()
                    .map(|e| e.as_f64().map(|f| format!("{f:.6}")).unwrap_or("-".into()))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .unwrap_or_default()
    };
    let _ = writeln!(
        s,
        "joints: {}",
        v["joints"]
            .as_array()
            .map(|a| a.iter().filter_map(|x| x.as_str()).collect::<Vec<_>>().join(", "))
            .unwrap_or_default()
    );
    for key in ["q", "qd", "qdd", "tau", "C", "gravity_torques"] {
        if !v[key].is_null() {
            let _ = writeln!(s, "{key}: [{}]", vec(&v[key]));
        }
    }
    for key in ["H", "drnea_dq", "drnea_dqd", "daba_dq", "daba_dqd", "daba_dtau"] {
        if let Some(rows) = v[key].as_array() {
            let _ = writeln!(s, "{key}:");
            for r in rows {
                let _ = writeln!(s, "  [{}]", vec(r));
            }
        }
    }
    let _ = writeln!(s, "mass: {:.6} kg; com: [{}]", v["mass"].as_f64().unwrap_or(0.0), vec(&v["com"]));
    let _ = writeln!(
        s,
        "kinetic energy: {:.6} J; potential energy: {:.6} J",
        v["kinetic_energy"].as_f64().unwrap_or(0.0),
        v["potential_energy"].as_f64().unwrap_or(0.0)
    );
    for key in ["constraint_residual", "constraint_forces"] {
        if !v[key].is_null() {
            let _ = writeln!(s, "{key}: {}", v[key]);
        }
    }
    s
}
