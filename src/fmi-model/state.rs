//! The serialized FMU state format of both FMI layers (`fmi2SerializeFMUstate` /
//! `fmi2DeSerializeFMUstate`, `fmi3SerializeFMUState` / `fmi3DeserializeFMUState`).
//!
//! Layout, all integers little-endian:
//! `b"CSIFOCST"` | format version `u32` | GUID length `u16` | GUID bytes (FMI 3.0: the
//! instantiation token) |
//! payload length `u64` | payload (postcard of the instance snapshot) | SHA-256 of all
//! preceding bytes (32 bytes).
//!
//! Owns: encoding and the checks that refuse truncated, corrupt, foreign or newer bytes.
//! Must not know any model: the payload is whatever the snapshot serializes to.

use serde::Serialize;
use serde::de::DeserializeOwned;
use sha2::{Digest, Sha256};

/// Leading bytes of every serialized state.
pub const MAGIC: &[u8; 8] = b"CSIFOCST";
/// Version of the layout above; bump it when the layout or any snapshot changes shape.
pub const FORMAT_VERSION: u32 = 3;
const DIGEST_LEN: usize = 32;

/// Encode a snapshot for the FMU with this GUID.
pub fn encode<S: Serialize>(guid: &str, snapshot: &S) -> Result<Vec<u8>, String> {
    let payload = postcard::to_stdvec(snapshot).map_err(|e| format!("the state could not be encoded: {e}"))?;
    let guid_len = u16::try_from(guid.len()).map_err(|_| "GUID longer than 65535 bytes".to_string())?;
    let mut out = Vec::with_capacity(MAGIC.len() + 4 + 2 + guid.len() + 8 + payload.len() + DIGEST_LEN);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&guid_len.to_le_bytes());
    out.extend_from_slice(guid.as_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&payload);
    let digest = Sha256::digest(&out);
    out.extend_from_slice(&digest);
    Ok(out)
}

/// Decode bytes made by [`encode`] for the FMU with this GUID, refusing anything else
/// with a message that says what is wrong.
pub fn decode<S: DeserializeOwned>(guid: &str, bytes: &[u8]) -> Result<S, String> {
    let mut r = Reader { bytes, at: 0 };
    if r.take(MAGIC.len())? != MAGIC {
        return Err("the bytes are not a serialized FMU state of a csifoc FMU (wrong leading bytes)".into());
    }
    let version = u32::from_le_bytes(r.take(4)?.try_into().expect("4 bytes"));
    let guid_len = u16::from_le_bytes(r.take(2)?.try_into().expect("2 bytes")) as usize;
    let stored_guid = r.take(guid_len)?;
    let payload_len = u64::from_le_bytes(r.take(8)?.try_into().expect("8 bytes"));
    let payload_len = usize::try_from(payload_len).map_err(|_| "the serialized state is corrupt".to_string())?;
    let payload = r.take(payload_len)?;
    let body_len = r.at;
    let digest = r.take(DIGEST_LEN)?;
    if r.at != bytes.len() {
        return Err(format!(
            "the serialized state has {} bytes but its header describes {}; it is corrupt",
            bytes.len(),
            r.at
        ));
    }
    if Sha256::digest(&bytes[..body_len]).as_slice() != digest {
        return Err("the serialized state is corrupt (checksum mismatch)".into());
    }
    if version != FORMAT_VERSION {
        return Err(format!(
            "the serialized state has format version {version}; this FMU reads version {FORMAT_VERSION}"
        ));
    }
    if stored_guid != guid.as_bytes() {
        return Err(format!(
            "the serialized state belongs to another FMU (GUID {}), not to this one ({guid})",
            String::from_utf8_lossy(stored_guid)
        ));
    }
    let (value, rest) = postcard::take_from_bytes(payload)
        .map_err(|e| format!("the serialized state does not decode ({e}); it is corrupt"))?;
    if !rest.is_empty() {
        return Err(format!("the serialized state has {} bytes after its end; it is corrupt", rest.len()));
    }
    Ok(value)
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len()).ok_or_else(|| {
            format!("the serialized state is truncated ({} bytes) or not a state of this FMU", self.bytes.len())
        })?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GUID: &str = "{00000000-0000-0000-0000-000000000001}";

    #[test]
    fn round_trip_returns_the_same_value() {
        let bytes = encode(GUID, &(1.5f64, vec![1u8, 2, 3])).unwrap();
        let back: (f64, Vec<u8>) = decode(GUID, &bytes).unwrap();
        assert_eq!(back, (1.5, vec![1, 2, 3]));
    }

    #[test]
    fn truncated_corrupt_foreign_and_newer_bytes_are_refused() {
        let bytes = encode(GUID, &42u64).unwrap();
        for n in 0..bytes.len() {
            assert!(decode::<u64>(GUID, &bytes[..n]).is_err(), "truncated to {n}");
        }
        for i in 0..bytes.len() {
            let mut b = bytes.clone();
            b[i] ^= 0x40;
            assert!(decode::<u64>(GUID, &b).is_err(), "flipped byte {i}");
        }
        let e = decode::<u64>("{other}", &bytes).unwrap_err();
        assert!(e.contains("another FMU"), "{e}");
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(decode::<u64>(GUID, &longer).is_err());
        // a well-formed state of a newer format version
        let mut newer = bytes[..bytes.len() - DIGEST_LEN].to_vec();
        newer[8..12].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
        let d = Sha256::digest(&newer);
        newer.extend_from_slice(&d);
        assert!(decode::<u64>(GUID, &newer).unwrap_err().contains("format version"));
    }
}
