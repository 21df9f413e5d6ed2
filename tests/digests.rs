//! The trajectory digests of the six paper configs and the scenario configs, pinned.
//!
//! Determinism is a contract: the same config and seed give the same digest. A change
//! that moves one of these must say why (in its commit and in CHANGELOG.md) and update
//! it here; nothing else may move them.

mod common;

const PINNED: [(&str, &str); 6] = [
    (
        "case1-dhmpc",
        "de60765668cd1c412052ec307a8a8a8bc7ca985e08bf11f480e92b541224fd37",
    ),
    (
        "case1-dhsmpc",
        "98b4347ee9e32c29fe67ca176361a48f9ea007083c0661d65ed67cfaae987cef",
    ),
    (
        "case2-dhmpc",
        "05029d94cc49923ee37cd219d053cdd44d3b72fde8995f39ff1c46c3a4cec929",
    ),
    (
        "case2-dhsmpc",
        "597564cb680bddf4d60376b486ae4bf5f8f7b042295fa76f4de5b6b70c42cda3",
    ),
    (
        "case3-dhmpc",
        "80afda71c75417912cff432db6baa85d1ce7635dc973cbd0c0afa32f9da4b8e1",
    ),
    (
        "case3-dh-dhsmpc",
        "fa8760a508a1187696e7e2d48c7ee7791a7cc4dface5314e5986752f927cc55f",
    ),
];

#[test]
fn the_paper_configs_keep_their_digests() {
    let dir = tempfile::tempdir().unwrap();
    let mut moved = Vec::new();
    for (name, want) in PINNED {
        let summary = common::sim(
            &common::config(name),
            &dir.path().join(format!("{name}.log")),
            &[],
        );
        let got = summary["trajectory_digest"].as_str().unwrap_or_default();
        assert_eq!(summary["ticks"], 600, "{name}");
        if got != want {
            moved.push(format!("{name}: {got} (pinned {want})"));
        }
    }
    assert!(moved.is_empty(), "digests moved:\n{}", moved.join("\n"));
}

/// The scenario configs' digests (seed 1), pinned when the safety shield and the
/// consistent prediction were added: both are off by default, and the build before them
/// gave these same digests.
const SCENARIOS: [(&str, &str); 7] = [
    (
        "bursty",
        "76ac0412bdc239b7f77cee176fcaa3f43266446999e64523250a897f39e6fff4",
    ),
    (
        "delayed",
        "873c3994c33334d50d2e469319c5c91eb93cd195bbbfcae84c14902a156003fa",
    ),
    (
        "mismatch",
        "d4b77d22d9c74def645f2230cdcb59010919d4b6c19216f71587737753dce25f",
    ),
    (
        "no-v2x",
        "f363ea6f02e57ab08fb7177b7ff535a0941d7761e44c9d02b5cc2d9814a36f0c",
    ),
    (
        "noisy-radar",
        "7b91d6be70be9bf2edd4144a64f42f8127c08cd8561a4e9ef4f29fd05ea91309",
    ),
    (
        "stop-and-go",
        "a8452470a0934f71bf3a5a7da8e6a64afb85d1cae170806fedd8b8af85db848d",
    ),
    (
        "truck",
        "6813b5f2350e6f0c9fd699b3965376f14c6f95689530461ed20131de665a57f6",
    ),
];

#[test]
fn the_scenario_configs_keep_their_digests() {
    let dir = tempfile::tempdir().unwrap();
    let mut moved = Vec::new();
    for (name, want) in SCENARIOS {
        let config = format!(
            "{}/configs/scenarios/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let summary = common::sim(&config, &dir.path().join(format!("{name}.log")), &[]);
        let got = summary["trajectory_digest"].as_str().unwrap_or_default();
        if got != want {
            moved.push(format!("{name}: {got} (pinned {want})"));
        }
    }
    assert!(moved.is_empty(), "digests moved:\n{}", moved.join("\n"));
}
