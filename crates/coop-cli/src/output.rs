//! Writing to stdout without panicking on a closed pipe.
use std::io::Write;

use crate::error::CliError;

/// Writes `text` to stdout (a closed pipe becomes [`CliError::BrokenPipe`]).
pub fn print(text: &str) -> Result<(), CliError> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|_| out.flush())
        .map_err(|e| {
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                CliError::BrokenPipe
            } else {
                CliError::Output(e)
            }
        })
}

/// A JSON object with its keys in the given order (serde_json's map sorts them otherwise).
pub fn ordered_json_object(entries: &[(&str, serde_json::Value)]) -> String {
    let body: Vec<String> = entries
        .iter()
        .map(|(k, v)| format!("{}:{}", serde_json::Value::from(*k), v))
        .collect();
    format!("{{{}}}", body.join(","))
}

/// Prints one path per line (the files a command wrote), as [`print`].
pub fn print_paths(files: &[std::path::PathBuf]) -> Result<(), CliError> {
    let mut text = String::new();
    for f in files {
        text.push_str(&f.display().to_string());
        text.push('\n');
    }
    print(&text)
}
