//! csifoc-packager — the FMU packager: builds each model's cdylibs for the requested platforms ([`platform`]),
//! checks every binary ([`binary`]) and writes deterministic `.fmu` archives
//! (modelDescription.xml, `binaries/<platform>/<id>.{so,dll,dylib}`, documentation generated
//! from the variable table, resources with the parameter defaults): the FMI 2.0 archives in
//! `target/fmu/` and, from the same tables, the FMI 3.0 ones in `target/fmu3/` ([`Fmi`]).
//!
//! Owns: the list of FMUs this project ships, archive layout, the golden modelDescription
//! files. Must not know model equations; it only reads each model's table and info. Must not
//! open or run FMUs (`csifoc-master`) nor know studies (`csifoc-study`).

#![forbid(unsafe_code)]

pub mod binary;
pub mod platform;

use std::fmt::Write as _;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

use csifoc_fmi2::description::{GENERATION_TOOL, guid, model_description, real_text};
use csifoc_fmi2::{LogCategory, Model, ModelInfo, VarDecl, VarType};
use csifoc_fmi3::description::{instantiation_token, model_description as model_description3};
use csifoc_model_controller::ControllerModel;
use csifoc_model_plant::PlantModel;
pub use platform::{Platform, PlatformChoice};

/// One FMU this project ships.
#[derive(Clone, Copy)]
pub struct FmuSpec {
    /// Cargo package of the cdylib.
    pub package: &'static str,
    /// Static facts.
    pub info: &'static ModelInfo,
    /// Variable table.
    pub table: &'static [VarDecl],
    /// modelDescription.xml generator.
    pub description: fn() -> Result<String, String>,
    /// GUID.
    pub guid: fn() -> String,
    /// Cargo package of the FMI 3.0 cdylib (`fmus/<model>3`).
    pub package3: &'static str,
    /// FMI 3.0 modelDescription.xml generator.
    pub description3: fn() -> Result<String, String>,
    /// FMI 3.0 instantiation token.
    pub token: fn() -> String,
}

fn spec<M: Model>(package: &'static str, package3: &'static str) -> FmuSpec {
    FmuSpec {
        package,
        info: M::info(),
        table: M::variables(),
        description: model_description::<M>,
        guid: guid::<M>,
        package3,
        description3: model_description3::<M>,
        token: instantiation_token::<M>,
    }
}

/// Every FMU of the project.
pub fn fmus() -> Vec<FmuSpec> {
    vec![
        spec::<PlantModel>("csi-pmsm-plant-fmu", "csi-pmsm-plant-fmu3"),
        spec::<ControllerModel>("csi-foc-controller-fmu", "csi-foc-controller-fmu3"),
    ]
}

/// The FMI version of an archive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fmi {
    /// FMI 2.0 Co-Simulation (`target/fmu/`, `modelDescription/<id>.xml`).
    V2,
    /// FMI 3.0 Co-Simulation (`target/fmu3/`, `modelDescription/fmi3/<id>.xml`).
    V3,
}

impl Fmi {
    /// Both versions, in the order the archives are written.
    pub const ALL: [Fmi; 2] = [Fmi::V2, Fmi::V3];
}

impl FmuSpec {
    /// The modelDescription.xml of this FMU in FMI version `fmi`.
    pub fn description_of(&self, fmi: Fmi) -> Result<String, String> {
        match fmi {
            Fmi::V2 => (self.description)(),
            Fmi::V3 => (self.description3)(),
        }
    }
}

/// The csifoc checkout the current directory is in: the nearest folder, from the current
/// directory upward, whose `Cargo.toml` is this project's workspace manifest (a
/// `[workspace]` with the package `csifoc`). Building FMUs and the golden modelDescriptions
/// need it (`what` names the command in the error); running a scenario does not.
pub fn checkout(what: &'static str) -> Result<PathBuf, PackError> {
    let cwd = std::env::current_dir().map_err(|e| PackError::Io(PathBuf::from("."), e))?;
    checkout_above(&cwd).ok_or(PackError::NoCheckout { what, from: cwd })
}

/// The csifoc checkout `dir` is in, if any (see [`checkout`]).
pub fn checkout_above(dir: &Path) -> Option<PathBuf> {
    dir.ancestors().find(|d| is_checkout(d)).map(Path::to_path_buf)
}

