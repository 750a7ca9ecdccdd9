//! The platforms an FMU binary is built for, and how each is built.
//!
//! Owns: the platform names of `build --platforms`, their Rust targets, the folder and file
//! name each binary has inside an archive, and the cross-build through `cargo-zigbuild`
//! (with the glibc 2.17 floor for the Linux ones). Must not know model equations or archive
//! contents beyond the binary's place.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;

use super::{PackError, target_dir};

/// The oldest glibc the Linux binaries may need (RHEL/CentOS 7, Ubuntu 14.04 and newer).
pub const GLIBC_FLOOR: (u32, u32) = (2, 17);

/// A platform an FMU binary is built for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Platform {
    /// The machine running this command, built by plain cargo (no glibc floor): for local
    /// runs on a machine with only Rust. Its binary goes where the host's FMI folder is.
    Host,
    /// x86_64 Linux, glibc ≥ 2.17.
    Linux64,
    /// x86_64 Windows 10 and newer.
    Win64,
    /// aarch64 Linux, glibc ≥ 2.17. FMI 2.0 has no folder for it and importers look in
    /// `binaries/linux64` there, so it ships as a separate FMU.
    LinuxAarch64,
}

impl Platform {
    /// Every platform `--platforms all` builds.
    pub const ALL: [Platform; 3] = [Platform::Linux64, Platform::Win64, Platform::LinuxAarch64];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Platform::Host => "host",
            Platform::Linux64 => "linux64",
            Platform::Win64 => "win64",
            Platform::LinuxAarch64 => "linux-aarch64",
        }
    }

    /// The platforms `--platforms` names (`all` is every cross platform), each once, sorted;
    /// refuses `host` together with the cross platform whose folder it fills.
    pub fn resolve(choices: &[PlatformChoice]) -> Result<Vec<Platform>, PackError> {
        let mut out = Vec::new();
        for c in choices {
            let add: Vec<Platform> = match c {
                PlatformChoice::All => Platform::ALL.to_vec(),
                PlatformChoice::Host => vec![Platform::Host],
                PlatformChoice::Linux64 => vec![Platform::Linux64],
                PlatformChoice::Win64 => vec![Platform::Win64],
                PlatformChoice::LinuxAarch64 => vec![Platform::LinuxAarch64],
            };
            for p in add {
                if !out.contains(&p) {
                    out.push(p);
                }
            }
        }
        if out.is_empty() {
            return Err(PackError::Platform("--platforms names no platform; use host, all or a list of them".into()));
        }
        if out.contains(&Platform::Host) && out.contains(&Platform::host_equivalent()) {
            return Err(PackError::Platform(format!(
                "--platforms names both host and {}, which go into the same folder; keep one",
                Platform::host_equivalent().name()
            )));
        }
        out.sort();
        Ok(out)
    }

    /// The cross platform whose folder the host build fills.
    pub fn host_equivalent() -> Platform {
        if cfg!(target_os = "windows") {
            Platform::Win64
        } else if cfg!(target_arch = "aarch64") {
            Platform::LinuxAarch64
        } else {
            Platform::Linux64
        }
    }

    /// The target triple cargo-zigbuild is given (with the glibc floor for Linux), or None
    /// for the host build.
    pub fn zig_target(self) -> Option<&'static str> {
        match self {
            Platform::Host => None,
            Platform::Linux64 => Some("x86_64-unknown-linux-gnu.2.17"),
            Platform::Win64 => Some("x86_64-pc-windows-gnu"),
            Platform::LinuxAarch64 => Some("aarch64-unknown-linux-gnu.2.17"),
        }
    }

    /// The Rust standard libraries the build needs (`rustup target add …`).
    pub fn rust_targets(self) -> &'static [&'static str] {
        match self {
            Platform::Host => &[],
            Platform::Linux64 => &["x86_64-unknown-linux-gnu"],
            Platform::Win64 => &["x86_64-pc-windows-gnu"],
            Platform::LinuxAarch64 => &["aarch64-unknown-linux-gnu"],
        }
    }

    /// The FMI 2.0 folder under `binaries/` in the archive.
    pub fn fmi_dir(self) -> &'static str {
        match self {
            Platform::Host => Platform::host_equivalent().fmi_dir(),
            Platform::Linux64 | Platform::LinuxAarch64 => "linux64",
            Platform::Win64 => "win64",
        }
    }

    /// The FMI 3.0 folder under `binaries/` (the standard's `<arch>-<sys>` platform tuple).
    pub fn fmi3_dir(self) -> &'static str {
        match self {
            Platform::Host => Platform::host_equivalent().fmi3_dir(),
            Platform::Linux64 => "x86_64-linux",
            Platform::Win64 => "x86_64-windows",
            Platform::LinuxAarch64 => "aarch64-linux",
        }
    }

    /// The binary format of the platform.
    pub fn kind(self) -> BinaryKind {
        match self {
            // linked against this machine's own C library: no floor to check
            Platform::Host => match Platform::host_equivalent().kind() {
                BinaryKind::Elf { machine, .. } => BinaryKind::Elf { machine, glibc_floor: None },
                other => other,
            },
            Platform::Linux64 => BinaryKind::Elf { machine: "x86_64", glibc_floor: Some(GLIBC_FLOOR) },
            Platform::LinuxAarch64 => BinaryKind::Elf { machine: "aarch64", glibc_floor: Some(GLIBC_FLOOR) },
            Platform::Win64 => BinaryKind::Pe,
        }
    }

    /// The file name inside `binaries/<fmi_dir>/`.
    pub fn archived_name(self, id: &str) -> String {
        match self.kind() {
            BinaryKind::Elf { .. } => format!("{id}.so"),
            BinaryKind::Pe => format!("{id}.dll"),
        }
    }

    /// The sub-folder of the FMU directory for platforms that ship as their own FMU.
    pub fn separate_folder(self) -> Option<&'static str> {
        match self {
            Platform::LinuxAarch64 => Some("linux-aarch64"),
            _ => None,
        }
    }

    /// Where cargo writes the cdylib of a model for this platform ([`FMU_PROFILE`]).
    pub fn built_library(self, id: &str) -> PathBuf {
        let (dir, file) = match self {
            Platform::Host => (
                FMU_PROFILE.to_string(),
                format!("{}{id}{}", std::env::consts::DLL_PREFIX, std::env::consts::DLL_SUFFIX),
            ),
            Platform::Linux64 => (format!("x86_64-unknown-linux-gnu/{FMU_PROFILE}"), format!("lib{id}.so")),
            Platform::LinuxAarch64 => (format!("aarch64-unknown-linux-gnu/{FMU_PROFILE}"), format!("lib{id}.so")),
            Platform::Win64 => (format!("x86_64-pc-windows-gnu/{FMU_PROFILE}"), format!("{id}.dll")),
        };
        target_dir().join(dir).join(file)
    }

    /// Where cargo writes the FMI 3.0 cdylib of a model (`fmus/<model>3`, library
    /// `<id>3`: named apart from the 2.0 one in the same target directory).
    pub fn built_library3(self, id: &str) -> PathBuf {
        self.built_library(&format!("{id}3"))
    }

    /// One line for the FMI 3.0 FMU's documentation page.
    pub fn describe3(self) -> String {
        let dir = self.fmi3_dir();
        match self {
            Platform::Host => format!(
                "<code>binaries/{dir}</code>: built for the machine that ran the build, with its own C library \
                 (a local build; use <code>build --platforms all</code> for FMUs to hand out)"
            ),
            Platform::Linux64 | Platform::LinuxAarch64 => format!(
                "<code>binaries/{dir}</code>: {} Linux with glibc ≥ {}.{}",
                if self == Platform::Linux64 { "x86_64" } else { "aarch64" },
                GLIBC_FLOOR.0,
                GLIBC_FLOOR.1
            ),
            Platform::Win64 => {
                format!("<code>binaries/{dir}</code>: x86_64 Windows 10 or newer; no runtime DLLs to install")
            }
        }
    }

    /// One line for the FMU's documentation page.
    pub fn describe(self) -> String {
        match self {
            Platform::Host => format!(
                "<code>binaries/{}</code>: built for the machine that ran the build, with its own C library \
                 (a local build; use <code>build --platforms all</code> for FMUs to hand out)",
                self.fmi_dir()
            ),
            Platform::Linux64 => format!(
                "<code>binaries/linux64</code>: x86_64 Linux with glibc ≥ {}.{} (RHEL/CentOS 7, Ubuntu 14.04, \
                 Debian 8 and newer)",
                GLIBC_FLOOR.0, GLIBC_FLOOR.1
            ),
            Platform::Win64 => "<code>binaries/win64</code>: x86_64 Windows 10 or newer (the Rust standard library \
                                uses <code>ProcessPrng</code> of <code>bcryptprimitives.dll</code>, which Windows 10 \
                                introduced); no runtime DLLs to install"
                .into(),
            Platform::LinuxAarch64 => format!(
                "<code>binaries/linux64</code> of this separate FMU holds an <b>aarch64</b> Linux binary \
                 (glibc ≥ {}.{}): FMI 2.0 has no folder name for aarch64 Linux, and importers on such machines \
                 look in <code>linux64</code>",
                GLIBC_FLOOR.0, GLIBC_FLOOR.1
            ),
        }
    }
}

