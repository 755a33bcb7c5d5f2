//! Points in time as the API writes them: RFC 3339 strings in UTC with millisecond precision
//! (`2026-12-13T12:21:38.123Z`), the convention of Kubernetes, qdrant and meilisearch. Records written
//! before timestamps were strings held float Unix seconds; those still read.

use std::time::{Duration, SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A point in time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Timestamp(SystemTime);

impl Timestamp {
    /// Now.
    pub fn now() -> Self {
        Self(SystemTime::now())
    }

    /// The time `seconds` after the Unix epoch (negative or non-finite values give the epoch).
    pub fn from_unix_seconds(seconds: f64) -> Self {
        let offset = if seconds.is_finite() && seconds > 0.0 {
            Duration::from_secs_f64(seconds.min(1e11))
        } else {
            Duration::ZERO
        };
        Self(UNIX_EPOCH + offset)
    }

    /// Seconds since the Unix epoch.
    pub fn unix_seconds(self) -> f64 {
        self.0
            .duration_since(UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64())
    }

    /// The RFC 3339 text.
    pub fn rfc3339(self) -> String {
        humantime::format_rfc3339_millis(self.0).to_string()
    }
}

impl Serialize for Timestamp {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(&self.rfc3339())
    }
}

impl<'de> Deserialize<'de> for Timestamp {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Form {
            Text(String),
            UnixSeconds(f64),
        }
        match Form::deserialize(deserializer)? {
            Form::Text(text) => humantime::parse_rfc3339_weak(&text)
                .map(Timestamp)
                .map_err(|e| serde::de::Error::custom(format!("not an RFC 3339 time: {e}"))),
            Form::UnixSeconds(seconds) => Ok(Self::from_unix_seconds(seconds)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps_are_rfc3339_and_read_back_old_unix_seconds() {
        let t = Timestamp::from_unix_seconds(1_765_628_498.25);
        assert_eq!(serde_json::to_value(t).unwrap(), "2025-12-13T12:21:38.250Z");
        let back: Timestamp = serde_json::from_str("\"2025-12-13T12:21:38.250Z\"").unwrap();
        assert_eq!(back, t);
        let old: Timestamp = serde_json::from_str("1765628498.25").unwrap();
        assert_eq!(old, t);
        assert!(serde_json::from_str::<Timestamp>("\"yesterday\"").is_err());
    }
}
