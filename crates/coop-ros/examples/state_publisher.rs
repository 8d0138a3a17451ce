//! A load generator for `coop ros`'s latency figures: publishes each arm's sensor_msgs/JointState
//! at the scenario's control rate (1 kHz) from coop's own simulation of the scenario (its plant
//! and controller), on loopback DDS, and counts the effort commands that come back. It does not
//! apply them (the closed loop over DDS is the Python fake robot's, examples/ros2/fake_robot.py):
//! it gives the node realistic joint states on a steady clock.
//!
//!     cargo run --release -p coop-ros --example state_publisher -- SCENARIO DOMAIN SECONDS [CONTROLLER]

use std::time::{Duration, Instant};

use coop_ros::cdr;
use coop_ros::dds::{self, RawAdapter, RawCdr};

/// Each arm's JointState of the simulation's current state.
fn publish(
    writers: &[dds::Writer],
    names: &[Vec<&str>],
    sim: &coop_sim::Simulation,
    buf: &mut Vec<u8>,
) -> Result<(), String> {
    let (q, qd) = (sim.joint_positions(), sim.joint_velocities());
    let mut off = 0;
    for (w, n) in writers.iter().zip(names) {
        let d = n.len();
        cdr::joint_state(buf, sim.time(), n, &q[off..off + d], &qd[off..off + d], &[]);
        w.write(
            RawCdr {
                data: buf.clone(),
                big_endian: false,
            },
            None,
        )
        .map_err(|e| format!("{e:?}"))?;
        off += d;
    }
    Ok(())
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        return Err("usage: state_publisher SCENARIO DOMAIN SECONDS [CONTROLLER]".into());
    }
    let domain: u16 = args[2]
        .parse()
        .map_err(|e| format!("DOMAIN '{}': {e}", args[2]))?;
    let seconds: f64 = args[3]
        .parse()
        .map_err(|e| format!("SECONDS '{}': {e}", args[3]))?;
    let s = coop_scenario::Scenario::load(&args[1], args.get(4).map(String::as_str))
        .map_err(|e| e.to_string())?;
    let built = coop_sim::setup::build(&s).map_err(|e| e.to_string())?;
    let dp = dds::loopback_participant(domain)?;
    let qos = dds::ros_default_qos(10);
    let publisher = dp.create_publisher(&qos).map_err(|e| format!("{e:?}"))?;
    let subscriber = dp.create_subscriber(&qos).map_err(|e| format!("{e:?}"))?;
    let mut writers = Vec::new();
    let mut readers = Vec::new();
    for a in &s.arms {
        let t = dds::topic(
            &dp,
            &format!("/{}/joint_states", a.name),
            cdr::types::JOINT_STATE,
            &qos,
        )?;
        writers.push(
            publisher
                .create_datawriter_no_key::<RawCdr, RawAdapter>(&t, None)
                .map_err(|e| format!("{e:?}"))?,
        );
        let name = format!("/{}/effort_controller/commands", a.name);
        let t = dds::topic(&dp, &name, cdr::types::FLOAT64_MULTI_ARRAY, &qos)?;
        readers.push(
            subscriber
                .create_datareader_no_key::<RawCdr, RawAdapter>(&t, None)
                .map_err(|e| format!("{e:?}"))?,
        );
    }
    let names: Vec<Vec<&str>> = built
        .nominal_chains
        .iter()
        .map(|c| c.joint_names().iter().map(String::as_str).collect())
        .collect();
    let mut sim = coop_sim::Simulation::new(&s).map_err(|e| e.to_string())?;
    let period = Duration::from_secs_f64(s.simulation.control_period);
    let steps = (seconds / s.simulation.control_period).round() as u32;
    let (mut commands, mut buf) = (0u64, Vec::new());
    // The initial state until the node answers, so that its clock and the simulation's start
    // together (the node's t = 0 is its first complete set of JointStates).
    let waiting = Instant::now();
    while commands == 0 {
        if waiting.elapsed() > Duration::from_secs(30) {
            return Err("no command from the node within 30 s".into());
        }
        publish(&writers, &names, &sim, &mut buf)?;
        for r in readers.iter_mut() {
            while let Ok(Some(_)) = r.take_next_sample() {
                commands += 1;
            }
        }
        std::thread::sleep(period);
    }
    let start = Instant::now();
    let mut sent = 0;
    for k in 0..steps {
        publish(&writers, &names, &sim, &mut buf)?;
        for r in readers.iter_mut() {
            while let Ok(Some(_)) = r.take_next_sample() {
                commands += 1;
            }
        }
        sent += 1;
        if let Err(e) = sim.step() {
            eprintln!("the simulation stopped at t = {:.3} s: {e}", sim.time());
            break;
        }
        if let Some(d) = (start + period * (k + 1)).checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
    }
    println!(
        "published {sent} JointStates per arm in {:.3} s; received {commands} commands",
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
