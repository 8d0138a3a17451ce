//! Closed-loop tests on synthetic plants: FTISMC (+FTDO) against PD+G and CTC, planar (d = 3) and
//! spatial (d = 6), and σ(0) = 0 with no reaching phase.

use crate::common;

use common::*;
use coop_control::*;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

const DT: f64 = 1e-3;

fn paper_circle() -> PlanarTrajectory {
    PlanarTrajectory::new(PlanarTrajectoryConfig::paper()).unwrap()
}

fn start_plant() -> PlanarPlant {
    // A few-centimetre start error and 0.05 rad in θ, at rest.
    PlanarPlant::new(Vector3::new(0.23, -0.02, 0.05), Vector3::zeros(), paper_fd)
}

fn summary(name: &str, run: &common::Run<3>) -> (f64, f64) {
    let rms = run.rms_error(2.0, 0..2);
    let max = run.max_after(2.0, |k| run.e[k].xy().amax());
    let sig = run.max_after(0.0, |k| run.sigma[k].amax());
    let th = run.max_after(2.0, |k| (run.theta_hat[k] - run.theta[k]).amax());
    let du = max_du(run);
    println!("{name}: rms(xy, t>=2) {rms:.3e}  max(xy, t>=2) {max:.3e}  max|sigma| {sig:.3e}  max|theta err| (t>=2) {th:.3e}  max|du| per step (t>=2) {du:.3e}");
    (rms, max)
}

/// Largest per-step change of any component of u after 2 s (chattering measure).
fn max_du(run: &common::Run<3>) -> f64 {
    run.max_after(2.0, |k| {
        if k == 0 {
            0.0
        } else {
            (run.u[k] - run.u[k - 1]).amax()
        }
    })
}

#[test]
fn ftismc_tracks_better_than_pd_g_and_ctc_planar() {
    let traj = paper_circle();
    let steps = 10_000; // 10 s at 1 ms

    let mut ftismc = Ftismc::<3>::new(FtismcGains::tuned()).unwrap();
    let run_f = run_planar(&mut ftismc, &mut start_plant(), &traj, DT, steps);
    let mut pd = PdGravity::<3>::new(PdGains::default()).unwrap();
    let run_p = run_planar(&mut pd, &mut start_plant(), &traj, DT, steps);
    let mut ctc = ComputedTorque::<3>::new(PdGains::default()).unwrap();
    let run_c = run_planar(&mut ctc, &mut start_plant(), &traj, DT, steps);

    let (rf, mf) = summary("ftismc(tuned)", &run_f);
    let (rp, _) = summary("pd_g", &run_p);
    let (rc, _) = summary("ctc", &run_c);

    // σ(0) = 0 exactly (s(0) taken at the first sample) ...
    assert_eq!(run_f.sigma[0], Vector3::zeros());
    // ... and |σ| stays small from the start: no reaching phase. Bound: 2e-3 (the start error is 3 cm,
    // |s(0)| ≈ 0.03·λ + |ė(0)| ≈ 0.05; σ only moves by the observer's initial error Θ̃(0) ≈ |Θ(0)|).
    let sig = run_f.max_after(0.0, |k| run_f.sigma[k].amax());
    assert!(sig < 2e-3, "max |sigma| = {sig}");
    // Tracking error converges: after 2 s every position error is below 1e-4 m.
    assert!(mf < 1e-4, "ftismc max xy error after 2 s = {mf}");
    // PD+G and CTC track worse (RMS position error after 2 s) by at least 10x.
    assert!(
        rp > 10.0 * rf && rc > 10.0 * rf,
        "rms: ftismc {rf}, pd_g {rp}, ctc {rc}"
    );
    // And the paper's ordering: PD+G worse than CTC.
    assert!(rp > rc, "pd_g {rp} vs ctc {rc}");
}

#[test]
fn ftismc_paper_gains_converge_and_observer_can_be_switched_off() {
    let traj = paper_circle();
    let steps = 6_000;
    let mut paper = Ftismc::<3>::new(FtismcGains::paper()).unwrap();
    let run_paper = run_planar(&mut paper, &mut start_plant(), &traj, DT, steps);
    let (_, m_paper) = summary("ftismc(paper)", &run_paper);
    assert!(
        m_paper < 1e-3,
        "paper gains: max xy error after 2 s = {m_paper}"
    );

    let mut off_gains = FtismcGains::tuned();
    off_gains.observer = ObserverConfig::Off {};
    let mut off = Ftismc::<3>::new(off_gains).unwrap();
    let run_off = run_planar(&mut off, &mut start_plant(), &traj, DT, steps);
    summary("ftismc(tuned, observer off)", &run_off);
    let mut on = Ftismc::<3>::new(FtismcGains::tuned()).unwrap();
    let run_on = run_planar(&mut on, &mut start_plant(), &traj, DT, steps);
    summary("ftismc(tuned)", &run_on);
    // What the observer adds: with u_d = −ΩΘ̂ the loop stays on σ = 0; without it the switching term
    // must hold σ away from 0 to balance Θ. After 2 s, |σ| is at least 10x smaller with the FTDO.
    let s_off = run_off.max_after(2.0, |k| run_off.sigma[k].amax());
    let s_on = run_on.max_after(2.0, |k| run_on.sigma[k].amax());
    println!("max|sigma| after 2 s: observer off {s_off:.3e}, ftdo {s_on:.3e}");
    assert!(s_off > 10.0 * s_on, "observer off {s_off} vs on {s_on}");
    // The linear (Chen 2004) observer sits in between: better than none, worse than the FTDO.
    let mut lin_gains = FtismcGains::tuned();
    lin_gains.observer = ObserverConfig::Linear(LinearDobGains { phi: 5.0 });
    let mut lin = Ftismc::<3>::new(lin_gains).unwrap();
    let run_lin = run_planar(&mut lin, &mut start_plant(), &traj, DT, steps);
    summary("ftismc(tuned, linear observer)", &run_lin);
    let s_lin = run_lin.max_after(2.0, |k| run_lin.sigma[k].amax());
    println!("max|sigma| after 2 s: linear observer {s_lin:.3e}");
    assert!(
        s_off > s_lin && s_lin > s_on,
        "off {s_off}, linear {s_lin}, ftdo {s_on}"
    );
    // With the observer off, Θ̂ and u_d are identically zero.
    assert_eq!(off.signals().theta_hat, Vector3::zeros());
    assert_eq!(off.signals().ud, Vector3::zeros());
}

