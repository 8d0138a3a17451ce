//! Object impedance control (Schneider & Cannon, "Object impedance control for cooperative
//! manipulation: theory and experimental results", IEEE Trans. Robotics and Automation 8(3),
//! 1992) on coop's plant, written only against coop's public API and registered as the controller
//! kind `impedance`.
//!
//! The law makes the held object behave as a mass–spring–damper about the reference:
//! `M_d ë + D ė + K e = F_ext` with designer-chosen stiffness K (N/m, N m/rad) and damping D. With
//! the desired inertia equal to the object-space inertia of the arms and the object, `M_d = Ω`
//! (eq. 16 of coop's model), no measurement of F_ext is needed, and the commanded object wrench
//! is the model-based
//!
//! ```text
//! ë_cmd = −Ω⁻¹ (K e + D ė),     u = Ω_e (ë_cmd − h) + bias   (coop's ErrorSpaceModel)
//! ```
//!
//! coop then distributes u to the arms (with the scenario's internal-force task). Unlike CTC, whose
//! gains are accelerations per unit error, K and D are a physical impedance: a constant
//! disturbance wrench F leaves the error K⁻¹ F whatever the inertia.
//!
//! Run: `cargo run --release --manifest-path examples/impedance/Cargo.toml --target-dir target`
//! prints the table of impedance beside FTISMC, CTC and PD+G on dual_two_link and
//! dual_arm_spatial (full runs; the scenarios' sinusoidal disturbance wrench F_d(t) acting).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use coop::control::snapshot::{push, StateReader};
use coop::control::{
    ControlError, Controller, CoupledModel, ErrorSpaceModel, PoseSpace, ObjectState,
    ReferenceSample, Signals,
};
use coop::sim::controllers::{resolve, Built, ControllerInfo};
use coop::sim::pose::SimPose;
use coop::sim::scenario::ControllerEntry;
use coop::sim::{
    register_controller, run_scenario, ControllerKind, RunOptions, Scenario, SimError, Simulation,
    Summary,
};
use nalgebra::{Isometry3, SVector, Vector3};

/// The `[controllers.NAME]` keys of `kind = "impedance"`.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ImpedanceGains {
    /// Stiffness K: `[translation (N/m), rotation (N m/rad)]`.
    stiffness: [f64; 2],
    /// Damping D: `[translation (N s/m), rotation (N m s/rad)]`.
    damping: [f64; 2],
}

impl Default for ImpedanceGains {
    fn default() -> Self {
        ImpedanceGains {
            stiffness: [100.0, 10.0],
            damping: [40.0, 4.0],
        }
    }
}

impl ImpedanceGains {
    fn validate(&self) -> Result<(), String> {
        let all = self.stiffness.iter().chain(&self.damping);
        if all.clone().any(|v| !v.is_finite() || *v < 0.0) {
            return Err(format!(
                "stiffness {:?} and damping {:?} must be finite and >= 0",
                self.stiffness, self.damping
            ));
        }
        Ok(())
    }
}

/// The controller: diagonal K and D over the object's axes (positions first).
#[derive(Debug, Clone)]
struct Impedance<const D: usize> {
    k: SVector<f64, D>,
    d: SVector<f64, D>,
    signals: Signals<D>,
    /// The impedance's wrench K e + D ė of the last step (its own logged signal).
    spring: SVector<f64, D>,
}

impl<const D: usize> Impedance<D> {
    fn new(g: &ImpedanceGains) -> Self {
        // Planar [x, y, θ]: two translations; spatial [p; ω]: three.
        let translations = if D == 3 { 2 } else { 3 };
        let axis = |v: [f64; 2]| SVector::from_fn(|i, _| v[usize::from(i >= translations)]);
        Impedance {
            k: axis(g.stiffness),
            d: axis(g.damping),
            signals: Signals::default(),
            spring: SVector::zeros(),
        }
    }
}