fn is_checkout(dir: &Path) -> bool {
    let Ok(text) = fs::read_to_string(dir.join("Cargo.toml")) else { return false };
    let Ok(t) = toml::from_str::<toml::Table>(&text) else { return false };
    t.contains_key("workspace")
        && t.get("package").and_then(|p| p.get("name")).and_then(toml::Value::as_str) == Some("csifoc")
}

/// The cargo target directory: `$CARGO_TARGET_DIR`, else `target/` of the checkout the
/// current directory is in, else `target/` of the current directory.
pub fn target_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("CARGO_TARGET_DIR") {
        return PathBuf::from(d);
    }
    match std::env::current_dir().ok().and_then(|d| checkout_above(&d)) {
        Some(root) => root.join("target"),
        None => PathBuf::from("target"),
    }
}

/// Where `build` writes the archives: `fmu/` of [`target_dir`].
pub fn fmu_dir() -> PathBuf {
    target_dir().join("fmu")
}

/// Where `build` writes the FMI 3.0 archives beside the 2.0 ones in `out_dir`: `out_dir`'s
/// sibling `fmu3/` (`target/fmu3/` for the default `target/fmu/`).
pub fn fmu3_dir_of(out_dir: &Path) -> PathBuf {
    out_dir.parent().map(|p| p.join("fmu3")).unwrap_or_else(|| PathBuf::from("fmu3"))
}

/// The FMU documentation page's template and the licence every archive carries, compiled
/// in (`fmu-template/documentation/`).
const DOC_TEMPLATE: &str = include_str!("../../fmu-template/documentation/index.html");
/// The FMI 3.0 archives' documentation page template.
const DOC_TEMPLATE3: &str = include_str!("../../fmu-template/documentation/index-fmi3.html");
const LICENCE: &[u8] = include_bytes!("../../fmu-template/documentation/LICENSE.txt");

/// Errors of the packager, each saying what to do.
#[derive(Debug)]
pub enum PackError {
    /// cargo could not be run or failed.
    Cargo(String),
    /// A file could not be read or written.
    Io(PathBuf, std::io::Error),
    /// A model's description is not valid.
    Description(String),
    /// The archive could not be written.
    Zip(String),
    /// A golden modelDescription differs from the generated one.
    GoldenDiffers(Vec<PathBuf>),
    /// A `--platforms` value is not understood.
    Platform(String),
    /// A cross toolchain is missing.
    Toolchain(String),
    /// A built binary is not what its platform needs.
    Binary(PathBuf, String),
    /// A checkout command (`what`) was run outside a csifoc checkout.
    NoCheckout {
        /// The command.
        what: &'static str,
        /// The folder the search started in (the current directory).
        from: PathBuf,
    },
}

impl std::fmt::Display for PackError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PackError::Cargo(m) => write!(f, "building the FMU binaries failed: {m}"),
            PackError::Io(p, e) => write!(f, "{}: {e}", p.display()),
            PackError::Description(m) => write!(f, "invalid model description: {m}"),
            PackError::Zip(m) => write!(f, "writing the FMU archive failed: {m}"),
            PackError::Platform(m) | PackError::Toolchain(m) => f.write_str(m),
            PackError::Binary(p, m) => write!(f, "{} {m}", p.display()),
            PackError::NoCheckout { what, from } => write!(
                f,
                "{what} needs a csifoc checkout (the sources, with the workspace Cargo.toml), and there is none in {} \
                 or a folder above it: run it inside a clone of the repository; to run a scenario anywhere, give \
                 FMUs built there with `--fmu-dir DIR` or CSIFOC_FMU_DIR=DIR",
                from.display()
            ),
            PackError::GoldenDiffers(p) => write!(
                f,
                "the checked-in modelDescription differs from the generated one for {}; review the interface change \
                 and run `cargo run --release -- model-descriptions` to update the golden files",
                p.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
            ),
        }
    }
}

impl std::error::Error for PackError {}

