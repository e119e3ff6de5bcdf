//! The first failed rule of a configuration, with its field and value.

use super::ConfigError;

/// A number as a message shows it: as written for the everyday range, in exponent form far
/// outside it (`1e300`, not three hundred digits).
#[derive(Debug, Clone, Copy)]
pub struct Shown(pub f64);

impl std::fmt::Display for Shown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let x = self.0;
        if x.is_finite() && x != 0.0 && !(1e-6..1e9).contains(&x.abs()) {
            // six significant digits, trailing zeros dropped: 4.87245e299, 1e300
            let text = format!("{x:.5e}");
            let (mantissa, exponent) = text.split_once('e').unwrap_or((&text, "0"));
            let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
            write!(f, "{mantissa}e{exponent}")
        } else {
            write!(f, "{x}")
        }
    }
}

#[derive(Default)]
pub(super) struct Validator {
    first: Option<ConfigError>,
}

impl Validator {
    pub(super) fn fail(&mut self, field: &str, value: impl std::fmt::Display, allowed: &str) {
        if self.first.is_none() {
            // a number is shown as `Shown` shows it, whichever rule found it
            let text = value.to_string();
            let text = match text.parse::<f64>() {
                Ok(x) => Shown(x).to_string(),
                Err(_) => text,
            };
            self.first = Some(ConfigError::Invalid {
                field: field.to_string(),
                value: text,
                allowed: allowed.to_string(),
            });
        }
    }
    pub(super) fn positive(&mut self, field: &str, x: f64) {
        if !(x.is_finite() && x > 0.0) {
            self.fail(field, Shown(x), "must be a finite number > 0");
        }
    }
    pub(super) fn non_negative(&mut self, field: &str, x: f64) {
        if !(x.is_finite() && x >= 0.0) {
            self.fail(field, Shown(x), "must be a finite number >= 0");
        }
    }
    pub(super) fn range(&mut self, field: &str, x: f64, lo: f64, hi: f64) {
        if !(x.is_finite() && x >= lo && x <= hi) {
            self.fail(
                field,
                Shown(x),
                &format!("must be between {} and {}", Shown(lo), Shown(hi)),
            );
        }
    }
    pub(super) fn finish(self) -> Result<(), ConfigError> {
        match self.first {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Shown;

    #[test]
    fn far_out_numbers_are_shown_in_exponent_form_with_six_digits() {
        for (x, want) in [
            (1e300, "1e300"),
            (4.872453359576e299, "4.87245e299"),
            (-2.5e-9, "-2.5e-9"),
            (1e9, "1e9"),
            (50.0, "50"),
            (0.001, "0.001"),
            (0.0, "0"),
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
        ] {
            assert_eq!(Shown(x).to_string(), want, "{x}");
        }
    }
}
