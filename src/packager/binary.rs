//! Checks on a built FMU binary (ELF or PE), read from the file itself: its format and machine, that it
//! exports exactly the FMI 2.0 (or 3.0) Co-Simulation functions, and for Linux the newest
//! glibc symbol version it needs.
//!
//! Owns: reading ELF and PE files with the `object` crate. Must not load or run the binary.

use object::read::elf::{ElfFile64, FileHeader};
use object::{Endianness, FileKind, Object};

use super::platform::BinaryKind;

/// The 34 functions an FMI 2.0 Co-Simulation binary exports (the common and Co-Simulation
/// functions of the standard, sorted; none of Model Exchange).
pub const FMI2_CS_EXPORTS: [&str; 34] = [
    "fmi2CancelStep",
    "fmi2DeSerializeFMUstate",
    "fmi2DoStep",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2FreeFMUstate",
    "fmi2FreeInstance",
    "fmi2GetBoolean",
    "fmi2GetBooleanStatus",
    "fmi2GetDirectionalDerivative",
    "fmi2GetFMUstate",
    "fmi2GetInteger",
    "fmi2GetIntegerStatus",
    "fmi2GetReal",
    "fmi2GetRealOutputDerivatives",
    "fmi2GetRealStatus",
    "fmi2GetStatus",
    "fmi2GetString",
    "fmi2GetStringStatus",
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2Instantiate",
    "fmi2Reset",
    "fmi2SerializeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SetBoolean",
    "fmi2SetDebugLogging",
    "fmi2SetFMUstate",
    "fmi2SetInteger",
    "fmi2SetReal",
    "fmi2SetRealInputDerivatives",
    "fmi2SetString",
    "fmi2SetupExperiment",
    "fmi2Terminate",
];

/// What was read from a binary.
#[derive(Debug, Clone, PartialEq)]
pub struct BinaryFacts {
    /// File format and machine, e.g. `ELF x86_64`, `PE x86_64`.
    pub format: String,
    /// Exported function names, sorted.
    pub exports: Vec<String>,
    /// The newest `GLIBC_x.y` version the binary needs (ELF only).
    pub newest_glibc: Option<(u32, u32)>,
    /// The DLLs (PE) or shared objects (ELF) it needs.
    pub needs: Vec<String>,
}

/// Read the facts of a binary.
pub fn inspect(data: &[u8]) -> Result<BinaryFacts, String> {
    let kind = FileKind::parse(data).map_err(|e| format!("not an object file ({e})"))?;
    match kind {
        FileKind::Elf64 => elf(data),
        FileKind::Pe64 => pe(data),
        other => Err(format!("unexpected object file kind {other:?}")),
    }
}

fn sorted(mut v: Vec<String>) -> Vec<String> {
    v.sort();
    v.dedup();
    v
}

/// The names of an export or import iterator, or what went wrong reading them.
fn names<T>(
    what: &str,
    items: object::Result<impl Iterator<Item = object::Result<T>>>,
    name: impl Fn(&T) -> String,
) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    for item in items.map_err(|e| format!("bad {what}: {e}"))? {
        out.push(name(&item.map_err(|e| format!("bad {what}: {e}"))?));
    }
    Ok(out)
}

/// An export's name (`#N` for one exported by ordinal only).
fn export_name(e: &object::Export<'_>) -> String {
    match e.name() {
        object::NameOrOrdinal::Name(n) => String::from_utf8_lossy(n).into_owned(),
        object::NameOrOrdinal::Ordinal(o) => format!("#{o}"),
    }
}

fn machine_name(a: object::Architecture) -> String {
    match a {
        object::Architecture::X86_64 => "x86_64".into(),
        object::Architecture::Aarch64 => "aarch64".into(),
        other => format!("{other:?}"),
    }
}

