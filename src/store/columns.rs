//! A stored row's JSON columns: values written as JSON text, and read back with errors that name the
//! column and whose row it is.

use serde::de::DeserializeOwned;

use super::StoreError;

/// A value as its JSON column holds it.
pub(super) fn json(value: &impl serde::Serialize) -> String {
    serde_json::to_string(value).expect("stored values serialize")
}

/// The JSON columns of one stored row, read with errors that name the column and the row's owner.
pub(super) struct Columns {
    pub(super) owner: String,
}

impl Columns {
    pub(super) fn corrupt(&self, what: &'static str, e: &dyn std::fmt::Display) -> StoreError {
        StoreError::Corrupt {
            what,
            owner: self.owner.clone(),
            message: e.to_string(),
        }
    }

    /// A JSON column.
    pub(super) fn json<T: DeserializeOwned>(
        &self,
        what: &'static str,
        text: &str,
    ) -> Result<T, StoreError> {
        serde_json::from_str(text).map_err(|e| self.corrupt(what, &e))
    }

    /// A nullable JSON column.
    pub(super) fn optional<T: DeserializeOwned>(
        &self,
        what: &'static str,
        text: Option<String>,
    ) -> Result<Option<T>, StoreError> {
        text.map(|t| self.json(what, &t)).transpose()
    }

    /// A column holding an enumeration's name.
    pub(super) fn name<T: DeserializeOwned>(
        &self,
        what: &'static str,
        name: String,
    ) -> Result<T, StoreError> {
        serde_json::from_value(serde_json::Value::String(name)).map_err(|e| self.corrupt(what, &e))
    }
}
