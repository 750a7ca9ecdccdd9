//! The `csifoc` command line: build the FMUs, list and run scenarios, benchmark, regenerate
//! or check the golden modelDescriptions.
//!
//! Owns: the commands and options, what they print (the progress of a run on stderr, the
//! diff of a golden file that differs) and the exit code (non-zero with `error: ...` on
//! stderr). Must not hold scenario rules, FMI plumbing or study logic: a scenario is checked
//! by `master::scenario` (before anything runs) and run by `study`.

use std::io::{IsTerminal as _, Write as _};
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use csifoc::master::scenario::Scenario;
use csifoc::master::ssp::{SspOptions, SspSystem};
use csifoc::packager::{self, PlatformChoice};
use csifoc::shipped;

/// The counting allocator (the system allocator counting each thread's allocations), for
/// `csifoc bench`'s allocations per step. Declared here, in the program: a library that
/// declares one forces it on every program linking it (tests/no_global_allocator.rs).
#[global_allocator]
static GLOBAL: csifoc::fmi2::abi::CountingAlloc = csifoc::fmi2::abi::CountingAlloc;

#[derive(Parser)]
#[command(name = "csifoc", version, about = "Sensorless FOC of CSI-fed PMSM pumps as FMI 2.0 Co-Simulation FMUs")]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Build every FMU into target/fmu/ (or --out DIR) for the given platforms, and the FMI 3.0
    /// FMUs of the same models into target/fmu3/ (beside DIR) (a checkout command: run it
    /// inside a clone of the repository).
    Build {
        /// Output directory for the .fmu archives.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Comma-separated platforms (e.g. `linux64,win64`). Every platform but host is linked
        /// with cargo-zigbuild: `bash tools/install-toolchains.sh` installs it.
        #[arg(long, value_enum, value_delimiter = ',', default_value = "host")]
        platforms: Vec<PlatformChoice>,
    },
    /// Run a scenario (default: the shipped paper) through the Rust FMI master: checks the
    /// scenario against the FMUs' modelDescriptions, writes target/run/<scenario>/ (trace.csv,
    /// metrics.json, figures) and prints the metrics table. Runs in any directory.
    Run {
        /// Scenario file (TOML), or the name of a shipped one (`csifoc scenarios` lists them;
        /// they are compiled into the tool).
        scenario: Option<PathBuf>,
        /// Output root (default: target/run of the checkout, or of the current directory
        /// outside one).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Take the FMUs from this folder as they are, never building them (default:
        /// $CSIFOC_FMU_DIR as it is; else, inside a checkout, its target/fmu, rebuilt for this
        /// machine by cargo when the sources changed).
        #[arg(long)]
        fmu_dir: Option<PathBuf>,
        /// Set a start value in every run, over the scenario's (repeatable), e.g.
        /// `--set plant.R_c=15.3`; checked against the FMU like the file's.
        #[arg(long = "set", value_name = "INSTANCE.VARIABLE=VALUE")]
        set: Vec<String>,
        /// Print no progress (only the table and the files written, on stdout).
        #[arg(long, short)]
        quiet: bool,
        /// An SSP package (`SYSTEM.ssp`): its communication step, over the package's (SSP 1.0
        /// has none of its own; OSP's `osp:FixedStepAlgorithm` annotation gives one) [s].
        #[arg(long, value_name = "SECONDS")]
        step: Option<f64>,
        /// An SSP package: the stop time, over its default experiment's [s].
        #[arg(long, value_name = "SECONDS")]
        stop_time: Option<f64>,
        /// An SSP package: step its components Gauss–Seidel in their order (default) or Jacobi
        /// (as OSP libcosim, ecos and fmpy step a package).
        #[arg(long, value_enum, default_value = "gauss-seidel")]
        algorithm: AlgorithmChoice,
    },
    /// List the shipped scenarios (scenarios/*.toml, compiled in) with their descriptions.
    Scenarios,
    /// Write an SSP 1.0 system package (SystemStructure.ssd, the FMUs, a parameter set per
    /// variant, the default experiment) of each scenario into target/ssp/<scenario>.ssp (or
    /// --out DIR), for tools that import SSP (docs/exchange.md). Runs in any directory.
    Ssp {
        /// Scenario files or names of shipped ones (default: every shipped scenario).
        scenarios: Vec<PathBuf>,
        /// Output folder (default: target/ssp of the checkout, or of the current directory
        /// outside one).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Take the FMUs from this folder as they are (default as for `run`).
        #[arg(long)]
        fmu_dir: Option<PathBuf>,
    },
    /// Benchmark: controller ns per control cycle, plant and closed-loop real-time factors
    /// (Rust master, and fmpy when the test venv .venv exists).
    Bench {
        /// Instead: the Monte Carlo studies scenarios/monte-carlo.toml and
        /// monte-carlo-demanding.toml (10,000 runs) on the local Dask cluster, and one run's
        /// cost through the Rust master (and fmpy) (tools/bench_study.py; needs the test venv
        /// .venv with the csifoc package).
        #[arg(long)]
        study: bool,
    },
    /// Regenerate the golden files modelDescription/<id>.xml of the checkout (or --check them).
    ModelDescriptions {
        /// Only check that the golden files match; print a diff and exit non-zero if not.
        #[arg(long)]
        check: bool,
    },
    /// (For tests/platforms.rs) check the importer's logger on this platform: each FMU in
    /// the folder is instantiated with logging on and asked for a value before
    /// initialization, an illegal call; the line it logs must arrive whole.
    #[command(hide = true)]
    CheckLogger {
        /// Folder with CsiPmsmPlant.fmu and CsiFocController.fmu.
        #[arg(long)]
        fmu_dir: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result: Result<(), Box<dyn std::error::Error>> = match cli.command {
        Cmd::Build { out, platforms } => packager::Platform::resolve(&platforms)
            .and_then(|platforms| packager::build(&out.unwrap_or_else(packager::fmu_dir), &platforms))
            .map(|paths| {
                for p in paths {
                    println!("wrote {}", p.display());
                }
            })
            .map_err(Into::into),
        Cmd::Run { scenario, out, fmu_dir, set, quiet, step, stop_time, algorithm } => {
            let ssp = SspOptions { algorithm: algorithm.into(), step, stop_time };
            run(scenario, out, fmu_dir, &set, quiet, &ssp)
        }
        Cmd::Scenarios => list_scenarios(),
        Cmd::Ssp { scenarios, out, fmu_dir } => write_ssps(scenarios, out, fmu_dir),
        Cmd::Bench { study: false } => csifoc::bench::run().map(|table| print!("{table}")).map_err(Into::into),
        Cmd::Bench { study: true } => bench_study(),
        Cmd::ModelDescriptions { check } => model_descriptions(check),
        Cmd::CheckLogger { fmu_dir } => check_logger(&fmu_dir),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// `--algorithm` of `run`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum AlgorithmChoice {
    GaussSeidel,
    Jacobi,
}

impl From<AlgorithmChoice> for csifoc::master::cosim::Algorithm {
    fn from(a: AlgorithmChoice) -> Self {
        match a {
            AlgorithmChoice::GaussSeidel => csifoc::master::cosim::Algorithm::GaussSeidel,
            AlgorithmChoice::Jacobi => csifoc::master::cosim::Algorithm::Jacobi,
        }
    }
}

/// Whether `run` was given an SSP package (`X.ssp` or `X.ssp#Variant.ssd`).
fn is_ssp(p: &std::path::Path) -> bool {
    let s = p.to_string_lossy();
    s.ends_with(".ssp") || s.split_once(".ssp#").is_some_and(|(_, v)| v.ends_with(".ssd"))
}

fn run(
    scenario: Option<PathBuf>,
    out: Option<PathBuf>,
    fmu_dir: Option<PathBuf>,
    set: &[String],
    quiet: bool,
    ssp: &SspOptions,
) -> Result<(), Box<dyn std::error::Error>> {
    use csifoc::study;
    // an SSP package brings its FMUs (unpacked until `package` is dropped)
    let mut package = None;
    let (mut sc, origin, text) = match &scenario {
        Some(p) if is_ssp(p) => {
            if fmu_dir.is_some() {
                return Err(format!(
                    "--fmu-dir: {} carries its own FMUs and runs with them; leave out --fmu-dir",
                    p.display()
                )
                .into());
            }
            let pkg = SspSystem::open(&p.to_string_lossy(), ssp)?;
            if !quiet {
                for (ssd, why) in &pkg.not_run {
                    eprintln!("not run: {ssd} of {}: {why}", p.display());
                }
            }
            let sc = pkg.scenario().clone();
            package = Some(pkg);
            let text = sc.to_toml();
            (sc, p.display().to_string(), text)
        }
        _ => {
            if *ssp != SspOptions::default() {
                return Err("--step, --stop-time and --algorithm are for an SSP package (SYSTEM.ssp); a scenario \
                            file sets step, stop_time and algorithm itself"
                    .into());
            }
            load_scenario(scenario)?
        }
    };
    for s in set {
        sc.set_override(s)?;
    }
    // a package's FMUs are in its own folder, named by absolute paths
    let fmu_dir = if package.is_some() { std::env::temp_dir() } else { study::fmus_for_run(fmu_dir)? };
    // every name, where it is set and every value, before the first step
    sc.check_fmus(&fmu_dir)?;
    let out = out.unwrap_or_else(|| packager::target_dir().join("run")).join(&sc.name);
    let mut progress = Progress::new(
        if quiet {
            Mode::Quiet
        } else if std::io::stderr().is_terminal() {
            Mode::Terminal
        } else {
            Mode::Lines
        },
        sc.start_time,
        sc.stop_time,
    );
    if !quiet {
        eprintln!("scenario {} ({origin}): runs {}", sc.name, sc.run_names().join(", "));
        if let Some(t) = &sc.study {
            eprintln!(
                "(its [study] table of {} runs is run by `python -m csifoc.study {}` (docs/studies.md); this is the \
                 nominal run)",
                t.runs, origin
            );
        }
    }
    let results = study::run(&sc, &fmu_dir, &mut |name, t| progress.update(name, t));
    let results = match results {
        Ok(r) => {
            progress.finish();
            r
        }
        Err(e) => {
            progress.abort();
            return Err(e.into());
        }
    };
    let files = study::write_outputs_with_source(&sc, Some((origin.as_str(), text.as_str())), &results, &out)?;
    println!("{}", study::table(&results, sc.stop_time - sc.start_time));
    println!("wrote {} files to {}", files.len(), out.display());
    if let Some(report) = files.iter().find(|f| f.file_name().is_some_and(|n| n == "report.html")) {
        println!("report: {}", report.display());
    }
    Ok(())
}

/// `bench --study`: tools/bench_study.py in the test venv, on the FMUs built for this machine.
fn bench_study() -> Result<(), Box<dyn std::error::Error>> {
    let root = packager::checkout("`csifoc bench --study` (it runs tools/bench_study.py of the checkout)")?;
    let python = root.join(".venv/bin/python");
    if !python.is_file() {
        return Err(
            "bench --study needs the test venv .venv with the csifoc package: run `bash tools/test.sh` once".into()
        );
    }
    csifoc::study::ensure_fmus()?;
    let status = std::process::Command::new(&python)
        .arg(root.join("tools/bench_study.py"))
        .arg("--fmu-dir")
        .arg(packager::fmu_dir())
        .status()
        .map_err(|e| format!("{}: {e}", python.display()))?;
    if !status.success() {
        return Err(format!("tools/bench_study.py failed ({status})").into());
    }
    Ok(())
}

/// The scenario of `run`, with where it comes from and its text: the file given, or a
/// shipped one (compiled in) by its name — `run speed-steps` is the shipped
/// `scenarios/speed-steps.toml` when there is no file `speed-steps` — by default `paper`.
/// `csifoc ssp`: one package per scenario, each written only when its bytes change.
fn write_ssps(
    scenarios: Vec<PathBuf>,
    out: Option<PathBuf>,
    fmu_dir: Option<PathBuf>,
) -> Result<(), Box<dyn std::error::Error>> {
    let given: Vec<Option<PathBuf>> = if scenarios.is_empty() {
        shipped::all().map(|s| Some(PathBuf::from(s.name))).collect()
    } else {
        scenarios.into_iter().map(Some).collect()
    };
    let fmu_dir = csifoc::study::fmus_for_run(fmu_dir)?;
    let out = out.unwrap_or_else(|| packager::target_dir().join("ssp"));
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    for g in given {
        let (sc, origin, _) = load_scenario(g)?;
        sc.check_fmus(&fmu_dir)?;
        let opened = csifoc::study::open_fmus(&sc, &fmu_dir)?;
        let refs: Vec<(String, &csifoc::master::Fmu)> = opened.iter().map(|(n, f)| (n.clone(), f)).collect();
        let bytes = csifoc::master::ssp::ssp_package(&sc, &refs).map_err(|e| format!("{origin}: {e}"))?;
        let path = out.join(format!("{}.ssp", sc.name));
        if std::fs::read(&path).ok().as_deref() != Some(bytes.as_slice()) {
            std::fs::write(&path, &bytes).map_err(|e| format!("{}: {e}", path.display()))?;
        }
        println!("wrote {} ({origin})", path.display());
    }
    Ok(())
}

fn load_scenario(given: Option<PathBuf>) -> Result<(Scenario, String, String), Box<dyn std::error::Error>> {
    let shipped = match &given {
        None => shipped::find("paper"),
        Some(p) if !p.exists() && p.extension().is_none() && p.components().count() == 1 => {
            shipped::find(&p.to_string_lossy())
        }
        Some(_) => None,
    };
    if let Some(s) = shipped {
        return Ok((s.scenario()?, s.origin(), s.text.to_string()));
    }
    let path = given.unwrap_or_else(|| PathBuf::from("paper"));
    let sc = Scenario::load(&path)?;
    let text = std::fs::read_to_string(&path).unwrap_or_default();
    Ok((sc, path.display().to_string(), text))
}

/// How the progress of a run is shown on stderr.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Mode {
    /// A terminal: one line per run, rewritten in place with `\r` every 10 %.
    Terminal,
    /// A pipe or a CI log: plain lines, one when a run starts and one when it ends.
    Lines,
    /// Nothing (`--quiet`).
    Quiet,
}

