//! Values in log lines as the FMI C APIs write them: `NULL`, C strings in quotes, arrays in
//! braces and numbers as `%g` writes them (with as many digits as it takes to read the same
//! double back). The booleans' names differ per version (`fmi2True`, `fmi3True`): each FMI
//! layer writes its own.
//!
//! Owns only formatting; no model, no checks, nothing of one FMI version.

/// A double as C's `%.17g` would write it, but with the shortest digits that read back
/// to the same value: `0.0001`, `2.5`, `1e+300`, `5e-324`, `-inf`, `nan`.
pub fn num(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf" } else { "-inf" }.into();
    }
    if x == 0.0 {
        return if x.is_sign_negative() { "-0" } else { "0" }.into();
    }
    let sci = format!("{x:e}"); // shortest round-trip digits, e.g. "1.797e308", "1e-7"
    let (mantissa, exp) = sci.split_once('e').expect("`{:e}` always writes an exponent");
    let exp: i32 = exp.parse().expect("`{:e}` writes a decimal exponent");
    if (-5..17).contains(&exp) {
        format!("{x}")
    } else {
        let sign = if exp < 0 { '-' } else { '+' };
        format!("{mantissa}e{sign}{:02}", exp.unsigned_abs())
    }
}

/// A Real as written in XML (modelDescription.xml, documentation): the shortest text that
/// reads back to the same double (`0.0001`, `2.5`, `1e300`).
pub fn real_text(x: f64) -> String {
    let s = format!("{x:?}");
    s.strip_suffix(".0").map(str::to_string).unwrap_or(s)
}

/// A C string argument: `"text"`, or `NULL`.
pub fn c_string(s: Option<&str>) -> String {
    match s {
        Some(s) => format!("\"{s}\""),
        None => "NULL".into(),
    }
}

/// A C array of doubles: `{0.5, 1e-07}`.
pub fn nums(xs: &[f64]) -> String {
    braces(xs.iter().map(|&x| num(x)))
}

/// A C array of value references or integers: `{3, 7}`.
pub fn ints<T: std::fmt::Display>(xs: &[T]) -> String {
    braces(xs.iter().map(|x| x.to_string()))
}

/// A C array of strings: `{"logCalls", "logEvents"}`.
pub fn strings(xs: &[&str]) -> String {
    braces(xs.iter().map(|s| c_string(Some(s))))
}

fn braces(items: impl Iterator<Item = String>) -> String {
    let parts: Vec<String> = items.collect();
    format!("{{{}}}", parts.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_written_like_percent_g_with_round_trip_digits() {
        for (x, text) in [
            (0.0, "0"),
            (1e-4, "0.0001"),
            (2.5, "2.5"),
            (-3.0, "-3"),
            (1e9, "1000000000"),
            (1e12, "1000000000000"),
            (1.7e9 + 0.25, "1700000000.25"),
            (1e-7, "1e-07"),
            (1e300, "1e+300"),
            (1.797e308, "1.797e+308"),
            (5e-324, "5e-324"),
            (f64::INFINITY, "inf"),
            (f64::NEG_INFINITY, "-inf"),
            (f64::NAN, "nan"),
        ] {
            assert_eq!(num(x), text, "{x:e}");
            if x.is_finite() {
                assert_eq!(num(x).parse::<f64>().unwrap(), x, "{text} reads back");
            }
        }
    }

    #[test]
    fn c_values_use_the_c_api_names() {
        assert_eq!(c_string(None), "NULL");
        assert_eq!(c_string(Some("file:///x")), "\"file:///x\"");
        assert_eq!(nums(&[0.5, 1e-7]), "{0.5, 1e-07}");
        assert_eq!(ints(&[3u32, 7]), "{3, 7}");
        assert_eq!(strings(&["logCalls"]), "{\"logCalls\"}");
    }
}
