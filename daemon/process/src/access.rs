//! Who may join a stack: the checks every bilbo process (and bilboctl) makes before it creates
//! its iceoryx2 node, and the permissions it tightens after.
//!
//! iceoryx2 0.10 has no access-rights management: only the user that created a domain's
//! resources can open them, because it creates its shared memory `0600`, its static files
//! `0400` and its directories `0750` — with one exception, the domain's `*.global_mgmt` segment
//! in `/dev/shm`, created `0666` (iceoryx2 #1810, `docs/shared-memory.md`), which any local
//! user could overwrite. So the stack's boundary is its Unix user, and this module makes that
//! explicit:
//!
//! - [`check_configured_user`]: with `access.user` set, a process running as anyone else
//!   refuses to start (a lab member who starts `bilbo-control` by hand would otherwise make a
//!   second, private stack, or a tool would fail with an opaque permission error).
//! - [`check_stack_owner`]: a domain already created by another user is refused with who owns
//!   it and what to do, before iceoryx2 fails with `InsufficientPermissions`.
//! - [`check_root_dir`]: an iceoryx2 root directory (`/tmp/iceoryx2`) owned by another
//!   non-root user, or writable by group or others, is refused — another user could have
//!   created it first to watch or tamper with the node and service files.
//! - [`restrict_domain_shm`]: after the node exists, every `/dev/shm/<prefix>*` file of the
//!   domain that this user owns loses its group and other permission bits (the `0666`
//!   management segment becomes `0600`).
//!
//! Group access is not possible with iceoryx2 0.10 (the segments are the creator's alone):
//! let a group command episodes through sudo (`%bilbo-operators ALL=(bilbo) NOPASSWD:
//! /usr/local/bin/bilboctl`), as the README describes.

use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};

/// Where iceoryx2 0.10 keeps node and service files unless `global.root-path` says otherwise.
pub const ICEORYX2_DEFAULT_ROOT: &str = "/tmp/iceoryx2";
/// Where the shared-memory segments live.
pub const SHM_DIR: &str = "/dev/shm";

/// Why this process may not join (or create) the stack.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AccessError {
    /// `access.user` names someone else.
    #[error(
        "access.user = {configured:?} (uid {configured_uid}), but this process runs as uid {uid} \
         ({name}); run it as that user, e.g. `sudo -u {configured} ...`"
    )]
    NotConfiguredUser {
        /// The configured user, as written.
        configured: String,
        /// Its uid.
        configured_uid: u32,
        /// Our effective uid.
        uid: u32,
        /// Our user's name (or the uid when unknown).
        name: String,
    },
    /// `access.user` names no user.
    #[error("access.user = {0:?}: no such user in /etc/passwd (give a numeric uid instead)")]
    UnknownUser(String),
    /// The domain was created by another user.
    #[error(
        "the bilbo stack in iceoryx2 domain {domain:?} belongs to uid {owner} ({owner_name}), \
         and this process runs as uid {uid} ({name}): iceoryx2 0.10 lets only the user who \
         created a stack open it; run as that user, e.g. `sudo -u {owner_name} ...` ({file})"
    )]
    ForeignStack {
        /// The domain prefix.
        domain: String,
        /// Its owner's uid.
        owner: u32,
        /// Its owner's name (or the uid).
        owner_name: String,
        /// Our effective uid.
        uid: u32,
        /// Our name (or the uid).
        name: String,
        /// The file that shows it.
        file: String,
    },
    /// The iceoryx2 root directory is not safe to use.
    #[error("iceoryx2 root directory {path}: {reason}")]
    UnsafeRootDir {
        /// The directory.
        path: String,
        /// What is wrong.
        reason: String,
    },
    /// A file's permissions could not be read or changed.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        reason: String,
    },
}

/// This process's effective uid.
pub fn effective_uid() -> u32 {
    #[allow(unsafe_code)]
    // SAFETY: geteuid(2) takes no arguments, cannot fail and touches no memory of ours.
    unsafe {
        libc::geteuid()
    }
}

/// The name of `uid` from `/etc/passwd`, or the uid as text (users from NSS services such as
/// LDAP are not looked up: only names and messages use this).
pub fn user_name(uid: u32) -> String {
    std::fs::read_to_string("/etc/passwd")
        .ok()
        .and_then(|passwd| {
            passwd.lines().find_map(|line| {
                let mut fields = line.split(':');
                let name = fields.next()?;
                let id: u32 = fields.nth(1)?.parse().ok()?;
                (id == uid).then(|| name.to_owned())
            })
        })
        .unwrap_or_else(|| uid.to_string())
}

