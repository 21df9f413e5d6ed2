//! Fixed-length number arrays that reject extra entries.
//!
//! `toml` fills a `[f64; N]` from the first N entries of a longer array and silently
//! drops the rest, so `q_follower = [1, 4, 1, 9]` would load as `[1, 4, 1]`. Config
//! arrays are deserialised through a `Vec` instead and must have exactly N entries.

use serde::de::{Deserialize, Deserializer, Error};

/// Deserialises exactly `N` numbers (use with `#[serde(deserialize_with = ...)]`).
pub fn exactly<'de, D, const N: usize>(deserializer: D) -> Result<[f64; N], D::Error>
where
    D: Deserializer<'de>,
{
    let values = Vec::<f64>::deserialize(deserializer)?;
    let len = values.len();
    values.try_into().map_err(|_| {
        let expected = format!("an array of exactly {N} numbers");
        D::Error::invalid_length(len, &expected.as_str())
    })
}
