//! One module per subcommand.
pub mod bench_distribution;
pub mod bench_dynamics;
pub mod bench_scaling;
pub mod check;
pub mod dynamics;
pub mod export;
pub mod inspect;
pub mod log;
pub mod plot;
pub mod ros;
pub mod sweep;

use std::path::PathBuf;

use clap::Args;
use coop_dynamics::Chain;

use crate::error::CliError;

/// This thread's CPU time in ns (`CLOCK_THREAD_CPUTIME_ID`): leaves out the time the thread waits
/// for a core on a shared machine (the benchmarks report it beside wall time).
pub fn thread_cpu_ns() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we pass; the clock id is a constant.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 * 1e9 + ts.tv_nsec as f64
}

/// The chain options shared by the commands that load a URDF chain: the URDF positional, as in
/// `coop inspect URDF` (`--urdf FILE`, the old spelling, is kept as a hidden alias).
#[derive(Debug, Args)]
pub struct ChainArgs {
    /// URDF file.
    #[arg(value_name = "URDF", required_unless_present = "urdf_flag")]
    pub urdf_path: Option<PathBuf>,
    /// The URDF file, old spelling (`--urdf FILE`): hidden, kept for one release.
    #[arg(
        long = "urdf",
        value_name = "FILE",
        hide = true,
        conflicts_with = "urdf_path"
    )]
    pub urdf_flag: Option<PathBuf>,
    /// Base link of the chain.
    #[arg(long, value_name = "LINK")]
    pub base: String,
    /// Tip link of the chain.
    #[arg(long, value_name = "LINK")]
    pub tip: String,
}

impl ChainArgs {
    /// The URDF file, however it was given.
    pub fn urdf(&self) -> Result<&PathBuf, CliError> {
        self.urdf_path
            .as_ref()
            .or(self.urdf_flag.as_ref())
            .ok_or_else(|| CliError::BadOption {
                arg: "URDF",
                message: "give the URDF file".into(),
            })
    }

    /// Loads the chain.
    pub fn load(&self) -> Result<Chain, CliError> {
        Ok(Chain::from_urdf_file(self.urdf()?, &self.base, &self.tip)?)
    }
}

/// "one per joint of base → tip: j1, j2" (for length errors).
pub fn joints_description(chain: &Chain) -> String {
    let names = chain.joint_names();
    if names.is_empty() {
        format!(
            "the chain {} → {} has no joints; pass \"\"",
            chain.base_link(),
            chain.tip_link()
        )
    } else {
        format!(
            "one per joint of {} → {}: {}",
            chain.base_link(),
            chain.tip_link(),
            names.join(", ")
        )
    }
}
