//! A number with its error.

/// A computed value and its error. For quadrature, `error` is the rule's error estimate
/// (an absolute bound in practice); for sampling, one standard error of the mean.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Estimate {
    /// The value.
    pub value: f64,
    /// Its error (same units as `value`).
    pub error: f64,
}

impl Estimate {
    /// A value with its error.
    pub fn new(value: f64, error: f64) -> Self {
        Estimate { value, error }
    }

    /// An exactly known value.
    pub fn exact(value: f64) -> Self {
        Estimate { value, error: 0.0 }
    }

    /// Relative error `error / |value|`.
    pub fn relative_error(&self) -> f64 {
        self.error / self.value.abs()
    }

    /// `c · self`.
    pub fn scale(self, c: f64) -> Self {
        Estimate {
            value: c * self.value,
            error: c.abs() * self.error,
        }
    }
}
