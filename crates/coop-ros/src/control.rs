//! The control thread: every period it takes the latest samples from the reader thread, steps
//! the cooperative controller, applies the torque limits, serialises each arm's command and hands
//! them to the publisher thread. Nothing on this path allocates after start (tests/no_alloc.rs).

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use coop_dynamics::Workspace;
use coop_log::ObjectSpace;
use coop_sim::CooperativeController;

use crate::cdr;
use crate::node::{
    ControlEvent, Diag, NodeOptions, NodeReport, SafeCommand, Setup, Shared, Trigger, WatchdogTrip,
};
use crate::stats::LoopStats;

/// The control thread's own buffers and counters.
pub(crate) struct Control<'s> {
    setup: &'s Setup,
    ctl: CooperativeController,
    q: Vec<f64>,
    qd: Vec<f64>,
    tau: Vec<f64>,
    pose: [f64; 7],
    twist: [f64; 6],
    stamps: Vec<f64>,
    /// Per input (arms, then the object when subscribed): last seq seen, current run of stale
    /// periods, total stale periods, longest run.
    last_seq: Vec<u64>,
    run: Vec<u32>,
    stale: Vec<u64>,
    longest: Vec<u32>,
    samples: Vec<u64>,
    ws: Vec<Workspace>,
    stats: LoopStats,
    periods: u64,
    missed: u64,
    saturated: u64,
    tripped: Option<WatchdogTrip>,
    trip_input: usize,
    failed: Option<String>,
    with_object: bool,
    last_stamp: f64,
    /// An event to hand over with the next period.
    pending: Option<ControlEvent>,
}

/// Why a wait for samples ended.
enum Wake {
    Ready,
    Timeout,
    Stop,
    Error(String),
}

