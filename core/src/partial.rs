//! Files that appear only when complete: written under a hidden, random name
//! beside their target (created exclusively, so no input of that name is ever
//! touched) and renamed into place. The partial file is removed when it is
//! dropped unfinished, and [`remove_unfinished`] removes every one still
//! open (what an interrupted process calls before it exits).
//!
//! A target that is not a regular file (a FIFO, `/dev/null`, a terminal,
//! or a link to one) is written directly, as it is made, and never renamed
//! over: there is nothing to rename, and a reader of a FIFO wants the bytes
//! as they come.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The partial files open now, for [`remove_unfinished`].
static UNFINISHED: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Removes every partial file not yet finished or dropped (for a process
/// stopped by a signal, whose destructors will not run).
pub fn remove_unfinished() {
    let paths = match UNFINISHED.lock() {
        Ok(mut paths) => std::mem::take(&mut *paths),
        Err(poisoned) => std::mem::take(&mut *poisoned.into_inner()),
    };
    for path in paths {
        let _ = std::fs::remove_file(path);
    }
}

/// Whether `path` exists and is not a regular file or a folder (a FIFO, a
/// device, a socket), following links.
fn is_special(path: &Path) -> bool {
    std::fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir())
}

/// The file a write to `target` replaces: a link's destination (so the link
/// stays a link), else `target` itself.
fn resolved(target: &Path) -> PathBuf {
    let is_link = std::fs::symlink_metadata(target).is_ok_and(|m| m.file_type().is_symlink());
    if is_link && let Ok(real) = std::fs::canonicalize(target) {
        return real;
    }
    target.to_path_buf()
}

/// A file being written: removed when dropped unless [`Partial::finish`]
/// put it in place (a special file, written directly, is left as it is).
#[derive(Debug)]
pub struct Partial {
    path: Option<tempfile::TempPath>,
    direct: Option<PathBuf>,
}

impl Partial {
    /// Creates a new hidden file for `target`'s contents
    /// (`.NAME.RANDOM.SUFFIX` beside it, created exclusively), open for
    /// writing; for a special `target`, `target` itself, open for writing.
    pub fn create(target: &Path, suffix: &str) -> std::io::Result<(Self, File)> {
        let target = resolved(target);
        if is_special(&target) {
            let file = std::fs::OpenOptions::new().write(true).open(&target)?;
            return Ok((Self::direct(target), file));
        }
        let name = target
            .file_name()
            .map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
        let folder = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let (prefix, suffix) = (format!(".{name}."), format!(".{suffix}"));
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(&suffix).rand_bytes(8);
        // A temporary file is made private (0600); the output it becomes is
        // created as any other, 0666 under the user's umask (0644, mostly).
        #[cfg(unix)]
        builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
        let file = builder.tempfile_in(folder)?;
        let (file, path) = file.into_parts();
        if let Ok(mut open) = UNFINISHED.lock() {
            open.push(path.to_path_buf());
        }
        let partial = Self {
            path: Some(path),
            direct: None,
        };
        Ok((partial, file))
    }

    /// Where a program that writes by path (ffmpeg) should write `target`:
    /// a reserved hidden file beside it ([`Partial::create`], closed), or a
    /// special `target` itself.
    pub fn reserve(target: &Path, suffix: &str) -> std::io::Result<Self> {
        let real = resolved(target);
        if is_special(&real) {
            return Ok(Self::direct(real));
        }
        Self::create(target, suffix).map(|(partial, _)| partial)
    }

    /// A special file written directly: nothing to put in place.
    fn direct(target: PathBuf) -> Self {
        Self {
            path: None,
            direct: Some(target),
        }
    }

    /// Where the bytes are being written.
    pub fn path(&self) -> &Path {
        match (&self.path, &self.direct) {
            (Some(path), _) => path,
            (None, Some(direct)) => direct,
            (None, None) => Path::new(""),
        }
    }

    /// Puts the finished file in place as `target`: synced, then renamed
    /// over a regular file (a link's destination for a link); a special file
    /// was written directly and is left as it is.
    pub fn finish(mut self, target: &Path) -> std::io::Result<()> {
        let Some(path) = self.path.take() else {
            return Ok(());
        };
        forget(&path);
        File::open(&path)?.sync_all()?;
        path.persist(resolved(target)).map_err(|e| e.error)
    }
}

/// Takes `path` off the list of unfinished files.
fn forget(path: &Path) {
    if let Ok(mut open) = UNFINISHED.lock() {
        open.retain(|p| p != path);
    }
}

