//! Surface paths as CSV, one row per point.

use std::io::{BufWriter, Write};

use levelset_grid::{PathLayer, Result};

use super::{check_paths, finite, stream_error, write_number};

/// Streams the paths as CSV with the header `x,y,z,nx,ny,nz,segment,section`: one row per
/// path point; `segment` numbers the paths across the file from 0, `section` is the path's
/// section index.
///
/// # Errors
///
/// [`levelset_grid::Error::InvalidParameter`] for a non-finite number or a path whose
/// normals do not match its points, [`levelset_grid::Error::Io`] when the writer fails.
pub fn write_paths_csv(w: impl Write, layers: &[PathLayer]) -> Result<()> {
    check_paths(layers)?;
    let mut w = BufWriter::with_capacity(1 << 16, w);
    w.write_all(b"x,y,z,nx,ny,nz,segment,section\n")
        .map_err(stream_error)?;
    for (segment, path) in layers.iter().flat_map(|l| &l.paths).enumerate() {
        for (p, n) in path.points.iter().zip(&path.normals) {
            for x in [p.x, p.y, p.z, n.x, n.y, n.z] {
                write_number(&mut w, finite("path value", x)?).map_err(stream_error)?;
                w.write_all(b",").map_err(stream_error)?;
            }
            writeln!(w, "{segment},{}", path.section).map_err(stream_error)?;
        }
    }
    w.flush().map_err(stream_error)
}
