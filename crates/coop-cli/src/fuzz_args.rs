//! Fuzz target of the command-line parsers (docs/reliability.md, "Fuzzing"): argument vectors made
//! of every subcommand's own flags, the other subcommands' flags, extreme and malformed values and
//! random text must parse or give clap's error — never panic. The flags are read from the parser
//! itself (`Cli::command()`), so a new flag is fuzzed without editing this file.
//!
//! `cargo test -p coop-cli --bin coop fuzz_args` runs 256 cases; `COOP_FUZZ_CASES=1000000` a
//! million.

use clap::{CommandFactory, Parser};
use proptest::prelude::*;

use crate::Cli;

/// Each subcommand path (`["run"]`, `["bench", "scaling"]`, …) with its long and short flags.
fn subcommands() -> Vec<(Vec<String>, Vec<String>)> {
    fn walk(cmd: &clap::Command, path: &[String], out: &mut Vec<(Vec<String>, Vec<String>)>) {
        for sub in cmd.get_subcommands() {
            let mut p = path.to_vec();
            p.push(sub.get_name().to_string());
            let flags = sub
                .get_arguments()
                .flat_map(|a| {
                    let long = a.get_long().map(|l| format!("--{l}"));
                    let short = a.get_short().map(|s| format!("-{s}"));
                    long.into_iter().chain(short)
                })
                .collect();
            out.push((p.clone(), flags));
            walk(sub, &p, out);
        }
    }
    let mut out = Vec::new();
    walk(&Cli::command(), &[], &mut out);
    out
}

const VALUES: &[&str] = &[
    "",
    "0",
    "-0",
    "1",
    "-5",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e308",
    "1e-320",
    "18446744073709551616",
    "-9223372036854775809",
    "0:1",
    "1:0",
    "nan:1",
    "0:inf",
    ":",
    "::",
    "a:b",
    "1:2:3",
    "0,1",
    ",",
    "x=1",
    "=",
    "controllers.ctc.kp=20",
    "simulation.duration=1e12",
    "a.b.c.=",
    "[[",
    "{",
    "/dev/zero",
    "/",
    ".",
    "..",
    "../escaped",
    "examples/dual_two_link/ctc.toml",
    "run.mcap",
    "bash",
    "zsh",
    "fish",
    "elvish",
    "powershell",
    "json",
    "-",
    "--",
    "--=",
    "-h",
    "--help",
    "\u{0}",
    "\u{7f}",
    "é",
    "日本",
    "\u{202e}",
    " ",
    "\t",
    "\n",
];

fn argv() -> impl Strategy<Value = Vec<String>> {
    let subs = subcommands();
    let all_flags: Vec<String> = subs.iter().flat_map(|(_, f)| f.clone()).collect();
    (
        0..subs.len(),
        prop::collection::vec((0u8..10, any::<usize>(), ".{0,12}"), 0..10),
    )
        .prop_map(move |(s, picks)| {
            let (path, own) = &subs[s];
            let mut v = vec!["coop".to_string()];
            v.extend(path.iter().cloned());
            for (kind, i, text) in picks {
                v.push(match kind {
                    0..=3 if !own.is_empty() => own[i % own.len()].clone(),
                    0..=4 => all_flags[i % all_flags.len()].clone(),
                    5..=7 => VALUES[i % VALUES.len()].to_string(),
                    8 if !own.is_empty() => format!("{}={}", own[i % own.len()], text),
                    _ => text,
                });
            }
            v
        })
}

fn cases() -> u32 {
    std::env::var("COOP_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(256)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]

    #[test]
    fn fuzz_args_parse_or_fail_cleanly(args in argv()) {
        match Cli::try_parse_from(&args) {
            Ok(_) => {}
            Err(e) => {
                // Rendering the error (what the user sees) must not panic either.
                let _ = e.render().to_string();
            }
        }
    }
}

/// The parser's own consistency checks (clap's debug assertions), and the generator reaches
/// every subcommand.
#[test]
fn fuzz_args_parser_is_consistent() {
    Cli::command().debug_assert();
    let subs = subcommands();
    assert!(subs.iter().any(|(p, _)| p == &["bench", "scaling"]));
    assert!(subs
        .iter()
        .any(|(p, f)| p == &["run"] && f.iter().any(|x| x == "--set")));
}