fn io<T>(path: &Path, r: std::io::Result<T>) -> Result<T, PackError> {
    r.map_err(|e| PackError::Io(path.to_path_buf(), e))
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn value_text(v: &VarDecl, x: Option<f64>) -> String {
    match (x, v.ty) {
        (None, _) => String::new(),
        (Some(x), VarType::Real) => real_text(x),
        (Some(x), VarType::Integer) => (x as i32).to_string(),
        (Some(x), VarType::Boolean) => (x != 0.0).to_string(),
    }
}

/// documentation/index.html from the template, the variable table and the platforms the
/// archive carries.
pub fn documentation(spec: &FmuSpec, template: &str, platforms: &[Platform]) -> String {
    documentation_of(spec, template, platforms, Fmi::V2)
}

/// [`documentation`] of the archive of FMI version `fmi` (the 3.0 page names the
/// instantiation token and the FMI 3.0 platform folders).
pub fn documentation_of(spec: &FmuSpec, template: &str, platforms: &[Platform], fmi: Fmi) -> String {
    let mut rows = String::from(
        "<table>\n<tr><th>name</th><th>vr</th><th>causality</th><th>variability</th><th>type</th><th>unit</th>\
         <th>start</th><th>min</th><th>max</th><th>description</th></tr>\n",
    );
    for (vr, v) in spec.table.iter().enumerate() {
        let unit = match (v.unit, v.display_unit) {
            (Some(u), Some(d)) => format!("{u} (display {d})"),
            (Some(u), None) => u.to_string(),
            _ => String::new(),
        };
        let _ = writeln!(
            rows,
            "<tr><td><code>{}</code></td><td>{vr}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>\
             <td>{}</td><td>{}</td></tr>",
            esc(v.name),
            v.causality.name(),
            v.variability.name(),
            v.ty.name(),
            esc(&unit),
            value_text(v, v.start),
            value_text(v, v.min),
            value_text(v, v.max),
            esc(v.description)
        );
    }
    rows.push_str("</table>");
    let de = spec.info.default_experiment;
    let cats: Vec<String> =
        LogCategory::ALL.iter().map(|c| format!("<code>{}</code> ({})", c.name(), esc(c.description()))).collect();
    template
        .replace("{{MODEL}}", spec.info.model_identifier)
        .replace("{{DESCRIPTION}}", &esc(spec.info.description))
        .replace("{{VERSION}}", spec.info.version)
        .replace("{{GUID}}", &if fmi == Fmi::V2 { (spec.guid)() } else { (spec.token)() })
        .replace("{{TOOL}}", GENERATION_TOOL)
        .replace(
            "{{EXPERIMENT}}",
            &format!("{} s to {} s, step {} s", de.start_time, de.stop_time, real_text(de.step_size)),
        )
        .replace("{{CATEGORIES}}", &cats.join(", "))
        .replace("{{NOTES}}", &(spec.info.notes_html)())
        .replace(
            "{{PLATFORMS}}",
            &platforms
                .iter()
                .map(|p| format!("<li>{}</li>", if fmi == Fmi::V2 { p.describe() } else { p.describe3() }))
                .collect::<Vec<_>>()
                .join("\n"),
        )
        .replace("{{VARIABLES}}", &rows)
}

/// resources/parameters.csv: the parameter defaults, for users who script their studies.
pub fn parameter_csv(spec: &FmuSpec) -> Result<String, PackError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut write = |rec: [&str; 7]| w.write_record(rec).map_err(|e| PackError::Zip(e.to_string()));
    write(["name", "valueReference", "type", "start", "unit", "min", "max"])?;
    for (vr, v) in spec.table.iter().enumerate().filter(|(_, v)| v.causality == csifoc_fmi2::Causality::Parameter) {
        write([
            v.name,
            &vr.to_string(),
            v.ty.name(),
            &value_text(v, v.start),
            v.unit.unwrap_or(""),
            &value_text(v, v.min),
            &value_text(v, v.max),
        ])?;
    }
    let bytes = w.into_inner().map_err(|e| PackError::Zip(e.to_string()))?;
    Ok(String::from_utf8(bytes).expect("csv of UTF-8 strings"))
}

/// One FMU archive holding the given binaries (each checked against its platform), as
/// bytes. Entries are sorted, timestamps fixed to 1980-01-01 and permissions fixed, so
/// identical inputs give byte-identical archives.
pub fn archive(spec: &FmuSpec, binaries: &[(Platform, PathBuf)]) -> Result<Vec<u8>, PackError> {
    archive_of(spec, binaries, Fmi::V2)
}

