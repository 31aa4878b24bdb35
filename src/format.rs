//! Numbers with their errors, the one home of the rule "round the value to the decimal
//! place of its error's second significant digit, so every printed digit is meaningful"
//! ([`decimals_for`]), in the three forms haff prints: `value ± error` on the terminal
//! ([`with_error`]), scientific cells ([`sig`]) and fixed-point cells ([`fixed`], through
//! [`crate::table::measured`]).

/// Decimals that keep a value to the place of `error`'s second significant digit,
/// `1 − ⌊log₁₀ error⌋` (negative for errors ≥ 10); `error` finite and `> 0`.
pub fn decimals_for(error: f64) -> i32 {
    1 - error.log10().floor() as i32
}

/// `value` in fixed point to the place of `error`'s second significant digit (no
/// decimals for errors ≥ 10); `error` finite and `> 0`.
pub fn fixed(value: f64, error: f64) -> String {
    let decimals = decimals_for(error).max(0) as usize;
    format!("{value:.decimals$}")
}

/// `value ± error` with as many decimals as the error supports (two significant digits
/// of the error). An exact value (`error == 0`) prints in full (shortest round-trip form).
pub fn with_error(value: f64, error: f64) -> String {
    if !(error.is_finite() && error > 0.0) {
        return format!("{value} (exact)");
    }
    let digits = decimals_for(error);
    let decimals = digits.clamp(0, 17) as usize;
    if value.abs() >= 1e-3 && value.abs() < 1e7 && decimals <= 17 {
        format!("{value:.decimals$} ± {error:.1e}")
    } else {
        let exp = value.abs().log10().floor() as i32;
        let place = 1 - digits; // the error's leading digit is at 10^place
        let mant_decimals = (exp - place + 1).clamp(0, 17) as usize;
        format!("{value:.mant_decimals$e} ± {error:.1e}")
    }
}

/// `value` in scientific notation with the significant digits its absolute `error`
/// supports (up to the error's second significant digit; 16 at most). For tables.
pub fn sig(value: f64, error: f64) -> String {
    if value == 0.0 || !(error > 0.0) {
        return format!("{value:.15e}");
    }
    let decimals =
        (value.abs().log10().floor() + f64::from(decimals_for(error))).clamp(0.0, 15.0) as usize;
    format!("{value:.decimals$e}")
}

#[cfg(test)]
mod tests {
    use super::with_error;

    #[test]
    fn rounds_to_the_error() {
        assert_eq!(with_error(1.234_567_89, 0.0012), "1.2346 ± 1.2e-3");
        assert_eq!(
            with_error(23.213_148_624_159_39, 7.6e-13),
            "23.21314862415939 ± 7.6e-13"
        );
        assert_eq!(
            with_error(12.566370614359172, 0.0),
            "12.566370614359172 (exact)"
        );
        assert_eq!(with_error(1.5e-8, 2.5e-11), "1.5000e-8 ± 2.5e-11");
        assert_eq!(
            super::sig(23.213_148_624_159_39, 7.6e-13),
            "2.321314862415939e1"
        );
        assert_eq!(super::sig(1.0, 0.05), "1.000e0");
    }
}
