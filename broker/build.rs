//! Records the commit the program is built from (`PLATOON_BUILD_COMMIT`), for the
//! `version` of run summaries: a result line says which code produced it. Outside a git
//! checkout (a source tarball) the commit is `unknown`.

use std::process::Command;

fn main() {
    let commit = Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".to_string());
    println!("cargo:rustc-env=PLATOON_BUILD_COMMIT={commit}");
    // A new commit moves HEAD (or the branch it names): build again then.
    let git_dir = Command::new("git")
        .args(["rev-parse", "--git-dir"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string());
    if let Some(dir) = git_dir {
        println!("cargo:rerun-if-changed={dir}/HEAD");
        if let Ok(head) = std::fs::read_to_string(format!("{dir}/HEAD")) {
            if let Some(reference) = head.strip_prefix("ref: ") {
                // A loose ref, or the packed ones once git has packed it (a path that
                // does not exist would make cargo run this script on every build).
                let loose = format!("{dir}/{}", reference.trim());
                let watched = if std::path::Path::new(&loose).exists() {
                    loose
                } else {
                    format!("{dir}/packed-refs")
                };
                println!("cargo:rerun-if-changed={watched}");
            }
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
}
