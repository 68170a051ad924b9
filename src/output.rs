//! Output formats: slice JSON and SVG, surface-path JSON, CSV and SVG, and atomic file writes.
//!
//! The JSON formats (also read by external checkers; the crate documentation describes both):
//!
//! ```text
//! {"axis": "z", "voxel_size": 0.2, "level": 0.0,
//!  "layers": [{"position": 1.0, "contours": [[[u, v], [u, v], ...], ...]}]}
//! ```
//!
//! Rings are written without repeating their first point, in the section's (u, v) frame in
//! world units, wound as traced (outer boundaries clockwise, holes counter-clockwise). Only
//! finite numbers are written: a non-finite value is an error, never `NaN` in the file.
//!
//! ```
//! use levelset_grid::output::{write_slices_json, slices_svg, SvgOptions};
//! use levelset_grid::{Axis, LayerPlan, LevelSetGrid, SliceSettings};
//! use glam::DVec3;
//! let g = LevelSetGrid::sphere(DVec3::ZERO, 3.0, 0.2, 3.0)?;
//! let layers = g.slice(&SliceSettings::new(Axis::Z, LayerPlan::LayerHeight(1.0)), None)?;
//! let mut json = Vec::new();
//! write_slices_json(&mut json, Axis::Z, 0.2, 0.0, &layers)?;
//! assert!(json.starts_with(b"{\"axis\": \"z\", \"voxel_size\": 0.2, \"level\": 0.0"));
//! let svg = slices_svg(Axis::Z, &layers, &SvgOptions::default());
//! assert!(svg.starts_with("<svg") && svg.contains("fill-rule=\"evenodd\""));
//! # Ok::<(), levelset_grid::Error>(())
//! ```

use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::{Axis, Contour, Error, Layer, Result};

/// The path reported for write errors on a writer that is not a named file.
const STREAM: &str = "<output>";

pub(crate) fn io_err(source: std::io::Error) -> Error {
    Error::Io {
        path: PathBuf::from(STREAM),
        source,
    }
}

/// Writes a finite number as JSON (shortest representation that reads back exactly).
fn num(w: &mut impl Write, what: &'static str, x: f64) -> Result<()> {
    if !x.is_finite() {
        return Err(Error::param(
            what,
            format!("cannot write the non-finite number {x}"),
        ));
    }
    // Integral values keep a ".0" so that readers see floats; -0.0 is written as 0.0.
    let x = if x == 0.0 { 0.0 } else { x };
    if x.fract() == 0.0 && x.abs() < 1e15 {
        write!(w, "{x:.1}").map_err(io_err)
    } else {
        write!(w, "{x}").map_err(io_err)
    }
}

fn raw(w: &mut impl Write, s: &str) -> Result<()> {
    w.write_all(s.as_bytes()).map_err(io_err)
}

/// The points of a ring as written: a repeated closing point is dropped. `None` for rings
/// that then have fewer than 3 points (not a ring).
fn ring_points(r: &Contour) -> Option<&[crate::DVec2]> {
    let mut p = r.points.as_slice();
    if p.len() > 1 && p.first() == p.last() {
        p = &p[..p.len() - 1];
    }
    (p.len() >= 3).then_some(p)
}

/// Starts layer `i` of a JSON layer list: `{"position": p, "<key>": [`.
fn open_layer(w: &mut impl Write, i: usize, position: f64, key: &str) -> Result<()> {
    raw(
        w,
        if i == 0 {
            "\n  {\"position\": "
        } else {
            ",\n  {\"position\": "
        },
    )?;
    num(w, "position", position)?;
    raw(w, &format!(", \"{key}\": ["))
}

