//! One control step of FTISMC + FTDO at d = 3 (planar) and d = 6 (spatial), plus the baselines.
//!
//! The inputs cycle through 128 precomputed samples (small enough to stay in L1/L2 cache) (reference along a trajectory, state converging
//! onto it, Ω fixed and SPD, Ψ v0 varying), so the timed work is one realistic `step`; the controller
//! is reset when the cycle wraps.

use std::hint::black_box;

use coop_control::*;
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Isometry3, Matrix3, SMatrix, SVector, Translation3, UnitQuaternion, Vector3};

const N: usize = 128;
const DT: f64 = 1e-3;

type Sample<P, const D: usize> = (ObjectState<P, D>, ReferenceSample<P, D>, CoupledModel<D>);

fn planar_samples() -> Vec<Sample<Vector3<f64>, 3>> {
    let tr = PlanarTrajectory::new(PlanarTrajectoryConfig::paper()).unwrap();
    let omega = Matrix3::new(2.0, 0.3, 0.1, 0.3, 1.5, 0.2, 0.1, 0.2, 0.6);
    (0..N)
        .map(|k| {
            let t = k as f64 * DT;
            let r = tr.sample(t).unwrap();
            let d = (-t).exp();
            let off = Vector3::new(0.03, -0.02, 0.05) * d;
            let s = ObjectState {
                pose: r.pose + off,
                velocity: r.velocity - off,
            };
            let m = CoupledModel {
                omega,
                psi_v0: 0.3 * s.velocity,
                gamma: Vector3::new(0.0, 21.56, 0.0),
            };
            (s, r, m)
        })
        .collect()
}

fn spatial_samples() -> Vec<Sample<Isometry3<f64>, 6>> {
    let tr = SpatialTrajectory::new(&SpatialTrajectoryConfig::Sinusoid {
        offset: [0.0, 0.0, 0.5],
        amplitude: [0.2, 0.1, 0.05],
        frequency: [0.1, 0.2, 0.3],
        phase: [0.0; 3],
        rotation: [0.0; 3],
        rotation_axis: [0.0, 0.0, 1.0],
        rotation_amplitude: 0.3,
        rotation_frequency: 0.2,
        rotation_phase: 0.0,
    })
    .unwrap();
    let mut a = SMatrix::<f64, 6, 6>::identity();
    for i in 0..6 {
        for j in 0..6 {
            a[(i, j)] += 0.05 * ((i * 7 + j * 3) % 5) as f64;
        }
    }
    let omega = a * a.transpose();
    (0..N)
        .map(|k| {
            let t = k as f64 * DT;
            let r = tr.sample(t).unwrap();
            let d = (-t).exp();
            let rot = UnitQuaternion::from_scaled_axis(Vector3::new(0.4, -0.2, 0.9) * d);
            let pose = Isometry3::from_parts(
                Translation3::from(r.pose.translation.vector + Vector3::new(0.03, -0.02, 0.01) * d),
                rot * r.pose.rotation,
            );
            let mut v = r.velocity;
            v[3] -= 0.1 * d;
            let s = ObjectState { pose, velocity: v };
            let mut gamma = SVector::<f64, 6>::zeros();
            gamma[2] = 19.6;
            let m = CoupledModel {
                omega,
                psi_v0: 0.2 * v,
                gamma,
            };
            (s, r, m)
        })
        .collect()
}

/// One step on sample `k` (the controller reset when the cycle wraps), then `k` advances.
#[inline(always)]
fn cycled_step<P: PoseSpace<D>, const D: usize, C: Controller<P, D>>(
    ctrl: &mut C,
    samples: &[Sample<P, D>],
    k: &mut usize,
) -> SVector<f64, D> {
    if *k == samples.len() {
        *k = 0;
        ctrl.reset();
    }
    let (s, r, m) = &samples[*k];
    let u = ctrl
        .step(*k as f64 * DT, DT, black_box(s), black_box(r), black_box(m))
        .unwrap();
    *k += 1;
    u
}

/// What is done with each benchmarked controller: a criterion benchmark or a min-of-batches row.
trait Visit {
    fn visit<P: PoseSpace<D>, const D: usize, C: Controller<P, D>>(
        &mut self,
        name: &str,
        ctrl: C,
        samples: &[Sample<P, D>],
    );
}

