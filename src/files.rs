//! Writing files so that they are never lost: the new content goes to a temporary file in the
//! same folder, is flushed to disk, and only then replaces the old file by a rename, which is
//! atomic on one file system. A run cut short (a full disk, a file-size limit, a kill) leaves
//! the old file whole, plus at most a stray temporary file.

use std::io::Write;
use std::path::{Path, PathBuf};

/// The temporary file `write_atomic` writes before renaming it to `path`.
fn temporary(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{name}.partial-{}", std::process::id()))
}

/// Replaces `path` with `bytes` atomically (see the module docs). On any error the old file is
/// untouched and the temporary file removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = temporary(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Fails as writing `path` would (a missing folder, no permission) without touching `path`:
/// run before a long computation whose result goes there.
pub fn check_writable(path: &Path) -> std::io::Result<()> {
    let tmp = temporary(path);
    std::fs::File::create(&tmp)?;
    std::fs::remove_file(&tmp)
}

/// A file written a piece at a time (a training log) that replaces `path` only when it is
/// complete ([`PartialFile::commit`]). Until then the content is in a temporary file beside
/// `path`, flushed as often as the writer flushes, so a run that fails leaves the old `path`
/// whole and what was written so far in [`PartialFile::temporary_path`].
pub struct PartialFile {
    path: PathBuf,
    tmp: PathBuf,
    file: std::io::BufWriter<std::fs::File>,
}

impl PartialFile {
    /// Starts the temporary file for `path`.
    pub fn create(path: &Path) -> std::io::Result<PartialFile> {
        let tmp = temporary(path);
        let file = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        Ok(PartialFile {
            path: path.to_path_buf(),
            tmp,
            file,
        })
    }

    /// Where the content is until [`PartialFile::commit`].
    pub fn temporary_path(&self) -> &Path {
        &self.tmp
    }

    /// Flushes the content to disk and puts it in place of `path`.
    pub fn commit(mut self) -> std::io::Result<()> {
        self.file.flush()?;
        self.file.get_ref().sync_all()?;
        std::fs::rename(&self.tmp, &self.path)
    }
}

impl Write for PartialFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.file.write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_write_replaces_the_file_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("racer-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("agent.json");
        std::fs::write(&path, "old").unwrap();
        write_atomic(&path, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_whole() {
        let dir = std::env::temp_dir().join(format!("racer-files-fail-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("agent.json");
        std::fs::write(&path, "old and whole").unwrap();
        // The temporary file's name is taken by a directory: creating it fails mid-way.
        std::fs::create_dir(temporary(&path)).unwrap();
        assert!(write_atomic(&path, b"new").is_err());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old and whole");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_partial_file_replaces_the_old_one_only_when_committed() {
        let dir = std::env::temp_dir().join(format!("racer-files-partial-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("run.jsonl");
        std::fs::write(&path, "old log\n").unwrap();
        let mut log = PartialFile::create(&path).unwrap();
        writeln!(log, "episode 0").unwrap();
        log.flush().unwrap();
        let tmp = log.temporary_path().to_path_buf();
        // Before the commit (a run that fails stops here) the old file is whole and the new
        // lines are in the temporary file.
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old log\n");
        assert_eq!(std::fs::read_to_string(&tmp).unwrap(), "episode 0\n");
        log.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "episode 0\n");
        assert!(!tmp.exists());
        assert!(check_writable(&path).is_ok());
        assert!(check_writable(&dir.join("missing").join("a.json")).is_err());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "no stray file");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
