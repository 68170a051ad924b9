//! Files written completely or not at all, for every file the library writes (`.vdb`,
//! meshes) and for callers' own files.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::{Error, Result};

/// The path that stream writers report in [`Error::Io`]; [`write_atomically`] replaces it
/// with the file's.
const STREAM: &str = "<output>";

/// A failure of the stream being written, as [`write_atomically`] expects it.
pub(crate) fn io_err(source: std::io::Error) -> Error {
    Error::Io {
        path: PathBuf::from(STREAM),
        source,
    }
}

/// Writes a file completely or not at all: `write` fills a uniquely named temporary file
/// beside the target, which is then flushed, synced and renamed onto it. On any error the
/// temporary file is removed, the target is left as it was, and the error is [`Error::Io`]
/// naming `path` and the OS error.
///
/// Targets that are not regular files (`/dev/null`, a FIFO, `/dev/stdout`) are written
/// directly, never replaced; a symbolic link is followed: its target file is replaced, the
/// link stays. A replaced file keeps its permissions.
///
/// An [`Error::Io`] that `write` returns at the path `<output>` (the name stream writers give
/// a stream they cannot know the name of) is reported at `path`.
///
/// ```
/// use std::io::Write;
/// let dir = std::env::temp_dir().join(format!("lsg-doc-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let out = dir.join("a.txt");
/// levelset_grid::write_atomically(&out, |w| {
///     w.write_all(b"hello").map_err(|e| levelset_grid::Error::Io { path: "a.txt".into(), source: e })
/// })?;
/// assert_eq!(std::fs::read(&out).unwrap(), b"hello");
/// # std::fs::remove_dir_all(&dir).unwrap();
/// # Ok::<(), levelset_grid::Error>(())
/// ```
pub fn write_atomically(
    path: impl AsRef<Path>,
    write: impl FnOnce(&mut dyn Write) -> Result<()>,
) -> Result<()> {
    let path = path.as_ref();
    let at = |source: std::io::Error| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    // Errors of the caller's writes name the stream; name the file instead.
    let fill = |file: File| -> Result<File> {
        let mut w = BufWriter::with_capacity(1 << 16, file);
        write(&mut w).map_err(|e| match e {
            Error::Io { path: p, source } if p.as_os_str() == STREAM => at(source),
            other => other,
        })?;
        w.into_inner().map_err(|e| at(e.into_error()))
    };
    replace_file(path, |target| match target {
        Target::Direct => fill(File::options().write(true).open(path).map_err(at)?).map(drop),
        Target::Temporary(tmp) => {
            let file = File::options()
                .write(true)
                .create_new(true)
                .open(tmp)
                .map_err(at)?;
            // Rust's File cannot report an error of close; fsync reports what close would.
            fill(file)?.sync_all().map_err(at)
        }
    })
}

/// Where [`replace_file`] asks its writer to write.
pub(crate) enum Target<'a> {
    /// The target itself: not a regular file (a device, a FIFO), written in place.
    Direct,
    /// A fresh temporary file beside the target (not yet created), renamed onto the target
    /// once the writer returns; the writer syncs it.
    Temporary(&'a Path),
}

/// Replaces the file at `path` with what `write` writes to the [`Target`] it is given (see
/// [`write_atomically`]): the temporary file is named by the process id, a counter and the
/// time, so concurrent writers (threads or processes) never share one, and the last rename wins
/// with one complete file.
pub(crate) fn replace_file(
    path: &Path,
    write: impl FnOnce(Target<'_>) -> Result<()>,
) -> Result<()> {
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let at = |source: std::io::Error| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let (target, permissions) = match std::fs::metadata(path) {
        Ok(m) if !m.is_file() => return write(Target::Direct),
        // Through symbolic links to the file they name: the link itself stays.
        Ok(m) => (
            std::fs::canonicalize(path).map_err(at)?,
            Some(m.permissions()),
        ),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => (path.to_path_buf(), None),
        Err(e) => return Err(at(e)),
    };
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let mut name = std::ffi::OsString::from(".");
    name.push(target.file_name().unwrap_or_else(|| "out".as_ref()));
    name.push(format!(
        ".{}.{}.{nanos}.tmp",
        std::process::id(),
        COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
    ));
    let tmp = target.with_file_name(name);
    let result = write(Target::Temporary(&tmp)).and_then(|()| {
        // A replaced file keeps its mode.
        if let Some(p) = permissions {
            std::fs::set_permissions(&tmp, p).map_err(at)?;
        }
        std::fs::rename(&tmp, &target).map_err(at)
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
