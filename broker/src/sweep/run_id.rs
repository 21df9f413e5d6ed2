//! Canonical run ids (sweeps.md section 1).
//!
//! A run is named by what it computes, not by where it sits in a sweep: the first 16 hex
//! digits of the SHA-256 of its resolved config with every default filled in (keys
//! sorted, floats in shortest round-trip form: `serde_json`'s), a drive cycle by the
//! SHA-256 of its content, plus the program's version. The same run has the same id in
//! every sweep and on every host running the same version, so results merge and resume
//! by id. The version is the package version without the build commit: a new commit that
//! does not change the program's version keeps a half-done sweep resumable.

use sha2::{Digest, Sha256};

use platoon_shared::config::ScenarioConfig;

/// `bytes` as lowercase hex.
fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The canonical JSON text of a run of `config` (seed and duration included).
pub fn canonical_form(config: &ScenarioConfig) -> String {
    let mut value = serde_json::to_value(config).unwrap_or(serde_json::Value::Null);
    if let Some(leader) = value.get_mut("leader").and_then(|l| l.as_object_mut()) {
        if let Some(text) = leader.remove("profile_csv_text") {
            let content = text.as_str().unwrap_or_default();
            let digest = hex(&Sha256::digest(content.as_bytes()));
            leader.insert(
                "profile_csv_sha256".into(),
                serde_json::Value::String(digest),
            );
        }
    }
    let canonical = serde_json::json!({
        "config": value,
        "version": env!("CARGO_PKG_VERSION"),
    });
    canonical.to_string()
}

/// The run id of a run of `config`: 16 hex digits.
pub fn run_id(config: &ScenarioConfig) -> String {
    let digest = Sha256::digest(canonical_form(config).as_bytes());
    hex(&digest)[..16].to_string()
}
