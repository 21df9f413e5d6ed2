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
        "1448f670464af8dfa099e2dcf72e5a9729b68ff6fb00140fd1bb1e8fcb9b5f14",
    ),
    (
        "case2-dhmpc",
        "05029d94cc49923ee37cd219d053cdd44d3b72fde8995f39ff1c46c3a4cec929",
    ),
    (
        "case2-dhsmpc",
        "12cff9e6fbe40b93636b8fa51caed4770acbceb832d7b4cc94a5166d372224f5",
    ),
    (
        "case3-dhmpc",
        "80afda71c75417912cff432db6baa85d1ce7635dc973cbd0c0afa32f9da4b8e1",
    ),
    (
        "case3-dh-dhsmpc",
        "c0dcef2312534d34f41b83893178b59f8cb70d2aab984730ac15f7f3825adadf",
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
