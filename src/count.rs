//! A count a request may ask for: a whole number in `1..=1000` (episodes of an evaluation, items on a
//! page, clauses listed, a compact policy's rule and condition limits), checked in one place.

/// The largest count a request may ask for.
pub const MAX_COUNT: u64 = 1000;

/// A whole number in `1..=`[`MAX_COUNT`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Count(u16);

/// A count out of range, naming what it counts.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{field} must be in 1..={MAX_COUNT}, got {got}")]
pub struct CountError {
    /// What the count is of (a field or flag name).
    pub field: String,
    /// The value given.
    pub got: u64,
}

impl Count {
    /// `n` as the count of `field`, if it is in range.
    pub fn parse(field: &str, n: u64) -> Result<Self, CountError> {
        if (1..=MAX_COUNT).contains(&n) {
            Ok(Self(n as u16))
        } else {
            Err(CountError {
                field: field.to_string(),
                got: n,
            })
        }
    }

    /// The count.
    pub fn get(self) -> usize {
        usize::from(self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_run_from_one_to_a_thousand() {
        assert_eq!(Count::parse("n", 1).unwrap().get(), 1);
        assert_eq!(Count::parse("n", 1000).unwrap().get(), 1000);
        for bad in [0, 1001, u64::MAX] {
            let e = Count::parse("limit", bad).unwrap_err();
            assert_eq!(
                e.to_string(),
                format!("limit must be in 1..=1000, got {bad}")
            );
        }
    }
}
