//! What the built-in controllers do once the object is dropped (every contact grasp open, the
//! `drop` event): the object-space law no longer applies — there is no object in the hands to
//! move — so each arm switches to a gravity-compensated joint hold at the pose it measured at
//! the first control step after the drop, for the rest of the run (docs/simulation.md, "After a
//! drop").
//!
//! The hold is joint-space computed torque with the controller's nominal arm models:
//! τ = M(q) q̈* + C(q, q̇) q̇ + g(q) with q̈* = K_p (q_hold − q) − K_d q̇ (the paper's joint-space
//! model, eq. 8, without the contact term, evaluated by RNEA), critically damped at
//! ω_n = [`HOLD_NATURAL_FREQUENCY`] rad/s: K_p = ω_n², K_d = 2 ω_n. Allocation-free per step:
//! its workspaces and buffers are made with the simulation.

use std::sync::Arc;

use coop_dynamics::{rnea, Chain, Workspace};

/// Natural frequency ω_n (rad/s) of the joint hold after a drop: K_p = ω_n² (1/s²),
/// K_d = 2 ω_n (1/s).
pub const HOLD_NATURAL_FREQUENCY: f64 = 10.0;

/// The joint hold of every arm after a drop.
pub(crate) struct JointHold {
    chains: Vec<Arc<Chain>>,
    ws: Vec<Workspace>,
    /// Joint offset of each arm in the flat q.
    offsets: Vec<usize>,
    /// The pose held (flat, arm order), set when the hold starts.
    target: Vec<f64>,
    /// q̈* of one arm (the largest arm's dof).
    qdd: Vec<f64>,
    /// Whether the hold runs (latched at the first control step after the drop).
    active: bool,
}

impl JointHold {
    /// The hold for the nominal arm models `chains` (their gravity as the controller's model has
    /// it), inactive.
    pub(crate) fn new(chains: &[Arc<Chain>]) -> JointHold {
        let mut offsets = Vec::with_capacity(chains.len());
        let mut n = 0;
        for c in chains {
            offsets.push(n);
            n += c.dof();
        }
        let largest = chains.iter().map(|c| c.dof()).max().unwrap_or(0);
        JointHold {
            ws: chains.iter().map(|c| Workspace::new(c)).collect(),
            chains: chains.to_vec(),
            offsets,
            target: vec![0.0; n],
            qdd: vec![0.0; largest],
            active: false,
        }
    }

    /// Whether the hold runs.
    pub(crate) fn active(&self) -> bool {
        self.active
    }

    /// The pose held, once the hold runs.
    pub(crate) fn target(&self) -> Option<&[f64]> {
        self.active.then_some(&self.target[..])
    }

    /// Restores a saved [`JointHold::target`] (`None`: not holding). A target of another length
    /// is checked by the caller.
    pub(crate) fn restore(&mut self, target: Option<&[f64]>) {
        match target {
            Some(t) => {
                self.target.copy_from_slice(t);
                self.active = true;
            }
            None => self.active = false,
        }
    }

    /// Starts the hold at the measured joint positions `q` (flat); a second call changes nothing.
    pub(crate) fn start(&mut self, q: &[f64]) {
        if !self.active {
            self.target.copy_from_slice(q);
            self.active = true;
        }
    }

    /// The hold's joint torques for the measured `q`, `qd` (flat) into `tau` (flat).
    pub(crate) fn torques(
        &mut self,
        q: &[f64],
        qd: &[f64],
        tau: &mut [f64],
    ) -> Result<(), coop_dynamics::DynamicsError> {
        let wn = HOLD_NATURAL_FREQUENCY;
        let (kp, kd) = (wn * wn, 2.0 * wn);
        for ((chain, ws), &o) in self.chains.iter().zip(&mut self.ws).zip(&self.offsets) {
            let n = chain.dof();
            let (qi, qdi) = (&q[o..o + n], &qd[o..o + n]);
            for j in 0..n {
                self.qdd[j] = kp * (self.target[o + j] - qi[j]) - kd * qdi[j];
            }
            rnea(chain, ws, qi, qdi, &self.qdd[..n])?;
            tau[o..o + n].copy_from_slice(ws.tau.as_slice());
        }
        Ok(())
    }
}