impl<'s> Control<'s> {
    pub fn new(setup: &'s Setup, ctl: CooperativeController, with_object: bool) -> Control<'s> {
        let inputs = setup.arms.len() + with_object as usize;
        Control {
            setup,
            ctl,
            q: vec![0.0; setup.dof],
            qd: vec![0.0; setup.dof],
            tau: vec![0.0; setup.dof],
            pose: [0.0; 7],
            twist: [0.0; 6],
            stamps: vec![0.0; setup.arms.len()],
            last_seq: vec![0; inputs],
            run: vec![0; inputs],
            stale: vec![0; inputs],
            longest: vec![0; inputs],
            samples: vec![0; inputs],
            ws: setup.chains.iter().map(|c| Workspace::new(c)).collect(),
            stats: LoopStats::default(),
            periods: 0,
            missed: 0,
            saturated: 0,
            tripped: None,
            trip_input: 0,
            failed: None,
            with_object,
            last_stamp: f64::NEG_INFINITY,
            pending: None,
        }
    }

    fn stopped(opts: &NodeOptions) -> bool {
        opts.stop.is_some_and(|s| s.load(Ordering::Relaxed))
    }

    /// Waits (up to `timeout`) until every arm has sent a JointState (`first`) or, for the
    /// JointStates trigger, until every arm's latest stamp is the same and newer than the last
    /// step's.
    fn wait(&self, shared: &Shared, opts: &NodeOptions, timeout: Duration, first: bool) -> Wake {
        let deadline = Instant::now() + timeout;
        let mut inbox = shared.inbox.lock().expect("inbox lock");
        loop {
            if let Some(e) = &inbox.error {
                return Wake::Error(e.clone());
            }
            if Self::stopped(opts) {
                return Wake::Stop;
            }
            let ready = match first {
                true => {
                    inbox.arms.iter().all(|a| a.seq > 0)
                        && (!self.with_object || inbox.object.seq > 0)
                }
                false => {
                    let s = inbox.arms[0].stamp;
                    inbox.arms.iter().all(|a| a.seq > 0 && a.stamp == s) && s > self.last_stamp
                }
            };
            if ready {
                return Wake::Ready;
            }
            let now = Instant::now();
            if now >= deadline {
                return Wake::Timeout;
            }
            // Short slices, so that a stop flag set by a signal handler is seen promptly.
            let slice = (deadline - now).min(Duration::from_millis(20));
            inbox = shared
                .inbox_cv
                .wait_timeout(inbox, slice)
                .expect("inbox lock")
                .0;
        }
    }

    /// Copies the latest samples; updates the per-input staleness. Returns the error the reader
    /// thread reported, if any.
    fn take(&mut self, shared: &Shared) -> Result<(), String> {
        let inbox = shared.inbox.lock().expect("inbox lock");
        if let Some(e) = &inbox.error {
            return Err(e.clone());
        }
        for (i, (arm, slot)) in self.setup.arms.iter().zip(&inbox.arms).enumerate() {
            let n = arm.joints.len();
            self.q[arm.offset..arm.offset + n].copy_from_slice(&slot.q);
            self.qd[arm.offset..arm.offset + n].copy_from_slice(&slot.qd);
            self.stamps[i] = slot.stamp;
            self.note(i, slot.seq);
        }
        if self.with_object {
            let o = &inbox.object;
            self.pose.copy_from_slice(&o.q[..7]);
            self.twist.copy_from_slice(&o.qd[..6]);
            let i = self.setup.arms.len();
            self.note(i, o.seq);
        }
        Ok(())
    }

    fn note(&mut self, i: usize, seq: u64) {
        if seq == self.last_seq[i] {
            self.run[i] += 1;
            self.stale[i] += 1;
            self.longest[i] = self.longest[i].max(self.run[i]);
        } else {
            self.samples[i] += seq - self.last_seq[i];
            self.last_seq[i] = seq;
            self.run[i] = 0;
        }
    }

    /// The watchdog: the first input stale for K periods trips it (latched).
    fn watchdog(&mut self, t: f64, k: u32) -> Option<ControlEvent> {
        if self.tripped.is_some() {
            return None;
        }
        let i = self.run.iter().position(|&r| r >= k)?;
        self.trip_input = i;
        self.tripped = Some(WatchdogTrip {
            t,
            input: String::new(), // named after the loop (no allocation here)
            periods: self.run[i],
        });
        Some(ControlEvent::Watchdog {
            input: i,
            periods: self.run[i],
        })
    }

    /// The safe command into `self.tau`.
    fn safe(&mut self, safe: SafeCommand) {
        self.tau.fill(0.0);
        if safe == SafeCommand::Gravity {
            for (i, arm) in self.setup.arms.iter().enumerate() {
                let n = arm.joints.len();
                let q = &self.q[arm.offset..arm.offset + n];
                if coop_dynamics::gravity(&self.setup.chains[i], &mut self.ws[i], q).is_ok() {
                    self.tau[arm.offset..arm.offset + n]
                        .copy_from_slice(self.ws[i].gravity_torque.as_slice());
                }
            }
        }
    }

    /// The controller's torques into `self.tau`; false (and the error kept) when it failed.
    fn step(&mut self, t: f64) -> bool {
        let r = match self.with_object {
            false => self.ctl.step(t, &self.q, &self.qd),
            true => {
                let (pose, twist) = object_state(self.setup.space, &self.pose, &self.twist);
                let np = self.setup.space.pose_names().len();
                let nv = self.setup.space.dim();
                self.ctl
                    .step_with_object(t, &self.q, &self.qd, &pose[..np], &twist[..nv])
            }
        };
        match r {
            Ok(tau) => {
                self.tau.copy_from_slice(tau);
                true
            }
            Err(e) => {
                self.failed = Some(format!("the controller failed at t = {t:.6} s: {e}"));
                false
            }
        }
    }

    /// Clamps to the limits; true when one clamped.
    fn limit(&mut self) -> bool {
        let mut clamped = false;
        for (tau, &l) in self.tau.iter_mut().zip(&self.setup.limits) {
            if tau.abs() > l {
                *tau = tau.clamp(-l, l);
                clamped = true;
            }
        }
        clamped
    }

    /// Serialises the period's messages into the outbox and wakes the publisher.
    fn hand_over(&mut self, shared: &Shared, t: f64, event: Option<ControlEvent>, last: bool) {
        let pending = self.pending.take();
        let mut out = shared.outbox.lock().expect("outbox lock");
        for (i, arm) in self.setup.arms.iter().enumerate() {
            let n = arm.joints.len();
            cdr::float64_multi_array(&mut out.commands[i], &self.tau[arm.offset..arm.offset + n]);
        }
        let mut pose = [0.0; 7];
        let mut vel = [0.0; 6];
        if self.with_object {
            let (p, _) = object_state(self.setup.space, &self.pose, &self.twist);
            pose = p;
        } else {
            self.ctl.write_object_estimate(&mut pose, &mut vel);
        }
        let (p, q) = world_object(self.setup.space, &pose);
        cdr::tf_message(&mut out.tf, t, "world", "object", &p, &q);
        out.pose = pose;
        out.tau.copy_from_slice(&self.tau);
        out.q.copy_from_slice(&self.q);
        out.qd.copy_from_slice(&self.qd);
        out.stamps.copy_from_slice(&self.stamps);
        out.t = t;
        out.seq += 1;
        out.last = last;
        for e in [pending, event].into_iter().flatten() {
            if out.events.len() < out.events.capacity() {
                out.events.push(e);
            }
        }
        out.diag = self.diag();
        drop(out);
        shared.outbox_cv.notify_all();
    }

    fn diag(&self) -> Diag {
        Diag {
            periods: self.periods,
            p50_us: self.stats.quantile_us(0.5),
            p99_us: self.stats.quantile_us(0.99),
            max_us: self.stats.max_us(),
            missed: self.missed,
            stale_total: self.stale.iter().sum(),
            longest_gap: self.longest.iter().copied().max().unwrap_or(0),
            saturated: self.saturated,
            tripped: self.tripped.is_some(),
        }
    }

    /// One period at control time `t`: take, step (or the safe command), limit, hand over.
    fn period(
        &mut self,
        shared: &Shared,
        opts: &NodeOptions,
        t: f64,
        started: Instant,
    ) -> Result<(), ()> {
        if let Err(e) = self.take(shared) {
            self.failed = Some(e);
            return Err(());
        }
        let mut event = self.watchdog(t, opts.watchdog_periods);
        if self.tripped.is_some() {
            self.safe(opts.safe);
        } else if !self.step(t) {
            self.safe(opts.safe);
            event = Some(ControlEvent::StepFailed);
        }
        if self.limit() {
            self.saturated += 1;
        }
        self.hand_over(shared, t, event, false);
        self.stats.record(started.elapsed().as_nanos() as u64);
        self.periods += 1;
        match self.failed {
            Some(_) => Err(()),
            None => Ok(()),
        }
    }

    /// Runs until the duration, a stop, a failure; then hands over the safe command as the last
    /// message. The report's per-input names are filled in by the caller.
    pub fn run(&mut self, shared: &Shared, opts: &mut NodeOptions) -> NodeReport {
        let wait = Duration::from_secs_f64(opts.wait_timeout.max(0.0));
        let mut reason = "duration";
        match self.wait(shared, opts, wait, true) {
            Wake::Ready => {}
            Wake::Stop => reason = "signal",
            Wake::Error(e) => self.failed = Some(e),
            Wake::Timeout => {
                self.failed = Some(self.missing_message(shared, opts.wait_timeout));
            }
        }
        if self.failed.is_none() && reason != "signal" {
            self.pending = Some(ControlEvent::Started);
            reason = self.control_loop(shared, opts);
        }
        if self.failed.is_some() {
            reason = "error";
        }
        let t = wait_published(shared);
        self.safe(opts.safe);
        self.limit();
        self.hand_over(shared, t, Some(ControlEvent::Stopped), true);
        self.report(reason)
    }

    fn control_loop(&mut self, shared: &Shared, opts: &mut NodeOptions) -> &'static str {
        let dt = self.setup.period;
        let period = Duration::from_secs_f64(dt);
        let k_periods = period * opts.watchdog_periods;
        let duration_steps = opts.duration.map(|d| (d / dt).round() as u64);
        let start = Instant::now();
        let mut k: u64 = 0;
        loop {
            if duration_steps.is_some_and(|n| k >= n) {
                return "duration";
            }
            if Self::stopped(opts) {
                return "signal";
            }
            let lockstep = opts.trigger == Trigger::JointStates && self.tripped.is_none();
            let t = if lockstep {
                match self.wait(shared, opts, k_periods, false) {
                    Wake::Ready => {}
                    Wake::Stop => return "signal",
                    Wake::Error(e) => {
                        self.failed = Some(e);
                        return "error";
                    }
                    // No complete set for K periods: every arm's run of stale periods is K.
                    Wake::Timeout => {
                        let stale = opts.watchdog_periods.saturating_sub(1);
                        self.run.iter_mut().for_each(|r| *r = (*r).max(stale));
                    }
                }
                let s = shared.inbox.lock().expect("inbox lock").arms[0].stamp;
                if s > self.last_stamp {
                    self.last_stamp = s;
                }
                self.last_stamp
            } else {
                let deadline = start + period * (k as u32);
                let now = Instant::now();
                if deadline > now {
                    std::thread::sleep(deadline - now);
                }
                let late = Instant::now().saturating_duration_since(deadline);
                let skip = (late.as_nanos() / period.as_nanos()) as u64;
                self.missed += skip;
                k += skip;
                k as f64 * dt
            };
            let started = Instant::now();
            let ok = self.period(shared, opts, t, started);
            k += 1;
            if let Some(f) = opts.on_period.as_mut() {
                f(self.periods);
            }
            if ok.is_err() {
                return "error";
            }
        }
    }