/// The progress display: which run is going, how far, and whether a line is open (so an
/// error never gets glued onto it).
struct Progress {
    mode: Mode,
    start: f64,
    span: f64,
    run: Option<String>,
    decile: Option<i64>,
    /// Width of the open terminal line (0: none open).
    open: usize,
}

impl Progress {
    fn new(mode: Mode, start: f64, stop: f64) -> Progress {
        Progress { mode, start, span: stop - start, run: None, decile: None, open: 0 }
    }

    /// Run `name` reached simulated time `t`.
    fn update(&mut self, name: &str, t: f64) {
        if self.run.as_deref() != Some(name) {
            self.end_run();
            self.run = Some(name.to_string());
            self.decile = None;
        }
        let pct = ((t - self.start) / self.span * 100.0).clamp(0.0, 100.0) as i64;
        let first = self.decile.is_none();
        if self.decile == Some(pct / 10) {
            return;
        }
        self.decile = Some(pct / 10);
        let text = format!("  {name}: {pct:>3} % (t = {t:.2} s)");
        match self.mode {
            Mode::Terminal => self.rewrite(&text),
            Mode::Lines if first => eprintln!("{text}"),
            Mode::Lines | Mode::Quiet => {}
        }
    }

    /// Replace the open terminal line with `text` (padded over what it replaces).
    fn rewrite(&mut self, text: &str) {
        let width = text.chars().count();
        eprint!("\r{text}{:pad$}", "", pad = self.open.saturating_sub(width));
        let _ = std::io::stderr().flush();
        self.open = width.max(1);
    }