#[test]
fn ftismc_levant_alpha1_derivative_tracks() {
    let traj = paper_circle();
    let mut g = FtismcGains::tuned();
    g.alpha1_derivative = Alpha1Derivative::Levant {
        l1: 15.0,
        l2: 110.0,
    };
    let mut c = Ftismc::<3>::new(g).unwrap();
    let run = run_planar(&mut c, &mut start_plant(), &traj, DT, 6_000);
    let (_, m) = summary("ftismc(tuned, levant)", &run);
    assert!(m < 1e-3, "levant: max xy error after 2 s = {m}");
}

fn spatial_traj() -> SpatialTrajectory {
    SpatialTrajectory::new(&SpatialTrajectoryConfig::Sinusoid {
        offset: [0.0, 0.0, 0.5],
        amplitude: [0.2, 0.1, 0.05],
        frequency: [0.1, 0.2, 0.3],
        phase: [std::f64::consts::FRAC_PI_2, 0.0, 0.0],
        rotation: [0.0, 0.0, 0.0],
        rotation_axis: [0.0, 0.0, 1.0],
        rotation_amplitude: 0.3,
        rotation_frequency: 0.2,
        rotation_phase: 0.0,
    })
    .unwrap()
}

fn spatial_start(angle: f64) -> SpatialPlant {
    let r0 = spatial_traj().sample(0.0).unwrap().pose;
    let dq = UnitQuaternion::from_scaled_axis(Vector3::new(1.0, -2.0, 0.5).normalize() * angle);
    let pose = Isometry3::from_parts(
        Translation3::from(r0.translation.vector + Vector3::new(0.03, -0.02, 0.01)),
        dq * r0.rotation,
    );
    SpatialPlant::new(pose, spatial_fd)
}

#[test]
fn same_code_runs_spatial_with_large_initial_rotation() {
    let traj = spatial_traj();
    let steps = 8_000;
    // Start 3.0 rad (172°) away in orientation.
    let mut f = Ftismc::<6>::new(FtismcGains::tuned()).unwrap();
    let run = run_spatial(&mut f, &mut spatial_start(3.0), &traj, DT, 4, steps);
    let rot0 = run.e[0].fixed_rows::<3>(3).norm();
    assert!((rot0 - 3.0).abs() < 1e-9, "initial rotation error {rot0}");
    assert_eq!(run.sigma[0], nalgebra::SVector::<f64, 6>::zeros());
    let sig = run.max_after(0.0, |k| run.sigma[k].amax());
    let e_after = run.max_after(4.0, |k| run.e[k].amax());
    println!("spatial ftismc: max|sigma| {sig:.3e}, max|e| after 4 s {e_after:.3e}");
    assert!(sig < 1e-2, "max |sigma| = {sig}");
    assert!(e_after < 1e-4, "max |e| after 4 s = {e_after}");

    let mut ctc = ComputedTorque::<6>::new(PdGains::default()).unwrap();
    let run_c = run_spatial(&mut ctc, &mut spatial_start(3.0), &traj, DT, 4, steps);
    let mut pd = PdGravity::<6>::new(PdGains::default()).unwrap();
    let run_p = run_spatial(&mut pd, &mut spatial_start(3.0), &traj, DT, 4, steps);
    let rf = run.rms_error(4.0, 0..6);
    let rc = run_c.rms_error(4.0, 0..6);
    let rp = run_p.rms_error(4.0, 0..6);
    println!("spatial rms after 4 s: ftismc {rf:.3e}, ctc {rc:.3e}, pd_g {rp:.3e}");
    assert!(rc > 10.0 * rf && rp > 10.0 * rf);
}

#[test]
fn ftismc_tracks_with_a_non_symmetric_omega_like_the_papers_m0() {
    // The paper's M0 = C0 = [[1,0,0],[0,1,1],[0,0,1]] are not symmetric; Ω = GᵀMG + M0 inherits that.
    let traj = paper_circle();
    let m0 = nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0);
    let make = || {
        let mut p = start_plant();
        p.omega = planar_omega() + m0;
        p.damping += m0;
        p
    };
    let mut f = Ftismc::<3>::new(FtismcGains::tuned()).unwrap();
    let run_f = run_planar(&mut f, &mut make(), &traj, DT, 5_000);
    let mut c = ComputedTorque::<3>::new(PdGains::default()).unwrap();
    let run_c = run_planar(&mut c, &mut make(), &traj, DT, 5_000);
    let (rf, mf) = summary("ftismc(tuned, non-symmetric omega)", &run_f);
    let (rc, _) = summary("ctc(non-symmetric omega)", &run_c);
    // Same bounds as the symmetric case: 1e-4 m after 2 s, and CTC at least 10x worse.
    assert!(mf < 1e-4, "max xy error after 2 s = {mf}");
    assert!(rc > 10.0 * rf);
}
