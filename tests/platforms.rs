//! The FMUs on every platform they ship for, proven by running them there: every binary
//! of every archive exports exactly the 34 FMI 2.0 Co-Simulation functions (and, on Linux,
//! needs no glibc newer than 2.17); the Rust master cross-built for Windows runs the paper
//! scenario under Wine on the win64 binaries, and the one cross-built for aarch64 runs it
//! under qemu-aarch64 on the aarch64 FMU; both traces are identical, byte for byte, to the
//! native linux64 run (the models take their elementary functions from the pure-Rust
//! `libm` through `csifoc-math`, not from each platform's C library); and on each of the
//! three the importer's logger receives the FMUs' lines intact (`csifoc check-logger`).
//!
//! Needs what `bash tools/test.sh` prepares before `cargo test`: the FMUs of
//! `cargo run --release -- build --platforms all`, the masters cross-built with
//! `cargo zigbuild --release --bin csifoc --target x86_64-pc-windows-gnu --target
//! aarch64-unknown-linux-gnu.2.17`, Wine and qemu-user (`bash tools/install-toolchains.sh`)
//! and the Wine prefix of `bash tools/wine-prefix.sh`. A missing piece fails with the
//! command that makes it.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use csifoc::packager::{self, Platform, binary};

fn target() -> PathBuf {
    packager::target_dir()
}

fn need(path: &Path, how: &str) -> PathBuf {
    assert!(path.exists(), "{} is missing: {how}", path.display());
    path.to_path_buf()
}

/// (archive entry name, bytes) of every binary in an FMU archive.
fn binaries(fmu: &Path) -> Vec<(String, Vec<u8>)> {
    let mut zip = zip::ZipArchive::new(std::fs::File::open(fmu).unwrap()).unwrap();
    let mut out = Vec::new();
    for i in 0..zip.len() {
        let mut f = zip.by_index(i).unwrap();
        let name = f.name().unwrap().to_string();
        if name.starts_with("binaries/") && !name.ends_with('/') {
            let mut data = Vec::new();
            f.read_to_end(&mut data).unwrap();
            out.push((name, data));
        }
    }
    out
}

#[test]
fn every_binary_of_every_fmu_exports_the_34_functions_within_its_platform_floor() {
    let built = "run `cargo run --release -- build --platforms all`";
    for (folder, platforms) in packager::archive_plan(&packager::fmu_dir(), &Platform::ALL) {
        for spec in packager::fmus() {
            let id = spec.info.model_identifier;
            let fmu = need(&folder.join(format!("{id}.fmu")), built);
            let found = binaries(&fmu);
            let names: Vec<&str> = found.iter().map(|(n, _)| n.as_str()).collect();
            let expected: Vec<String> =
                platforms.iter().map(|p| format!("binaries/{}/{}", p.fmi_dir(), p.archived_name(id))).collect();
            assert_eq!(names, expected, "{}: binaries ({built})", fmu.display());
            for ((name, data), p) in found.iter().zip(&platforms) {
                let facts = binary::check(data, p.kind()).unwrap_or_else(|e| panic!("{} {name} {e}", fmu.display()));
                assert_eq!(facts.exports.len(), 34);
                if let Some(v) = facts.newest_glibc {
                    assert!(v <= packager::platform::GLIBC_FLOOR, "{name}: GLIBC_{}.{}", v.0, v.1);
                }
                eprintln!(
                    "{:<40} {:<30} {:>9} bytes  {}  needs glibc {}  {}",
                    fmu.strip_prefix(target()).unwrap_or(&fmu).display(),
                    name,
                    data.len(),
                    facts.format,
                    facts.newest_glibc.map(|v| format!("{}.{}", v.0, v.1)).unwrap_or_else(|| "-".into()),
                    facts.needs.join(" ")
                );
            }
        }
    }
}

#[test]
fn the_windows_def_file_lists_exactly_the_checked_exports() {
    let text =
        std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fmus/fmi2-cs.def")).unwrap();
    let listed: Vec<&str> = text.lines().map(str::trim).filter(|l| l.starts_with("fmi2")).collect();
    assert_eq!(listed, binary::FMI2_CS_EXPORTS.to_vec());
}

/// A trace.csv as column name → values.
fn read_trace(path: &Path) -> BTreeMap<String, Vec<f64>> {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let names: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    for rec in r.records() {
        for (c, v) in cols.iter_mut().zip(rec.unwrap().iter()) {
            c.push(v.parse().unwrap());
        }
    }
    names.into_iter().zip(cols).collect()
}

/// Run `csifoc run scenarios/paper.toml --fmu-dir <fmus> --out <out>` through a launcher
/// (none, wine, qemu-aarch64), returning the method's and the baseline's traces.
fn run_paper(launcher: &[&str], env: &[(&str, &str)], master: &Path, fmus: &Path, out: &Path) -> [PathBuf; 2] {
    let _ = std::fs::remove_dir_all(out);
    let scenario = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml");
    let mut cmd = match launcher.split_first() {
        Some((l, rest)) => {
            let mut c = Command::new(l);
            c.args(rest).arg(master);
            c
        }
        None => Command::new(master),
    };
    cmd.args(["run"]).arg(&scenario).arg("--fmu-dir").arg(fmus).arg("--out").arg(out);
    cmd.current_dir(std::path::Path::new(env!("CARGO_MANIFEST_DIR"))).envs(env.iter().copied());
    let res = cmd.output().unwrap_or_else(|e| panic!("cannot start {launcher:?} {}: {e}", master.display()));
    assert!(
        res.status.success(),
        "{launcher:?} {} run failed ({}):\n{}\n{}",
        master.display(),
        res.status,
        String::from_utf8_lossy(&res.stdout),
        String::from_utf8_lossy(&res.stderr)
    );
    ["trace.csv", "trace-baseline.csv"].map(|f| out.join("paper").join(f))
}

