//! Checks of the figures' SVG text.

/// True when `label` (with `_{…}` subscripts) is drawn in `svg`: each run of plain or subscript
/// text a `<text>` element of its own, in order.
pub fn has_label(svg: &str, label: &str) -> bool {
    let mut runs = Vec::new();
    let mut rest = label;
    while let Some(p) = rest.find("_{") {
        let end = p + rest[p..].find('}').expect("closed subscript");
        if p > 0 {
            runs.push(&rest[..p]);
        }
        runs.push(&rest[p + 2..end]);
        rest = &rest[end + 1..];
    }
    if !rest.is_empty() {
        runs.push(rest);
    }
    // The runs' text elements follow one another.
    let contents: Vec<&str> = svg
        .split("</text>")
        .filter_map(|t| t.rsplit_once('>').map(|(_, c)| c.trim_matches('\n')))
        .collect();
    contents.windows(runs.len()).any(|w| w == runs.as_slice())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_subscripts_as_runs_in_order() {
        let svg = "<svg><text x=\"1\">e</text><text x=\"2\">x</text><text>other</text></svg>";
        assert!(has_label(svg, "e_{x}"));
        assert!(!has_label(svg, "x_{e}"));
        assert!(has_label(svg, "other"));
        assert!(!has_label(svg, "missing"));
    }
}
