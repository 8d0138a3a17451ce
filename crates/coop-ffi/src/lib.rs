//! coop-ffi: a C ABI over [`coop_sim::CooperativeController`] — measured joint states in, joint
//! torques out — for a C or C++ control loop (a `ros2_control` controller plugin:
//! examples/ros2_control).
//!
//! The header `include/coop_ffi.h` is cbindgen's output for this file (`cbindgen.toml`); the test
//! `header::committed_header_is_cbindgens_output` fails when the committed header differs and
//! rewrites it with `COOP_FFI_WRITE_HEADER=1`.
//!
//! Conventions:
//! - A handle comes from [`coop_controller_new`] and goes back to [`coop_controller_free`]; one
//!   handle is used by one thread at a time.
//! - Functions that can fail return a [`CoopStatus`]; the message of the last failure is
//!   [`coop_controller_last_error`] (per handle) or [`coop_last_error`] (a failed
//!   [`coop_controller_new`], per thread). Both stay valid until the next call on the same handle
//!   or thread.
//! - Arrays are flat in arm order, each arm's joints in its URDF chain's order (base to tip): the
//!   names are [`coop_controller_joint_name`].
//! - [`coop_controller_step`] allocates nothing (the error message of a failed step is written
//!   into a buffer preallocated with the handle); a panic inside coop is caught and reported as
//!   [`CoopStatus::Panic`], never unwound into C.

use std::cell::RefCell;
use std::ffi::{c_char, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use coop_scenario::Scenario;
use coop_sim::CooperativeController;

/// Capacity of a handle's error message buffer (bytes, including the terminating NUL); a longer
/// message is cut at a character boundary.
const ERROR_CAPACITY: usize = 1024;

/// What a call returned.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CoopStatus {
    /// Success.
    Ok = 0,
    /// A required pointer argument was NULL.
    NullArgument = 1,
    /// An array length does not match the controller's (joint count, object pose or velocity).
    LengthMismatch = 2,
    /// The controller rejected the input or failed (non-finite value, singular arm, ...).
    StepFailed = 3,
    /// coop panicked (a bug): the handle should be freed.
    Panic = 4,
}

/// An opaque controller handle.
pub struct CoopController {
    ctl: CooperativeController,
    /// NUL-terminated message of the last failure ("" after a success).
    error: Box<[u8; ERROR_CAPACITY]>,
    arm_names: Vec<CString>,
    arm_offsets: Vec<usize>,
    arm_dofs: Vec<usize>,
    joint_names: Vec<CString>,
    control_period: f64,
}

/// Writes into a fixed buffer, cutting what does not fit (no allocation).
struct FixedWriter<'a> {
    buf: &'a mut [u8],
    len: usize,
}

impl std::fmt::Write for FixedWriter<'_> {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let room = self.buf.len() - 1 - self.len;
        let mut n = s.len().min(room);
        while !s.is_char_boundary(n) {
            n -= 1;
        }
        self.buf[self.len..self.len + n].copy_from_slice(&s.as_bytes()[..n]);
        self.len += n;
        Ok(())
    }
}

/// Writes `message` NUL-terminated into `buf`, cut to fit.
fn write_error(buf: &mut [u8; ERROR_CAPACITY], message: std::fmt::Arguments) {
    let mut w = FixedWriter {
        buf: &mut buf[..],
        len: 0,
    };
    let _ = std::fmt::write(&mut w, message);
    let len = w.len;
    buf[len] = 0;
}

impl CoopController {
    fn set_error(&mut self, message: std::fmt::Arguments) {
        write_error(&mut self.error, message);
    }

    fn clear_error(&mut self) {
        self.error[0] = 0;
    }
}

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_thread_error(message: String) {
    let c = CString::new(message.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = c);
}

/// Reads a C string argument; `what` names it in the error.
unsafe fn arg_str<'a>(p: *const c_char, what: &str) -> Result<&'a str, String> {
    if p.is_null() {
        return Err(format!("{what} is NULL"));
    }
    CStr::from_ptr(p)
        .to_str()
        .map_err(|e| format!("{what} is not UTF-8: {e}"))
}

fn build(path: &str, controller: Option<&str>) -> Result<CoopController, String> {
    let s = Scenario::load(path, controller).map_err(|e| e.to_string())?;
    let built = coop_sim::setup::build(&s).map_err(|e| e.to_string())?;
    let ctl = CooperativeController::new(&s).map_err(|e| e.to_string())?;
    let cstring = |n: &str| CString::new(n).map_err(|e| format!("name `{n}`: {e}"));
    let mut arm_names = Vec::new();
    let mut arm_offsets = Vec::new();
    let mut arm_dofs = Vec::new();
    let mut joint_names = Vec::new();
    for (arm, chain) in s.arms.iter().zip(&built.nominal_chains) {
        arm_names.push(cstring(&arm.name)?);
        arm_offsets.push(joint_names.len());
        arm_dofs.push(chain.dof());
        for j in chain.joint_names() {
            joint_names.push(cstring(j)?);
        }
    }
    Ok(CoopController {
        ctl,
        error: Box::new([0; ERROR_CAPACITY]),
        arm_names,
        arm_offsets,
        arm_dofs,
        joint_names,
        control_period: s.simulation.control_period,
    })
}

