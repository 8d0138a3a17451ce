//! A fake robot in Rust for the node's tests: coop's own simulation behind RustDDS endpoints on
//! loopback, publishing each arm's JointState (lockstep: stamp k·Δt, then waits for every arm's
//! command; or free-running once per period) and collecting the commands it receives.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use coop_ros::cdr;
use coop_ros::dds::{self, RawAdapter, RawCdr, Reader, Writer};

pub fn example(case: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../examples/{case}/common.toml"))
}

/// A domain id per call, so that tests in one process do not hear each other.
pub fn domain() -> u16 {
    static NEXT: std::sync::atomic::AtomicU16 = std::sync::atomic::AtomicU16::new(0);
    150 + (std::process::id() % 40) as u16 + NEXT.fetch_add(1, Ordering::Relaxed) * 2
}

pub struct Robot {
    pub joints: Vec<Vec<String>>,
    writers: Vec<Writer>,
    readers: Vec<Reader>,
    _dp: rustdds::DomainParticipant,
}

impl Robot {
    pub fn new(s: &coop_scenario::Scenario, domain: u16, drop_joint: Option<&str>) -> Robot {
        let built = coop_sim::setup::build(s).unwrap();
        let dp = dds::loopback_participant(domain).unwrap();
        let qos = dds::ros_default_qos(10);
        let publisher = dp.create_publisher(&qos).unwrap();
        let subscriber = dp.create_subscriber(&qos).unwrap();
        let mut writers = Vec::new();
        let mut readers = Vec::new();
        let mut joints = Vec::new();
        for (a, c) in s.arms.iter().zip(&built.nominal_chains) {
            let t = dds::topic(
                &dp,
                &format!("/{}/joint_states", a.name),
                cdr::types::JOINT_STATE,
                &qos,
            )
            .unwrap();
            writers.push(
                publisher
                    .create_datawriter_no_key::<RawCdr, RawAdapter>(&t, None)
                    .unwrap(),
            );
            let t = dds::topic(
                &dp,
                &format!("/{}/effort_controller/commands", a.name),
                cdr::types::FLOAT64_MULTI_ARRAY,
                &qos,
            )
            .unwrap();
            readers.push(
                subscriber
                    .create_datareader_no_key::<RawCdr, RawAdapter>(&t, None)
                    .unwrap(),
            );
            joints.push(
                c.joint_names()
                    .iter()
                    .filter(|j| Some(j.as_str()) != drop_joint)
                    .cloned()
                    .collect(),
            );
        }
        Robot {
            joints,
            writers,
            readers,
            _dp: dp,
        }
    }

    pub fn publish(&self, t: f64, q: &[f64], qd: &[f64]) {
        let mut off = 0;
        for (i, w) in self.writers.iter().enumerate() {
            let names: Vec<&str> = self.joints[i].iter().map(String::as_str).collect();
            let n = names.len();
            let mut buf = Vec::new();
            cdr::joint_state(
                &mut buf,
                t,
                &names,
                &q[off..off + n],
                &qd[off..off + n],
                &[],
            );
            w.write(
                RawCdr {
                    data: buf,
                    big_endian: false,
                },
                None,
            )
            .unwrap();
            off += n;
        }
    }

    /// Every command each arm received since the last call.
    pub fn commands(&mut self) -> Vec<Vec<Vec<f64>>> {
        self.readers
            .iter_mut()
            .map(|r| {
                let mut v = Vec::new();
                while let Ok(Some(s)) = r.take_next_sample() {
                    v.push(cdr::read_float64_multi_array(&s.value().data, false).unwrap());
                }
                v
            })
            .collect()
    }
}

/// Lockstep: `steps` steps of the scenario's own simulation (its plant, its controller), each
/// published and then held until every arm's command for it came back. Returns the commands.
pub fn lockstep(
    s: coop_scenario::Scenario,
    domain: u16,
    steps: usize,
    stop: Arc<AtomicBool>,
) -> Vec<Vec<f64>> {
    let mut robot = Robot::new(&s, domain, None);
    let mut sim = coop_sim::Simulation::new(&s).unwrap();
    let mut got = Vec::new();
    for _ in 0..steps {
        robot.publish(sim.time(), sim.joint_positions(), sim.joint_velocities());
        let mut per_arm: Vec<Option<Vec<f64>>> = vec![None; s.arms.len()];
        let deadline = Instant::now() + Duration::from_secs(20);
        let mut resend = Instant::now() + Duration::from_millis(100);
        while per_arm.iter().any(Option::is_none) && !stop.load(Ordering::Relaxed) {
            assert!(Instant::now() < deadline, "no command from the node");
            // VOLATILE: a sample sent before the node's reader matched is gone; send it again
            // (the node steps once per stamp).
            if Instant::now() > resend {
                robot.publish(sim.time(), sim.joint_positions(), sim.joint_velocities());
                resend += Duration::from_millis(100);
            }
            for (i, c) in robot.commands().into_iter().enumerate() {
                // The first: in lockstep the node sends one per step (and the safe command
                // after its last).
                if let Some(first) = c.into_iter().next() {
                    per_arm[i].get_or_insert(first);
                }
            }
            std::thread::sleep(Duration::from_micros(50));
        }
        got.push(per_arm.into_iter().flatten().flatten().collect());
        sim.step().unwrap();
    }
    got
}

/// Free-running: publishes the simulation's state once per control period (stepping the
/// simulation with its own controller) until `stop`.
pub fn free_running(
    s: coop_scenario::Scenario,
    domain: u16,
    stop: Arc<AtomicBool>,
    drop_joint: Option<String>,
) {
    let robot = Robot::new(&s, domain, drop_joint.as_deref());
    let mut sim = coop_sim::Simulation::new(&s).unwrap();
    let start = Instant::now();
    let mut k = 0u32;
    while !stop.load(Ordering::Relaxed) {
        robot.publish(sim.time(), sim.joint_positions(), sim.joint_velocities());
        if sim.step().is_err() {
            break;
        }
        k += 1;
        let next = start + Duration::from_millis(1) * k;
        if let Some(d) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
    }
}
