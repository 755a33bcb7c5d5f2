//! Key secrets: made from the operating system's randomness, handed out once as `<key id>.<secret>`,
//! kept only as a SHA-256 digest, and compared in constant time.
//!
//! Why a plain SHA-256 and not a password hash such as argon2: a secret here is 32 random bytes
//! (256 bits), not a word a person chose, so there is no dictionary to try and no brute force that a
//! slow hash would slow further; a slow hash would instead cost every request tens of
//! milliseconds. Why no server-side HMAC key: it would have to live beside the database, so whoever
//! reads one reads both.

use rand::TryRngCore;
use sha2::{Digest, Sha256};
use subtle::ConstantTimeEq;

/// Random bytes in a secret.
const SECRET_BYTES: usize = 32;

/// A secret's stored form: its SHA-256 digest.
#[derive(Clone, PartialEq, Eq)]
pub struct SecretHash([u8; 32]);

impl std::fmt::Debug for SecretHash {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("SecretHash(..)")
    }
}

impl SecretHash {
    /// The digest of `secret`.
    pub fn of(secret: &str) -> Self {
        Self(Sha256::digest(secret.as_bytes()).into())
    }

    /// Whether `secret` has this digest, in time that does not depend on where they differ.
    pub fn verifies(&self, secret: &str) -> bool {
        Self::of(secret).0.ct_eq(&self.0).into()
    }

    /// The digest in hex, as stored.
    pub fn to_hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }

    /// A digest read back from its hex form.
    pub fn from_hex(hex: &str) -> Option<Self> {
        if hex.len() != 64 {
            return None;
        }
        let mut bytes = [0u8; 32];
        for (i, byte) in bytes.iter_mut().enumerate() {
            *byte = u8::from_str_radix(hex.get(2 * i..2 * i + 2)?, 16).ok()?;
        }
        Some(Self(bytes))
    }
}

/// A fresh secret: 32 bytes from the operating system, in hex.
pub fn generate() -> Result<String, String> {
    let mut bytes = [0u8; SECRET_BYTES];
    rand::rngs::OsRng
        .try_fill_bytes(&mut bytes)
        .map_err(|e| format!("the operating system gave no randomness: {e}"))?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// The token a client sends for key `id` with `secret`.
pub fn token(id: &str, secret: &str) -> String {
    format!("{id}.{secret}")
}

/// A token's key id and secret, if it has the shape of a key's token.
pub fn split_token(token: &str) -> Option<(&str, &str)> {
    token.split_once('.')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_secret_verifies_against_its_digest_only() {
        let secret = generate().unwrap();
        assert_eq!(secret.len(), 2 * SECRET_BYTES);
        let hash = SecretHash::of(&secret);
        assert!(hash.verifies(&secret));
        assert!(!hash.verifies(&generate().unwrap()));
        assert_eq!(SecretHash::from_hex(&hash.to_hex()), Some(hash.clone()));
        assert!(!hash.to_hex().contains(&secret));
        assert_eq!(SecretHash::from_hex("zz"), None);
    }

    #[test]
    fn tokens_split_into_id_and_secret() {
        assert_eq!(split_token(&token("k-1", "abc")), Some(("k-1", "abc")));
        assert_eq!(split_token("no-dot"), None);
    }
}