    /// The current run ended.
    fn end_run(&mut self) {
        let Some(name) = self.run.take() else { return };
        let text = format!("  {name}: done");
        match self.mode {
            Mode::Terminal => {
                self.rewrite(&text);
                eprintln!();
                self.open = 0;
            }
            Mode::Lines => eprintln!("{text}"),
            Mode::Quiet => {}
        }
    }

    /// Every run ended.
    fn finish(&mut self) {
        self.end_run();
    }

    /// A run failed: end the open line (without "done") so the error starts a line.
    fn abort(&mut self) {
        if self.open > 0 {
            eprintln!();
            self.open = 0;
        }
        self.run = None;
    }
}

/// `csifoc scenarios`: every shipped scenario (scenarios/*.toml, compiled in) with its
/// description and runs.
fn list_scenarios() -> Result<(), Box<dyn std::error::Error>> {
    let all: Vec<shipped::Shipped> = shipped::all().collect();
    let width = all.iter().map(|s| s.name.len()).max().unwrap_or(0);
    let mut bad = 0;
    for s in &all {
        let name = s.name;
        match s.scenario() {
            Ok(sc) => match &sc.study {
                Some(t) => {
                    println!("{name:<width$}  {} (a study of {} runs: python -m csifoc.study)", sc.description, t.runs)
                }
                None => println!("{name:<width$}  {} (runs: {})", sc.description, sc.run_names().join(", ")),
            },
            Err(e) => {
                bad += 1;
                println!("{name:<width$}  cannot be used: {e}");
            }
        }
    }
    println!(
        "run one with `csifoc run <name or file>` (`cargo run --release -- run ...` in the checkout), a study with \
         `python -m csifoc.study <file>`; the files are scenarios/<name>.toml of the repository, the keys are in \
         docs/scenarios.md and docs/studies.md"
    );
    if bad > 0 {
        return Err(format!("{bad} of the shipped scenarios cannot be used (see above)").into());
    }
    Ok(())
}

