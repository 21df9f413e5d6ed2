//! Another local user can neither read, write nor create anything a live run uses.
//!
//! What a run uses: iceoryx2's shared memory in /dev/shm (the user's prefix) and the
//! user's root folder in /tmp (static service configs, node files, sockets). Their modes
//! are checked for any user; when the tests run as root, a shell dropped to `nobody`
//! with `setpriv` also tries to read, append to, create, remove and rename them. The run
//! log is the run's output, created with the user's umask like any file a tool writes:
//! another user must not be able to change it.

mod common;

use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use common::{config, eventually, launch, one_platoon_at_a_time};
use platoon_wire::names::{iox_prefix, iox_root};
use platoon_wire::private::euid;

/// This user's files in /dev/shm of the default domain (iceoryx2 puts shared memory
/// there, named by prefix and a 40-digit hash; another domain's prefix adds its name).
fn shm_files() -> Vec<PathBuf> {
    let prefix = iox_prefix();
    let ours = |name: &str| {
        name.strip_prefix(&prefix).is_some_and(|rest| {
            rest.len() > 40
                && rest.as_bytes()[..40].iter().all(u8::is_ascii_hexdigit)
                && rest.as_bytes()[40] == b'_'
        })
    };
    std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .filter(|e| ours(&e.file_name().to_string_lossy()))
        .map(|e| e.path())
        .collect()
}

/// What `nobody` manages to do to the run, one line per success (none expected).
fn probe_as_nobody(root: &str, files: &[PathBuf], log: &Path) -> Option<String> {
    let setpriv = ["/usr/bin/setpriv", "/bin/setpriv"]
        .into_iter()
        .find(|p| Path::new(p).exists())?;
    let mut script = format!(
        "ls {root} >/dev/null 2>&1 && echo listed {root}\n\
         touch {root}intruder 2>/dev/null && echo created {root}intruder\n\
         mkdir {root}services/x 2>/dev/null && echo created {root}services/x\n"
    );
    for f in files {
        let f = f.display();
        script.push_str(&format!(
            "cat '{f}' >/dev/null 2>&1 && echo read {f}\n\
             (: >> '{f}') 2>/dev/null && echo wrote {f}\n\
             rm -f '{f}' 2>/dev/null; [ -e '{f}' ] || echo removed {f}\n\
             mv '{f}' '{f}.moved' 2>/dev/null && echo renamed {f}\n"
        ));
    }
    let log = log.display();
    script.push_str(&format!(
        "(: >> '{log}') 2>/dev/null && echo wrote {log}\nexit 0\n"
    ));
    let out = Command::new(setpriv)
        .args([
            "--reuid=65534",
            "--regid=65534",
            "--clear-groups",
            "sh",
            "-c",
        ])
        .arg(&script)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(String::from_utf8_lossy(&out.stdout).into_owned())
}

#[test]
fn another_user_can_neither_read_write_nor_create_what_a_run_uses() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    // Open the folder: only the log's own mode may protect it.
    std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o755)).unwrap();
    let log = dir.path().join("private.log");
    let launched = launch(
        &config("case1-dhmpc"),
        &log,
        &["--realtime", "--duration", "4"],
    );
    let run_id = launched.run_id.clone();
    assert!(eventually(Duration::from_secs(10), || {
        !common::files_with(&run_id).is_empty() && log.exists()
    }));
    std::thread::sleep(Duration::from_millis(300));

    let root = iox_root();
    let meta = std::fs::symlink_metadata(&root).unwrap();
    assert!(meta.is_dir() && !meta.file_type().is_symlink());
    assert_eq!((meta.uid(), meta.mode() & 0o777), (euid(), 0o700), "{root}");
    let files = shm_files();
    assert!(files.len() > 10, "the live run's shared memory: {files:?}");
    for f in &files {
        let meta = std::fs::metadata(f).unwrap();
        assert_eq!(meta.uid(), euid(), "{}", f.display());
        assert_eq!(
            meta.mode() & 0o077,
            0,
            "{} is {:o}",
            f.display(),
            meta.mode()
        );
    }

    if euid() == 0 {
        match probe_as_nobody(&root, &files, &log) {
            Some(done) => assert!(done.is_empty(), "nobody managed to:\n{done}"),
            None => eprintln!("no setpriv on this machine: the unprivileged probe is skipped"),
        }
    } else {
        eprintln!("not root: the unprivileged probe is skipped (modes were checked)");
    }
    let (code, summary) = launched.finish();
    assert_eq!(code, 0, "the probe did not disturb the run: {summary}");
    assert_eq!(summary["deadline_misses"], 0, "{summary}");
}