impl<P: PoseSpace<D>, const D: usize> Controller<P, D> for Impedance<D> {
    fn name(&self) -> &'static str {
        "impedance"
    }

    fn reset(&mut self) {
        self.signals = Signals::default();
        self.spring = SVector::zeros();
    }

    fn step(
        &mut self,
        _t: f64,
        dt: f64,
        state: &ObjectState<P, D>,
        reference: &ReferenceSample<P, D>,
        model: &CoupledModel<D>,
    ) -> Result<SVector<f64, D>, ControlError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ControlError::BadTimeStep { dt });
        }
        state.pose.check_finite("state.pose")?;
        reference.pose.check_finite("reference.pose")?;
        let prepared = model.prepare()?;
        let ek = state.pose.error_kinematics(&state.velocity, reference);
        // M_d ë + D ė + K e = 0 with M_d = Ω.
        let spring = self.k.component_mul(&ek.e) + self.d.component_mul(&ek.e_dot);
        let u = ErrorSpaceModel::new(model, &ek).wrench_for(&(-prepared.solve(&spring)));
        if u.iter().any(|v| !v.is_finite()) {
            return Err(ControlError::NonFiniteOutput {
                controller: "impedance",
                signal: "u",
            });
        }
        self.signals.e = ek.e;
        self.signals.e_dot = ek.e_dot;
        self.signals.u = u;
        self.spring = spring;
        Ok(u)
    }

    fn signals(&self) -> &Signals<D> {
        &self.signals
    }

    /// `/controller/signals` of a run's MCAP log: the spring–damper wrench per axis.
    fn signal_names(&self) -> Vec<String> {
        let axes: &[&str] = if D == 3 {
            &["x", "y", "theta"]
        } else {
            &["x", "y", "z", "rx", "ry", "rz"]
        };
        axes.iter().map(|a| format!("spring_{a}")).collect()
    }

    fn signal_values(&self) -> &[f64] {
        self.spring.as_slice()
    }

    /// The law is static: its state is what it reports of the last step (the signals and the
    /// spring–damper wrench), for a snapshot of a run (`Simulation::state`).
    fn save_state(&self, out: &mut Vec<f64>) -> bool {
        self.signals.save(out);
        push(out, &self.spring);
        true
    }

    fn load_state(&mut self, state: &[f64]) -> Result<(), ControlError> {
        let mut r = StateReader::new(state, "impedance");
        self.signals.load(&mut r)?;
        self.spring = r.vector()?;
        r.finish()
    }
}

fn gains(entry: &ControllerEntry) -> Result<ImpedanceGains, SimError> {
    let g: ImpedanceGains = resolve(entry, &[("default", ImpedanceGains::default())])?;
    g.validate()
        .map_err(|m| SimError::Config(format!("controllers.{}: {m}", entry.name)))?;
    Ok(g)
}

fn build<P: SimPose<D>, const D: usize>(entry: &ControllerEntry) -> Result<Built<P, D>, SimError> {
    let g = gains(entry)?;
    let info = ControllerInfo {
        name: entry.name.clone(),
        kind: entry.kind.clone(),
        observer: None,
        has_sigma: false,
        gains: serde_json::to_value(g).unwrap_or(serde_json::Value::Null),
    };
    Ok((Box::new(Impedance::<D>::new(&g)), info))
}

/// Registers `kind = "impedance"` for this process.
fn register() -> Result<(), SimError> {
    register_controller(
        "impedance",
        ControllerKind {
            check: Box::new(|e| gains(e).map(drop)),
            planar: Box::new(build::<Vector3<f64>, 3>),
            spatial: Box::new(build::<Isometry3<f64>, 6>),
        },
    )
}

/// One row of the table, and whether the run reached its duration; with `out`, the run's
/// `run.mcap` and `summary.json` go there.
fn row(label: &str, file: &Path, out: Option<PathBuf>) -> Result<(String, bool), SimError> {
    let s = Scenario::load(file, None)?;
    let options = RunOptions {
        out_dir: out,
        ..RunOptions::default()
    };
    let sum = run_scenario(&s, options)?.summary;
    let fin = sum
        .final_error_norm_position
        .map_or("-".to_string(), |v| format!("{v:.3e}"));
    let status = match &sum.reason {
        None => "ok".to_string(),
        Some(r) => format!("STOPPED at {:.2} s: {r}", sum.duration_s),
    };
    let line = format!(
        "{label:<12} {:>12.3e} {:>12.3e} {fin:>12} {:>12.3} {:>10.2}  {status}",
        sum.rms_error_norm_position,
        sum.max_error_norm_position,
        sum.max_internal_force,
        sum.max_abs_joint_torque,
    );
    Ok((line, sum.ok))
}

/// The summary as JSON text without the timing fields (exact: every f64 reads back the same).
fn physics(s: &Summary) -> Result<String, SimError> {
    let json = |e: serde_json::Error| SimError::Output(e.to_string());
    let mut v = serde_json::to_value(s).map_err(json)?;
    if let Some(m) = v.as_object_mut() {
        for k in ["wall_time_s", "realtime_factor", "mcap", "mcap_messages"] {
            m.remove(k);
        }
    }
    serde_json::to_string(&v).map_err(json)
}

