//! Numbers in messages without float noise.
//!
//! Rust's `{}` prints the shortest text that reads back as the same `f64`,
//! so a computed value such as `0.1 + 0.2` prints as `0.30000000000000004`.
//! [`num`] prints at most 12 significant digits, which gives back what the
//! user wrote for every value typed by hand and hides the last-bit noise of
//! arithmetic.

/// `x` rounded to 12 significant digits (NaN, infinities and 0 unchanged).
pub fn round_sig(x: f64) -> f64 {
    if !x.is_finite() || x == 0.0 {
        return x;
    }
    format!("{x:.11e}").parse().unwrap_or(x)
}

/// `x` for a message: shortest form of [`round_sig`]`(x)`, e.g. `0.3`,
/// `6`; below 1e-3 and from 1e6 on in exponent form, `5e-6`.
pub fn num(x: f64) -> String {
    let r = round_sig(x);
    if r != 0.0 && r.is_finite() && !(1e-3..1e6).contains(&r.abs()) {
        format!("{r:e}")
    } else {
        format!("{r}")
    }
}

/// `x` as a TOML float (always with a `.` or an exponent), rounded as
/// [`num`]: `2.0`, `0.125`, `1e-7`.
pub fn toml_float(x: f64) -> String {
    format!("{:?}", round_sig(x))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_dropped_and_typed_values_are_kept() {
        assert_eq!(num(0.1 + 0.2), "0.3");
        assert_eq!(num(20.0 * 0.3), "6");
        assert_eq!(num(0.35 * 0.1), "0.035");
        assert_eq!(num(5e-6), "5e-6");
        assert_eq!(num(29e9), "2.9e10");
        assert_eq!(num(0.001), "0.001");
        assert_eq!(num(0.1044), "0.1044");
        assert_eq!(num(-3.0), "-3");
        assert_eq!(num(f64::NAN), "NaN");
        assert_eq!(toml_float(20.0 * 0.3), "6.0");
        assert_eq!(toml_float(2.5 * 0.05), "0.125");
        assert_eq!(toml_float(1e-7), "1e-7");
        // 12 significant digits survive
        assert_eq!(num(1.23456789012), "1.23456789012");
    }
}
