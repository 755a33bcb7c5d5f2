//! Compact serde form for numeric arrays: little-endian bytes in one base64 string.
//!
//! A 2000-clause bank holds tens of thousands of u64 words and a replay memory hundreds of thousands of
//! floats; as JSON numbers they would be several times larger and far slower to parse than as one
//! base64 string. Use with `#[serde(with = "crate::tm::packed")]` on a `Vec` of u64, u32, f32 or f64.

use base64::Engine;
use base64::engine::general_purpose::STANDARD;
use serde::{Deserialize, Deserializer, Serializer};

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

/// Serializes `values` as base64 of their little-endian bytes.
pub fn serialize<T: Packable, S: Serializer>(
    values: &[T],
    serializer: S,
) -> Result<S::Ok, S::Error> {
    let mut bytes = Vec::with_capacity(values.len() * T::SIZE);
    values.iter().for_each(|v| v.put(&mut bytes));
    serializer.serialize_str(&STANDARD.encode(bytes))
}

/// Parses what [`serialize`] wrote; a malformed string is an error, never a panic.
pub fn deserialize<'de, T: Packable, D: Deserializer<'de>>(
    deserializer: D,
) -> Result<Vec<T>, D::Error> {
    let text = <std::borrow::Cow<'de, str>>::deserialize(deserializer)?;
    let bytes = STANDARD
        .decode(text.as_bytes())
        .map_err(|e| serde::de::Error::custom(format!("invalid base64 array: {e}")))?;
    if bytes.len() % T::SIZE != 0 {
        return Err(serde::de::Error::custom(format!(
            "array length is not a multiple of {} bytes",
            T::SIZE
        )));
    }
    Ok(bytes.chunks_exact(T::SIZE).map(T::get).collect())
}
