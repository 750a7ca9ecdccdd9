//! `cargo install --path .` gives a `csifoc` that runs from any directory: the shipped
//! scenarios are compiled in (`csifoc scenarios`, `csifoc run paper`), the FMUs come from
//! `--fmu-dir`, and the checkout commands (`build`) say they need a checkout. Installs into
//! a temporary root with the checkout's own target directory, so cargo reuses the release
//! build (`--locked --offline`: the dependencies from Cargo.lock, already downloaded).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

#[test]
fn the_installed_tool_runs_a_shipped_scenario_outside_the_checkout() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let fmu_dir = common::fmu_path(common::PLANT_FMU).parent().unwrap().to_path_buf();
    common::fmu_path(common::CONTROLLER_FMU);
    let target = std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root.join("target"));
    let prefix = tempfile::tempdir().unwrap();
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let out = Command::new(&cargo)
        .args(["install", "--locked", "--offline", "--quiet", "--bin", "csifoc", "--path"])
        .arg(root)
        .arg("--root")
        .arg(prefix.path())
        .env("CARGO_TARGET_DIR", &target)
        .output()
        .unwrap();
    assert!(out.status.success(), "cargo install failed:\n{}", String::from_utf8_lossy(&out.stderr));
    let exe = prefix.path().join("bin").join(format!("csifoc{}", std::env::consts::EXE_SUFFIX));

    let work = tempfile::tempdir().unwrap();
    assert!(csifoc::packager::checkout_above(work.path()).is_none(), "{} is inside a checkout", work.path().display());
    let csifoc = |args: &[&std::ffi::OsStr]| {
        Command::new(&exe)
            .args(args)
            .current_dir(work.path())
            .env_remove("CSIFOC_FMU_DIR")
            .env_remove("CARGO_TARGET_DIR")
            .output()
            .unwrap()
    };
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();

    let list = csifoc(&["scenarios".as_ref()]);
    assert!(list.status.success(), "{}", text(&list.stderr));
    for s in csifoc::shipped::all() {
        assert!(
            text(&list.stdout).lines().any(|l| l.starts_with(s.name)),
            "{} not listed:\n{}",
            s.name,
            text(&list.stdout)
        );
    }

    let run = csifoc(&[
        "run".as_ref(),
        "paper".as_ref(),
        "--quiet".as_ref(),
        "--fmu-dir".as_ref(),
        fmu_dir.as_os_str(),
        "--out".as_ref(),
        "out".as_ref(),
    ]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    let trace = work.path().join("out/paper/trace.csv");
    assert!(std::fs::metadata(&trace).is_ok_and(|m| m.len() > 0), "no {}", trace.display());
    let metrics = std::fs::read_to_string(work.path().join("out/paper/metrics.json")).unwrap();
    assert!(metrics.contains("\"commit\": \"unknown\""), "outside a checkout the commit is unknown");

    // without FMUs, and the checkout command: each says what to do
    let run = csifoc(&["run".as_ref(), "paper".as_ref()]);
    assert!(!run.status.success() && text(&run.stderr).contains("--fmu-dir"), "{}", text(&run.stderr));
    let build = csifoc(&["build".as_ref()]);
    assert!(
        !build.status.success() && text(&build.stderr).contains("needs a csifoc checkout"),
        "{}",
        text(&build.stderr)
    );
}