/// A value of `build --platforms` (comma-separated; clap refuses any other word and lists
/// these).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PlatformChoice {
    /// This machine, plain cargo, linked against the local C library.
    Host,
    /// Every cross platform: linux64, win64 and linux-aarch64.
    All,
    /// x86_64 Linux, glibc ≥ 2.17.
    Linux64,
    /// x86_64 Windows 10 and newer.
    Win64,
    /// aarch64 Linux, glibc ≥ 2.17, a separate FMU in <out>/linux-aarch64/.
    LinuxAarch64,
}

/// What a binary of a platform must look like.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinaryKind {
    /// A Linux shared object for a machine, with a glibc floor.
    Elf {
        /// The ELF machine name (`x86_64`, `aarch64`).
        machine: &'static str,
        /// The newest `GLIBC_x.y` symbol version it may need.
        glibc_floor: Option<(u32, u32)>,
    },
    /// A Windows DLL (x86_64).
    Pe,
}

/// The `cargo-zigbuild` to use: `$CSIFOC_ZIGBUILD`, else the one in the checkout's `.venv`,
/// else one on `PATH`.
fn zigbuild(root: &Path) -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("CSIFOC_ZIGBUILD") {
        return Some(PathBuf::from(p));
    }
    let venv = root.join(".venv/bin/cargo-zigbuild");
    if venv.is_file() {
        return Some(venv);
    }
    std::env::var_os("PATH")
        .and_then(|path| std::env::split_paths(&path).map(|d| d.join("cargo-zigbuild")).find(|p| p.is_file()))
}

