//! Files that appear only when complete: written under a hidden name beside
//! their target and renamed into place, the partial file removed on failure.

use std::path::{Path, PathBuf};

/// A hidden file name beside `path` for work in progress (`.NAME.SUFFIX`).
pub fn beside(path: &Path, suffix: &str) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{name}.{suffix}"))
}

/// A file being written: removed when dropped unless [`Partial::finish`] renamed it.
#[derive(Debug)]
pub struct Partial(pub PathBuf);

impl Partial {
    /// A partial file beside `target`.
    pub fn beside(target: &Path, suffix: &str) -> Self {
        Self(beside(target, suffix))
    }

    /// Renames the finished file to `target`.
    pub fn finish(self, target: &Path) -> std::io::Result<()> {
        std::fs::rename(&self.0, target)
    }
}

/// Whether two paths name the same existing file (by device and inode, so hard
/// links and different spellings count).
pub fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt as _;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

/// Refuses to write `target` when it is one of `inputs`, saying which.
pub fn refuse_input(target: &Path, inputs: &[&Path]) -> std::io::Result<()> {
    match inputs.iter().find(|i| same_file(target, i)) {
        Some(i) => Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!(
                "{} is an input ({}): refusing to overwrite it",
                target.display(),
                i.display()
            ),
        )),
        None => Ok(()),
    }
}

/// Writes `bytes` to `target` so that it appears only when complete (a
/// failure half way leaves whatever was there before), never over one of
/// `inputs`.
pub fn write_complete(target: &Path, bytes: &[u8], inputs: &[&Path]) -> std::io::Result<()> {
    refuse_input(target, inputs)?;
    let partial = Partial::beside(target, "part");
    std::fs::write(&partial.0, bytes)?;
    partial.finish(target)
}

impl Drop for Partial {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_complete_write_replaces_the_target_and_leaves_no_partial() {
        let dir = std::env::temp_dir().join(format!("gyrolens-complete-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let target = dir.join("lens.json");
        std::fs::write(&target, b"old").unwrap();
        write_complete(&target, b"new", &[]).unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
        assert!(!beside(&target, "part").exists());
        // A missing folder fails the write and leaves nothing behind.
        let blocked = dir.join("sub/none/lens.json");
        assert!(write_complete(&blocked, b"x", &[]).is_err());
        assert!(!blocked.exists() && !beside(&blocked, "part").exists());
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
        // An input is never written over, however it is spelled.
        let spelled = dir.join(".").join("lens.json");
        let refused = write_complete(&target, b"lost", &[&spelled]).unwrap_err();
        assert!(refused.to_string().contains("is an input"), "{refused}");
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
    }

    #[test]
    fn a_partial_file_is_renamed_when_finished_and_removed_when_not() {
        let dir = std::env::temp_dir().join(format!("gyrolens-partial-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let target = dir.join("out.bin");
        let p = Partial::beside(&target, "part");
        assert_eq!(p.0, dir.join(".out.bin.part"));
        std::fs::write(&p.0, b"done").unwrap();
        p.finish(&target).unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"done");
        let q = Partial::beside(&target, "part");
        std::fs::write(&q.0, b"half").unwrap();
        drop(q);
        assert!(!dir.join(".out.bin.part").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