/// Builds the cooperative controller of the scenario file `scenario_path` (UTF-8, NUL-terminated;
/// includes resolved relative to it). `controller` names the controller entry to use, or NULL for
/// the file's `controller` key. Returns NULL on failure: [`coop_last_error`] says why.
///
/// # Safety
/// `scenario_path` is a NUL-terminated string; `controller` is NULL or one.
#[no_mangle]
pub unsafe extern "C" fn coop_controller_new(
    scenario_path: *const c_char,
    controller: *const c_char,
) -> *mut CoopController {
    let result = catch_unwind(|| {
        let path = arg_str(scenario_path, "scenario_path")?;
        let controller = match controller.is_null() {
            true => None,
            false => Some(arg_str(controller, "controller")?),
        };
        build(path, controller)
    });
    match result {
        Ok(Ok(c)) => Box::into_raw(Box::new(c)),
        Ok(Err(message)) => {
            set_thread_error(message);
            std::ptr::null_mut()
        }
        Err(_) => {
            set_thread_error("coop panicked while building the controller".into());
            std::ptr::null_mut()
        }
    }
}

/// The message of this thread's last failed [`coop_controller_new`] ("" when none). Valid until
/// the next `coop_controller_new` on this thread.
#[no_mangle]
pub extern "C" fn coop_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

/// Frees a handle (NULL is ignored).
///
/// # Safety
/// `c` came from [`coop_controller_new`] and is not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn coop_controller_free(c: *mut CoopController) {
    if !c.is_null() {
        drop(Box::from_raw(c));
    }
}

/// The message of the handle's last failed call ("" after a success; "" for NULL).
///
/// # Safety
/// `c` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn coop_controller_last_error(c: *const CoopController) -> *const c_char {
    match c.as_ref() {
        Some(c) => c.error.as_ptr() as *const c_char,
        None => c"".as_ptr(),
    }
}

/// Total joint count n (the length of q, qd and the torques); 0 for NULL.
///
/// # Safety
/// `c` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn coop_controller_dof(c: *const CoopController) -> usize {
    c.as_ref().map_or(0, |c| c.ctl.dof())
}

/// Object dimension d (3 planar, 6 spatial); 0 for NULL.
///
/// # Safety
/// `c` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn coop_controller_object_dim(c: *const CoopController) -> usize {
    c.as_ref().map_or(0, |c| c.ctl.object_dim())
}

/// The scenario's control period (s): the controller's internal states advance by it every step.
/// 0 for NULL.
///
/// # Safety
/// `c` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn coop_controller_control_period(c: *const CoopController) -> f64 {
    c.as_ref().map_or(0.0, |c| c.control_period)
}

/// Number of arms m; 0 for NULL.
///
/// # Safety
/// `c` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn coop_controller_arm_count(c: *const CoopController) -> usize {
    c.as_ref().map_or(0, |c| c.arm_names.len())
}

/// Name of arm `arm` (the scenario's `[[arms]] name`), or NULL when out of range. Valid while the
/// handle lives.
///
/// # Safety
/// `c` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn coop_controller_arm_name(
    c: *const CoopController,
    arm: usize,
) -> *const c_char {
    c.as_ref()
        .and_then(|c| c.arm_names.get(arm))
        .map_or(std::ptr::null(), |n| n.as_ptr())
}

/// Index of arm `arm`'s first joint in the flat arrays (0 when out of range).
///
/// # Safety
/// `c` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn coop_controller_arm_offset(c: *const CoopController, arm: usize) -> usize {
    c.as_ref()
        .and_then(|c| c.arm_offsets.get(arm).copied())
        .unwrap_or(0)
}

/// Joint count of arm `arm` (0 when out of range).
///
/// # Safety
/// `c` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn coop_controller_arm_dof(c: *const CoopController, arm: usize) -> usize {
    c.as_ref()
        .and_then(|c| c.arm_dofs.get(arm).copied())
        .unwrap_or(0)
}

/// URDF name of joint `joint` (flat index, 0 ≤ joint < n), or NULL when out of range. Valid
/// while the handle lives.
///
/// # Safety
/// `c` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn coop_controller_joint_name(
    c: *const CoopController,
    joint: usize,
) -> *const c_char {
    c.as_ref()
        .and_then(|c| c.joint_names.get(joint))
        .map_or(std::ptr::null(), |n| n.as_ptr())
}

/// Reads `n` doubles at `p` (None when NULL).
unsafe fn slice<'a>(p: *const f64, n: usize) -> Option<&'a [f64]> {
    (!p.is_null()).then(|| std::slice::from_raw_parts(p, n))
}

