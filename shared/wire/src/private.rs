//! Keeping every file of a run private to the user who runs it.
//!
//! iceoryx2 has no permission setting in its config, and it accepts a root folder that
//! already exists without looking at who owns it. Its files are private on their own
//! (shared memory 0600, static configs 0400, sockets 0600, folders 0750) with one
//! exception: the node-management segment `/dev/shm/<prefix>…global_mgmt` is created
//! 0666 on purpose, so that every user's nodes can share it. The project therefore
//! isolates each user instead:
//!
//! - a per-user prefix and root folder ([`names::iox_prefix`], [`names::iox_root`]), so
//!   two users' runs never open one file;
//! - the root folder is created 0700 before iceoryx2 sees it, and refused when it is a
//!   symbolic link, not a folder, owned by another user, or open to group or others
//!   (a folder pre-created in `/tmp` by someone else);
//! - the management segment of the user's prefix is refused when another user owns it
//!   and made 0600 once the first node has created it.
//!
//! What remains is in `docs/reliability.md` (threat model).

use std::fs;
use std::io;
use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};

use crate::iox::IoxError;
use crate::names;

/// The effective user id of this process.
pub fn euid() -> u32 {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

fn refuse(path: &Path, detail: impl Into<String>) -> IoxError {
    IoxError {
        what: format!("{}", path.display()),
        detail: detail.into(),
    }
}

/// Makes this user's root folder private (creating it 0700) and checks the management
/// segment; every process calls it before it creates a node, and the launcher before it
/// starts any process (so a refused folder is one error, not one per process).
pub fn prepare() -> Result<(), IoxError> {
    ensure_private_root(Path::new(&names::iox_root()))?;
    check_management_segment()
}

/// Creates the root folder `root` mode 0700 if it does not exist, then checks it is a
/// real folder of this user that no one else may enter.
pub fn ensure_private_root(root: &Path) -> Result<(), IoxError> {
    match fs::DirBuilder::new().mode(0o700).create(root) {
        Ok(()) => {}
        Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {}
        Err(e) => return Err(refuse(root, format!("cannot create the folder: {e}"))),
    }
    let meta = fs::symlink_metadata(root)
        .map_err(|e| refuse(root, format!("cannot inspect the folder: {e}")))?;
    check_private(root, &meta, true)
}

/// `Err` unless `meta` (of `path`) belongs to this user, is not a symbolic link, is a
/// folder when `folder`, and gives group and others no access.
fn check_private(path: &Path, meta: &fs::Metadata, folder: bool) -> Result<(), IoxError> {
    let me = euid();
    if meta.file_type().is_symlink() {
        return Err(refuse(path, "is a symbolic link: refusing to use it"));
    }
    if folder && !meta.is_dir() {
        return Err(refuse(path, "is not a folder: refusing to use it"));
    }
    if meta.uid() != me {
        return Err(refuse(
            path,
            format!(
                "belongs to user {}, not to you (user {me}): refusing to use it",
                meta.uid()
            ),
        ));
    }
    if folder && meta.mode() & 0o077 != 0 {
        return Err(refuse(
            path,
            format!(
                "is open to other users (mode {:o}): refusing to use it; `chmod 700` it",
                meta.mode() & 0o777
            ),
        ));
    }
    Ok(())
}

/// The management segments of `prefix` in `/dev/shm` (iceoryx2 names one per prefix).
fn management_segments(prefix: &str) -> Vec<PathBuf> {
    let Ok(entries) = fs::read_dir("/dev/shm") else {
        return Vec::new();
    };
    entries
        .flatten()
        .filter(|e| {
            let name = e.file_name();
            let name = name.to_string_lossy();
            name.starts_with(prefix) && name.ends_with(".global_mgmt")
        })
        .map(|e| e.path())
        .collect()
}

/// Before a node is created: refuses a management segment of this user's prefix that
/// another user owns (planted to watch or disturb this user's runs).
pub fn check_management_segment() -> Result<(), IoxError> {
    for path in management_segments(&names::iox_prefix()) {
        if let Ok(meta) = fs::symlink_metadata(&path) {
            check_private(&path, &meta, false)?;
        }
    }
    Ok(())
}

/// After a node is created: makes this user's management segment 0600 (iceoryx2
/// creates it 0666). Only its owner can, so a failure is left to the check above.
pub fn restrict_management_segment() {
    for path in management_segments(&names::iox_prefix()) {
        let Ok(meta) = fs::symlink_metadata(&path) else {
            continue;
        };
        if meta.uid() == euid() && meta.mode() & 0o077 != 0 {
            let _ = fs::set_permissions(&path, fs::Permissions::from_mode(0o600));
        }
    }
}

/// Removes the node-details folders of this user's root that no node owns, older than
/// `min_age`; returns how many.
///
/// iceoryx2 writes a node's details (`nodes/<id>/`) before its monitoring token
/// (`nodes/<prefix><id>.node_monitor`) and finds dead nodes by their tokens, so a process
/// killed between the two leaves a folder no cleanup ever sees. `min_age` keeps a node
/// that is being created right now (the two writes are microseconds apart) out of reach.
pub fn remove_orphaned_node_details(min_age: std::time::Duration) -> usize {
    let nodes = Path::new(&names::iox_root()).join("nodes");
    let Ok(entries) = fs::read_dir(&nodes) else {
        return 0;
    };
    let names: Vec<String> = entries
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .collect();
    let token_of = |id: &str| format!("{}{id}.node_monitor", names::iox_prefix());
    let mut removed = 0;
    for id in names
        .iter()
        .filter(|n| n.bytes().all(|b| b.is_ascii_digit()))
    {
        if names.contains(&token_of(id)) {
            continue;
        }
        let folder = nodes.join(id);
        let old_enough = fs::symlink_metadata(&folder)
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|age| age >= min_age);
        if old_enough && is_own_folder(&folder) && fs::remove_dir_all(&folder).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// A real folder (not a link) of this user.
fn is_own_folder(path: &Path) -> bool {
    fs::symlink_metadata(path).is_ok_and(|m| m.is_dir() && m.uid() == euid())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_new_root_is_created_private_and_an_open_one_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("root");
        ensure_private_root(&root).unwrap();
        let mode = fs::metadata(&root).unwrap().mode() & 0o777;
        assert_eq!(mode, 0o700);
        // Idempotent on its own folder.
        ensure_private_root(&root).unwrap();

        fs::set_permissions(&root, fs::Permissions::from_mode(0o777)).unwrap();
        let err = ensure_private_root(&root).unwrap_err();
        assert!(
            err.detail.contains("open to other users (mode 777)"),
            "{err}"
        );

        let link = dir.path().join("link");
        std::os::unix::fs::symlink(&root, &link).unwrap();
        let err = ensure_private_root(&link).unwrap_err();
        assert!(err.detail.contains("symbolic link"), "{err}");

        let file = dir.path().join("file");
        fs::write(&file, b"").unwrap();
        let err = ensure_private_root(&file).unwrap_err();
        assert!(err.detail.contains("not a folder"), "{err}");
    }

    #[test]
    fn a_root_of_another_user_is_refused() {
        // Root can hand a folder to another user; anyone else has /tmp-like folders of
        // root's to try: "/" itself belongs to root.
        if euid() == 0 {
            let dir = tempfile::tempdir().unwrap();
            let root = dir.path().join("theirs");
            fs::DirBuilder::new().mode(0o700).create(&root).unwrap();
            std::os::unix::fs::chown(&root, Some(65534), Some(65534)).unwrap();
            let err = ensure_private_root(&root).unwrap_err();
            assert!(err.detail.contains("belongs to user 65534"), "{err}");
        } else {
            let err = ensure_private_root(Path::new("/")).unwrap_err();
            assert!(err.detail.contains("belongs to user 0"), "{err}");
        }
    }

    #[test]
    fn orphaned_node_details_are_removed_and_owned_ones_kept() {
        // The real root of this user: a folder with a token is kept, one without is
        // removed once old enough, a fresh one is kept.
        prepare().unwrap();
        let nodes = Path::new(&names::iox_root()).join("nodes");
        fs::create_dir_all(&nodes).unwrap();
        let orphan = nodes.join("900000000000000000000000000000001");
        let owned = nodes.join("900000000000000000000000000000002");
        for dir in [&orphan, &owned] {
            fs::create_dir_all(dir).unwrap();
            fs::write(dir.join("x.details"), b"").unwrap();
        }
        let token = nodes.join(format!(
            "{}900000000000000000000000000000002.node_monitor",
            names::iox_prefix()
        ));
        fs::write(&token, b"").unwrap();
        assert_eq!(
            remove_orphaned_node_details(std::time::Duration::from_secs(3600)),
            0
        );
        assert!(orphan.exists(), "too young to be taken for an orphan");
        remove_orphaned_node_details(std::time::Duration::ZERO);
        assert!(!orphan.exists());
        assert!(owned.exists());
        fs::remove_dir_all(&owned).unwrap();
        fs::remove_file(&token).unwrap();
    }
}
