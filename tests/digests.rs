//! The trajectory digests of the six paper configs, pinned.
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
