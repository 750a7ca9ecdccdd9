//! The `csifoc` command line: build the FMUs, regenerate the golden modelDescriptions.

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
    /// Build every FMU into target/fmu/ (or --out DIR).
    Build {
        /// Output directory for the .fmu archives.
        #[arg(long)]
        out: Option<PathBuf>,
    },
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
        Cmd::Build { out } => {
            let dir = out.unwrap_or_else(packager::fmu_dir);
            packager::build_all(&dir).map(|paths| {
                for p in paths {
                    println!("wrote {}", p.display());
                }
            })
        }
        .map_err(Into::into),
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
