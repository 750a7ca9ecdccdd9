//! The master treats FMU archives from partners as untrusted input: entry names that climb
//! out of the unpack folder, absolute names, symbolic links, decompression bombs, a huge,
//! deeply nested or entity-laden modelDescription, and a binary that does not export the
//! FMI functions each give a clear error, write nothing outside the master's temporary
//! folder and never exhaust memory.

use std::io::Write;
use std::path::Path;

use csifoc::master::Fmu;
use csifoc::master::unpack::{Limits, unpack};
use csifoc::packager;
use zip::write::SimpleFileOptions;

/// Write an archive of (name, bytes) entries.
fn archive(path: &Path, entries: &[(&str, &[u8])]) {
    let mut z = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
    for (name, data) in entries {
        z.start_file(*name, SimpleFileOptions::default()).unwrap();
        z.write_all(data).unwrap();
    }
    z.finish().unwrap();
}

/// Unpack `path` into `<tmp>/dest` with `limits`; returns the error and every file that
/// exists anywhere below `<tmp>` afterwards.
fn unpack_err(path: &Path, tmp: &Path, limits: Limits) -> (String, Vec<String>) {
    let dest = tmp.join("dest");
    std::fs::create_dir_all(&dest).unwrap();
    let mut zip = zip::ZipArchive::new(std::fs::File::open(path).unwrap()).unwrap();
    let err = unpack(&mut zip, &dest, limits).expect_err("a crafted archive was unpacked");
    let mut files = Vec::new();
    let mut stack = vec![tmp.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            if e.path().is_dir() {
                stack.push(e.path());
            } else {
                files.push(e.path().strip_prefix(tmp).unwrap().display().to_string());
            }
        }
    }
    files.sort();
    (err, files)
}

#[test]
fn entries_that_climb_out_or_are_absolute_are_refused_and_nothing_lands_outside() {
    let tmp = tempfile::tempdir().unwrap();
    for (name, why) in [("../escaped.txt", ".."), ("a/../../escaped.txt", ".."), ("/tmp/escaped.txt", "absolute")] {
        let fmu = tmp.path().join("Evil.fmu");
        archive(&fmu, &[("modelDescription.xml", b"<x/>"), (name, b"owned")]);
        let work = tempfile::tempdir().unwrap();
        let (err, files) = unpack_err(&fmu, work.path(), Limits::DEFAULT);
        assert!(err.contains(name) && err.contains(why), "{name}: {err}");
        assert_eq!(files, vec!["dest/modelDescription.xml".to_string()], "{name}");
        assert!(!Path::new("/tmp/escaped.txt").exists());
    }
}

#[test]
fn symbolic_link_entries_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let fmu = tmp.path().join("Link.fmu");
    let mut z = zip::ZipWriter::new(std::fs::File::create(&fmu).unwrap());
    z.add_symlink("resources/passwd", "/etc/passwd", SimpleFileOptions::default()).unwrap();
    z.finish().unwrap();
    let (err, files) = unpack_err(&fmu, tmp.path(), Limits::DEFAULT);
    assert!(err.contains("symbolic link"), "{err}");
    assert!(!files.iter().any(|f| f.contains("passwd")), "{files:?}");
}

#[test]
fn a_decompression_bomb_is_stopped_at_the_entry_and_total_limits() {
    let tmp = tempfile::tempdir().unwrap();
    let fmu = tmp.path().join("Bomb.fmu");
    let zeros = vec![0u8; 4 << 20];
    archive(&fmu, &[("resources/a.bin", &zeros), ("resources/b.bin", &zeros)]);
    assert!(std::fs::metadata(&fmu).unwrap().len() < 64 << 10, "the bomb compresses");
    let per_entry = Limits { entry_bytes: 1 << 20, ..Limits::DEFAULT };
    let (err, _) = unpack_err(&fmu, &tmp.path().join("1"), per_entry);
    assert!(err.contains("resources/a.bin") && err.contains("limit of 1048576"), "{err}");
    let total = Limits { total_bytes: 6 << 20, ..Limits::DEFAULT };
    let (err, _) = unpack_err(&fmu, &tmp.path().join("2"), total);
    assert!(err.contains("limit of 6291456"), "{err}");
    let few = Limits { entries: 1, ..Limits::DEFAULT };
    let (err, _) = unpack_err(&fmu, &tmp.path().join("3"), few);
    assert!(err.contains("2 entries"), "{err}");
}

fn shipped_binary() -> (String, Vec<u8>) {
    let id = "CsiPmsmPlant";
    let name = format!("binaries/{}/{id}{}", csifoc::master::fmu::platform_dir(), std::env::consts::DLL_SUFFIX);
    let mut zin = zip::ZipArchive::new(std::fs::File::open(packager::fmu_dir().join(format!("{id}.fmu"))).unwrap())
        .expect("run `cargo run --release -- build` first");
    let mut data = Vec::new();
    std::io::Read::read_to_end(&mut zin.by_name(&name).unwrap(), &mut data).unwrap();
    (name, data)
}

fn open_err(path: &Path) -> String {
    match Fmu::open(path) {
        Ok(_) => panic!("{} opened but should have been refused", path.display()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_model_description_with_entities_deep_nesting_or_huge_size_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let (bin, data) = shipped_binary();
    let laughs = r#"<?xml version="1.0"?><!DOCTYPE f [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;">]><fmiModelDescription fmiVersion="2.0" modelName="&b;" guid="g"/>"#;
    let deep = format!("<fmiModelDescription>{}{}</fmiModelDescription>", "<a>".repeat(10_000), "</a>".repeat(10_000));
    let huge = format!("<fmiModelDescription>{}</fmiModelDescription>", " ".repeat(65 << 20));
    for (what, md, expect) in
        [("entities", laughs.to_string(), "DOCTYPE"), ("deep", deep, "deeper than 64"), ("huge", huge, "limit")]
    {
        let fmu = tmp.path().join(format!("{what}.fmu"));
        archive(&fmu, &[("modelDescription.xml", md.as_bytes()), (&bin, &data)]);
        let e = open_err(&fmu);
        assert!(e.contains(expect), "{what}: {e}");
    }
}

#[test]
fn a_binary_that_does_not_export_the_fmi_functions_is_refused_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let (bin, _) = shipped_binary();
    let md = std::fs::read(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("modelDescription/CsiPmsmPlant.xml"))
        .unwrap();
    // any real shared library of the platform that is not an FMU: the C math library
    let not_fmu = std::fs::read(if cfg!(target_os = "windows") {
        "C:/Windows/System32/kernel32.dll"
    } else {
        "/lib/x86_64-linux-gnu/libm.so.6"
    })
    .or_else(|_| std::fs::read("/lib/aarch64-linux-gnu/libm.so.6"))
    .expect("a system shared library to stand in for a foreign binary");
    let fmu = tmp.path().join("NotAnFmu.fmu");
    archive(&fmu, &[("modelDescription.xml", &md), (&bin, &not_fmu)]);
    let e = open_err(&fmu);
    assert!(e.contains("does not export fmi2"), "{e}");
}
