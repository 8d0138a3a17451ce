//! Comma-separated number lists on the command line (`--q "0.1,-0.5"`).
use coop_dynamics::{check_finite, check_len};

use crate::error::CliError;

/// Parses `text` as comma-separated finite numbers. An empty (or all-blank) string is the empty
/// list, for chains with no joints.
pub fn parse_list(arg: &'static str, text: &str) -> Result<Vec<f64>, CliError> {
    if text.trim().is_empty() {
        return Ok(Vec::new());
    }
    let v = text
        .split(',')
        .enumerate()
        .map(|(index, item)| {
            let item = item.trim();
            item.parse().map_err(|_| CliError::NotANumber {
                arg,
                index,
                text: item.to_string(),
            })
        })
        .collect::<Result<Vec<f64>, _>>()?;
    check_finite(arg, &v).map_err(|source| CliError::List {
        source,
        expected: String::new(),
    })?;
    Ok(v)
}

/// Parses a list that must have `expected` entries; `what` says why (for the error).
pub fn parse_sized(
    arg: &'static str,
    text: &str,
    expected: usize,
    what: &str,
) -> Result<Vec<f64>, CliError> {
    let v = parse_list(arg, text)?;
    check_len(arg, v.len(), expected).map_err(|source| CliError::List {
        source,
        expected: what.to_string(),
    })?;
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use coop_dynamics::InputError;

    #[test]
    fn parses_negative_and_blank() {
        assert_eq!(parse_list("--q", "-0.5, 1.2").unwrap(), vec![-0.5, 1.2]);
        assert_eq!(parse_list("--q", "").unwrap(), Vec::<f64>::new());
        assert_eq!(parse_list("--q", "  ").unwrap(), Vec::<f64>::new());
        assert_eq!(parse_list("--q", "1e-3").unwrap(), vec![1e-3]);
    }

    #[test]
    fn rejects_bad_entries() {
        assert!(matches!(
            parse_list("--q", "1,,2"),
            Err(CliError::NotANumber { index: 1, .. })
        ));
        assert!(matches!(
            parse_list("--q", "1,x"),
            Err(CliError::NotANumber { index: 1, .. })
        ));
        assert!(matches!(
            parse_list("--q", "nan"),
            Err(CliError::List {
                source: InputError::NotFinite { index: 0, .. },
                ..
            })
        ));
        assert!(matches!(
            parse_list("--q", "1,-inf"),
            Err(CliError::List {
                source: InputError::NotFinite { index: 1, .. },
                ..
            })
        ));
        assert!(matches!(
            parse_sized("--q", "1,2", 3, "x"),
            Err(CliError::List {
                source: InputError::WrongLength {
                    got: 2,
                    expected: 3,
                    ..
                },
                ..
            })
        ));
    }
}