/// [`archive`] of FMI version `fmi`: the 3.0 archive has the 3.0 modelDescription and
/// documentation, its binaries in the 3.0 folders (`x86_64-linux`, `x86_64-windows`,
/// `aarch64-linux`, all in one archive), each checked to export exactly the FMI 3.0 functions.
pub fn archive_of(spec: &FmuSpec, binaries: &[(Platform, PathBuf)], fmi: Fmi) -> Result<Vec<u8>, PackError> {
    let md = spec.description_of(fmi).map_err(PackError::Description)?;
    let id = spec.info.model_identifier;
    let platforms: Vec<Platform> = binaries.iter().map(|(p, _)| *p).collect();
    let template = if fmi == Fmi::V2 { DOC_TEMPLATE } else { DOC_TEMPLATE3 };

    let mut entries: Vec<(String, Vec<u8>)> = vec![
        ("modelDescription.xml".into(), md.into_bytes()),
        ("documentation/index.html".into(), documentation_of(spec, template, &platforms, fmi).into_bytes()),
        ("documentation/LICENSE.txt".into(), LICENCE.to_vec()),
        ("resources/parameters.csv".into(), parameter_csv(spec)?.into_bytes()),
    ];
    for (platform, library) in binaries {
        let data = io(library, fs::read(library))?;
        let (checked, dir) = match fmi {
            Fmi::V2 => (binary::check(&data, platform.kind()), platform.fmi_dir()),
            Fmi::V3 => (binary::check3(&data, platform.kind()), platform.fmi3_dir()),
        };
        checked.map_err(|m| PackError::Binary(library.clone(), m))?;
        entries.push((format!("binaries/{dir}/{}", platform.archived_name(id)), data));
    }
    entries.sort_by(|a, b| a.0.cmp(&b.0));
    if let Some(dup) = entries.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(PackError::Platform(format!("two binaries for {} in one archive", dup[0].0)));
    }

    let mut zip = ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let zerr = |e: zip::result::ZipError| PackError::Zip(e.to_string());
    let opts = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .last_modified_time(DateTime::default())
        .unix_permissions(0o644);
    for (name, data) in &entries {
        zip.start_file(name.as_str(), opts).map_err(zerr)?;
        zip.write_all(data).map_err(|e| PackError::Zip(e.to_string()))?;
    }
    Ok(zip.finish().map_err(zerr)?.into_inner())
}

/// Write one FMU archive ([`archive`]) to `out`, through a temporary file renamed over it.
pub fn write_archive(spec: &FmuSpec, binaries: &[(Platform, PathBuf)], out: &Path) -> Result<(), PackError> {
    let bytes = archive(spec, binaries)?;
    write_file(out, &bytes)
}

fn write_file(out: &Path, bytes: &[u8]) -> Result<(), PackError> {
    if let Some(dir) = out.parent() {
        io(dir, fs::create_dir_all(dir))?;
    }
    let tmp = out.with_extension("fmu.tmp");
    io(&tmp, fs::write(&tmp, bytes))?;
    io(out, fs::rename(&tmp, out))
}

/// The archives one build writes, each with the platforms it carries: the platforms that
/// share the FMI folders go into `<out_dir>/<id>.fmu`, each separate one into
/// `<out_dir>/<folder>/<id>.fmu`.
pub fn archive_plan(out_dir: &Path, platforms: &[Platform]) -> Vec<(PathBuf, Vec<Platform>)> {
    let mut plan: Vec<(PathBuf, Vec<Platform>)> = Vec::new();
    for &p in platforms {
        let dir = match p.separate_folder() {
            Some(f) => out_dir.join(f),
            None => out_dir.to_path_buf(),
        };
        match plan.iter_mut().find(|(d, _)| *d == dir) {
            Some((_, ps)) => ps.push(p),
            None => plan.push((dir, vec![p])),
        }
    }
    plan
}

