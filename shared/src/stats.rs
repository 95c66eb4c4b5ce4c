//! Order statistics, one definition for the whole project: the `q` quantile of `n` values is the
//! sorted value at rank `round((n - 1) q)`, with no interpolation, so the median of an even count
//! is the upper of the two middle values. The value a report quotes is a value that was measured.
//! NaN for no values; NaNs sort last (`f64::total_cmp`).

/// Sorts `v` in place and returns its `q` quantile (`q` in 0..=1).
pub fn quantile_in_place(v: &mut [f64], q: f64) -> f64 {
    v.sort_unstable_by(f64::total_cmp);
    quantile_of_sorted(v, q)
}

/// The `q` quantile of values already sorted ascending.
pub fn quantile_of_sorted(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = libm::round((sorted.len() - 1) as f64 * q.clamp(0.0, 1.0)) as usize;
    sorted[rank]
}

/// Sorts `v` in place and returns its median.
pub fn median_in_place(v: &mut [f64]) -> f64 {
    quantile_in_place(v, 0.5)
}

/// The `q` quantile of `v`, which is left as it is.
#[cfg(feature = "std")]
pub fn quantile(v: &[f64], q: f64) -> f64 {
    quantile_in_place(&mut v.to_vec(), q)
}

/// The median of `v`, which is left as it is.
#[cfg(feature = "std")]
pub fn median(v: &[f64]) -> f64 {
    quantile(v, 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranks_round_to_a_measured_value_and_the_even_median_is_the_upper_middle() {
        assert!(median(&[]).is_nan());
        assert_eq!(median(&[3.0]), 3.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 3.0);
        assert_eq!(median(&[5.0, 1.0, 3.0]), 3.0);
        let v: Vec<f64> = (0..=100).rev().map(f64::from).collect();
        assert_eq!(quantile(&v, 0.9), 90.0);
        assert_eq!(quantile(&v, 0.0), 0.0);
        assert_eq!(quantile(&v, 1.0), 100.0);
        assert_eq!(quantile(&[1.0, 2.0], 0.49), 1.0);
        assert_eq!(quantile(&[1.0, f64::NAN, 2.0], 0.5), 2.0, "NaN sorts last");
    }
}
