//! Compact serde form for word arrays: little-endian bytes in one base64 string.
//!
//! A 2000-clause bank holds tens of thousands of u64 words; as JSON numbers they would be about three
//! times larger and far slower to parse than as one base64 string.

use base64::Engine;
use base64::engine::general_purpose::STANDARD;
use serde::{Deserialize, Deserializer, Serializer};

/// Serializes `words` as base64 of their little-endian bytes.
pub fn serialize<S: Serializer>(words: &[u64], serializer: S) -> Result<S::Ok, S::Error> {
    let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
    serializer.serialize_str(&STANDARD.encode(bytes))
}

/// Parses what [`serialize`] wrote; a malformed string is an error, never a panic.
pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Vec<u64>, D::Error> {
    let text = <std::borrow::Cow<'de, str>>::deserialize(deserializer)?;
    let bytes = STANDARD
        .decode(text.as_bytes())
        .map_err(|e| serde::de::Error::custom(format!("invalid base64 word array: {e}")))?;
    if bytes.len() % 8 != 0 {
        return Err(serde::de::Error::custom(
            "word array length is not a multiple of 8 bytes",
        ));
    }
    Ok(bytes
        .chunks_exact(8)
        .map(|c| u64::from_le_bytes(c.try_into().expect("chunks of 8")))
        .collect())
}
