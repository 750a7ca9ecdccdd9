//! Where each key of a scenario file was written: the line lookup of the TOML source
//! ([`key_lines`], by key path) and what a scenario keeps of it ([`Source`]).
//!
//! Owns: byte offsets to lines, the key paths (`parameters.plant.k_pump`, `events[1].set`)
//! and the record of each key's [`Location`]. Must not touch: the format, its rules or their
//! messages (it knows only `error`'s [`Location`]).

use std::collections::BTreeMap;

use super::error::Location;

/// The origin of a scenario and where each key was written, by key path
/// (`parameters.plant.k_pump`, `events[1].set`, `variants.baseline.controller.transition`).
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct Source {
    pub(super) origin: String,
    pub(super) at: BTreeMap<String, Location>,
}

/// The 1-based line of byte offset `at` of `text`.
pub(super) fn line_at(text: &str, at: usize) -> usize {
    text.as_bytes()[..at.min(text.len())].iter().filter(|&&b| b == b'\n').count() + 1
}

/// Record the line of every key of `table` under `prefix` (recursively).
pub(super) fn key_lines(text: &str, table: &toml::de::DeTable<'_>, prefix: &str, out: &mut BTreeMap<String, usize>) {
    for (k, v) in table {
        let path = if prefix.is_empty() { k.get_ref().to_string() } else { format!("{prefix}.{}", k.get_ref()) };
        out.entry(path.clone()).or_insert_with(|| line_at(text, k.span().start));
        value_lines(text, v, &path, out);
    }
}

fn value_lines(text: &str, v: &toml::Spanned<toml::de::DeValue<'_>>, path: &str, out: &mut BTreeMap<String, usize>) {
    match v.get_ref() {
        toml::de::DeValue::Table(t) => key_lines(text, t, path, out),
        toml::de::DeValue::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                let p = format!("{path}[{i}]");
                out.entry(p.clone()).or_insert_with(|| line_at(text, item.span().start));
                value_lines(text, item, &p, out);
            }
        }
        _ => {}
    }
}