/// The uid of `user`: a number, or a name in `/etc/passwd`.
fn resolve_user(user: &str) -> Result<u32, AccessError> {
    if let Ok(uid) = user.parse::<u32>() {
        return Ok(uid);
    }
    std::fs::read_to_string("/etc/passwd")
        .ok()
        .and_then(|passwd| {
            passwd.lines().find_map(|line| {
                let mut fields = line.split(':');
                (fields.next()? == user).then_some(())?;
                fields.nth(1)?.parse().ok()
            })
        })
        .ok_or_else(|| AccessError::UnknownUser(user.to_owned()))
}

/// With `configured` non-empty (`access.user`: a name or a uid), refuses unless this process
/// runs as that user.
pub fn check_configured_user(configured: &str) -> Result<(), AccessError> {
    if configured.is_empty() {
        return Ok(());
    }
    let configured_uid = resolve_user(configured)?;
    let uid = effective_uid();
    if uid == configured_uid {
        return Ok(());
    }
    Err(AccessError::NotConfiguredUser {
        configured: configured.to_owned(),
        configured_uid,
        uid,
        name: user_name(uid),
    })
}

/// The domain's files in `shm_dir` (`<prefix>*`).
fn domain_files(shm_dir: &Path, prefix: &str) -> Vec<PathBuf> {
    std::fs::read_dir(shm_dir)
        .map(|rd| {
            rd.flatten()
                .filter(|e| e.file_name().to_string_lossy().starts_with(prefix))
                .map(|e| e.path())
                .collect()
        })
        .unwrap_or_default()
}

/// Refuses when the domain `prefix` already has a management segment in `shm_dir` owned by
/// another user than `uid`. Root may join any stack (it can open the files anyway).
pub fn check_stack_owner(shm_dir: &Path, prefix: &str, uid: u32) -> Result<(), AccessError> {
    if uid == 0 {
        return Ok(());
    }
    for path in domain_files(shm_dir, prefix) {
        if !path.to_string_lossy().ends_with(".global_mgmt") {
            continue;
        }
        let Ok(meta) = std::fs::metadata(&path) else {
            continue; // gone since the listing: nothing to refuse
        };
        if meta.uid() != uid {
            return Err(AccessError::ForeignStack {
                domain: prefix.to_owned(),
                owner: meta.uid(),
                owner_name: user_name(meta.uid()),
                uid,
                name: user_name(uid),
                file: path.display().to_string(),
            });
        }
    }
    Ok(())
}

/// Refuses an existing iceoryx2 root directory that another non-root user owns, or that group
/// or others may write to. A missing one is fine: iceoryx2 creates it `0750` for us.
pub fn check_root_dir(root: &Path, uid: u32) -> Result<(), AccessError> {
    let meta = match std::fs::symlink_metadata(root) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => {
            return Err(AccessError::Io {
                path: root.display().to_string(),
                reason: e.to_string(),
            });
        }
    };
    let unsafe_dir = |reason: String| AccessError::UnsafeRootDir {
        path: root.display().to_string(),
        reason,
    };
    if meta.file_type().is_symlink() {
        return Err(unsafe_dir(
            "is a symbolic link (it could point anywhere)".into(),
        ));
    }
    if !meta.is_dir() {
        return Err(unsafe_dir("is not a directory".into()));
    }
    if meta.uid() != uid && meta.uid() != 0 {
        return Err(unsafe_dir(format!(
            "belongs to uid {} ({}), not to this user (uid {uid}) or root",
            meta.uid(),
            user_name(meta.uid())
        )));
    }
    let mode = meta.permissions().mode() & 0o7777;
    if mode & 0o022 != 0 {
        return Err(unsafe_dir(format!(
            "mode {mode:04o} lets group or others write to it; remove it or `chmod go-w` it"
        )));
    }
    Ok(())
}

/// Takes the group and other permission bits off every file of domain `prefix` in `shm_dir`
/// that `uid` owns; returns the files changed. A file that vanished meanwhile is skipped.
pub fn restrict_domain_shm(
    shm_dir: &Path,
    prefix: &str,
    uid: u32,
) -> Result<Vec<PathBuf>, AccessError> {
    let mut changed = Vec::new();
    for path in domain_files(shm_dir, prefix) {
        let Ok(meta) = std::fs::metadata(&path) else {
            continue;
        };
        let mode = meta.permissions().mode() & 0o7777;
        if meta.uid() != uid || mode & 0o077 == 0 {
            continue;
        }
        match std::fs::set_permissions(&path, std::fs::Permissions::from_mode(mode & 0o700)) {
            Ok(()) => changed.push(path),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => {
                return Err(AccessError::Io {
                    path: path.display().to_string(),
                    reason: format!("cannot restrict its permissions: {e}"),
                });
            }
        }
    }
    Ok(changed)
}

/// The domain prefix iceoryx2 uses for `domain` (its default when `None`).
fn prefix_of(domain: Option<&str>) -> &str {
    domain.unwrap_or(bilbo_shm_types::domain::ICEORYX2_DEFAULT_PREFIX)
}

