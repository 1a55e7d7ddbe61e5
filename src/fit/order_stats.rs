//! Order statistics of heights, offsets and positions: the median (the
//! fitting's robust centre, upper for an even count), the weighted median
//! and the extent.

/// The median of `values` (the upper of the two middle ones), reordering
/// them; None for none.
pub(crate) fn median(values: &mut [f64]) -> Option<f64> {
    let mid = values.len() / 2;
    (!values.is_empty()).then(|| *values.select_nth_unstable_by(mid, f64::total_cmp).1)
}

/// The weighted median of `(value, weight)` pairs: the least value with
/// at least half the total weight at or below it, reordering them; None
/// for none.
pub(crate) fn weighted_median(pairs: &mut [(f64, f64)]) -> Option<f64> {
    pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    let half = 0.5 * pairs.iter().map(|p| p.1).sum::<f64>();
    let mut below = 0.0;
    pairs
        .iter()
        .find(|p| {
            below += p.1;
            below >= half
        })
        .map(|p| p.0)
}

/// The least and the greatest of `values`; `(inf, -inf)` for none.
pub(crate) fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_median_is_the_upper_middle_and_the_span_the_extremes() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), Some(3.0));
        assert_eq!(median(&mut []), None);
        assert_eq!(
            weighted_median(&mut [(3.0, 1.0), (1.0, 1.0), (2.0, 2.0)]),
            Some(2.0)
        );
        assert_eq!(weighted_median(&mut [(3.0, 5.0), (1.0, 1.0)]), Some(3.0));
        assert_eq!(weighted_median(&mut []), None);
        assert_eq!(span([2.0, -1.0, 5.0].into_iter()), (-1.0, 5.0));
        assert_eq!(span(std::iter::empty()), (f64::INFINITY, f64::NEG_INFINITY));
    }
}