    fn missing_message(&self, shared: &Shared, timeout: f64) -> String {
        let inbox = shared.inbox.lock().expect("inbox lock");
        let missing: Vec<String> = self
            .setup
            .arms
            .iter()
            .zip(&inbox.arms)
            .filter(|(_, s)| s.seq == 0)
            .map(|(a, _)| format!("arm `{}` on `{}`", a.name, a.state_topic))
            .collect();
        let mut m = format!(
            "no JointState within {timeout} s from {}",
            missing.join(", ")
        );
        if self.with_object && inbox.object.seq == 0 {
            m.push_str(" (nor the object's pose and twist)");
        }
        m
    }

    fn report(&self, reason: &str) -> NodeReport {
        let m = self.setup.arms.len();
        let mut names: Vec<String> = self.setup.arms.iter().map(|a| a.name.clone()).collect();
        names.push("object".into());
        let tripped = self.tripped.clone().map(|mut w| {
            w.input = names[self.trip_input.min(names.len() - 1)].clone();
            w
        });
        let stop_reason = match (&tripped, reason) {
            (Some(_), "duration" | "signal") => format!("watchdog, then {reason}"),
            _ => reason.to_string(),
        };
        NodeReport {
            periods: self.periods,
            loop_p50_us: self.stats.quantile_us(0.5),
            loop_p99_us: self.stats.quantile_us(0.99),
            loop_mean_us: self.stats.mean_us(),
            loop_max_us: self.stats.max_us(),
            missed_periods: self.missed,
            samples: self.samples[..m].to_vec(),
            stale_periods: self.stale[..m].to_vec(),
            longest_gap: self.longest[..m].to_vec(),
            superseded_periods: 0,
            saturated_periods: self.saturated,
            watchdog: tripped,
            stop_reason,
            error: self.failed.clone(),
            arms: names[..m].to_vec(),
            scheduler: "default".into(),
        }
    }
}