/// Build every FMU for the given platforms into `out_dir` (default `target/fmu/`) from the
/// checkout the current directory is in, writing every archive; returns the archive paths.
pub fn build(out_dir: &Path, platforms: &[Platform]) -> Result<Vec<PathBuf>, PackError> {
    let root = checkout("building the FMUs (`csifoc build`)")?;
    let specs = fmus();
    let packages: Vec<&str> = specs.iter().flat_map(|s| [s.package, s.package3]).collect();
    platform::cargo_build(&root, &packages, platforms)?;
    let mut written = Vec::new();
    for (dir, ps) in archive_plan(out_dir, platforms) {
        for s in &specs {
            let id = s.info.model_identifier;
            let out = dir.join(format!("{id}.fmu"));
            let binaries: Vec<(Platform, PathBuf)> = ps.iter().map(|&p| (p, p.built_library(id))).collect();
            write_archive(s, &binaries, &out)?;
            written.push(out);
        }
    }
    // FMI 3.0 names a folder for every platform: one archive per FMU holds them all
    let dir3 = fmu3_dir_of(out_dir);
    for s in &specs {
        let id = s.info.model_identifier;
        let out = dir3.join(format!("{id}.fmu"));
        let binaries: Vec<(Platform, PathBuf)> = platforms.iter().map(|&p| (p, p.built_library3(id))).collect();
        let bytes = archive_of(s, &binaries, Fmi::V3)?;
        write_file(&out, &bytes)?;
        written.push(out);
    }
    Ok(written)
}

/// Build every FMU for this machine only (plain cargo, no cross toolchain) into `out_dir`.
pub fn build_host(out_dir: &Path) -> Result<Vec<PathBuf>, PackError> {
    build(out_dir, &[Platform::Host])
}

/// Bring the archives in `out_dir` up to date, as `csifoc run` does in a checkout, for
/// the platforms each already holds: an archive of this machine only (or none yet) is
/// rebuilt for this machine; one that also holds win64 (`build --platforms all` or
/// `linux64,win64`) for linux64 and win64 again. Cargo (and cargo-zigbuild) decide what is
/// stale — a no-op when nothing changed — and an archive is rewritten only when its bytes
/// differ from what the packager makes of the built binaries (the build is deterministic).
/// Without the cross toolchain such an archive is rebuilt for this machine only, and
/// the message says so. Returns the archives rewritten.
pub fn update_host(out_dir: &Path) -> Result<Vec<PathBuf>, PackError> {
    let root = checkout("building the FMUs")?;
    let specs = fmus();
    let archive_of = |s: &FmuSpec| out_dir.join(format!("{}.fmu", s.info.model_identifier));
    if specs.iter().any(|s| !archive_of(s).is_file()) {
        eprintln!("building the FMUs into {} ...", out_dir.display());
    }
    // the platforms the archives hold now: cross-built when any holds win64
    let cross = specs.iter().any(|s| fs::read(archive_of(s)).is_ok_and(|b| archive_has(&b, "binaries/win64/")));
    let (mut platforms, mut zigbuild) = (vec![Platform::Host], None);
    if cross {
        let wanted = [Platform::Linux64, Platform::Win64];
        if let Ok(zb) = platform::check_toolchains(&root, &wanted) {
            (platforms, zigbuild) = (wanted.to_vec(), zb);
        } else {
            eprintln!(
                "{}: the archives hold win64 binaries but the cross toolchain is missing \
                 (tools/install-toolchains.sh); rebuilding them for this machine only",
                out_dir.display()
            );
        }
    }
    let packages: Vec<&str> = specs.iter().map(|s| s.package).collect();
    platform::cargo_build_with(&root, &packages, &platforms, zigbuild)?;
    let mut written = Vec::new();
    for s in &specs {
        let out = archive_of(s);
        let id = s.info.model_identifier;
        let binaries: Vec<(Platform, PathBuf)> = platforms.iter().map(|&p| (p, p.built_library(id))).collect();
        let bytes = archive(s, &binaries)?;
        if fs::read(&out).ok().as_deref() != Some(bytes.as_slice()) {
            write_file(&out, &bytes)?;
            written.push(out);
        }
    }
    Ok(written)
}

/// Whether the archive `bytes` has an entry whose name starts with `prefix`.
fn archive_has(bytes: &[u8], prefix: &str) -> bool {
    zip::ZipArchive::new(std::io::Cursor::new(bytes))
        .is_ok_and(|z| z.file_names().any(|n| n.is_ok_and(|n| n.starts_with(prefix))))
}

/// Path of a model's golden FMI 2.0 modelDescription in the checkout `root`.
pub fn golden_path(root: &Path, spec: &FmuSpec) -> PathBuf {
    golden_path_of(root, spec, Fmi::V2)
}

