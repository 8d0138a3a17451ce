//! Comma-separated number lists on the command line (`--q "0.1,-0.5"`).
use crate::error::CliError;

/// Parses `text` as comma-separated finite numbers. An empty (or all-blank) string is the empty
/// list, for chains with no joints.
pub fn parse_list(arg: &'static str, text: &str) -> Result<Vec<f64>, CliError> {
    if text.trim().is_empty() {
        return Ok(Vec::new());
    }
    text.split(',')
        .enumerate()
        .map(|(index, item)| {
            let item = item.trim();
            let value: f64 = item.parse().map_err(|_| CliError::NotANumber {
                arg,
                index,
                text: item.to_string(),
            })?;
            if !value.is_finite() {
                return Err(CliError::NotFinite { arg, index, value });
            }
            Ok(value)
        })
        .collect()
}

/// Parses a list that must have `expected` entries; `what` says why (for the error).
pub fn parse_sized(
    arg: &'static str,
    text: &str,
    expected: usize,
    what: &str,
) -> Result<Vec<f64>, CliError> {
    let v = parse_list(arg, text)?;
    if v.len() != expected {
        return Err(CliError::WrongLength {
            arg,
            got: v.len(),
            expected,
            what: what.to_string(),
        });
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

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
            Err(CliError::NotFinite { index: 0, .. })
        ));
        assert!(matches!(
            parse_list("--q", "1,-inf"),
            Err(CliError::NotFinite { index: 1, .. })
        ));
        assert!(matches!(
            parse_sized("--q", "1,2", 3, "x"),
            Err(CliError::WrongLength {
                got: 2,
                expected: 3,
                ..
            })
        ));
    }
}
