//! No library of the workspace declares a `#[global_allocator]`: a library that does forces
//! its allocator on every program linking it (the `csifoc` binary, the Python extension in
//! python/, anyone's importer). The counting allocator (`csifoc::fmi2::abi::CountingAlloc`)
//! is declared only by the programs that count: the binary (`src/main.rs`, for `csifoc
//! bench`) and the tests that count allocations.
//!
//! Two checks: this test program, which links the `csifoc` library and every crate it
//! depends on but declares no allocator, counts nothing; and no library source declares one.

use std::path::{Path, PathBuf};

use csifoc::fmi2::abi::counted_allocations;

#[test]
fn a_program_linking_the_library_gets_the_system_allocator() {
    let before = counted_allocations();
    let v: Vec<u64> = std::hint::black_box(vec![1; 1000]);
    assert_eq!(v.len(), 1000);
    assert_eq!(
        counted_allocations(),
        before,
        "an allocation was counted: a library linked into this test declares the counting allocator as \
         #[global_allocator]; declare it in the program (src/main.rs, the test) instead"
    );
}

/// The sources that may declare a global allocator: programs, and test-only modules.
const PROGRAMS: [&str; 2] = ["src/main.rs", "src/fmi2/abi/no_alloc_tests.rs"];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn no_library_source_declares_a_global_allocator() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in ["src", "fmus", "python/src"] {
        rust_files(&root.join(dir), &mut files);
    }
    assert!(files.len() > 20, "found only {} sources", files.len());
    let mut bad = Vec::new();
    for f in &files {
        let rel = f.strip_prefix(root).unwrap().to_string_lossy().replace('\\', "/");
        if PROGRAMS.contains(&rel.as_str()) {
            continue;
        }
        let text = std::fs::read_to_string(f).unwrap();
        for (k, line) in text.lines().enumerate() {
            if line.trim_start().starts_with("#[global_allocator]") {
                bad.push(format!("{rel}:{}", k + 1));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "#[global_allocator] in a library, forced on every program that links it: {}; declare it in the program \
         (src/main.rs or the test that counts) instead",
        bad.join(", ")
    );
    // the test-only module is compiled only into its crate's unit tests
    let abi = std::fs::read_to_string(root.join("src/fmi2/abi/mod.rs")).unwrap();
    assert!(abi.contains("#[cfg(test)]\nmod no_alloc_tests;"), "src/fmi2/abi/no_alloc_tests.rs must stay #[cfg(test)]");
    // the bench's allocation figures need the binary's counting allocator
    let main = std::fs::read_to_string(root.join("src/main.rs")).unwrap();
    assert!(
        main.contains("#[global_allocator]\nstatic"),
        "src/main.rs lost the counting allocator `csifoc bench` counts with"
    );
}
