//! The private iceoryx2 root directory of a deployment: where iceoryx2 keeps
//! its node and service files instead of the shared `/tmp/iceoryx2/`.
//!
//! In a directory that only the deployment's user can write, no other user
//! can create a service before the executive (and so squat on its name), nor
//! plant or remove node files; iceoryx2 creates its shared-memory objects
//! readable and writable by their owner only, so other users cannot map them
//! either.
//!
//! ```
//! let dir = std::env::temp_dir().join(format!("root-doc-{}", std::process::id()));
//! let path = tunnel_ipc::root::private_root(&dir).unwrap();
//! assert!(path.to_string().ends_with('/'));
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```

use crate::bus::BusError;
use iceoryx2::prelude::Path as IoxPath;
use iceoryx2::prelude::SemanticString;
use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};

/// Creates `dir` (mode 0750) if it is missing, checks that it is a directory
/// owned by this process's effective user with no write permission for group
/// or others, and returns it as iceoryx2's root path (with a trailing `/`).
pub fn private_root(dir: &std::path::Path) -> Result<IoxPath, BusError> {
    if !dir.exists() {
        std::fs::DirBuilder::new()
            .recursive(true)
            .mode(0o750)
            .create(dir)
            .map_err(|e| root_error(dir, format!("cannot create it: {e}")))?;
    }
    check_private(dir)?;
    let mut text = dir.display().to_string();
    if !text.ends_with('/') {
        text.push('/');
    }
    IoxPath::new(text.as_bytes())
        .map_err(|e| root_error(dir, format!("not a valid iceoryx2 path: {e:?}")))
}

fn root_error(dir: &std::path::Path, detail: String) -> BusError {
    BusError::Root {
        path: dir.display().to_string(),
        detail,
    }
}

/// Checks, without creating anything, that `dir` is a directory owned by this
/// process's effective user that neither group nor others can write: what
/// [`private_root`] demands of a root it did not make.
pub fn check_private(dir: &std::path::Path) -> Result<(), BusError> {
    let err = |detail: String| root_error(dir, detail);
    let meta = std::fs::metadata(dir).map_err(|e| err(format!("cannot read it: {e}")))?;
    if !meta.is_dir() {
        return Err(err("not a directory".into()));
    }
    // SAFETY: geteuid has no preconditions and cannot fail.
    let euid = unsafe { libc::geteuid() };
    if meta.uid() != euid {
        return Err(err(format!(
            "owned by uid {}, not by this process's uid {euid}",
            meta.uid()
        )));
    }
    let mode = meta.permissions().mode() & 0o7777;
    if mode & 0o022 != 0 {
        return Err(err(format!(
            "mode {mode:o} lets group or others write to it (use 0750 or 0700)"
        )));
    }
    Ok(())
}

/// The reason a node cannot be created under iceoryx2's root `root` when it is
/// the directory's permissions: an existing root this process can neither
/// write nor enter belongs to another user's bus, and iceoryx2 reports that
/// only as `InternalError`. `None` when the root is missing or usable.
pub fn unwritable(root: &str) -> Option<String> {
    let path = std::ffi::CString::new(root.trim_end_matches('/')).ok()?;
    // SAFETY: `path` is a NUL-terminated string that outlives both calls;
    // access and geteuid have no other preconditions.
    let (exists, usable, euid) = unsafe {
        (
            libc::access(path.as_ptr(), libc::F_OK) == 0,
            libc::access(path.as_ptr(), libc::W_OK | libc::X_OK) == 0,
            libc::geteuid(),
        )
    };
    (exists && !usable).then(|| {
        format!(
            "the iceoryx2 root {root} is not writable by this process's uid {euid}: \
             the bus belongs to the user that owns it (run as that user, docs/SECURITY.md)"
        )
    })
}

#[cfg(test)]
mod tests {
    use super::unwritable;

    #[test]
    fn a_missing_or_writable_root_has_no_permission_reason() {
        let dir = std::env::temp_dir().join(format!("root-unwritable-{}", std::process::id()));
        let text = dir.to_str().unwrap().to_string();
        assert_eq!(unwritable(&text), None);
        std::fs::create_dir_all(&dir).unwrap();
        assert_eq!(unwritable(&format!("{text}/")), None);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
