//! Comparisons of computed numbers.

/// The largest |a_i − b_i|, relative to the largest |b_i| (at least 1): the error of `a` against
/// the reference `b`.
pub fn max_rel(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

#[cfg(test)]
mod tests {
    #[test]
    fn relative_to_the_reference_or_to_one() {
        assert_eq!(super::max_rel(&[1.0, 2.5], &[1.0, 2.0]), 0.25);
        assert_eq!(super::max_rel(&[0.1], &[0.0]), 0.1);
    }
}