/// `csifoc model-descriptions [--check]`; a check that fails prints the unified diff of
/// each differing file on stderr before the error that names them.
fn model_descriptions(check: bool) -> Result<(), Box<dyn std::error::Error>> {
    let root = packager::checkout("`csifoc model-descriptions` (the golden files are in the checkout)")?;
    match packager::golden_model_descriptions(&root, !check) {
        Ok(paths) => {
            for p in paths {
                println!("{} {}", if check { "matches" } else { "wrote" }, p.display());
            }
            Ok(())
        }
        Err(packager::PackError::GoldenDiffers(paths)) => {
            for (spec, fmi) in packager::fmus().into_iter().flat_map(|s| packager::Fmi::ALL.map(|f| (s, f))) {
                let path = packager::golden_path_of(&root, &spec, fmi);
                if !paths.contains(&path) {
                    continue;
                }
                let generated = spec.description_of(fmi).map_err(packager::PackError::Description)?;
                let golden = std::fs::read_to_string(&path).unwrap_or_default();
                let shown = path.strip_prefix(&root).unwrap_or(&path).display().to_string();
                eprint!("{}", unified_diff(&golden, &generated, &shown));
            }
            Err(packager::PackError::GoldenDiffers(paths).into())
        }
        Err(e) => Err(e.into()),
    }
}

