//! OpenVDB files (.vdb): write a grid, read the first float level set or one by name.

use std::path::Path;

use crate::ffi::bridge;
use crate::{Error, LevelSetGrid, Result};

fn utf8(path: &Path) -> Result<&str> {
    path.to_str().ok_or_else(|| Error::param("path", format!("{} is not valid UTF-8", path.display())))
}

impl LevelSetGrid {
    /// Writes the grid (its name, level-set class and transform) to a .vdb file readable by
    /// OpenVDB's tools (vdb_print, pyopenvdb). The file appears complete or not at all: it is
    /// written beside the target and renamed.
    pub fn write_vdb(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let tmp = path.with_extension("vdb.partial");
        bridge::write_vdb(self.raw(), utf8(&tmp)?).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            Error::from_cxx(e)
        })?;
        std::fs::rename(&tmp, path).map_err(|source| {
            let _ = std::fs::remove_file(&tmp);
            Error::Io { path: path.to_path_buf(), source }
        })
    }

    /// Reads a level set from a .vdb file: the grid called `name`, or the first float grid of
    /// level-set class. Errors: [`Error::Io`] for a missing file, [`Error::Format`] for a file
    /// OpenVDB cannot parse or that holds no such grid.
    pub fn read_vdb(path: impl AsRef<Path>, name: Option<&str>) -> Result<Self> {
        let path = path.as_ref();
        // OpenVDB reports a missing file as a generic IoError; check first for a clear message.
        std::fs::metadata(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
        Self::wrap(bridge::read_vdb(utf8(path)?, name.unwrap_or(""))).map_err(|e| match e {
            Error::OpenVdb { kind, message } => {
                Error::Format { path: path.to_path_buf(), reason: format!("not a readable level set ({kind}: {message})") }
            }
            other => other,
        })
    }
}