/// Streams the slice JSON to `w`: top-level keys `axis`, `voxel_size`, `level`
/// and `layers`; each layer `{"position": p, "contours": [[[u, v], ...], ...]}`.
///
/// Rings with fewer than 3 distinct points are left out, and a repeated first point is not
/// written. Errors: [`Error::InvalidParameter`] on a non-finite number (nothing sensible can
/// be written), [`Error::Io`] when the writer fails. Write to a file with
/// [`write_atomically`] so that a failure leaves no half-written file.
pub fn write_slices_json(
    w: impl Write,
    axis: Axis,
    voxel_size: f64,
    level: f64,
    layers: &[Layer],
) -> Result<()> {
    let mut w = BufWriter::with_capacity(1 << 16, w);
    write!(w, "{{\"axis\": \"{}\", \"voxel_size\": ", axis.name()).map_err(io_err)?;
    num(&mut w, "voxel_size", voxel_size)?;
    raw(&mut w, ", \"level\": ")?;
    num(&mut w, "level", level)?;
    raw(&mut w, ",\n \"layers\": [")?;
    for (i, layer) in layers.iter().enumerate() {
        open_layer(&mut w, i, layer.position, "contours")?;
        let mut first_ring = true;
        for ring in &layer.contours {
            let Some(points) = ring_points(ring) else {
                continue;
            };
            raw(&mut w, if first_ring { "[" } else { ", [" })?;
            first_ring = false;
            for (k, p) in points.iter().enumerate() {
                raw(&mut w, if k == 0 { "[" } else { ", [" })?;
                num(&mut w, "contour point", p.x)?;
                raw(&mut w, ", ")?;
                num(&mut w, "contour point", p.y)?;
                raw(&mut w, "]")?;
            }
            raw(&mut w, "]")?;
        }
        raw(&mut w, "]}")?;
    }
    raw(&mut w, if layers.is_empty() { "]}\n" } else { "\n ]}\n" })?;
    w.flush().map_err(io_err)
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
/// ```
/// use std::io::Write;
/// let dir = std::env::temp_dir().join(format!("lsg-doc-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let out = dir.join("a.txt");
/// levelset_grid::output::write_atomically(&out, |w| {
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

/// How [`slices_svg`] and the path pictures are drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct SvgOptions {
    /// The most layers drawn; when there are more, this many are picked evenly (first and
    /// last included). 0 draws all layers.
    pub max_layers: usize,
    /// Width of one layer's drawing (a thumbnail in the grid of layers), pixels.
    pub cell_px: f64,
    /// Columns of the thumbnail grid; 0 picks about a square grid.
    pub columns: usize,
    /// Name of the world unit, for the scale bar label (`"mm"`).
    pub units: String,
    /// Stroke colour of outer boundaries (clockwise rings).
    pub outer_color: String,
    /// Stroke colour of holes (counter-clockwise rings).
    pub hole_color: String,
    /// Fill colour of material (filled with the even-odd rule, so holes stay empty).
    pub fill_color: String,
}

impl Default for SvgOptions {
    fn default() -> Self {
        Self {
            max_layers: 36,
            cell_px: 240.0,
            columns: 0,
            units: "mm".into(),
            outer_color: "#1f4e9c".into(),
            hole_color: "#d62728".into(),
            fill_color: "#c6dbef".into(),
        }
    }
}

/// `count` indices in `0..n` spread evenly, first and last included (all when `count` is 0
/// or at least `n`).
pub fn pick_evenly(n: usize, count: usize) -> Vec<usize> {
    if count == 0 || count >= n {
        return (0..n).collect();
    }
    if count == 1 {
        return vec![0];
    }
    let mut out: Vec<usize> = (0..count)
        .map(|i| (i * (n - 1) + (count - 1) / 2) / (count - 1))
        .collect();
    out.dedup();
    out
}