/// The installed Rust standard libraries.
fn rust_sysroot() -> Option<PathBuf> {
    let out = Command::new("rustc").args(["--print", "sysroot"]).output().ok()?;
    out.status.success().then(|| PathBuf::from(String::from_utf8_lossy(&out.stdout).trim()))
}

const INSTALL_HINT: &str = "bash tools/install-toolchains.sh";

/// Check that every toolchain the cross platforms need is installed; the error names the
/// platform and the command that installs what is missing.
pub fn check_toolchains(root: &Path, platforms: &[Platform]) -> Result<Option<PathBuf>, PackError> {
    let cross: Vec<Platform> = platforms.iter().copied().filter(|p| *p != Platform::Host).collect();
    if cross.is_empty() {
        return Ok(None);
    }
    let sysroot = rust_sysroot();
    for p in &cross {
        for t in p.rust_targets() {
            let present = sysroot.as_ref().is_some_and(|s| s.join("lib/rustlib").join(t).join("lib").is_dir());
            if !present {
                return Err(PackError::Toolchain(format!(
                    "platform {} needs the Rust standard library for {t}: run `rustup target add {t}` \
                     (or `{INSTALL_HINT}`, which installs every cross toolchain)",
                    p.name()
                )));
            }
        }
    }
    let Some(zb) = zigbuild(root) else {
        return Err(PackError::Toolchain(format!(
            "platform {} is linked with cargo-zigbuild and zig, which are not installed: run `{INSTALL_HINT}` \
             (it puts the pinned ziglang and cargo-zigbuild into .venv)",
            cross[0].name()
        )));
    };
    Ok(Some(zb))
}

/// The cargo profile of the FMU binaries (Cargo.toml: release with fat LTO).
pub const FMU_PROFILE: &str = "fmu-release";

/// Build the given cargo packages of the checkout `root` for the given platforms with
/// [`FMU_PROFILE`]: the host with plain cargo, every other platform in one `cargo zigbuild`
/// call.
pub fn cargo_build(root: &Path, packages: &[&str], platforms: &[Platform]) -> Result<(), PackError> {
    let zb = check_toolchains(root, platforms)?;
    cargo_build_with(root, packages, platforms, zb)
}

