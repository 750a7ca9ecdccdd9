//! Values in log lines as the FMI 2.0 C API names them: the shared formatting of
//! `csifoc_fmi_model::text` (`NULL`, C strings, arrays, `%g` numbers) and the 2.0 booleans
//! `fmi2True`/`fmi2False`.
//!
//! Owns only the 2.0 names; no model, no checks.

pub use csifoc_fmi_model::text::*;

/// `fmi2True` / `fmi2False`.
pub fn boolean(b: bool) -> &'static str {
    if b { "fmi2True" } else { "fmi2False" }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn booleans_use_the_fmi2_names() {
        assert_eq!(boolean(true), "fmi2True");
        assert_eq!(boolean(false), "fmi2False");
    }
}
