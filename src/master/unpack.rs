//! Unpacking an FMU archive that came from someone else, as untrusted input: every entry
//! name must stay inside the destination (no `..`, no absolute or drive paths, no
//! backslashes), no symbolic links, and bounded sizes (entries, each entry, the total, the
//! modelDescription), so a crafted archive gives a clear error and never writes outside
//! the master's temporary folder or exhausts memory or disk.
//!
//! Owns: [`unpack`] and its [`Limits`]. Must not interpret the contents (that is `fmu.rs`).

use std::fs;
use std::io::{Read, Write};
use std::path::{Component, Path, PathBuf};

/// The bounds an archive must keep.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// Entries in the archive.
    pub entries: usize,
    /// Unpacked bytes of one entry.
    pub entry_bytes: u64,
    /// Unpacked bytes of all entries together.
    pub total_bytes: u64,
    /// Unpacked bytes of modelDescription.xml.
    pub description_bytes: u64,
}

impl Limits {
    /// Generous for any real FMU (binaries of a few hundred MB, large resources), tight
    /// enough that a bomb fails quickly.
    pub const DEFAULT: Limits =
        Limits { entries: 10_000, entry_bytes: 1 << 30, total_bytes: 4 << 30, description_bytes: 64 << 20 };
}

/// Check an entry name and turn it into a path below the destination.
fn safe_relative(name: &str) -> Result<PathBuf, String> {
    if name.is_empty() || name.contains('\\') || name.contains('\0') {
        return Err(format!("entry \"{}\" has an empty name, a backslash or a NUL byte", name.escape_default()));
    }
    let path = Path::new(name);
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::Normal(p) => {
                let s = p.to_string_lossy();
                // a Windows drive or alternate data stream ("C:", "x:y")
                if s.contains(':') {
                    return Err(format!("entry \"{name}\" names a drive or stream (\":\")"));
                }
                out.push(p);
            }
            Component::CurDir => {}
            Component::ParentDir => return Err(format!("entry \"{name}\" climbs out of the archive (\"..\")")),
            Component::RootDir | Component::Prefix(_) => {
                return Err(format!("entry \"{name}\" is an absolute path"));
            }
        }
    }
    if out.as_os_str().is_empty() {
        return Err(format!("entry \"{name}\" names no file"));
    }
    Ok(out)
}

/// Unpack `archive` into `dest` within `limits`; returns the bytes written.
pub fn unpack<R: Read + std::io::Seek>(
    zip: &mut zip::ZipArchive<R>,
    dest: &Path,
    limits: Limits,
) -> Result<u64, String> {
    if zip.len() > limits.entries {
        return Err(format!(
            "the archive has {} entries, more than the {} this master accepts",
            zip.len(),
            limits.entries
        ));
    }
    let mut total = 0u64;
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).map_err(|e| format!("entry {i} cannot be read: {e}"))?;
        let name = String::from_utf8_lossy(entry.name_raw()).into_owned();
        let rel = safe_relative(&name)?;
        if entry.is_symlink() {
            return Err(format!("entry \"{name}\" is a symbolic link; FMU archives hold plain files only"));
        }
        let target = dest.join(&rel);
        if entry.is_dir() {
            fs::create_dir_all(&target).map_err(|e| format!("cannot create {}: {e}", target.display()))?;
            continue;
        }
        let cap = if name == "modelDescription.xml" { limits.description_bytes } else { limits.entry_bytes };
        if entry.size() > cap {
            return Err(format!("entry \"{name}\" unpacks to {} bytes, more than the limit of {cap}", entry.size()));
        }
        if let Some(dir) = target.parent() {
            fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        }
        let mut out = fs::File::create_new(&target)
            .map_err(|e| format!("entry \"{name}\" cannot be written (a duplicate name?): {e}"))?;
        // The sizes in the archive are claims: count what actually comes out.
        let budget = cap.min(limits.total_bytes - total) + 1;
        let mut buf = [0u8; 64 * 1024];
        let mut taken = (&mut entry).take(budget);
        let mut written = 0u64;
        loop {
            let n = taken.read(&mut buf).map_err(|e| format!("entry \"{name}\" is corrupt: {e}"))?;
            if n == 0 {
                break;
            }
            written += n as u64;
            if written > cap {
                return Err(format!("entry \"{name}\" unpacks to more than the limit of {cap} bytes"));
            }
            if total + written > limits.total_bytes {
                return Err(format!("the archive unpacks to more than the limit of {} bytes", limits.total_bytes));
            }
            out.write_all(&buf[..n]).map_err(|e| format!("cannot write {}: {e}", target.display()))?;
        }
        total += written;
    }
    Ok(total)
}

/// Check a modelDescription's text before it is parsed: no DOCTYPE (so no entity
/// definitions to expand) and elements nested at most `max_depth` deep.
pub fn check_xml_shape(text: &str, max_depth: usize) -> Result<(), String> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(text);
    let mut depth = 0usize;
    loop {
        match reader.read_event().map_err(|e| format!("malformed XML: {e}"))? {
            Event::DocType(_) => {
                return Err("has a DOCTYPE; FMI modelDescriptions have none (entities are refused)".into());
            }
            Event::Start(_) => {
                depth += 1;
                if depth > max_depth {
                    return Err(format!("nests elements deeper than {max_depth} levels"));
                }
            }
            Event::End(_) => depth = depth.saturating_sub(1),
            Event::Eof => return Ok(()),
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entry_names_that_leave_the_folder_are_refused() {
        for bad in ["../x", "a/../../x", "/etc/passwd", "C:/x", "a\\..\\x", "", "x:stream"] {
            assert!(safe_relative(bad).is_err(), "{bad:?} accepted");
        }
        assert_eq!(safe_relative("binaries/linux64/a.so").unwrap(), PathBuf::from("binaries/linux64/a.so"));
        assert_eq!(safe_relative("./a").unwrap(), PathBuf::from("a"));
    }

    #[test]
    fn doctype_and_deep_nesting_are_refused() {
        let entity = r#"<?xml version="1.0"?><!DOCTYPE x [<!ENTITY a "aaaa">]><x>&a;</x>"#;
        assert!(check_xml_shape(entity, 64).unwrap_err().contains("DOCTYPE"));
        let deep = "<a>".repeat(100) + &"</a>".repeat(100);
        assert!(check_xml_shape(&deep, 64).unwrap_err().contains("deeper"));
        assert!(check_xml_shape("<a><b/></a>", 64).is_ok());
    }
}
