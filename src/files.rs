//! Reading and writing the files a run is given, safely.
//!
//! Writing so that a file is never lost: the new content goes to a temporary file in the same
//! folder, is flushed to disk, and only then replaces the old file by a rename, which is atomic
//! on one file system. A run cut short (a full disk, a file-size limit, a kill) leaves the old
//! file whole, plus at most a stray temporary file. Each temporary file is created exclusively
//! (`create_new`, so a file or symbolic link already at its name is never opened or followed)
//! under a name that cannot be guessed: the process id, a counter and a random tag.
//!
//! Reading with a bound: [`read_bounded`] reads at most the bound and refuses when more is
//! there, so an endless input (`/dev/zero`, a pipe whose writer never stops) is refused after
//! the bound, not read forever; input given as JSON is refused at its first byte when that byte
//! cannot start JSON.

use std::fs::{File, OpenOptions};
use std::hash::BuildHasher;
use std::io::{ErrorKind, Read, Write};
use std::path::{Path, PathBuf};

/// Names tried for one temporary file before giving up (each one is taken only if a file is
/// already there, which an unguessable name makes rare).
const TEMPORARY_ATTEMPTS: u32 = 8;

/// Longest part of the target's file name a temporary name repeats, bytes: the rest of the
/// name (about 50 bytes) must fit the file system's limit of 255.
const NAME_PART: usize = 150;

/// A fresh, unguessable name for a temporary file beside `path`:
/// `.<name>.partial-<pid>-<counter>-<random tag>`.
fn temporary_name(path: &Path) -> PathBuf {
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let count = COUNTER.fetch_add(1, Ordering::Relaxed);
    let pid = std::process::id();
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    // RandomState's keys come from the system's randomness: the tag is not predictable from
    // the pid, the counter or the time.
    let tag = std::collections::hash_map::RandomState::new().hash_one((pid, count, nanos));
    let name = path
        .file_name()
        .map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
    let mut cut = name.len().min(NAME_PART);
    while !name.is_char_boundary(cut) {
        cut -= 1;
    }
    path.with_file_name(format!(
        ".{}.partial-{pid}-{count}-{tag:016x}",
        &name[..cut]
    ))
}

/// Creates the first of `names` that is free, exclusively: a name already taken (by a file,
/// a folder or a symbolic link, which is not followed) is passed over.
fn create_first(names: impl IntoIterator<Item = PathBuf>) -> std::io::Result<(PathBuf, File)> {
    let mut taken = std::io::Error::new(ErrorKind::AlreadyExists, "no temporary name was free");
    for name in names {
        match OpenOptions::new().write(true).create_new(true).open(&name) {
            Ok(file) => return Ok((name, file)),
            Err(e) if e.kind() == ErrorKind::AlreadyExists => taken = e,
            Err(e) => return Err(e),
        }
    }
    Err(taken)
}

/// A new temporary file beside `path`, created exclusively under a fresh name.
fn create_temporary(path: &Path) -> std::io::Result<(PathBuf, File)> {
    create_first((0..TEMPORARY_ATTEMPTS).map(|_| temporary_name(path)))
}