/// The longest "nice" length (1, 2 or 5 × 10ⁿ) not above `target` (`target` > 0).
pub fn nice_length(target: f64) -> f64 {
    if !(target.is_finite() && target > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(target.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&l| l <= target * (1.0 + 1e-12))
        .unwrap_or(p)
}

/// Formats a number for an SVG attribute: a few decimals, no trailing zeros.
fn f(x: f64) -> String {
    if !x.is_finite() {
        return "0".into();
    }
    let s = format!("{x:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

/// Formats a length for a label: as short as it reads exactly.
fn label_len(x: f64) -> String {
    let s = format!("{x:.6}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// An axis-aligned world rectangle mapped to a pixel rectangle, v (or the second
/// coordinate) flipped so that it points up on screen.
#[derive(Debug, Clone, Copy)]
struct View {
    min: [f64; 2],
    max: [f64; 2],
    scale: f64,
    origin: [f64; 2],
}

impl View {
    fn fit(min: [f64; 2], max: [f64; 2], width_px: f64, origin: [f64; 2]) -> Self {
        let (mut min, mut max) = (min, max);
        for a in 0..2 {
            if !(min[a].is_finite() && max[a].is_finite()) || max[a] < min[a] {
                min[a] = 0.0;
                max[a] = 1.0;
            }
            if max[a] - min[a] < 1e-9 {
                min[a] -= 0.5;
                max[a] += 0.5;
            }
        }
        let scale = width_px / (max[0] - min[0]);
        Self {
            min,
            max,
            scale,
            origin,
        }
    }
    fn height_px(&self) -> f64 {
        (self.max[1] - self.min[1]) * self.scale
    }
    fn x(&self, u: f64) -> f64 {
        self.origin[0] + (u - self.min[0]) * self.scale
    }
    fn y(&self, v: f64) -> f64 {
        self.origin[1] + (self.max[1] - v) * self.scale
    }
    fn pt(&self, u: f64, v: f64) -> String {
        format!("{},{}", f(self.x(u)), f(self.y(v)))
    }
}

fn ring_d(view: &View, points: &[crate::DVec2], d: &mut String) {
    for (k, p) in points.iter().enumerate() {
        let _ = write!(
            d,
            "{}{} ",
            if k == 0 { "M" } else { "L" },
            view.pt(p.x, p.y)
        );
    }
    d.push_str("Z ");
}

/// A scale bar of a nice length about a quarter of `width_world`, with its left end at pixel
/// (x, y), labelled in `units`.
fn scale_bar(svg: &mut String, x: f64, y: f64, scale: f64, width_world: f64, units: &str) {
    let len = nice_length(width_world / 4.0);
    let px = len * scale;
    let _ = writeln!(
        svg,
        "<g class=\"scale-bar\" data-length=\"{}\"><path d=\"M{},{} v-4 M{},{} h{} M{},{} v-4\" stroke=\"black\" stroke-width=\"2\" fill=\"none\"/>\
         <text x=\"{}\" y=\"{}\" font-size=\"12\" font-family=\"sans-serif\" text-anchor=\"middle\">{} {}</text></g>",
        label_len(len),
        f(x),
        f(y),
        f(x),
        f(y),
        f(px),
        f(x + px),
        f(y),
        f(x + px / 2.0),
        f(y + 14.0),
        label_len(len),
        escape(units)
    );
}

/// The slices as an SVG picture: a grid of layer drawings (all layers, or
/// [`SvgOptions::max_layers`] picked evenly), all at one scale, in the (u, v) frame seen
/// normally (v up). Each layer is a `<g class="layer">` with `data-position`; material is
/// filled with the even-odd rule, outer boundaries (clockwise rings) are stroked in
/// [`SvgOptions::outer_color`] and holes in [`SvgOptions::hole_color`]. A scale bar in world
/// units is drawn below the grid.
pub fn slices_svg(axis: Axis, layers: &[Layer], opts: &SvgOptions) -> String {
    let picked = pick_evenly(layers.len(), opts.max_layers);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for &i in &picked {
        for r in &layers[i].contours {
            for p in &r.points {
                lo = [lo[0].min(p.x), lo[1].min(p.y)];
                hi = [hi[0].max(p.x), hi[1].max(p.y)];
            }
        }
    }
    let n = picked.len().max(1);
    let cols = if opts.columns > 0 {
        opts.columns.min(n)
    } else {
        (n as f64).sqrt().ceil() as usize
    }
    .max(1);
    let rows = n.div_ceil(cols);
    let cell = if opts.cell_px.is_finite() && opts.cell_px >= 16.0 {
        opts.cell_px
    } else {
        240.0
    };
    let pad = 0.05 * cell;
    let inner = cell - 2.0 * pad;
    let probe = View::fit(lo, hi, inner, [0.0, 0.0]);
    let label_h = 16.0;
    let cell_h = probe.height_px() + 2.0 * pad + label_h;
    let width = cols as f64 * cell;
    let height = rows as f64 * cell_h + 40.0;
    let (un, vn) = axis.frame();
    let names = ["x", "y", "z"];
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\" data-axis=\"{}\" data-u=\"{}\" data-v=\"{}\">",
        f(width),
        f(height),
        f(width),
        f(height),
        axis.name(),
        names[un],
        names[vn]
    );
    let _ = writeln!(svg, "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>");
    let stroke_w = (cell / 400.0).max(0.5);
    for (slot, &i) in picked.iter().enumerate() {
        let layer = &layers[i];
        let (cx, cy) = ((slot % cols) as f64 * cell, (slot / cols) as f64 * cell_h);
        let view = View::fit(lo, hi, inner, [cx + pad, cy + pad + label_h]);
        let (mut all, mut outer, mut holes) = (String::new(), String::new(), String::new());
        for r in &layer.contours {
            let Some(points) = ring_points(r) else {
                continue;
            };
            ring_d(&view, points, &mut all);
            ring_d(
                &view,
                points,
                if r.is_clockwise() {
                    &mut outer
                } else {
                    &mut holes
                },
            );
        }
        let _ = writeln!(
            svg,
            "<g class=\"layer\" id=\"layer-{i}\" data-index=\"{i}\" data-position=\"{}\">",
            layer.position
        );
        let _ = writeln!(
            svg,
            "<text x=\"{}\" y=\"{}\" font-size=\"12\" font-family=\"sans-serif\">{} = {}</text>",
            f(cx + pad),
            f(cy + pad + 10.0),
            axis.name(),
            label_len(layer.position)
        );
        if !all.is_empty() {
            let _ = writeln!(
                svg,
                "<path class=\"material\" d=\"{}\" fill=\"{}\" fill-rule=\"evenodd\" stroke=\"none\"/>",
                all.trim_end(),
                escape(&opts.fill_color)
            );
        }
        if !outer.is_empty() {
            let _ = writeln!(
                svg,
                "<path class=\"outer\" d=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{}\"/>",
                outer.trim_end(),
                escape(&opts.outer_color),
                f(stroke_w)
            );
        }
        if !holes.is_empty() {
            let _ = writeln!(
                svg,
                "<path class=\"hole\" d=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{}\"/>",
                holes.trim_end(),
                escape(&opts.hole_color),
                f(stroke_w)
            );
        }
        svg.push_str("</g>\n");
    }
    let legend_y = rows as f64 * cell_h + 16.0;
    scale_bar(
        &mut svg,
        10.0,
        legend_y,
        probe.scale,
        probe.max[0] - probe.min[0],
        &opts.units,
    );
    let _ = writeln!(
        svg,
        "<text x=\"{}\" y=\"{}\" font-size=\"12\" font-family=\"sans-serif\">{} of {} layers along {}; (u, v) = ({}, {}); \
         <tspan fill=\"{}\">outer</tspan> / <tspan fill=\"{}\">hole</tspan></text>",
        f(width.min(10.0 + 0.35 * width).max(140.0)),
        f(legend_y),
        picked.len(),
        layers.len(),
        axis.name(),
        names[un],
        names[vn],
        escape(&opts.outer_color),
        escape(&opts.hole_color)
    );
    svg.push_str("</svg>\n");
    svg
}

/// One surface path in world coordinates, as the path writers see it (borrowed from the
/// pathing module's `SurfacePath`, or from any other source).
#[derive(Debug, Clone, Copy)]
pub struct PathView<'a> {
    /// Index of the section the path lies on.
    pub section: usize,
    /// World position of that section along the sectioning axis.
    pub position: f64,
    /// Path points, world units.
    pub points: &'a [DVec3],
    /// Unit outward surface normals, one per point.
    pub normals: &'a [DVec3],
    /// Whether the path returns to its first point.
    pub closed: bool,
}

/// One section's paths and the surface points rejected by the tool-orientation constraint.
#[derive(Debug, Clone)]
pub struct PathLayerView<'a> {
    /// World position of the section along the axis.
    pub position: f64,
    /// The kept paths.
    pub paths: Vec<PathView<'a>>,
    /// Contour points whose normal is further than the tool's maximum angle from its axis.
    pub rejected: &'a [DVec3],
}

impl<'a> From<&'a crate::SurfacePath> for PathView<'a> {
    fn from(p: &'a crate::SurfacePath) -> Self {
        Self {
            section: p.section,
            position: p.position,
            points: &p.points,
            normals: &p.normals,
            closed: p.closed,
        }
    }
}

impl<'a> From<&'a crate::PathLayer> for PathLayerView<'a> {
    fn from(l: &'a crate::PathLayer) -> Self {
        Self {
            position: l.position,
            paths: l.paths.iter().map(PathView::from).collect(),
            rejected: &l.rejected,
        }
    }
}

