//! `coop log recover FILE [--out OUT]`: rewrites a run log cut short (a run killed with SIGKILL, a
//! power loss) as a valid indexed MCAP file, from every complete record it holds (coop-log's
//! `recover`). The log writer writes each chunk whole, so only the chunk being filled is lost.

use std::path::PathBuf;

use clap::{Args, Subcommand};

/// Arguments of `coop log`.
#[derive(Debug, Args)]
pub struct LogArgs {
    /// What to do with the log.
    #[command(subcommand)]
    pub what: LogCommand,
}

/// `coop log` subcommands.
#[derive(Debug, Subcommand)]
pub enum LogCommand {
    /// Rebuild a cut-short run.mcap (killed run) as a valid indexed file.
    #[command(after_help = "\
Reads RUN.mcap record by record up to the first cut or damaged one and writes every schema,
channel, message, attachment and metadata record before it to the --out FILE, with a summary
section and indexes. RUN.mcap is not changed.

Example:
  coop log recover runs/dual_two_link/ftismc_tuned/run.mcap")]
    Recover {
        /// The cut-short log.
        #[arg(value_name = "RUN.mcap")]
        file: PathBuf,
        /// Output file (default: RUN.mcap's name with .recovered.mcap, beside it).
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
}

/// Runs `coop log`.
pub fn run(args: &LogArgs) -> Result<(), crate::error::CliError> {
    match &args.what {
        LogCommand::Recover { file, out } => {
            let out = out
                .clone()
                .unwrap_or_else(|| coop_log::recovered_path(file));
            let r = coop_log::recover(file, &out)?;
            let state = match (&r.complete, &r.cut) {
                (true, _) => "the input was complete".to_string(),
                (false, Some(why)) => format!("the input was cut short ({why})"),
                (false, None) => "the input was cut short (it ends without a footer)".to_string(),
            };
            crate::output::print(&format!(
                "{}: {} messages on {} channels, {} attachments, {} metadata records; {state}\n",
                out.display(),
                r.messages,
                r.channels,
                r.attachments,
                r.metadata
            ))?;
            Ok(())
        }
    }
}
