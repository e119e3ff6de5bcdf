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
            write!(f, "{x:e}")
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
            self.first = Some(ConfigError::Invalid {
                field: field.to_string(),
                value: value.to_string(),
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
