//! The scenarios shipped in `scenarios/*.toml`, compiled into the tool by `build.rs`: `csifoc
//! run paper` and `csifoc scenarios` use these, so the tool needs no checkout to find them.
//!
//! Owns: the list of shipped scenarios and the name each is shown under
//! (`scenarios/<name>.toml`, as in the repository). Must not hold scenario rules
//! (`master::scenario`).

use crate::scenario::{Scenario, ScenarioError};

include!(concat!(env!("OUT_DIR"), "/shipped_scenarios.rs"));

/// A shipped scenario: its name (`paper`), the file it was compiled from and its text.
#[derive(Clone, Copy, Debug)]
pub struct Shipped {
    /// The name `csifoc run` takes (`paper`).
    pub name: &'static str,
    /// The TOML text, as in `scenarios/<name>.toml` when the tool was built.
    pub text: &'static str,
}

impl Shipped {
    /// Where it comes from, for messages and reports: `scenarios/<name>.toml`.
    pub fn origin(&self) -> String {
        format!("scenarios/{}.toml", self.name)
    }

    /// Parse it (messages name [`Shipped::origin`] and the line).
    pub fn scenario(&self) -> Result<Scenario, ScenarioError> {
        Scenario::parse(self.text, &self.origin())
    }
}

/// Every shipped scenario, in the order of their file names.
pub fn all() -> impl Iterator<Item = Shipped> {
    SHIPPED.iter().map(|&(name, text)| Shipped { name, text })
}

/// The shipped scenario of this name (`paper`, not `paper.toml`).
pub fn find(name: &str) -> Option<Shipped> {
    all().find(|s| s.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_file_of_scenarios_is_shipped_with_its_text() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios");
        let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(dir)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        files.sort();
        let names: Vec<String> = files.iter().map(|p| p.file_stem().unwrap().to_string_lossy().into_owned()).collect();
        assert_eq!(all().map(|s| s.name.to_string()).collect::<Vec<_>>(), names);
        for s in all() {
            let on_disk = std::fs::read_to_string(format!("{dir}/{}.toml", s.name)).unwrap();
            assert_eq!(s.text, on_disk, "{}", s.origin());
        }
        assert!(find("paper").is_some() && find("paper.toml").is_none());
    }
}