/// Borrowed views of [`LevelSetGrid::surface_paths`](crate::LevelSetGrid::surface_paths)'s
/// result, for the path writers.
pub fn path_views(layers: &[crate::PathLayer]) -> Vec<PathLayerView<'_>> {
    layers.iter().map(PathLayerView::from).collect()
}

/// Maps a world point onto a picture's two axes.
type Projection = fn(DVec3) -> (f64, f64);

/// The header of a path file: axis, voxel size and the tool's orientation constraint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathHeader {
    /// Sectioning axis.
    pub axis: Axis,
    /// Voxel size of the grid, world units.
    pub voxel_size: f64,
    /// Tool axis O_t (world frame).
    pub tool_axis: DVec3,
    /// The largest angle allowed between a surface normal and the tool axis, degrees.
    pub max_angle_deg: f64,
}

impl PathHeader {
    /// The header for paths along `axis` on a grid of `voxel_size`, made with `tool`.
    pub fn new(axis: Axis, voxel_size: f64, tool: &crate::Tool) -> Self {
        Self {
            axis,
            voxel_size,
            tool_axis: tool.orientation(),
            max_angle_deg: tool.max_angle_deg(),
        }
    }
}

fn vec3(w: &mut impl Write, what: &'static str, p: DVec3) -> Result<()> {
    raw(w, "[")?;
    num(w, what, p.x)?;
    raw(w, ", ")?;
    num(w, what, p.y)?;
    raw(w, ", ")?;
    num(w, what, p.z)?;
    raw(w, "]")
}

