//! Compact serde form for numeric arrays: their little-endian bytes, as raw bytes in binary formats
//! (the stored checkpoints) and as one base64 string in text formats (export files, JSON).
//!
//! A 2000-clause bank holds tens of thousands of u64 words and a replay memory hundreds of thousands of
//! floats; as JSON numbers they would be several times larger and far slower to parse. Use with
//! `#[serde(with = "crate::tm::packed")]` on a `Vec` of u64, u32, f32 or f64.

use base64::Engine;
use base64::engine::general_purpose::STANDARD;
use serde::{Deserializer, Serializer};

/// A fixed-size number with a little-endian byte form.
pub trait Packable: Copy {
    /// Bytes per value.
    const SIZE: usize;
    /// Appends the value's little-endian bytes.
    fn put(self, out: &mut Vec<u8>);
    /// Reads a value from exactly `SIZE` bytes.
    fn get(bytes: &[u8]) -> Self;
}

macro_rules! packable {
    ($($t:ty),*) => {$(
        impl Packable for $t {
            const SIZE: usize = std::mem::size_of::<$t>();
            fn put(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
            fn get(bytes: &[u8]) -> Self {
                <$t>::from_le_bytes(bytes.try_into().expect("exactly SIZE bytes"))
            }
        }
    )*};
}
packable!(u64, u32, f32, f64);

/// Serializes `values` as their little-endian bytes (base64 of them in a human-readable format).
pub fn serialize<T: Packable, S: Serializer>(
    values: &[T],
    serializer: S,
) -> Result<S::Ok, S::Error> {
    let mut bytes = Vec::with_capacity(values.len() * T::SIZE);
    values.iter().for_each(|v| v.put(&mut bytes));
    if serializer.is_human_readable() {
        serializer.serialize_str(&STANDARD.encode(bytes))
    } else {
        serializer.serialize_bytes(&bytes)
    }
}

/// The bytes of a packed array: raw, or base64 text.
struct PackedBytes;

impl serde::de::Visitor<'_> for PackedBytes {
    type Value = Vec<u8>;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a packed array (bytes, or a base64 string)")
    }
    fn visit_str<E: serde::de::Error>(self, text: &str) -> Result<Vec<u8>, E> {
        STANDARD
            .decode(text.as_bytes())
            .map_err(|e| E::custom(format!("invalid base64 array: {e}")))
    }
    fn visit_bytes<E: serde::de::Error>(self, bytes: &[u8]) -> Result<Vec<u8>, E> {
        Ok(bytes.to_vec())
    }
    fn visit_byte_buf<E: serde::de::Error>(self, bytes: Vec<u8>) -> Result<Vec<u8>, E> {
        Ok(bytes)
    }
}

/// Parses what [`serialize`] wrote; a malformed array is an error, never a panic.
pub fn deserialize<'de, T: Packable, D: Deserializer<'de>>(
    deserializer: D,
) -> Result<Vec<T>, D::Error> {
    let bytes = if deserializer.is_human_readable() {
        deserializer.deserialize_str(PackedBytes)?
    } else {
        deserializer.deserialize_byte_buf(PackedBytes)?
    };
    if bytes.len() % T::SIZE != 0 {
        return Err(serde::de::Error::custom(format!(
            "array length is not a multiple of {} bytes",
            T::SIZE
        )));
    }
    Ok(bytes.chunks_exact(T::SIZE).map(T::get).collect())
}