/// The unified diff from the checked-in text `golden` to the generated one, `name` in the
/// headers.
fn unified_diff(golden: &str, generated: &str, name: &str) -> String {
    similar::TextDiff::from_lines(golden, generated)
        .unified_diff()
        .context_radius(3)
        .header(&format!("{name} (checked in)"), &format!("{name} (generated)"))
        .to_string()
}

/// `check-logger`: the importer hands its fixed-argument logger to the FMU as the variadic
/// `fmi2CallbackLogger` (a platform assumption, `src/fmi2-import/ffi.rs`); on this platform
/// the FMU's lines must arrive through it with every argument intact.
fn check_logger(fmu_dir: &std::path::Path) -> Result<(), Box<dyn std::error::Error>> {
    for spec in packager::fmus() {
        let id = spec.info.model_identifier;
        let fmu = csifoc::master::Fmu::open(&fmu_dir.join(format!("{id}.fmu")))?;
        let mut inst = fmu.instantiate("logger-check", true, false)?;
        let vr = fmu.md.variables.first().ok_or_else(|| format!("{id} has no variables"))?.vr;
        let status = inst.get_real(&[vr], &mut [0.0]);
        if status != csifoc::fmi2::Status::Error {
            return Err(format!("{id}: fmi2GetReal before initialization returned {status:?}, not fmi2Error").into());
        }
        let lines = inst.log().lines();
        let line = lines.iter().find(|l| l.status == 3).ok_or_else(|| format!("{id}: no error line arrived"))?;
        let whole = line.instance == "logger-check"
            && line.category == "logStatusError"
            && line.message.starts_with("fmi2GetReal: illegal call sequence");
        if !whole {
            return Err(format!("{id}: the logged line arrived damaged: {line:?}").into());
        }
        println!("{id}: {} lines through the logger, the error intact: {}", lines.len(), line.message);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_golden_diff_names_the_file_and_shows_the_changed_line() {
        let d = unified_diff("a\nb\nc\n", "a\nB\nc\n", "modelDescription/X.xml");
        assert!(
            d.starts_with("--- modelDescription/X.xml (checked in)\n+++ modelDescription/X.xml (generated)\n"),
            "{d}"
        );
        assert!(d.contains("\n-b\n+B\n"), "{d}");
    }

    #[test]
    fn progress_on_a_terminal_shows_0_percent_and_an_abort_closes_the_open_line() {
        let mut p = Progress::new(Mode::Terminal, 0.0, 1.0);
        p.update("method", 0.0);
        assert_eq!(p.decile, Some(0));
        assert!(p.open > 0, "the 0 % line is shown and open");
        p.abort();
        assert_eq!(p.open, 0, "an error after it starts a line of its own");
    }

    #[test]
    fn progress_in_lines_mode_prints_the_start_once_and_keeps_no_line_open() {
        let mut p = Progress::new(Mode::Lines, 0.0, 1.0);
        for k in 0..=10 {
            p.update("method", f64::from(k) * 0.1);
        }
        assert_eq!((p.decile, p.open), (Some(10), 0));
        p.finish();
        assert!(p.run.is_none());
    }
}