fn check_path(p: &PathView<'_>) -> Result<()> {
    if p.points.len() != p.normals.len() {
        return Err(Error::param(
            "path",
            format!("{} points but {} normals", p.points.len(), p.normals.len()),
        ));
    }
    Ok(())
}

/// Streams the surface-path JSON: `{"axis", "voxel_size", "tool_axis",
/// "max_angle_deg", "layers": [{"position", "paths": [{"points": [[x, y, z], ...],
/// "normals": [[nx, ny, nz], ...]}]}]}`, world coordinates.
///
/// ```
/// use levelset_grid::output::{write_paths_json, PathHeader, PathLayerView, PathView};
/// use levelset_grid::Axis;
/// use glam::DVec3;
/// let pts = [DVec3::new(0.0, 1.0, 2.0), DVec3::new(1.0, 1.0, 2.0)];
/// let nrm = [DVec3::Z, DVec3::Z];
/// let layer = PathLayerView {
///     position: 1.0,
///     paths: vec![PathView { section: 0, position: 1.0, points: &pts, normals: &nrm, closed: false }],
///     rejected: &[],
/// };
/// let h = PathHeader { axis: Axis::Y, voxel_size: 0.2, tool_axis: DVec3::Z, max_angle_deg: 89.0 };
/// let mut out = Vec::new();
/// write_paths_json(&mut out, &h, &[layer])?;
/// let s = String::from_utf8(out).unwrap();
/// assert!(s.starts_with("{\"axis\": \"y\", \"voxel_size\": 0.2, \"tool_axis\": [0.0, 0.0, 1.0], \"max_angle_deg\": 89.0"));
/// # Ok::<(), levelset_grid::Error>(())
/// ```
pub fn write_paths_json(
    w: impl Write,
    header: &PathHeader,
    layers: &[PathLayerView<'_>],
) -> Result<()> {
    let mut w = BufWriter::with_capacity(1 << 16, w);
    write!(
        w,
        "{{\"axis\": \"{}\", \"voxel_size\": ",
        header.axis.name()
    )
    .map_err(io_err)?;
    num(&mut w, "voxel_size", header.voxel_size)?;
    raw(&mut w, ", \"tool_axis\": ")?;
    vec3(&mut w, "tool_axis", header.tool_axis)?;
    raw(&mut w, ", \"max_angle_deg\": ")?;
    num(&mut w, "max_angle_deg", header.max_angle_deg)?;
    raw(&mut w, ",\n \"layers\": [")?;
    for (i, layer) in layers.iter().enumerate() {
        open_layer(&mut w, i, layer.position, "paths")?;
        for (j, path) in layer.paths.iter().enumerate() {
            check_path(path)?;
            raw(
                &mut w,
                if j == 0 {
                    "{\"points\": ["
                } else {
                    ", {\"points\": ["
                },
            )?;
            for (k, p) in path.points.iter().enumerate() {
                if k > 0 {
                    raw(&mut w, ", ")?;
                }
                vec3(&mut w, "path point", *p)?;
            }
            raw(&mut w, "], \"normals\": [")?;
            for (k, n) in path.normals.iter().enumerate() {
                if k > 0 {
                    raw(&mut w, ", ")?;
                }
                vec3(&mut w, "path normal", *n)?;
            }
            raw(&mut w, "]}")?;
        }
        raw(&mut w, "]}")?;
    }
    raw(&mut w, if layers.is_empty() { "]}\n" } else { "\n ]}\n" })?;
    w.flush().map_err(io_err)
}

/// Streams the paths as CSV with the header `x,y,z,nx,ny,nz,segment,section`: one row per
/// path point; `segment` numbers the paths across the file from 0, `section` is the path's
/// section index.
pub fn write_paths_csv(w: impl Write, layers: &[PathLayerView<'_>]) -> Result<()> {
    let mut w = BufWriter::with_capacity(1 << 16, w);
    raw(&mut w, "x,y,z,nx,ny,nz,segment,section\n")?;
    let mut segment = 0usize;
    for layer in layers {
        for path in &layer.paths {
            check_path(path)?;
            for (p, n) in path.points.iter().zip(path.normals) {
                for x in [p.x, p.y, p.z, n.x, n.y, n.z] {
                    num(&mut w, "path value", x)?;
                    raw(&mut w, ",")?;
                }
                writeln!(w, "{segment},{}", path.section).map_err(io_err)?;
            }
            segment += 1;
        }
    }
    w.flush().map_err(io_err)
}

/// The paths as an SVG picture with two projections: top (x right, y up) and side (x right,
/// z up), at one scale. Kept paths are polylines (`class="path"`) with their normals drawn as
/// short ticks (`class="normals"`); rejected points are red crosses (`class="rejected"`).
/// Each section is a `<g class="layer">` with `data-position`; a scale bar is drawn below.
/// [`SvgOptions::cell_px`] sets each projection's width.
pub fn paths_svg(header: &PathHeader, layers: &[PathLayerView<'_>], opts: &SvgOptions) -> String {
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for l in layers {
        for p in l
            .paths
            .iter()
            .flat_map(|p| p.points.iter())
            .chain(l.rejected)
        {
            if p.is_finite() {
                lo = lo.min(*p);
                hi = hi.max(*p);
            }
        }
    }
    if lo.x > hi.x {
        (lo, hi) = (DVec3::ZERO, DVec3::ONE);
    }
    let width = (opts.cell_px * 2.0).max(200.0);
    let pad = 20.0;
    let ext = (hi - lo).max_element().max(1e-9);
    let tick = 0.03 * ext;
    let top = View::fit([lo.x, lo.y], [hi.x, hi.y], width, [pad, pad + 18.0]);
    let side_y = top.origin[1] + top.height_px() + 40.0;
    let side = View {
        min: [lo.x, lo.z],
        max: [hi.x, hi.z.max(lo.z + 1e-9)],
        scale: top.scale,
        origin: [pad, side_y],
    };
    let total_h = side.origin[1] + side.height_px() + 60.0;
    let total_w = width + 2.0 * pad;
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\" data-axis=\"{}\" \
         data-tool-axis=\"{} {} {}\" data-max-angle-deg=\"{}\">",
        f(total_w),
        f(total_h),
        f(total_w),
        f(total_h),
        header.axis.name(),
        header.tool_axis.x,
        header.tool_axis.y,
        header.tool_axis.z,
        header.max_angle_deg
    );
    let _ = writeln!(svg, "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>");
    let views: [(&str, &View, Projection); 2] = [
        ("top (x, y)", &top, |p| (p.x, p.y)),
        ("side (x, z)", &side, |p| (p.x, p.z)),
    ];
    let cross = 1.5;
    for (name, view, proj) in views {
        let _ = writeln!(
            svg,
            "<g class=\"projection\" data-view=\"{}\"><text x=\"{}\" y=\"{}\" font-size=\"13\" font-family=\"sans-serif\">{}</text>",
            &name[..name.find(' ').unwrap_or(name.len())],
            f(pad),
            f(view.origin[1] - 6.0),
            name
        );
        for l in layers {
            let _ = writeln!(svg, "<g class=\"layer\" data-position=\"{}\">", l.position);
            let (mut d, mut ticks, mut rej) = (String::new(), String::new(), String::new());
            for p in &l.paths {
                for (k, q) in p.points.iter().enumerate() {
                    let (u, v) = proj(*q);
                    let _ = write!(d, "{}{} ", if k == 0 { "M" } else { "L" }, view.pt(u, v));
                }
                if p.closed && p.points.len() > 2 {
                    d.push_str("Z ");
                }
                for (q, n) in p.points.iter().zip(p.normals) {
                    let (u0, v0) = proj(*q);
                    let (u1, v1) = proj(*q + *n * tick);
                    let _ = write!(ticks, "M{} L{} ", view.pt(u0, v0), view.pt(u1, v1));
                }
            }
            for q in l.rejected {
                let (u, v) = proj(*q);
                let (x, y) = (view.x(u), view.y(v));
                let _ = write!(
                    rej,
                    "M{},{} l{},{} M{},{} l{},{} ",
                    f(x - cross),
                    f(y - cross),
                    f(2.0 * cross),
                    f(2.0 * cross),
                    f(x - cross),
                    f(y + cross),
                    f(2.0 * cross),
                    f(-2.0 * cross)
                );
            }
            // Rejected points underneath, the kept path on top, so the path stays visible.
            if !rej.is_empty() {
                let _ = writeln!(
                    svg,
                    "<path class=\"rejected\" d=\"{}\" stroke=\"{}\" stroke-width=\"0.6\" stroke-opacity=\"0.45\" fill=\"none\"/>",
                    rej.trim_end(),
                    escape(&opts.hole_color)
                );
            }
            if !ticks.is_empty() {
                let _ = writeln!(
                    svg,
                    "<path class=\"normals\" d=\"{}\" stroke=\"#2ca02c\" stroke-width=\"0.5\" fill=\"none\"/>",
                    ticks.trim_end()
                );
            }
            if !d.is_empty() {
                let _ = writeln!(
                    svg,
                    "<path class=\"path\" d=\"{}\" stroke=\"{}\" stroke-width=\"1.5\" fill=\"none\"/>",
                    d.trim_end(),
                    escape(&opts.outer_color)
                );
            }
            svg.push_str("</g>\n");
        }
        svg.push_str("</g>\n");
    }
    let legend_y = total_h - 36.0;
    scale_bar(&mut svg, pad, legend_y, top.scale, hi.x - lo.x, &opts.units);
    let _ = writeln!(
        svg,
        "<text x=\"{}\" y=\"{}\" font-size=\"12\" font-family=\"sans-serif\"><tspan fill=\"{}\">kept path</tspan>, \
         <tspan fill=\"#2ca02c\">normals</tspan>, <tspan fill=\"{}\">rejected (angle &gt; {}°)</tspan>; sections along {}</text>",
        f(pad + 180.0),
        f(legend_y),
        escape(&opts.outer_color),
        escape(&opts.hole_color),
        header.max_angle_deg,
        header.axis.name()
    );
    svg.push_str("</svg>\n");
    svg
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{DVec2, Ring};

    #[test]
    fn nice_lengths() {
        assert_eq!(nice_length(7.0), 5.0);
        assert_eq!(nice_length(3.0), 2.0);
        assert_eq!(nice_length(1.5), 1.0);
        assert_eq!(nice_length(0.06), 0.05);
        assert_eq!(nice_length(20.0), 20.0);
    }

    #[test]
    fn picks_evenly() {
        assert_eq!(pick_evenly(10, 3), vec![0, 5, 9]);
        assert_eq!(pick_evenly(3, 10), vec![0, 1, 2]);
        assert_eq!(pick_evenly(5, 0).len(), 5);
        assert_eq!(pick_evenly(100, 36).len(), 36);
    }

    #[test]
    fn json_drops_repeated_point_and_rejects_nan() {
        let ring = Ring::new(vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(0.0, 1.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(0.0, 0.0),
        ]);
        let layer = Layer {
            position: 1.0,
            contours: vec![ring],
            dropped_specks: 0,
        };
        let mut out = Vec::new();
        write_slices_json(&mut out, Axis::Z, 0.2, 0.0, std::slice::from_ref(&layer)).unwrap();
        let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
        assert_eq!(v["layers"][0]["contours"][0].as_array().unwrap().len(), 3);
        assert_eq!(v["layers"][0]["position"], 1.0);
        let mut bad = layer;
        bad.position = f64::NAN;
        assert!(write_slices_json(Vec::new(), Axis::Z, 0.2, 0.0, &[bad]).is_err());
    }
}