/// [`cargo_build`] with the toolchains already checked: `zb` is what [`check_toolchains`]
/// returned for `platforms`.
pub fn cargo_build_with(
    root: &Path,
    packages: &[&str],
    platforms: &[Platform],
    zb: Option<PathBuf>,
) -> Result<(), PackError> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    if platforms.contains(&Platform::Host) {
        let mut cmd = Command::new(&cargo);
        cmd.current_dir(root).args(["build", "--profile", FMU_PROFILE, "--quiet"]);
        for p in packages {
            cmd.args(["-p", p]);
        }
        run(cmd, "cargo build")?;
    }
    if let Some(zb) = zb {
        let mut cmd = Command::new(&zb);
        cmd.current_dir(root).args(["zigbuild", "--profile", FMU_PROFILE, "--quiet"]);
        for p in packages {
            cmd.args(["-p", p]);
        }
        for p in platforms.iter().filter_map(|p| p.zig_target()) {
            cmd.args(["--target", p]);
        }
        // cargo-zigbuild finds zig as `python3 -m ziglang` of the venv it lives in.
        if let Some(bin) = zb.parent() {
            cmd.env("PATH", prepend_path(bin));
        }
        cmd.env("CARGO", &cargo);
        run(cmd, "cargo zigbuild")?;
    }
    Ok(())
}

fn prepend_path(dir: &Path) -> OsString {
    let mut dirs = vec![dir.to_path_buf()];
    if let Some(p) = std::env::var_os("PATH") {
        dirs.extend(std::env::split_paths(&p));
    }
    std::env::join_paths(dirs).unwrap_or_default()
}

fn run(mut cmd: Command, what: &str) -> Result<(), PackError> {
    let status = cmd.status().map_err(|e| PackError::Cargo(format!("could not run {what}: {e}")))?;
    if !status.success() {
        return Err(PackError::Cargo(format!("{what} exited with {status}")));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn platform_lists_resolve_all_host_and_names() {
        use PlatformChoice as C;
        assert_eq!(Platform::resolve(&[C::All]).unwrap(), Platform::ALL.to_vec());
        assert_eq!(Platform::resolve(&[C::Win64, C::Linux64]).unwrap(), vec![Platform::Linux64, Platform::Win64]);
        assert_eq!(Platform::resolve(&[C::Host]).unwrap(), vec![Platform::Host]);
        assert_eq!(Platform::resolve(&[C::All, C::Win64]).unwrap(), Platform::ALL.to_vec());
    }

    #[test]
    fn host_with_the_platform_of_its_folder_is_refused() {
        let e = Platform::resolve(&[PlatformChoice::Host, PlatformChoice::All]).unwrap_err().to_string();
        assert!(e.contains("same folder"), "{e}");
    }

    #[test]
    fn the_command_line_names_are_the_platform_names() {
        use clap::ValueEnum as _;
        for c in PlatformChoice::value_variants() {
            let name = c.to_possible_value().unwrap().get_name().to_string();
            match Platform::resolve(&[*c]).unwrap().as_slice() {
                [p] => assert_eq!(p.name(), name),
                ps => assert_eq!((name.as_str(), ps), ("all", Platform::ALL.as_slice())),
            }
        }
    }

    #[test]
    fn the_host_build_is_not_held_to_the_glibc_floor() {
        assert!(matches!(Platform::Host.kind(), BinaryKind::Elf { glibc_floor: None, .. } | BinaryKind::Pe));
        assert!(matches!(Platform::Linux64.kind(), BinaryKind::Elf { glibc_floor: Some(GLIBC_FLOOR), .. }));
    }

    #[test]
    fn aarch64_ships_separately_in_the_linux64_folder() {
        assert_eq!(Platform::LinuxAarch64.fmi_dir(), "linux64");
        assert_eq!(Platform::LinuxAarch64.separate_folder(), Some("linux-aarch64"));
        assert_eq!(Platform::Win64.archived_name("X"), "X.dll");
    }

    #[test]
    fn fmi3_folders_are_the_platform_tuples_and_the_library_is_named_apart() {
        assert_eq!(Platform::Linux64.fmi3_dir(), "x86_64-linux");
        assert_eq!(Platform::Win64.fmi3_dir(), "x86_64-windows");
        assert_eq!(Platform::LinuxAarch64.fmi3_dir(), "aarch64-linux");
        assert!(Platform::Win64.built_library3("X").ends_with("x86_64-pc-windows-gnu/fmu-release/X3.dll"));
    }
}