/// Writes `bytes` to the first free name of `names`, then renames it to `path`.
fn write_via(
    path: &Path,
    bytes: &[u8],
    names: impl IntoIterator<Item = PathBuf>,
) -> std::io::Result<()> {
    let (tmp, mut f) = create_first(names)?;
    let result = (|| {
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    drop(f);
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Replaces `path` with `bytes` atomically (see the module docs). On any error the old file is
/// untouched and the temporary file removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_via(
        path,
        bytes,
        (0..TEMPORARY_ATTEMPTS).map(|_| temporary_name(path)),
    )
}

fn refuse(kind: ErrorKind, msg: &str) -> std::io::Error {
    std::io::Error::new(kind, msg.to_string())
}

/// Fails as writing `path` would, without touching `path` and without leaving a file behind:
/// run before a long computation whose result goes there. Refuses an empty path, a path that
/// ends in `/` or names no file (`.`, `..`), a folder, something other than a regular file
/// (a device, a pipe), and a folder where no file can be created (missing, not writable).
pub fn check_writable(path: &Path) -> std::io::Result<()> {
    let bytes = path.as_os_str().as_encoded_bytes();
    if bytes.is_empty() {
        return Err(refuse(ErrorKind::InvalidInput, "the path is empty"));
    }
    let dot = bytes == b"." || bytes.ends_with(b"/.");
    if bytes.ends_with(b"/") || dot || path.file_name().is_none() {
        return Err(refuse(
            ErrorKind::InvalidInput,
            "names a folder, not a file (it ends in '/', '.' or '..')",
        ));
    }
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => return Err(refuse(ErrorKind::InvalidInput, "is a folder")),
        Ok(m) if !m.is_file() => {
            return Err(refuse(
                ErrorKind::InvalidInput,
                "is not a regular file (a device, a pipe or a socket)",
            ))
        }
        _ => {}
    }
    let (tmp, file) = create_temporary(path).map_err(|e| {
        let folder = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.display().to_string(),
            _ => ".".to_string(),
        };
        std::io::Error::new(e.kind(), format!("cannot create a file in {folder}: {e}"))
    })?;
    drop(file);
    std::fs::remove_file(&tmp)
}

/// Whether writing `a` and writing `b` would replace the same directory entry: the same file
/// name in the same folder (the folders compared after resolving links, `.` and `..`).
pub fn same_target(a: &Path, b: &Path) -> bool {
    fn entry(p: &Path) -> Option<PathBuf> {
        let folder = match p.parent() {
            Some(f) if !f.as_os_str().is_empty() => f,
            _ => Path::new("."),
        };
        Some(std::fs::canonicalize(folder).ok()?.join(p.file_name()?))
    }
    match (entry(a), entry(b)) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

/// A file written a piece at a time (a training log) that replaces `path` only when it is
/// complete ([`PartialFile::commit`]). Until then the content is in a temporary file beside
/// `path`, flushed as often as the writer flushes, so a run that fails leaves the old `path`
/// whole and what was written so far in [`PartialFile::temporary_path`].
pub struct PartialFile {
    path: PathBuf,
    tmp: PathBuf,
    file: std::io::BufWriter<File>,
}

impl PartialFile {
    /// Starts the temporary file for `path`.
    pub fn create(path: &Path) -> std::io::Result<PartialFile> {
        let (tmp, file) = create_temporary(path)?;
        Ok(PartialFile {
            path: path.to_path_buf(),
            tmp,
            file: std::io::BufWriter::new(file),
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

/// What the bounded read expects of the content beyond its length.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Content {
    /// Any UTF-8 text.
    Text,
    /// JSON (one document, or one per line): the first byte that is not JSON whitespace must
    /// be one that can start a JSON value; the rest is the JSON reader's to check.
    Json,
}

/// Why [`read_bounded`] refused.
#[derive(Debug)]
pub enum ReadError {
    /// The file could not be opened or read.
    Io(std::io::Error),
    /// There is more than the bound.
    TooLong {
        /// The bound, bytes.
        limit: u64,
    },
    /// JSON was expected and this byte (at `offset`) cannot start it.
    NotJson {
        /// The byte.
        byte: u8,
        /// Its offset from the start, bytes.
        offset: usize,
    },
    /// The content is not UTF-8 from byte `offset` on.
    NotUtf8 {
        /// Offset of the first byte that is not UTF-8.
        offset: usize,
    },
}

impl std::fmt::Display for ReadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReadError::Io(e) => write!(f, "{e}"),
            ReadError::TooLong { limit } => {
                write!(f, "longer than the {limit} bytes this reads")
            }
            ReadError::NotJson { byte, offset } => {
                write!(f, "not JSON (byte {offset} is 0x{byte:02x})")
            }
            ReadError::NotUtf8 { offset } => write!(f, "not UTF-8 text (at byte {offset})"),
        }
    }
}

impl std::error::Error for ReadError {}

/// Whether a JSON value can start with byte `b` (after whitespace).
fn starts_json(b: u8) -> bool {
    matches!(
        b,
        b'{' | b'[' | b'"' | b'-' | b'0'..=b'9' | b't' | b'f' | b'n'
    )
}

/// The text `reader` gives, read up to `limit` bytes: one byte more is refused
/// ([`ReadError::TooLong`]) without reading further; so is content that is not UTF-8 and, for
/// [`Content::Json`], a first byte that cannot start JSON, as soon as that byte is read.
pub fn read_bounded_from(
    reader: impl Read,
    limit: u64,
    content: Content,
) -> Result<String, ReadError> {
    let mut reader = reader.take(limit.saturating_add(1));
    let mut buf = Vec::new();
    let mut chunk = vec![0u8; 64 << 10];
    let mut looked = content == Content::Text;
    loop {
        let n = match reader.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            Err(e) => return Err(ReadError::Io(e)),
        };
        let from = buf.len();
        buf.extend_from_slice(&chunk[..n]);
        if !looked {
            let first = buf[from..]
                .iter()
                .position(|b| !matches!(b, b' ' | b'\t' | b'\n' | b'\r'));
            if let Some(i) = first {
                looked = true;
                let byte = buf[from + i];
                if !starts_json(byte) {
                    return Err(ReadError::NotJson {
                        byte,
                        offset: from + i,
                    });
                }
            }
        }
        if buf.len() as u64 > limit {
            return Err(ReadError::TooLong { limit });
        }
    }
    String::from_utf8(buf).map_err(|e| ReadError::NotUtf8 {
        offset: e.utf8_error().valid_up_to(),
    })
}

