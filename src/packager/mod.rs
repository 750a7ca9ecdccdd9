//! The FMU packager: builds each model's cdylib for the requested platforms ([`platform`]),
//! checks every binary ([`binary`]) and writes deterministic `.fmu` archives
//! (modelDescription.xml, `binaries/<platform>/<id>.{so,dll,dylib}`, documentation generated
//! from the variable table, resources with the parameter defaults).
//!
//! Owns: the list of FMUs this project ships, archive layout, the golden modelDescription
//! files. Must not know model equations; it only reads each model's table and info.

pub mod binary;
pub mod platform;

use std::fmt::Write as _;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

use crate::fmi2::description::{GENERATION_TOOL, guid, model_description, real_text};
use crate::fmi2::{LogCategory, Model, ModelInfo, VarDecl, VarType};
use crate::models::controller::ControllerModel;
use crate::models::plant::PlantModel;
pub use platform::Platform;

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
}

fn spec<M: Model>(package: &'static str) -> FmuSpec {
    FmuSpec { package, info: M::info(), table: M::variables(), description: model_description::<M>, guid: guid::<M> }
}

/// Every FMU of the project.
pub fn fmus() -> Vec<FmuSpec> {
    vec![spec::<PlantModel>("csi-pmsm-plant-fmu"), spec::<ControllerModel>("csi-foc-controller-fmu")]
}

/// The repository root (where Cargo.toml is).
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The cargo target directory.
pub fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| repo_root().join("target"))
}

/// Where `build` writes the archives.
pub fn fmu_dir() -> PathBuf {
    target_dir().join("fmu")
}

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
        .replace("{{GUID}}", &(spec.guid)())
        .replace("{{TOOL}}", GENERATION_TOOL)
        .replace(
            "{{EXPERIMENT}}",
            &format!("{} s to {} s, step {} s", de.start_time, de.stop_time, real_text(de.step_size)),
        )
        .replace("{{CATEGORIES}}", &cats.join(", "))
        .replace("{{NOTES}}", &(spec.info.notes_html)())
        .replace(
            "{{PLATFORMS}}",
            &platforms.iter().map(|p| format!("<li>{}</li>", p.describe())).collect::<Vec<_>>().join("\n"),
        )
        .replace("{{VARIABLES}}", &rows)
}

/// resources/parameters.csv: the parameter defaults, for users who script their studies.
pub fn parameter_csv(spec: &FmuSpec) -> Result<String, PackError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut write = |rec: [&str; 7]| w.write_record(rec).map_err(|e| PackError::Zip(e.to_string()));
    write(["name", "valueReference", "type", "start", "unit", "min", "max"])?;
    for (vr, v) in spec.table.iter().enumerate().filter(|(_, v)| v.causality == crate::fmi2::Causality::Parameter) {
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

/// Write one FMU archive holding the given binaries (each checked against its platform).
/// Entries are sorted, timestamps fixed to 1980-01-01 and permissions fixed, so identical
/// inputs give byte-identical archives.
pub fn write_archive(spec: &FmuSpec, binaries: &[(Platform, PathBuf)], out: &Path) -> Result<(), PackError> {
    let root = repo_root().join("fmu-template");
    let template_path = root.join("documentation/index.html");
    let template = io(&template_path, fs::read_to_string(&template_path))?;
    let licence_path = root.join("documentation/LICENSE.txt");
    let licence = io(&licence_path, fs::read(&licence_path))?;
    let md = (spec.description)().map_err(PackError::Description)?;
    let id = spec.info.model_identifier;
    let platforms: Vec<Platform> = binaries.iter().map(|(p, _)| *p).collect();

    let mut entries: Vec<(String, Vec<u8>)> = vec![
        ("modelDescription.xml".into(), md.into_bytes()),
        ("documentation/index.html".into(), documentation(spec, &template, &platforms).into_bytes()),
        ("documentation/LICENSE.txt".into(), licence),
        ("resources/parameters.csv".into(), parameter_csv(spec)?.into_bytes()),
    ];
    for (platform, library) in binaries {
        let data = io(library, fs::read(library))?;
        binary::check(&data, platform.kind()).map_err(|m| PackError::Binary(library.clone(), m))?;
        entries.push((format!("binaries/{}/{}", platform.fmi_dir(), platform.archived_name(id)), data));
    }
    entries.sort_by(|a, b| a.0.cmp(&b.0));
    if let Some(dup) = entries.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(PackError::Platform(format!("two binaries for {} in one archive", dup[0].0)));
    }

    if let Some(dir) = out.parent() {
        io(dir, fs::create_dir_all(dir))?;
    }
    let tmp = out.with_extension("fmu.tmp");
    let file = io(&tmp, fs::File::create(&tmp))?;
    let mut zip = ZipWriter::new(file);
    let zerr = |e: zip::result::ZipError| PackError::Zip(e.to_string());
    let opts = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .last_modified_time(DateTime::default())
        .unix_permissions(0o644);
    for (name, data) in &entries {
        zip.start_file(name.as_str(), opts).map_err(zerr)?;
        io(&tmp, zip.write_all(data))?;
    }
    zip.finish().map_err(zerr)?;
    io(out, fs::rename(&tmp, out))?;
    Ok(())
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

/// Build every FMU for the given platforms into `out_dir` (default `target/fmu/`);
/// returns the archive paths.
pub fn build(out_dir: &Path, platforms: &[Platform]) -> Result<Vec<PathBuf>, PackError> {
    let specs = fmus();
    let packages: Vec<&str> = specs.iter().map(|s| s.package).collect();
    platform::cargo_build(&packages, platforms)?;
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
    Ok(written)
}

/// Build every FMU for this machine only (plain cargo, no cross toolchain) into `out_dir`.
pub fn build_host(out_dir: &Path) -> Result<Vec<PathBuf>, PackError> {
    build(out_dir, &[Platform::Host])
}

/// Path of a model's golden modelDescription.
pub fn golden_path(spec: &FmuSpec) -> PathBuf {
    repo_root().join("modelDescription").join(format!("{}.xml", spec.info.model_identifier))
}

/// Write the golden modelDescription files (`update`), or check them against the
/// generated text (returns the ones that differ as an error).
pub fn golden_model_descriptions(update: bool) -> Result<Vec<PathBuf>, PackError> {
    let mut differ = Vec::new();
    let mut paths = Vec::new();
    for s in fmus() {
        let md = (s.description)().map_err(PackError::Description)?;
        let path = golden_path(&s);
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
    use super::*;

    #[test]
    fn golden_model_descriptions_match_the_generated_ones() {
        if let Err(e) = golden_model_descriptions(false) {
            panic!("{e}");
        }
    }

    #[test]
    fn documentation_lists_every_variable_of_the_table() {
        let template = fs::read_to_string(repo_root().join("fmu-template/documentation/index.html")).unwrap();
        for s in fmus() {
            let html = documentation(&s, &template, &Platform::ALL);
            assert!(!html.contains("{{"), "unfilled placeholder");
            for v in s.table {
                assert!(html.contains(&format!("<code>{}</code>", v.name)), "{} missing", v.name);
            }
        }
    }
}