/// Hands every benchmarked controller, in output order, to `v`.
fn each_controller(
    v: &mut impl Visit,
    p: &[Sample<Vector3<f64>, 3>],
    s: &[Sample<Isometry3<f64>, 6>],
) {
    let ftismc3 = |g| Ftismc::<3>::new(g).unwrap();
    let ftismc6 = |g| Ftismc::<6>::new(g).unwrap();
    v.visit(
        "ftismc_ftdo_step_d3_paper",
        ftismc3(FtismcGains::paper()),
        p,
    );
    v.visit(
        "ftismc_ftdo_step_d3_tuned",
        ftismc3(FtismcGains::tuned()),
        p,
    );
    let mut lev = FtismcGains::tuned();
    lev.alpha1_derivative = Alpha1Derivative::Levant {
        l1: 15.0,
        l2: 110.0,
    };
    v.visit("ftismc_ftdo_step_d3_levant", ftismc3(lev), p);
    v.visit(
        "ftismc_ftdo_step_d6_paper",
        ftismc6(FtismcGains::paper()),
        s,
    );
    v.visit(
        "ftismc_ftdo_step_d6_tuned",
        ftismc6(FtismcGains::tuned()),
        s,
    );
    let pd = PdGains::default;
    v.visit("pd_g_step_d3", PdGravity::<3>::new(pd()).unwrap(), p);
    v.visit("ctc_step_d3", ComputedTorque::<3>::new(pd()).unwrap(), p);
    v.visit("ctc_step_d6", ComputedTorque::<6>::new(pd()).unwrap(), s);
}

/// Criterion's wall-clock benchmark of each controller's step.
struct CriterionSteps<'a>(&'a mut Criterion);

impl Visit for CriterionSteps<'_> {
    fn visit<P: PoseSpace<D>, const D: usize, C: Controller<P, D>>(
        &mut self,
        name: &str,
        mut ctrl: C,
        samples: &[Sample<P, D>],
    ) {
        let mut k = 0usize;
        self.0.bench_function(name, |b| {
            b.iter(|| black_box(cycled_step(&mut ctrl, samples, &mut k)))
        });
    }
}

fn benches(c: &mut Criterion) {
    each_controller(
        &mut CriterionSteps(c),
        &planar_samples(),
        &spatial_samples(),
    );
}

/// Minimum over 300 batches of 1000 steps of the time per step: robust against other processes on a
/// loaded machine (a batch that was not preempted shows the uncontended cost).
struct MinOfBatches;

impl Visit for MinOfBatches {
    fn visit<P: PoseSpace<D>, const D: usize, C: Controller<P, D>>(
        &mut self,
        name: &str,
        mut ctrl: C,
        samples: &[Sample<P, D>],
    ) {
        let mut best = f64::INFINITY;
        let mut k = 0usize;
        for _ in 0..300 {
            let t0 = std::time::Instant::now();
            for _ in 0..1000 {
                black_box(cycled_step(&mut ctrl, samples, &mut k));
            }
            best = best.min(t0.elapsed().as_secs_f64() * 1e9 / 1000.0);
        }
        println!("{name:32} min-of-batches {best:8.1} ns/step");
    }
}

/// Minimum over batches of the time per call of `f` (parts of a step, for docs/performance.md).
fn min_time(name: &str, mut f: impl FnMut(usize)) {
    let mut best = f64::INFINITY;
    for _ in 0..300 {
        let t0 = std::time::Instant::now();
        for k in 0..1000 {
            f(k % N);
        }
        best = best.min(t0.elapsed().as_secs_f64() * 1e9 / 1000.0);
    }
    println!("{name:32} min-of-batches {best:8.1} ns/call");
}

fn batches(_c: &mut Criterion) {
    let p = planar_samples();
    let s = spatial_samples();
    min_time("part: prepare d3", |k| {
        black_box(black_box(&p[k].2).prepare().unwrap());
    });
    min_time("part: prepare d6", |k| {
        black_box(black_box(&s[k].2).prepare().unwrap());
    });
    min_time("ref: nalgebra try_inverse 3x3", |k| {
        black_box(black_box(&p[k].2).omega.try_inverse());
    });
    min_time("ref: nalgebra try_inverse 6x6", |k| {
        black_box(black_box(&s[k].2).omega.try_inverse());
    });
    min_time("ref: 100 dependent f64 divisions", |k| {
        let mut x = black_box(1.0 + k as f64);
        for _ in 0..100 {
            x = 1.0 / (x + 1.0);
        }
        black_box(x);
    });
    min_time("part: error_kinematics d3", |k| {
        let (st, r, _) = black_box(&p[k]);
        black_box(st.pose.error_kinematics(&st.velocity, r));
    });
    min_time("part: error_kinematics d6", |k| {
        let (st, r, _) = black_box(&s[k]);
        black_box(st.pose.error_kinematics(&st.velocity, r));
    });
    each_controller(&mut MinOfBatches, &p, &s);
}

criterion_group! {
    name = step;
    config = Criterion::default().sample_size(50).measurement_time(std::time::Duration::from_secs(2)).warm_up_time(std::time::Duration::from_millis(500));
    targets = benches, batches
}
criterion_main!(step);