/// [`read_bounded_from`] the file at `path`.
pub fn read_bounded(path: &Path, limit: u64, content: Content) -> Result<String, ReadError> {
    let file = File::open(path).map_err(ReadError::Io)?;
    read_bounded_from(file, limit, content)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An empty folder of its own for one test.
    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("racer-files-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_write_replaces_the_file_and_leaves_no_temporary() {
        let dir = scratch("write");
        let path = dir.join("agent.json");
        std::fs::write(&path, "old").unwrap();
        write_atomic(&path, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_whole() {
        let dir = scratch("fail");
        let path = dir.join("agent.json");
        std::fs::write(&path, "old and whole").unwrap();
        // Every temporary name tried is taken by a folder: creating the file fails.
        let names: Vec<PathBuf> = (0..3).map(|i| dir.join(format!(".taken-{i}"))).collect();
        for n in &names {
            std::fs::create_dir(n).unwrap();
        }
        let e = write_via(&path, b"new", names.clone()).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::AlreadyExists);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old and whole");
        // A rename that fails (onto a folder that is not empty) removes the temporary file.
        let folder = dir.join("folder");
        std::fs::create_dir(&folder).unwrap();
        std::fs::write(folder.join("inside"), "x").unwrap();
        assert!(write_atomic(&folder, b"new").is_err());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 5, "no stray file");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_partial_file_replaces_the_old_one_only_when_committed() {
        let dir = scratch("partial");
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

    #[test]
    #[cfg(unix)]
    fn symbolic_links_at_temporary_names_are_never_followed() {
        let dir = scratch("symlink");
        let victim = dir.join("victim.txt");
        std::fs::write(&victim, "precious").unwrap();
        let path = dir.join("out.json");
        // Links at `.<name>.partial-<pid>`, the names a temporary file named by the pid alone
        // would have.
        let pid = std::process::id();
        for name in ["out.json", "run.jsonl"] {
            let old = dir.join(format!(".{name}.partial-{pid}"));
            std::os::unix::fs::symlink(&victim, old).unwrap();
        }
        check_writable(&path).unwrap();
        write_atomic(&path, b"new").unwrap();
        let log_path = dir.join("run.jsonl");
        let mut log = PartialFile::create(&log_path).unwrap();
        writeln!(log, "line").unwrap();
        log.commit().unwrap();
        // A link planted at the very name tried is passed over, not opened.
        let planted = dir.join(".planted");
        std::os::unix::fs::symlink(&victim, &planted).unwrap();
        let other = dir.join(".free");
        write_via(&path, b"newer", [planted.clone(), other]).unwrap();
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "newer");
        assert_eq!(std::fs::read_to_string(&log_path).unwrap(), "line\n");
        assert!(std::fs::symlink_metadata(&planted).unwrap().is_symlink());
        // The victim, the two old-scheme links, the planted one, out.json and run.jsonl.
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 6, "no stray file");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn temporary_names_differ_and_stay_in_the_folder() {
        let path = Path::new("some/folder/agent.json");
        let names: std::collections::HashSet<PathBuf> =
            (0..1000).map(|_| temporary_name(path)).collect();
        assert_eq!(names.len(), 1000);
        for n in &names {
            assert_eq!(n.parent(), path.parent());
            let file = n.file_name().unwrap().to_str().unwrap();
            assert!(file.starts_with(".agent.json.partial-"), "{file}");
        }
        let long = "é".repeat(120);
        let name = temporary_name(Path::new(&long));
        assert!(name.as_os_str().len() <= 255, "{}", name.display());
    }

    #[test]
    fn outputs_that_cannot_be_files_are_refused_before_anything_is_written() {
        let dir = scratch("outputs");
        let file = dir.join("a.json");
        let folder = dir.join("sub");
        std::fs::create_dir(&folder).unwrap();
        for (bad, needle) in [
            (PathBuf::new(), "empty"),
            (PathBuf::from(format!("{}/", file.display())), "ends in '/'"),
            (dir.join("."), "names a folder"),
            (dir.join(".."), "names a folder"),
            (folder.clone(), "is a folder"),
            (PathBuf::from("/dev/null"), "not a regular file"),
            (
                dir.join("missing").join("a.json"),
                "cannot create a file in",
            ),
        ] {
            let e = check_writable(&bad).unwrap_err().to_string();
            assert!(e.contains(needle), "{}: {e}", bad.display());
        }
        assert!(check_writable(&file).is_ok());
        assert!(same_target(
            &file,
            &dir.join("sub").join("..").join("a.json")
        ));
        assert!(!same_target(&file, &folder.join("a.json")));
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "no stray file");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_bounded_read_stops_at_the_bound_and_at_a_byte_that_cannot_start_json() {
        let read = |bytes: &[u8], limit, content| read_bounded_from(bytes, limit, content);
        assert_eq!(read(b"{}", 2, Content::Json).unwrap(), "{}");
        assert!(matches!(
            read(b"{} ", 2, Content::Json),
            Err(ReadError::TooLong { limit: 2 })
        ));
        assert!(matches!(
            read(b" \n\0", 100, Content::Json),
            Err(ReadError::NotJson { byte: 0, offset: 2 })
        ));
        assert_eq!(read(b"\0", 100, Content::Text).unwrap(), "\0");
        assert_eq!(read(b"", 0, Content::Json).unwrap(), "");
        assert!(matches!(
            read(b"ok\xff", 100, Content::Text),
            Err(ReadError::NotUtf8 { offset: 2 })
        ));
        // An endless input: only the bound is read.
        let endless = std::io::repeat(b' ');
        assert!(matches!(
            read_bounded_from(endless, 1 << 20, Content::Json),
            Err(ReadError::TooLong { .. })
        ));
        let zeros = std::fs::File::open("/dev/zero");
        if let Ok(zeros) = zeros {
            let e = read_bounded_from(zeros, u64::MAX, Content::Json).unwrap_err();
            assert_eq!(e.to_string(), "not JSON (byte 0 is 0x00)");
        }
    }
}
