//! The first failed rule of a configuration, with its field and value.

use super::ConfigError;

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
            self.fail(field, x, "must be a finite number > 0");
        }
    }
    pub(super) fn non_negative(&mut self, field: &str, x: f64) {
        if !(x.is_finite() && x >= 0.0) {
            self.fail(field, x, "must be a finite number >= 0");
        }
    }
    pub(super) fn range(&mut self, field: &str, x: f64, lo: f64, hi: f64) {
        if !(x.is_finite() && x >= lo && x <= hi) {
            self.fail(field, x, &format!("must be between {lo} and {hi}"));
        }
    }
    pub(super) fn finish(self) -> Result<(), ConfigError> {
        match self.first {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}
