//! The `csifoc` command line: build the FMUs, run a study, benchmark, regenerate the golden
//! modelDescriptions.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use csifoc::packager;

#[derive(Parser)]
#[command(name = "csifoc", version, about = "Sensorless FOC of CSI-fed PMSM pumps as FMI 2.0 Co-Simulation FMUs")]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Build every FMU into target/fmu/ (or --out DIR) for the given platforms.
    Build {
        /// Output directory for the .fmu archives.
        #[arg(long)]
        out: Option<PathBuf>,
        /// `host` (this machine, plain cargo), `all`, or a comma-separated list of linux64
        /// (x86_64, glibc ≥ 2.17), win64 (Windows 10 and newer) and linux-aarch64 (aarch64,
        /// glibc ≥ 2.17, a separate FMU in <out>/linux-aarch64/). Every platform but host is
        /// linked with cargo-zigbuild: `bash tools/install-toolchains.sh` installs it.
        #[arg(long, default_value = "host")]
        platforms: String,
    },
    /// Run a scenario (default scenarios/paper.toml) through the Rust FMI master: builds stale
    /// FMUs, writes target/run/<scenario>/ (trace.csv, metrics.json, figures) and prints the
    /// metrics table.
    Run {
        /// Scenario file (TOML).
        scenario: Option<PathBuf>,
        /// Output root (default target/run).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Take the FMUs from this folder as they are, never building them (default: target/fmu,
        /// rebuilt for this machine when older than the sources).
        #[arg(long)]
        fmu_dir: Option<PathBuf>,
    },
    /// Benchmark: controller ns per control cycle, plant and closed-loop real-time factors
    /// (Rust master, and fmpy when the test venv .venv exists).
    Bench,
    /// Regenerate the golden files modelDescription/<id>.xml (or --check them).
    ModelDescriptions {
        /// Only check that the golden files match; exit non-zero if not.
        #[arg(long)]
        check: bool,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result: Result<(), Box<dyn std::error::Error>> = match cli.command {
        Cmd::Build { out, platforms } => packager::Platform::parse_list(&platforms)
            .and_then(|platforms| packager::build(&out.unwrap_or_else(packager::fmu_dir), &platforms))
            .map(|paths| {
                for p in paths {
                    println!("wrote {}", p.display());
                }
            })
            .map_err(Into::into),
        Cmd::Run { scenario, out, fmu_dir } => run(scenario, out, fmu_dir),
        Cmd::Bench => csifoc::bench::run().map(|table| print!("{table}")).map_err(Into::into),
        Cmd::ModelDescriptions { check } => packager::golden_model_descriptions(!check)
            .map(|paths| {
                for p in paths {
                    println!("{} {}", if check { "matches" } else { "wrote" }, p.display());
                }
            })
            .map_err(Into::into),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(
    scenario: Option<PathBuf>,
    out: Option<PathBuf>,
    fmu_dir: Option<PathBuf>,
) -> Result<(), Box<dyn std::error::Error>> {
    use csifoc::master::scenario::Scenario;
    use csifoc::study;
    use std::io::Write as _;
    let path = scenario.unwrap_or_else(|| packager::repo_root().join("scenarios/paper.toml"));
    let sc = Scenario::load(&path)?;
    let fmu_dir = match fmu_dir {
        Some(d) => d,
        None => {
            study::ensure_fmus()?;
            packager::fmu_dir()
        }
    };
    let out = out.unwrap_or_else(|| packager::target_dir().join("run")).join(&sc.name);
    eprintln!("scenario {} ({}): runs {}", sc.name, path.display(), sc.run_names().join(", "));
    let span = sc.stop_time - sc.start_time;
    let mut last = -1i64;
    let results = study::run(&sc, &fmu_dir, &mut |name, t| {
        let pct = ((t - sc.start_time) / span * 100.0) as i64;
        if pct / 10 != last / 10 {
            last = pct;
            eprint!("\r  {name}: {pct:>3} % (t = {t:.2} s)   ");
            let _ = std::io::stderr().flush();
        }
    })?;
    eprintln!("\r  done.                              ");
    let files = study::write_outputs(&sc, &results, &out)?;
    println!("{}", study::table(&results, span));
    for f in files {
        println!("wrote {}", f.display());
    }
    Ok(())
}
