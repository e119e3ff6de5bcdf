//! Decibels: the one conversion every level, slice and comparison uses.

/// Levels below this are floored (an exact zero would be -inf dB).
pub const FLOOR: f64 = 1e-30;

/// A power-like quantity (a PSD, a spectral correlation magnitude, a ratio of powers) in dB:
/// 10 log10(x), floored at [`FLOOR`].
#[inline]
pub fn power_db(x: f64) -> f64 {
    10.0 * x.max(FLOOR).log10()
}

/// 10 log10(a / b) of two power-like quantities, each floored at [`FLOOR`].
#[inline]
pub fn power_ratio_db(a: f64, b: f64) -> f64 {
    10.0 * (a.max(FLOOR) / b.max(FLOOR)).log10()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decades_are_ten_db() {
        assert_eq!(power_db(1.0), 0.0);
        assert!((power_db(1000.0) - 30.0).abs() < 1e-12);
        assert!((power_ratio_db(2.0, 1.0) - 3.0103).abs() < 1e-4);
        assert_eq!(power_db(0.0), -300.0);
        assert_eq!(power_ratio_db(0.0, 0.0), 0.0);
    }
}
