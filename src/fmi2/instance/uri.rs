//! `fmuResourceLocation`: a percent-encoded `file:` URI to a local path.
//!
//! Owns: the URI decoding. Must not touch: the instance.

use std::path::PathBuf;

use percent_encoding::percent_decode_str;

/// Decode a `file:` URI (`file:///abs/path`, `file://localhost/abs/path`, `file:/abs/path`)
/// with percent-encoding into a path.
pub fn decode_file_uri(uri: &str) -> Result<PathBuf, String> {
    let Some(rest) = uri.strip_prefix("file:") else {
        return Err("is not a file: URI (expected file:///absolute/path)".into());
    };
    let path = if let Some(after) = rest.strip_prefix("//") {
        // authority: empty or localhost
        let (host, path) = after.split_at(after.find('/').unwrap_or(after.len()));
        if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
            return Err(format!("names host \"{host}\"; only local file: URIs are supported"));
        }
        path
    } else {
        rest
    };
    if !path.starts_with('/') {
        return Err("is not an absolute file: URI (expected file:///absolute/path)".into());
    }
    let decoded =
        percent_decode_str(path).decode_utf8().map_err(|_| "is not valid UTF-8 after percent-decoding".to_string())?;
    Ok(PathBuf::from(local_path(&decoded, cfg!(windows))))
}

/// The URI path as a local path: on Windows `/C:/dir` (RFC 8089, as Dymola, Simulink and
/// fmpy write it) is the drive path `C:/dir`.
fn local_path(path: &str, windows: bool) -> &str {
    let b = path.as_bytes();
    if windows && b.len() >= 3 && b[0] == b'/' && b[1].is_ascii_alphabetic() && b[2] == b':' {
        &path[1..]
    } else {
        path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_uris_decode_with_percent_escapes_and_localhost() {
        assert_eq!(decode_file_uri("file:///tmp/a%20b/res").unwrap(), PathBuf::from("/tmp/a b/res"));
        assert_eq!(decode_file_uri("file://localhost/tmp/x").unwrap(), PathBuf::from("/tmp/x"));
        assert_eq!(decode_file_uri("file:/tmp/x").unwrap(), PathBuf::from("/tmp/x"));
        assert!(decode_file_uri("http://host/x").is_err());
        assert!(decode_file_uri("file://server/share").is_err());
        assert!(decode_file_uri("file:relative").is_err());
        assert_eq!(local_path("/C:/Users/a b/res", true), "C:/Users/a b/res");
        assert_eq!(local_path("/C:/Users/x", false), "/C:/Users/x");
        assert_eq!(local_path("/tmp/x", true), "/tmp/x");
    }
}