impl Drop for Partial {
    fn drop(&mut self) {
        if let Some(path) = &self.path {
            forget(path);
        }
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
    use std::io::Write as _;
    refuse_input(target, inputs)?;
    let (partial, mut file) = Partial::create(target, "part")?;
    file.write_all(bytes)?;
    drop(file);
    partial.finish(target)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hidden files in `dir`.
    fn hidden(dir: &Path) -> Vec<String> {
        std::fs::read_dir(dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.'))
            .collect()
    }

    #[cfg(unix)]
    #[test]
    fn an_output_is_as_readable_as_any_new_file() {
        use std::os::unix::fs::PermissionsExt;
        let dir = std::env::temp_dir().join(format!("gyrolens-mode-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        let plain = dir.join("plain.txt");
        std::fs::File::create(&plain).unwrap();
        let written = dir.join("written.json");
        write_complete(&written, b"{}", &[]).unwrap();
        // Under the usual umask (022) both are 0644; a temporary file is 0600.
        assert_eq!(mode(&written), mode(&plain), "{:o}", mode(&written));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_complete_write_replaces_the_target_and_leaves_no_partial() {
        let dir = std::env::temp_dir().join(format!("gyrolens-complete-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let target = dir.join("lens.json");
        std::fs::write(&target, b"old").unwrap();
        write_complete(&target, b"new", &[]).unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
        assert!(hidden(&dir).is_empty(), "{:?}", hidden(&dir));
        // A missing folder fails the write and leaves nothing behind.
        let blocked = dir.join("sub/none/lens.json");
        assert!(write_complete(&blocked, b"x", &[]).is_err());
        assert!(!blocked.exists());
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
        // An input is never written over, however it is spelled.
        let spelled = dir.join(".").join("lens.json");
        let refused = write_complete(&target, b"lost", &[&spelled]).unwrap_err();
        assert!(refused.to_string().contains("is an input"), "{refused}");
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_partial_file_is_renamed_when_finished_and_removed_when_not() {
        let dir = std::env::temp_dir().join(format!("gyrolens-partial-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let target = dir.join("out.bin");
        let (p, mut f) = Partial::create(&target, "part").unwrap();
        let name = p.path().file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            name.starts_with(".out.bin.") && name.ends_with(".part"),
            "{name}"
        );
        std::io::Write::write_all(&mut f, b"done").unwrap();
        p.finish(&target).unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"done");
        let q = Partial::reserve(&target, "part").unwrap();
        assert!(q.path().exists());
        drop(q);
        assert!(hidden(&dir).is_empty(), "{:?}", hidden(&dir));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_input_named_like_a_partial_file_is_never_touched() {
        let dir = std::env::temp_dir().join(format!("gyrolens-named-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let target = dir.join("out.jsonl");
        // The names partial files had before they were random.
        for name in [".out.jsonl.part", ".out.jsonl.part.mp4"] {
            std::fs::write(dir.join(name), b"an input").unwrap();
        }
        write_complete(&target, b"new", &[]).unwrap();
        for name in [".out.jsonl.part", ".out.jsonl.part.mp4"] {
            assert_eq!(std::fs::read(dir.join(name)).unwrap(), b"an input");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn special_files_and_links_are_written_through_not_replaced() {
        let dir = std::env::temp_dir().join(format!("gyrolens-special-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // /dev/null stays a character device.
        write_complete(Path::new("/dev/null"), b"gone", &[]).unwrap();
        let null = std::fs::metadata("/dev/null").unwrap();
        assert!(!null.is_file(), "/dev/null became a regular file");
        // A link to /dev/null stays a link to it.
        let link = dir.join("null-link");
        std::os::unix::fs::symlink("/dev/null", &link).unwrap();
        write_complete(&link, b"gone", &[]).unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        // A link to a regular file: the file gets the bytes, the link stays.
        let real = dir.join("real.txt");
        std::fs::write(&real, b"old").unwrap();
        let to_real = dir.join("to-real.txt");
        std::os::unix::fs::symlink(&real, &to_real).unwrap();
        write_complete(&to_real, b"new", &[]).unwrap();
        assert!(
            std::fs::symlink_metadata(&to_real)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read(&real).unwrap(), b"new");
        // A FIFO gets the bytes through it and stays a FIFO.
        let fifo = dir.join("pipe");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            let reader = {
                let fifo = fifo.clone();
                std::thread::spawn(move || std::fs::read(fifo).unwrap())
            };
            write_complete(&fifo, b"through", &[]).unwrap();
            assert_eq!(reader.join().unwrap(), b"through");
            use std::os::unix::fs::FileTypeExt as _;
            assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
        } else {
            eprintln!("no mkfifo here: the FIFO case is not tried");
        }
        assert!(hidden(&dir).is_empty(), "{:?}", hidden(&dir));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