/// The caller's torque buffer `tau_out` of `n` doubles, which must be one per joint of the
/// controller; else the status (and the handle's error message) that refuses the call.
///
/// # Safety
/// `tau_out` is NULL or points to `n` writable doubles.
unsafe fn torque_out<'a>(
    c: &mut CoopController,
    tau_out: *mut f64,
    n: usize,
) -> Result<&'a mut [f64], CoopStatus> {
    if tau_out.is_null() {
        c.set_error(format_args!("tau_out is NULL"));
        return Err(CoopStatus::NullArgument);
    }
    if n != c.ctl.dof() {
        c.set_error(format_args!(
            "n = {n}, the controller has {} joints",
            c.ctl.dof()
        ));
        return Err(CoopStatus::LengthMismatch);
    }
    Ok(std::slice::from_raw_parts_mut(tau_out, n))
}

/// Runs `f` on the handle, catching a panic; the status of the call.
unsafe fn with_handle(
    c: *mut CoopController,
    f: impl FnOnce(&mut CoopController) -> CoopStatus,
) -> CoopStatus {
    let Some(c) = c.as_mut() else {
        return CoopStatus::NullArgument;
    };
    match catch_unwind(AssertUnwindSafe(move || f(c))) {
        Ok(status) => status,
        Err(_) => CoopStatus::Panic,
    }
}

/// Copies a step's torques out, or keeps its error message.
fn finish(
    error: &mut [u8; ERROR_CAPACITY],
    result: Result<&[f64], coop_sim::SimError>,
    tau: &mut [f64],
) -> CoopStatus {
    match result {
        Ok(t) => {
            tau.copy_from_slice(t);
            error[0] = 0;
            CoopStatus::Ok
        }
        Err(e) => {
            write_error(error, format_args!("{e}"));
            CoopStatus::StepFailed
        }
    }
}

/// One control step at time `t` (s since the reference's start) from the measured joint angles
/// `q` and velocities `qd` (`n` each, rad and rad/s): the object state is estimated from the
/// arms' forward kinematics and the grasps. Writes the `n` joint torques (N m) to `tau_out`.
/// Allocates nothing.
///
/// # Safety
/// `c` is NULL or a live handle; `q`, `qd` and `tau_out` are NULL or point to `n` doubles.
#[no_mangle]
pub unsafe extern "C" fn coop_controller_step(
    c: *mut CoopController,
    t: f64,
    q: *const f64,
    qd: *const f64,
    n: usize,
    tau_out: *mut f64,
) -> CoopStatus {
    with_handle(c, |c| {
        let (Some(q), Some(qd)) = (slice(q, n), slice(qd, n)) else {
            c.set_error(format_args!("q or qd is NULL"));
            return CoopStatus::NullArgument;
        };
        let tau = match torque_out(c, tau_out, n) {
            Ok(tau) => tau,
            Err(status) => return status,
        };
        finish(&mut c.error, c.ctl.step(t, q, qd), tau)
    })
}

/// [`coop_controller_step`] with a measured object state (motion capture): `pose` (`pose_len`:
/// planar 3 `[x, y, θ]`, spatial 7 `[x, y, z, qx, qy, qz, qw]`) and `velocity` (`d`: planar
/// `[ẋ, ẏ, θ̇]`, spatial `[ṗ; ω]`, world axes). Allocates nothing on success.
///
/// # Safety
/// As [`coop_controller_step`]; `pose` points to `pose_len` doubles, `velocity` to
/// `velocity_len`.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn coop_controller_step_with_object(
    c: *mut CoopController,
    t: f64,
    q: *const f64,
    qd: *const f64,
    n: usize,
    pose: *const f64,
    pose_len: usize,
    velocity: *const f64,
    velocity_len: usize,
    tau_out: *mut f64,
) -> CoopStatus {
    with_handle(c, |c| {
        let inputs = (
            slice(q, n),
            slice(qd, n),
            slice(pose, pose_len),
            slice(velocity, velocity_len),
        );
        let (Some(q), Some(qd), Some(pose), Some(velocity)) = inputs else {
            c.set_error(format_args!("q, qd, pose or velocity is NULL"));
            return CoopStatus::NullArgument;
        };
        let tau = match torque_out(c, tau_out, n) {
            Ok(tau) => tau,
            Err(status) => return status,
        };
        let r = c.ctl.step_with_object(t, q, qd, pose, velocity);
        finish(&mut c.error, r, tau)
    })
}

/// Restarts the controller's internal state (integrals, observer, differentiators) and the pose
/// estimate at the scenario's start pose.
///
/// # Safety
/// `c` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn coop_controller_reset(c: *mut CoopController) -> CoopStatus {
    with_handle(c, |c| {
        c.ctl.reset();
        c.clear_error();
        CoopStatus::Ok
    })
}