/// Path of a model's golden modelDescription of FMI version `fmi` in the checkout `root`
/// (`modelDescription/<id>.xml`, `modelDescription/fmi3/<id>.xml`).
pub fn golden_path_of(root: &Path, spec: &FmuSpec, fmi: Fmi) -> PathBuf {
    let dir = root.join("modelDescription");
    let dir = if fmi == Fmi::V2 { dir } else { dir.join("fmi3") };
    dir.join(format!("{}.xml", spec.info.model_identifier))
}

/// Write the golden modelDescription files (FMI 2.0 and 3.0) of the checkout `root` (`update`), or check them
/// against the generated text (returns the ones that differ as an error).
pub fn golden_model_descriptions(root: &Path, update: bool) -> Result<Vec<PathBuf>, PackError> {
    let mut differ = Vec::new();
    let mut paths = Vec::new();
    for (s, fmi) in fmus().into_iter().flat_map(|s| Fmi::ALL.map(|f| (s, f))) {
        let md = s.description_of(fmi).map_err(PackError::Description)?;
        let path = golden_path_of(root, &s, fmi);
        if update {
            if let Some(d) = path.parent() {
                io(d, fs::create_dir_all(d))?;
            }
            io(&path, fs::write(&path, &md))?;
        } else if fs::read_to_string(&path).ok().as_deref() != Some(md.as_str()) {
            differ.push(path.clone());
        }
        paths.push(path);
    }
    if differ.is_empty() { Ok(paths) } else { Err(PackError::GoldenDiffers(differ)) }
}

#[cfg(test)]
mod tests {

    /// A zip of `(name, bytes)` entries.
    fn zip_of(entries: &[(&str, &[u8])]) -> Vec<u8> {
        let mut w = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
        for (name, bytes) in entries {
            w.start_file(*name, zip::write::SimpleFileOptions::default()).unwrap();
            std::io::Write::write_all(&mut w, bytes).unwrap();
        }
        w.finish().unwrap().into_inner()
    }

    #[test]
    fn an_archive_with_win64_binaries_is_told_from_a_host_one() {
        let host = zip_of(&[("modelDescription.xml", b"<fmi/>"), ("binaries/linux64/m.so", b"so")]);
        let all = zip_of(&[("binaries/linux64/m.so", b"so"), ("binaries/win64/m.dll", b"dll")]);
        assert!(archive_has(&all, "binaries/win64/") && !archive_has(&host, "binaries/win64/"));
        assert!(!archive_has(b"not a zip", "binaries/"));
    }
    use super::*;

    #[test]
    fn golden_model_descriptions_match_the_generated_ones() {
        if let Err(e) = golden_model_descriptions(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")), false) {
            panic!("{e}");
        }
    }

    #[test]
    fn documentation_lists_every_variable_of_the_table() {
        for s in fmus() {
            let html = documentation(&s, DOC_TEMPLATE, &Platform::ALL);
            assert!(!html.contains("{{"), "unfilled placeholder");
            for v in s.table {
                assert!(html.contains(&format!("<code>{}</code>", v.name)), "{} missing", v.name);
            }
        }
    }

    #[test]
    fn the_fmi3_documentation_says_fmi3_and_names_the_token_and_the_3_0_folders() {
        for s in fmus() {
            let html = documentation_of(&s, DOC_TEMPLATE3, &Platform::ALL, Fmi::V3);
            assert!(!html.contains("{{"), "unfilled placeholder");
            assert!(html.contains("— FMI 3.0 Co-Simulation FMU</title>"));
            assert!(html.contains(&(s.token)()) && !html.contains(&(s.guid)()));
            for dir in ["x86_64-linux", "x86_64-windows", "aarch64-linux"] {
                assert!(html.contains(&format!("<code>binaries/{dir}</code>")), "{dir} missing");
            }
            for v in s.table {
                assert!(html.contains(&format!("<code>{}</code>", v.name)), "{} missing", v.name);
            }
        }
    }

    #[test]
    fn the_fmi3_archives_go_beside_the_2_0_ones() {
        assert_eq!(fmu3_dir_of(Path::new("/x/target/fmu")), Path::new("/x/target/fmu3"));
    }
}