/// The run of `file` resumed from a snapshot at T/2 (`Simulation::state`, sent through
/// serde_json, `set_state` on a fresh simulation) against the straight run: whether their
/// summaries are equal bit for bit, and the step of the snapshot.
fn resumes_bit_for_bit(file: &Path) -> Result<(bool, u64), SimError> {
    let json = |e: serde_json::Error| SimError::Output(e.to_string());
    let s = Scenario::load(file, None)?;
    let mut straight = Simulation::new(&s)?;
    straight.run()?;
    let mut half = Simulation::new(&s)?;
    let (_, steps) = half.steps();
    while half.steps().0 < steps / 2 {
        half.step()?;
    }
    let text = serde_json::to_string(&half.state()?).map_err(json)?;
    let mut resumed = Simulation::new(&s)?;
    resumed.set_state(&serde_json::from_str(&text).map_err(json)?)?;
    resumed.run()?;
    Ok((
        physics(&resumed.summary())? == physics(&straight.summary())?,
        steps / 2,
    ))
}

fn main() -> ExitCode {
    if let Err(e) = register() {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    // `--out DIR`: the impedance runs' logs go to DIR/<example>/ (their own signals on
    // /controller/signals); the program prints how many samples each holds.
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out: Option<PathBuf> = match args.as_slice() {
        [] => None,
        [flag, dir] if flag == "--out" => Some(PathBuf::from(dir)),
        _ => {
            eprintln!("usage: impedance [--out DIR]");
            return ExitCode::from(2);
        }
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let examples = root.join("..");
    let here = |f: &str| -> PathBuf { root.join(f) };
    let tables: [(&str, Vec<(&str, PathBuf)>); 2] = [
        (
            "dual_two_link (planar, 60 s)",
            vec![
                ("ftismc", examples.join("dual_two_link/ftismc_tuned.toml")),
                ("ctc", examples.join("dual_two_link/ctc.toml")),
                ("pd_g", examples.join("dual_two_link/pd_g.toml")),
                ("impedance", here("dual_two_link.toml")),
            ],
        ),
        (
            "dual_arm_spatial (spatial, 12 s)",
            vec![
                ("ftismc", examples.join("dual_arm_spatial/ftismc.toml")),
                ("ctc", examples.join("dual_arm_spatial/ctc.toml")),
                ("pd_g", examples.join("dual_arm_spatial/pd_g.toml")),
                ("impedance", here("dual_arm_spatial.toml")),
            ],
        ),
    ];
    let mut all_ok = true;
    let mut logs = Vec::new();
    for (title, rows) in &tables {
        println!("{title}");
        println!(
            "{:<12} {:>12} {:>12} {:>12} {:>12} {:>10}  run",
            "controller", "rms |e_p| m", "max |e_p| m", "final |e_p|", "max |f_int|", "max |tau|"
        );
        for (label, file) in rows {
            let example = title.split(' ').next().unwrap_or("run");
            let dir = out
                .as_ref()
                .filter(|_| *label == "impedance")
                .map(|o| o.join(example));
            if let Some(d) = &dir {
                logs.push(d.join("run.mcap"));
            }
            match row(label, file, dir) {
                Ok((line, ok)) => {
                    println!("{line}");
                    all_ok &= ok;
                }
                Err(e) => {
                    eprintln!("error: {}: {e}", file.display());
                    return ExitCode::FAILURE;
                }
            }
        }
        println!();
    }
    // A registered controller of the user's snapshots like the built-ins.
    for file in [here("dual_two_link.toml"), here("dual_arm_spatial.toml")] {
        match resumes_bit_for_bit(&file) {
            Ok((true, k)) => println!(
                "{}: resumed from a snapshot at step {k}: summary equal bit for bit",
                file.display()
            ),
            Ok((false, k)) => {
                eprintln!(
                    "error: {}: the run resumed from a snapshot at step {k} differs from the straight run",
                    file.display()
                );
                return ExitCode::FAILURE;
            }
            Err(e) => {
                eprintln!("error: {}: {e}", file.display());
                return ExitCode::FAILURE;
            }
        }
    }
    for log in &logs {
        let counted = coop::log::read(log).and_then(|l| {
            l.messages(coop::sim::CONTROLLER_SIGNALS_TOPIC)
                .map(|m| (m.len(), m.first().map(|m| m.value.to_string())))
        });
        match counted {
            Ok((n, first)) => println!(
                "{}: {n} samples on {} (first: {})",
                log.display(),
                coop::sim::CONTROLLER_SIGNALS_TOPIC,
                first.unwrap_or_default()
            ),
            Err(e) => {
                eprintln!("error: {}: {e}", log.display());
                return ExitCode::FAILURE;
            }
        }
    }
    if all_ok {
        ExitCode::SUCCESS
    } else {
        eprintln!("error: a run did not reach its duration (see the table)");
        ExitCode::FAILURE
    }
}
