//! OpenVDB files (.vdb): write a grid, read the first float level set or one by name.

use std::path::Path;

use crate::atomic::Target;
use crate::ffi::NativeGrid;
use crate::{Error, LevelSetGrid, Result};

fn utf8(path: &Path) -> Result<&str> {
    path.to_str()
        .ok_or_else(|| Error::param("path", format!("{} is not valid UTF-8", path.display())))
}

impl LevelSetGrid {
    /// Writes the grid (its name, level-set class and transform) to a .vdb file readable by
    /// OpenVDB's tools (vdb_print, pyopenvdb). The file appears complete or not at all, as
    /// with [`write_atomically`](crate::write_atomically): a temporary file beside
    /// the target is written, checked, synced and renamed; devices and FIFOs are written
    /// directly.
    ///
    /// # Errors
    ///
    /// [`Error::Io`] naming `path` and the OS error, [`Error::InvalidParameter`] for a path
    /// that is not UTF-8.
    pub fn write_vdb(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let at = |source: std::io::Error| Error::Io {
            path: path.to_path_buf(),
            source,
        };
        // The shim reports OS errors as "errno N: ..." in an IoError.
        let os_error = |e: Error| match e {
            Error::OpenVdb { kind, message } if kind == "IoError" => {
                let code = message
                    .strip_prefix("errno ")
                    .and_then(|m| m.split_once(':'))
                    .and_then(|(n, _)| n.parse().ok());
                at(match code {
                    Some(n) if n != 0 => std::io::Error::from_raw_os_error(n),
                    _ => std::io::Error::other(message),
                })
            }
            other => other,
        };
        crate::atomic::replace_file(path, |target| match target {
            Target::Direct => self
                .inner
                .write_vdb(utf8(path)?, false)
                .map(drop)
                .map_err(os_error),
            Target::Temporary(tmp) => {
                let written = self.inner.write_vdb(utf8(tmp)?, true).map_err(os_error)?;
                let file = std::fs::File::open(tmp).map_err(at)?;
                file.sync_all().map_err(at)?;
                let len = file.metadata().map_err(at)?.len();
                if len != written {
                    return Err(at(std::io::Error::other(format!(
                        "short write: {len} of {written} bytes"
                    ))));
                }
                Ok(())
            }
        })
    }

    /// Reads a level set from a .vdb file: the grid called `name`, or the first float grid of
    /// level-set class.
    ///
    /// # Errors
    ///
    /// [`Error::Io`] for a missing file, [`Error::Format`] for a file OpenVDB cannot parse,
    /// that is truncated, or that holds no such grid. The whole file is checked before OpenVDB
    /// reads it (OpenVDB 10 trusts the sizes in its stream): a malformed or hostile file is an
    /// [`Error::Format`] naming the byte offset and the problem, as is one whose reading would
    /// allocate more than 64 × its size + 64 MiB. File format versions 222 to 224 (OpenVDB 6
    /// to 10) are read.
    pub fn read_vdb(path: impl AsRef<Path>, name: Option<&str>) -> Result<Self> {
        let path = path.as_ref();
        // OpenVDB 10 trusts the sizes in the stream (a raw chunk longer than its leaf is read
        // into the leaf, a length is allocated before it is read): the whole stream is checked
        // first, and only the checked bytes reach it.
        let bytes = std::fs::read(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        crate::vdb_validate::validate(&bytes).map_err(|e| Error::Format {
            path: path.to_path_buf(),
            reason: format!("not a readable level set: {e}"),
        })?;
        let grid =
            Self::wrap(NativeGrid::read_vdb(&bytes, name.unwrap_or(""))).map_err(|e| match e {
                Error::OpenVdb { kind, message } => Error::Format {
                    path: path.to_path_buf(),
                    reason: format!("not a readable level set ({kind}: {message})"),
                },
                other => other,
            })?;
        // Sections and paths read the background as the distance beyond the band: a file's
        // background must be a usable one.
        let bg = grid.background();
        if !(bg.is_finite() && bg > 0.0) {
            return Err(Error::Format {
                path: path.to_path_buf(),
                reason: format!("not a usable level set: background {bg} (must be finite and > 0)"),
            });
        }
        Ok(grid)
    }
}

/// Logs `message` as a warning through OpenVDB's logger, the way libopenvdb reports problems
/// (an unsupported file version, duplicate grid names). Such warnings go to stderr, never to
/// stdout, where the programs' own output goes. For tests of that routing.
#[doc(hidden)]
pub fn log_openvdb_warning(message: &str) {
    crate::ffi::log_openvdb_warning(message);
}