/// Run `csifoc check-logger --fmu-dir <fmus>` through a launcher: the FMUs' log lines
/// reach the importer's logger, whose fixed-argument definition is handed over as the
/// variadic `fmi2CallbackLogger` (the platform assumption of `src/fmi2-import/ffi.rs`).
fn check_logger(launcher: &[&str], env: &[(&str, &str)], master: &Path, fmus: &Path) {
    let mut cmd = match launcher.split_first() {
        Some((l, rest)) => {
            let mut c = Command::new(l);
            c.args(rest).arg(master);
            c
        }
        None => Command::new(master),
    };
    cmd.arg("check-logger").arg("--fmu-dir").arg(fmus).envs(env.iter().copied());
    let res = cmd.output().unwrap_or_else(|e| panic!("cannot start {launcher:?} {}: {e}", master.display()));
    let stdout = String::from_utf8_lossy(&res.stdout);
    assert!(
        res.status.success() && stdout.matches("the error intact").count() == 2,
        "{launcher:?} {} check-logger failed ({}):\n{stdout}\n{}",
        master.display(),
        res.status,
        String::from_utf8_lossy(&res.stderr)
    );
}

#[test]
fn the_importers_logger_receives_the_fmus_lines_natively() {
    check_logger(&[], &[], Path::new(env!("CARGO_BIN_EXE_csifoc")), &packager::fmu_dir());
}

fn native() -> &'static [PathBuf; 2] {
    static NATIVE: OnceLock<[PathBuf; 2]> = OnceLock::new();
    NATIVE.get_or_init(|| {
        run_paper(
            &[],
            &[],
            Path::new(env!("CARGO_BIN_EXE_csifoc")),
            &packager::fmu_dir(),
            &target().join("platforms/native"),
        )
    })
}

/// The largest deviation of `other` from `native`, relative to each column's range.
fn agreement(native: &Path, other: &Path) -> (f64, String) {
    let (a, b) = (read_trace(native), read_trace(other));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>(), "columns of {}", other.display());
    let mut worst = (0.0, String::new());
    for (name, x) in &a {
        let y = &b[name];
        assert_eq!(x.len(), y.len(), "{name}: rows of {}", other.display());
        let (lo, hi) = x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(*v), h.max(*v)));
        let range = if hi > lo { hi - lo } else { 1.0 };
        let dev = x.iter().zip(y).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max) / range;
        if dev > worst.0 || worst.1.is_empty() {
            worst = (dev, name.clone());
        }
    }
    worst
}

fn check_against_native(what: &str, traces: [PathBuf; 2]) {
    for (n, t) in native().iter().zip(&traces) {
        let (dev, col) = agreement(n, t);
        eprintln!("{what} {}: largest deviation {dev:.2e} of range ({col})", t.display());
        assert!(dev == 0.0, "{what}: {col} deviates by {dev:.3e} of its range from the native run");
        let same = std::fs::read(n).unwrap() == std::fs::read(t).unwrap();
        assert!(same, "{what}: {} is not byte-identical to {}", t.display(), n.display());
    }
}

#[test]
fn the_paper_scenario_under_wine_on_the_win64_binaries_is_identical_to_the_native_run() {
    let exe = need(
        &target().join("x86_64-pc-windows-gnu/release/csifoc.exe"),
        "cross-build the master: cargo zigbuild --release --bin csifoc --target x86_64-pc-windows-gnu",
    );
    let prefix = need(&target().join("wine-prefix/system.reg"), "run `bash tools/wine-prefix.sh`");
    let prefix = prefix.parent().unwrap().to_str().unwrap().to_string();
    let env = [("WINEPREFIX", prefix.as_str()), ("WINEDEBUG", "-all"), ("WINEDLLOVERRIDES", "mscoree=;mshtml=")];
    check_logger(&["wine"], &env, &exe, &packager::fmu_dir());
    let traces = run_paper(&["wine"], &env, &exe, &packager::fmu_dir(), &target().join("platforms/wine"));
    check_against_native("wine", traces);
}

#[test]
fn the_paper_scenario_under_qemu_on_the_aarch64_fmu_is_identical_to_the_native_run() {
    let exe = need(
        &target().join("aarch64-unknown-linux-gnu/release/csifoc"),
        "cross-build the master: cargo zigbuild --release --bin csifoc --target aarch64-unknown-linux-gnu.2.17",
    );
    let sysroot =
        need(Path::new("/usr/aarch64-linux-gnu"), "run `bash tools/install-toolchains.sh` (libc6-arm64-cross)");
    let fmus = packager::fmu_dir().join(Platform::LinuxAarch64.separate_folder().unwrap());
    let launcher = ["qemu-aarch64", "-L", sysroot.to_str().unwrap()];
    check_logger(&launcher, &[], &exe, &fmus);
    let traces = run_paper(&launcher, &[], &exe, &fmus, &target().join("platforms/qemu"));
    check_against_native("qemu-aarch64", traces);
}