/// Puts the calling thread under SCHED_FIFO at `priority` (threads it starts afterwards inherit
/// it: RustDDS's, the reader's and the publisher's).
pub(crate) fn realtime(priority: u8) -> Result<(), String> {
    if !(1..=99).contains(&priority) {
        return Err(format!(
            "--rt-priority {priority}: SCHED_FIFO priorities are 1 to 99"
        ));
    }
    let param = libc::sched_param {
        sched_priority: priority as libc::c_int,
    };
    // SAFETY: pthread_self() is the calling thread; `param` is a valid sched_param.
    let r = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    match r {
        0 => Ok(()),
        e => Err(format!(
            "cannot run the control thread under SCHED_FIFO {priority}: {} (needs root or CAP_SYS_NICE)",
            std::io::Error::from_raw_os_error(e)
        )),
    }
}

/// Waits (at most 1 s) until the publisher took the last period handed over, so that the final
/// safe command does not replace it unpublished; the last period's time.
fn wait_published(shared: &Shared) -> f64 {
    let deadline = Instant::now() + Duration::from_secs(1);
    let mut out = shared.outbox.lock().expect("outbox lock");
    while out.published != out.seq && Instant::now() < deadline {
        out = shared
            .outbox_cv
            .wait_timeout(out, Duration::from_millis(10))
            .expect("outbox lock")
            .0;
    }
    out.t
}

/// The controller's object state from a PoseStamped ([x, y, z, qx, qy, qz, qw]) and a
/// TwistStamped ([linear; angular]): planar [x, y, θ] and [ẋ, ẏ, θ̇] (θ the yaw), spatial as is.
fn object_state(space: ObjectSpace, pose: &[f64; 7], twist: &[f64; 6]) -> ([f64; 7], [f64; 6]) {
    if space == ObjectSpace::Spatial {
        return (*pose, *twist);
    }
    let [_, _, _, x, y, z, w] = *pose;
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    (
        [pose[0], pose[1], yaw, 0.0, 0.0, 0.0, 0.0],
        [twist[0], twist[1], twist[5], 0.0, 0.0, 0.0],
    )
}

/// world_T_object as translation and quaternion [x, y, z, w] from the controller's flat pose.
fn world_object(space: ObjectSpace, pose: &[f64; 7]) -> ([f64; 3], [f64; 4]) {
    if space == ObjectSpace::Planar {
        let h = pose[2] / 2.0;
        ([pose[0], pose[1], 0.0], [0.0, 0.0, h.sin(), h.cos()])
    } else {
        (
            [pose[0], pose[1], pose[2]],
            [pose[3], pose[4], pose[5], pose[6]],
        )
    }
}
