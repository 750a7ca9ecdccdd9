//! Build script of `csifoc-master`: compiles the shipped scenarios (`scenarios/*.toml` at the
//! workspace root) into the master (`csifoc_master::shipped`, re-exported as
//! `csifoc::shipped`), so `csifoc run paper` and `csifoc scenarios` work in any directory,
//! not only in the checkout the tool was built in.

use std::fmt::Write as _;
use std::path::PathBuf;

fn main() {
    let root = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));

    // the scenarios: a directory given to rerun-if-changed is scanned for any change
    let dir = root.join("..").join("..").join("scenarios");
    println!("cargo::rerun-if-changed={}", dir.display());
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    let mut code = String::from(
        "/// The scenarios shipped in `scenarios/*.toml`: (name, text), in the order of the file names.\n\
         pub const SHIPPED: &[(&str, &str)] = &[\n",
    );
    for p in &files {
        let name = p.file_stem().and_then(|s| s.to_str()).expect("scenario file names are UTF-8");
        let path = p.to_str().expect("the checkout's path is UTF-8");
        let _ = writeln!(code, "    ({name:?}, include_str!({path:?})),");
    }
    code.push_str("];\n");
    std::fs::write(out.join("shipped_scenarios.rs"), code).expect("write OUT_DIR/shipped_scenarios.rs");
}
