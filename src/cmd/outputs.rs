//! Output paths checked before a run, so a long run does not end in "cannot
//! write" with its results lost.

use anyhow::{Result, bail};
use std::path::Path;

/// The option whose file is a recording: never overwritten, so a repeated
/// command line or a restart after a failure does not lose the flight before.
pub const RECORD_FLAG: &str = "--record";

/// Fails unless `path` can be created as a file: its folder exists and it is
/// not itself a folder (nor, for [`RECORD_FLAG`], an existing file). `flag`
/// names the option in the message.
pub fn check_file(flag: &str, path: &Path) -> Result<()> {
    if path.is_dir() {
        bail!("{flag} {}: is a folder, not a file", path.display());
    }
    if flag == RECORD_FLAG && path.exists() {
        bail!(
            "{flag} {}: exists, and a recording is never overwritten (move it away or name another file)",
            path.display()
        );
    }
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(dir) = parent
        && !dir.is_dir()
    {
        bail!(
            "{flag} {}: the folder {} does not exist",
            path.display(),
            dir.display()
        );
    }
    Ok(())
}

/// Fails if `path` exists and is not a folder (it is created when missing).
pub fn check_dir(flag: &str, path: &Path) -> Result<()> {
    if path.exists() && !path.is_dir() {
        bail!("{flag} {}: exists and is not a folder", path.display());
    }
    Ok(())
}

/// [`check_file`] for every optional file output `(flag, path)`.
pub fn check_files(outputs: &[(&str, Option<&Path>)]) -> Result<()> {
    for (flag, path) in outputs {
        if let Some(p) = path {
            check_file(flag, p)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_need_an_existing_folder_and_folders_must_not_be_files() {
        let dir = std::env::temp_dir().join(format!("tunnel-outputs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("f.json");
        std::fs::write(&file, "x").unwrap();
        assert!(
            check_file("--report", &file).is_ok(),
            "overwriting a file is fine"
        );
        assert!(
            check_file("--report", Path::new("r.json")).is_ok(),
            "current folder"
        );
        let e = check_file("--report", &dir.join("missing/r.json")).unwrap_err();
        assert!(e.to_string().contains("does not exist"), "{e}");
        let e = check_file("--plot", &dir).unwrap_err();
        assert!(e.to_string().contains("is a folder"), "{e}");
        assert!(check_dir("--hlog", &dir).is_ok());
        assert!(check_dir("--hlog", &dir.join("new")).is_ok());
        let e = check_dir("--hlog", &file).unwrap_err();
        assert!(e.to_string().contains("not a folder"), "{e}");
        assert!(check_files(&[("--report", Some(&file)), ("--plot", None)]).is_ok());
        let e = check_file(RECORD_FLAG, &file).unwrap_err();
        assert!(e.to_string().contains("never overwritten"), "{e}");
        assert!(check_file(RECORD_FLAG, &dir.join("new.mcap")).is_ok());
        std::fs::remove_dir_all(&dir).ok();
    }
}