/// The checks before a node of `domain` is created: a safe root directory, and a domain that
/// is this user's (or new).
pub fn before_node(domain: Option<&str>) -> Result<(), AccessError> {
    let uid = effective_uid();
    check_root_dir(Path::new(ICEORYX2_DEFAULT_ROOT), uid)?;
    check_stack_owner(Path::new(SHM_DIR), prefix_of(domain), uid)
}

/// After a node of `domain` exists: the domain's shared-memory files are this user's alone.
pub fn after_node(domain: Option<&str>) -> Result<(), AccessError> {
    let changed = restrict_domain_shm(Path::new(SHM_DIR), prefix_of(domain), effective_uid())?;
    for path in changed {
        tracing::debug!("restricted {} to its owner", path.display());
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn file(dir: &Path, name: &str, mode: u32) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, b"x").unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(mode)).unwrap();
        p
    }

    fn mode(p: &Path) -> u32 {
        std::fs::metadata(p).unwrap().permissions().mode() & 0o7777
    }

    #[test]
    fn the_domains_files_lose_group_and_other_bits_and_no_one_elses_do() {
        let dir = tempfile::tempdir().unwrap();
        let mgmt = file(dir.path(), "dom_x_abc_node.0_10_0.global_mgmt", 0o666);
        let data = file(dir.path(), "dom_x_123.data", 0o600);
        let other = file(dir.path(), "other_abc.global_mgmt", 0o666);
        let uid = effective_uid();
        let changed = restrict_domain_shm(dir.path(), "dom_x_", uid).unwrap();
        assert_eq!(changed, vec![mgmt.clone()]);
        assert_eq!(mode(&mgmt), 0o600);
        assert_eq!(mode(&data), 0o600);
        assert_eq!(mode(&other), 0o666, "another domain is left alone");
        // Nothing left to change.
        assert!(
            restrict_domain_shm(dir.path(), "dom_x_", uid)
                .unwrap()
                .is_empty()
        );
        // Files of another owner are not ours to change.
        assert!(
            restrict_domain_shm(dir.path(), "other_", uid.wrapping_add(1))
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn a_stack_of_another_user_is_refused_with_its_owner() {
        let dir = tempfile::tempdir().unwrap();
        file(dir.path(), "dom_y_abc_node.0_10_0.global_mgmt", 0o600);
        let owner = effective_uid();
        assert!(check_stack_owner(dir.path(), "dom_y_", owner).is_ok());
        assert!(check_stack_owner(dir.path(), "dom_z_", owner + 1).is_ok());
        let e = check_stack_owner(dir.path(), "dom_y_", owner + 1).unwrap_err();
        let text = e.to_string();
        assert!(matches!(e, AccessError::ForeignStack { .. }), "{text}");
        assert!(text.contains(&format!("belongs to uid {owner}")) && text.contains("sudo -u"));
        // Root may join any stack.
        assert!(check_stack_owner(dir.path(), "dom_y_", 0).is_ok());
    }

    #[test]
    fn an_unsafe_root_directory_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let uid = effective_uid();
        let root = dir.path().join("iceoryx2");
        assert!(
            check_root_dir(&root, uid).is_ok(),
            "missing: iceoryx2 creates it"
        );
        std::fs::create_dir(&root).unwrap();
        std::fs::set_permissions(&root, std::fs::Permissions::from_mode(0o750)).unwrap();
        assert!(check_root_dir(&root, uid).is_ok());
        std::fs::set_permissions(&root, std::fs::Permissions::from_mode(0o777)).unwrap();
        let e = check_root_dir(&root, uid).unwrap_err().to_string();
        assert!(
            e.contains("0777") && e.contains("group or others write"),
            "{e}"
        );
        std::fs::set_permissions(&root, std::fs::Permissions::from_mode(0o750)).unwrap();
        if uid != 0 {
            // Owned by us, seen as someone else who is not root.
            let e = check_root_dir(&root, uid + 1).unwrap_err().to_string();
            assert!(e.contains(&format!("belongs to uid {uid}")), "{e}");
        }
        let link = dir.path().join("link");
        std::os::unix::fs::symlink(&root, &link).unwrap();
        assert!(check_root_dir(&link, uid).is_err());
    }

    #[test]
    fn the_configured_user_is_checked() {
        assert!(check_configured_user("").is_ok());
        let uid = effective_uid();
        assert!(check_configured_user(&uid.to_string()).is_ok());
        assert!(check_configured_user(&user_name(uid)).is_ok());
        let e = check_configured_user(&(uid + 1).to_string()).unwrap_err();
        assert!(matches!(e, AccessError::NotConfiguredUser { .. }), "{e}");
        assert!(e.to_string().contains("sudo -u"));
        let e = check_configured_user("no-such-user-here").unwrap_err();
        assert_eq!(e, AccessError::UnknownUser("no-such-user-here".into()));
    }
}