fn elf(data: &[u8]) -> Result<BinaryFacts, String> {
    let file = ElfFile64::<Endianness>::parse(data).map_err(|e| format!("bad ELF file: {e}"))?;
    let exports = names("ELF dynamic symbols", file.exports(), export_name)?;
    let endian = file.endian();
    let sections = file.elf_header().sections(endian, data).map_err(|e| format!("bad ELF sections: {e}"))?;
    let mut newest: Option<(u32, u32)> = None;
    if let Some((mut needs, link)) =
        sections.gnu_verneed(endian, data).map_err(|e| format!("bad .gnu.version_r: {e}"))?
    {
        let strings = sections.strings(endian, data, link).map_err(|e| format!("bad version strings: {e}"))?;
        while let Some((_, mut aux)) = needs.next().map_err(|e| format!("bad .gnu.version_r: {e}"))? {
            while let Some(a) = aux.next().map_err(|e| format!("bad .gnu.version_r: {e}"))? {
                let name = a.name(endian, strings).map_err(|e| format!("bad version name: {e}"))?;
                if let Some(v) = std::str::from_utf8(name).ok().and_then(|n| n.strip_prefix("GLIBC_")) {
                    let mut parts = v.split('.').map(|p| p.parse::<u32>().unwrap_or(0));
                    let ver = (parts.next().unwrap_or(0), parts.next().unwrap_or(0));
                    newest = newest.max(Some(ver));
                }
            }
        }
    }
    let needs = names("ELF imports", file.imports(), |i| String::from_utf8_lossy(i.library()).into_owned())?
        .into_iter()
        .filter(|l| !l.is_empty())
        .collect();
    Ok(BinaryFacts {
        format: format!("ELF {}", machine_name(file.architecture())),
        exports: sorted(exports),
        newest_glibc: newest,
        needs: sorted(needs),
    })
}

fn pe(data: &[u8]) -> Result<BinaryFacts, String> {
    let file = object::read::pe::PeFile64::parse(data).map_err(|e| format!("bad PE file: {e}"))?;
    let exports = names("PE export table", file.exports(), export_name)?;
    let needs =
        names("PE import table", file.imports(), |i| String::from_utf8_lossy(i.library()).to_ascii_lowercase())?;
    Ok(BinaryFacts {
        format: format!("PE {}", machine_name(file.architecture())),
        exports: sorted(exports),
        newest_glibc: None,
        needs: sorted(needs),
    })
}

/// Check a binary against what its platform needs: the right format and machine, exactly
/// the FMI 2.0 Co-Simulation exports, and the glibc floor.
pub fn check(data: &[u8], kind: BinaryKind) -> Result<BinaryFacts, String> {
    check_exports(data, kind, &FMI2_CS_EXPORTS, "FMI 2.0 Co-Simulation")
}

/// [`check`] for an FMI 3.0 binary: exactly the functions of fmi3Functions.h
/// ([`csifoc_fmi3::abi::FMI3_EXPORTS`]), which FMI 3.0 requires of every FMU.
pub fn check3(data: &[u8], kind: BinaryKind) -> Result<BinaryFacts, String> {
    check_exports(data, kind, &csifoc_fmi3::abi::FMI3_EXPORTS, "FMI 3.0 (fmi3Functions.h)")
}

fn check_exports(data: &[u8], kind: BinaryKind, exports: &[&str], what: &str) -> Result<BinaryFacts, String> {
    let facts = inspect(data)?;
    let want_format = match kind {
        BinaryKind::Elf { machine, .. } => format!("ELF {machine}"),
        BinaryKind::Pe => "PE x86_64".into(),
    };
    if facts.format != want_format {
        return Err(format!("is {} where {want_format} was expected", facts.format));
    }
    let want: Vec<String> = exports.iter().map(|s| s.to_string()).collect();
    if facts.exports != want {
        let missing: Vec<&String> = want.iter().filter(|w| !facts.exports.contains(w)).collect();
        let extra: Vec<&String> = facts.exports.iter().filter(|e| !want.contains(e)).collect();
        return Err(format!(
            "exports {} functions, not the {} of {what} (missing {missing:?}, extra {extra:?})",
            facts.exports.len(),
            want.len()
        ));
    }
    if let BinaryKind::Elf { glibc_floor: Some(floor), .. } = kind
        && let Some(v) = facts.newest_glibc.filter(|v| *v > floor)
    {
        return Err(format!(
            "needs GLIBC_{}.{}, newer than the floor {}.{}: it was not linked against the old glibc",
            v.0, v.1, floor.0, floor.1
        ));
    }
    Ok(facts)
}
