//! `lsg`: the levelset-grid command line; its README describes the commands and formats.
//!
//! ```text
//! lsg demo [--out DIR]
//! lsg convert MODEL OUT.vdb [--voxel H] [--half-width W] [--scale S]
//!             [--sign auto|flood|exact|winding]
//! lsg info MODEL|FILE.vdb
//! lsg slice MODEL [--axis z] [--step MM | --every N] [--from MM] [--to MM] [--level D] [--feature-angle DEG | --no-corners]
//!                 [--format json|svg] [-o OUT]
//! lsg path MODEL [--axis y] [--every N] [--tool-axis X,Y,Z] [--max-angle DEG]
//!                [--simplify TOL] [--format json|csv|svg] [-o OUT]
//! lsg mesh MODEL|FILE.vdb OUT.stl|OUT.obj [--adaptivity A] [--level D]
//! ```

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::{Args, Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use levelset_grid::write_atomically;
use levelset_grid::{
    Axis, BuildSettings, Layer, LayerPlan, LevelSetGrid, MeshSettings, Progress, SignMode,
    SignReport, SliceSettings, TriangleMesh,
};

/// `println!` for everything lsg prints on stdout: returns a [`CliResult`] so that a closed
/// stdout ends the program quietly (see [`stdout_error`]) instead of panicking.
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::say(format_args!($($arg)*))
    };
}

mod hybrid;
mod output;
mod paths;

/// Command-line errors: a message for one line on stderr.
type CliResult<T> = Result<T, String>;

fn lib(e: levelset_grid::Error) -> String {
    e.to_string()
}

#[derive(Parser, Debug)]
#[command(
    name = "lsg",
    version,
    about = "Level-set grids for hybrid manufacturing: convert, inspect, slice and path parts"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Builds the built-in demo part, prints its figures and writes pictures and JSON.
    Demo {
        /// Output directory.
        #[arg(long, default_value = "demo-out")]
        out: PathBuf,
    },
    /// Converts a mesh into a level-set .vdb file.
    Convert {
        /// The model: .stl, .obj (or .vdb, re-written).
        model: PathBuf,
        /// The .vdb file to write.
        out: PathBuf,
        #[command(flatten)]
        build: BuildArgs,
    },
    /// Prints a model's or a .vdb file's figures: voxel size, bbox, active voxels, memory, band
    /// (and, as JSON, volume and area).
    Info {
        /// The model: .stl, .obj or .vdb.
        model: PathBuf,
        #[command(flatten)]
        build: BuildArgs,
        /// Output format: text lines, or one JSON object with volume_mm3 and area_mm2.
        #[arg(long, value_enum, default_value = "text")]
        format: InfoFormat,
    },
    /// Slices a model into layers of closed contours (JSON or SVG).
    Slice(SliceArgs),
    /// Writes the grid's zero surface as a closed triangle mesh (binary STL or OBJ); prints
    /// its triangles, vertices and volume.
    Mesh(MeshArgs),
    /// Surface paths on section curves, filtered by the tool's orientation (JSON, CSV or SVG).
    Path(paths::PathArgs),
    /// Checks tool poses (cutter and holder) against the part: verdicts CSV.
    Check(hybrid::CheckArgs),
    /// Drop-cutter: the lowest gouge-free tip height at given points or on a raster.
    Drop(hybrid::DropArgs),
    /// The part built up to a height: prints the partial part's volume.
    Partial(hybrid::PartialArgs),
    /// A collision-free alternative to a planned path: colliding stretches lifted.
    Avoid(hybrid::AvoidArgs),
    /// Removes what a cutter sweeps along straight moves: prints the removed volume.
    Remove(hybrid::RemoveArgs),
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum InfoFormat {
    Text,
    Json,
}

/// How a model is read and, for meshes, built.
#[derive(Args, Debug, Clone)]
struct BuildArgs {
    /// Voxel size H (world units), for meshes.
    #[arg(long = "voxel", value_name = "H", default_value_t = 0.2, value_parser = positive)]
    voxel: f64,
    /// Narrow-band half width in voxels (at least 1), for meshes.
    #[arg(long = "half-width", value_name = "W", default_value_t = 3.0, value_parser = at_least_one)]
    half_width: f64,
    /// Scale applied to a mesh on reading (25.4: inches to mm).
    #[arg(long, value_name = "S", default_value_t = 1.0, value_parser = positive)]
    scale: f64,
    /// The grid to read from a .vdb file (default: the first float level set).
    #[arg(long, value_name = "NAME")]
    grid: Option<String>,
    /// How a mesh's inside is decided: auto (the default: exact for closed meshes, winding
    /// otherwise), flood (OpenVDB's own: fills narrow gaps, loses open meshes' interior),
    /// exact (closed meshes only) or winding.
    #[arg(long, value_name = "MODE", default_value = "auto", value_parser = parse_sign)]
    sign: SignMode,
}

#[derive(Args, Debug)]
struct SliceArgs {
    /// The model: .stl, .obj or .vdb.
    model: PathBuf,
    #[command(flatten)]
    build: BuildArgs,
    /// Slicing axis.
    #[arg(long, default_value = "z", value_parser = parse_axis)]
    axis: Axis,
    /// Layer height MM: layers at mid-heights from the part's bottom.
    #[arg(long, value_name = "MM", value_parser = positive, conflicts_with = "every")]
    step: Option<f64>,
    /// Every N-th voxel plane (default: every plane).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    every: Option<u32>,
    /// Lowest position sliced (world units).
    #[arg(long, value_name = "MM", value_parser = finite, allow_negative_numbers = true)]
    from: Option<f64>,
    /// Highest position sliced (world units).
    #[arg(long, value_name = "MM", value_parser = finite, allow_negative_numbers = true)]
    to: Option<f64>,
    /// Iso level traced (world units; negative is inside the surface).
    #[arg(long, value_name = "D", default_value_t = 0.0, value_parser = finite, allow_negative_numbers = true)]
    level: f64,
    /// Keep corners where the contour's normals turn by more than DEG degrees.
    #[arg(long, value_name = "DEG", default_value_t = levelset_grid::levelset_contour::DEFAULT_FEATURE_ANGLE_DEG, value_parser = finite)]
    feature_angle: f64,
    /// Plain marching squares: cut corners, every point on a cell edge.
    #[arg(long, conflicts_with = "feature_angle")]
    no_corners: bool,
    /// Output format (default: from the -o extension, else json).
    #[arg(long, value_enum)]
    format: Option<SliceFormat>,
    /// Output file (default or `-`: stdout).
    #[arg(short = 'o', long = "out", value_name = "OUT")]
    out: Option<PathBuf>,
}

#[derive(Args, Debug)]
struct MeshArgs {
    /// The model: .stl, .obj or .vdb.
    model: PathBuf,
    /// The mesh to write: .stl (binary) or .obj.
    out: PathBuf,
    #[command(flatten)]
    build: BuildArgs,
    /// Adaptivity in [0, 1]: 0 puts a vertex in every voxel the surface crosses; larger values
    /// merge flatter regions into fewer triangles.
    #[arg(long, value_name = "A", default_value_t = 0.0, value_parser = unit_interval)]
    adaptivity: f64,
    /// Iso level meshed (world units; negative is inside the surface).
    #[arg(long, value_name = "D", default_value_t = 0.0, value_parser = finite, allow_negative_numbers = true)]
    level: f64,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum SliceFormat {
    Json,
    Svg,
}

fn parse_sign(s: &str) -> Result<SignMode, String> {
    s.trim().parse().map_err(lib)
}

fn positive(s: &str) -> Result<f64, String> {
    let x: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number"))?;
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(format!("must be a finite number > 0, got {s}"))
    }
}

fn at_least_one(s: &str) -> Result<f64, String> {
    let x: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number"))?;
    if x.is_finite() && x >= 1.0 {
        Ok(x)
    } else {
        Err(format!("must be at least 1 voxel, got {s}"))
    }
}

fn finite(s: &str) -> Result<f64, String> {
    let x: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number"))?;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(format!("must be a finite number, got {s}"))
    }
}

fn unit_interval(s: &str) -> Result<f64, String> {
    let x = finite(s)?;
    if (0.0..=1.0).contains(&x) {
        Ok(x)
    } else {
        Err(format!("must be in [0, 1], got {s}"))
    }
}

fn parse_axis(s: &str) -> Result<Axis, String> {
    s.parse::<Axis>()
        .map_err(|_| format!("expected x, y or z, got `{s}`"))
}

/// Whether progress bars are shown: only when stderr is a terminal.
fn interactive() -> bool {
    std::io::stderr().is_terminal()
}

fn bar(len: u64, msg: &'static str) -> Option<ProgressBar> {
    if !interactive() {
        return None;
    }
    let pb = ProgressBar::new(len);
    let style = ProgressStyle::with_template("{msg:>10} [{bar:40}] {pos}/{len} {elapsed}")
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ");
    pb.set_style(style);
    pb.set_message(msg);
    pb.enable_steady_tick(Duration::from_millis(200));
    Some(pb)
}

/// A progress bar of `len` units (when stderr is a terminal) and the [`Progress`] that drives
/// it from a library call's fractions.
fn bar_progress(len: u64, msg: &'static str) -> (Option<ProgressBar>, Progress) {
    let pb = bar(len, msg);
    let progress = match &pb {
        Some(pb) => {
            let pb = pb.clone();
            Progress::new().on_report(move |f| pb.set_position((f * len as f64).round() as u64))
        }
        None => Progress::new(),
    };
    (pb, progress)
}

/// A model read from the command line: the grid, and the mesh when it came from one.
struct Model {
    grid: LevelSetGrid,
    mesh: Option<TriangleMesh>,
    build_time: Option<Duration>,
    /// What the build's sign step did (meshes only).
    sign: Option<SignReport>,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Mesh,
    Vdb,
}

fn kind(path: &Path) -> CliResult<Kind> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("stl") | Some("obj") => Ok(Kind::Mesh),
        Some("vdb") => Ok(Kind::Vdb),
        _ => Err(format!(
            "{}: unknown model format (expected .stl, .obj or .vdb)",
            path.display()
        )),
    }
}

fn read_mesh(path: &Path, scale: f64) -> CliResult<TriangleMesh> {
    let mesh = TriangleMesh::from_path(path).map_err(lib)?;
    if scale == 1.0 {
        Ok(mesh)
    } else {
        mesh.scaled(scale as f32).map_err(lib)
    }
}

/// The grid of a mesh, its build time and sign report; the report's warnings go to stderr.
fn build(mesh: &TriangleMesh, args: &BuildArgs) -> CliResult<(LevelSetGrid, Duration, SignReport)> {
    let (pb, progress) = bar_progress(1000, "building");
    let settings = BuildSettings::new(args.voxel)
        .half_width(args.half_width)
        .sign(args.sign)
        .progress(progress);
    let t = Instant::now();
    let built = LevelSetGrid::from_mesh_with_report(mesh, &settings);
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    let (grid, report) = built.map_err(lib)?;
    for w in &report.warnings {
        eprintln!("lsg: warning: {w}");
    }
    Ok((grid, t.elapsed(), report))
}

fn load(path: &Path, args: &BuildArgs) -> CliResult<Model> {
    match kind(path)? {
        Kind::Vdb => {
            let grid = LevelSetGrid::read_vdb(path, args.grid.as_deref()).map_err(lib)?;
            Ok(Model {
                grid,
                mesh: None,
                build_time: None,
                sign: None,
            })
        }
        Kind::Mesh => {
            let mesh = read_mesh(path, args.scale)?;
            let (grid, t, report) = build(&mesh, args)?;
            Ok(Model {
                grid,
                mesh: Some(mesh),
                build_time: Some(t),
                sign: Some(report),
            })
        }
    }
}

/// The mesh's exact extent along `axis`, world units.
fn mesh_extent(mesh: &TriangleMesh, axis: Axis) -> (f64, f64) {
    let (lo, hi) = mesh.bbox();
    let a = axis.index();
    (f64::from(lo[a]), f64::from(hi[a]))
}

/// Writes to `out` atomically, or to stdout when `None` or `-`.
fn emit(
    out: Option<&Path>,
    write: impl FnOnce(&mut dyn Write) -> levelset_grid::Result<()>,
) -> CliResult<()> {
    match out.filter(|p| p.as_os_str() != "-") {
        Some(p) => write_atomically(p, write).map_err(lib),
        None => {
            let stdout = std::io::stdout();
            let mut lock = stdout.lock();
            write(&mut lock).map_err(|e| match e {
                levelset_grid::Error::Io { source, .. } => stdout_error(&source),
                other => other.to_string(),
            })?;
            lock.flush().map_err(|e| stdout_error(&e))
        }
    }
}

fn slice_layers(grid: &LevelSetGrid, settings: &SliceSettings) -> CliResult<Vec<Layer>> {
    let count = grid.layer_positions(settings).map_err(lib)?.len();
    let (pb, progress) = bar_progress(count as u64, "slicing");
    let layers = grid.slice(&SliceSettings {
        progress,
        ..settings.clone()
    });
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    layers.map_err(lib)
}

fn mib(bytes: u64) -> String {
    format!("{:.1} MiB", bytes as f64 / f64::from(1u32 << 20))
}

fn grid_figures(grid: &LevelSetGrid) -> CliResult<Vec<(&'static str, String)>> {
    let h = grid.voxel_size();
    let mut v = vec![
        ("voxel size", format!("{h}")),
        (
            "half width",
            format!(
                "{} voxels (background {})",
                fmt_g(grid.half_width()),
                grid.background()
            ),
        ),
        ("active voxels", grid.active_voxel_count().to_string()),
        ("leaf nodes", grid.leaf_count().to_string()),
        ("memory", mib(grid.memory_usage())),
    ];
    match grid.index_bbox().map_err(lib)? {
        Some(b) => {
            v.push((
                "index bbox",
                format!(
                    "[{}, {}, {}] .. [{}, {}, {}]",
                    b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z
                ),
            ));
            let (lo, hi) = (b.min.as_dvec3() * h, b.max.as_dvec3() * h);
            v.push((
                "world bbox",
                format!(
                    "({}) .. ({}) (voxel centres)",
                    fmt3(lo.to_array()),
                    fmt3(hi.to_array())
                ),
            ));
        }
        None => v.push(("bbox", "empty grid".into())),
    }
    Ok(v)
}

/// The message for a failed write to stdout; empty (exit quietly) when the reader went away,
/// as in `lsg slice part.stl | head`.
fn stdout_error(e: &std::io::Error) -> String {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        String::new()
    } else {
        format!("writing to stdout: {e}")
    }
}

/// Writes one line to stdout (use [`say!`]).
fn say(line: std::fmt::Arguments) -> CliResult<()> {
    let mut out = std::io::stdout().lock();
    writeln!(out, "{line}")
        .and_then(|()| out.flush())
        .map_err(|e| stdout_error(&e))
}

fn fmt_g(x: f64) -> String {
    let s = format!("{:.4}", x + 0.0);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

fn fmt3(p: [f64; 3]) -> String {
    format!("{}, {}, {}", fmt_g(p[0]), fmt_g(p[1]), fmt_g(p[2]))
}

fn print_figures(rows: &[(&str, String)]) -> CliResult<()> {
    for (k, v) in rows {
        say!("{:<15} {v}", format!("{k}:"))?;
    }
    Ok(())
}

/// The rows of `lsg info` for a build's sign report.
fn sign_rows(r: &SignReport) -> Vec<(&'static str, String)> {
    let t = &r.topology;
    let mut rows = vec![
        (
            "edges",
            format!(
                "{} boundary, {} non-manifold, {} misoriented; {} shells",
                t.boundary_edges, t.non_manifold_edges, t.misoriented_edges, t.shells
            ),
        ),
        (
            "sign",
            match (r.requested, r.overlapping_shells) {
                (SignMode::Auto, true) => {
                    format!(
                        "{} (picked by auto: closed, but its shells overlap)",
                        r.used
                    )
                }
                (SignMode::Auto, false) => format!("{} (picked by auto)", r.used),
                _ => r.used.to_string(),
            },
        ),
        (
            "sign corrected",
            format!(
                "{} of {} band voxels ({} to inside, {} to outside)",
                r.corrected_voxels(),
                r.band_voxels,
                r.corrected_to_inside,
                r.corrected_to_outside
            ),
        ),
    ];
    if r.restored_voxels > 0 {
        rows.push((
            "sign restored",
            format!(
                "{} band voxels OpenVDB had dropped (in filled gaps, at cavity walls)",
                r.restored_voxels
            ),
        ));
    }
    if r.used == SignMode::Winding {
        rows.push((
            "ambiguous",
            format!(
                "{} band voxels (winding number 0.25..0.75), {} of them joined to the material; \
                 {} evaluations",
                r.ambiguous_voxels, r.joined_voxels, r.winding_evaluations
            ),
        ));
    }
    rows.extend(r.warnings.iter().map(|w| ("warning", w.clone())));
    rows
}

fn cmd_info(model: &Path, args: &BuildArgs) -> CliResult<()> {
    let mut rows: Vec<(&str, String)> = vec![("file", model.display().to_string())];
    let m = load(model, args)?;
    if let Some(mesh) = &m.mesh {
        let (lo, hi) = mesh.bbox();
        rows.push(("triangles", mesh.triangle_count().to_string()));
        rows.push((
            "closed",
            if mesh.is_closed() {
                "yes".into()
            } else {
                "no (open or non-manifold edges)".into()
            },
        ));
        if let Some(r) = &m.sign {
            rows.extend(sign_rows(r));
        }
        rows.push((
            "mesh bbox",
            format!(
                "({}) .. ({}), size {}",
                fmt3(lo.as_dvec3().to_array()),
                fmt3(hi.as_dvec3().to_array()),
                fmt3((hi - lo).as_dvec3().to_array())
            ),
        ));
    }
    let name = m.grid.name().map_err(lib)?;
    if !name.is_empty() {
        rows.push(("grid", name));
    }
    rows.extend(grid_figures(&m.grid)?);
    if let Some(t) = m.build_time {
        rows.push(("build time", format!("{:.2} s", t.as_secs_f64())));
    }
    let kernels = if LevelSetGrid::vector_kernels_active() {
        "AVX-512"
    } else {
        "scalar"
    };
    rows.push(("point kernels", kernels.into()));
    print_figures(&rows)
}

fn cmd_convert(model: &Path, out: &Path, args: &BuildArgs) -> CliResult<()> {
    if out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
        != Some("vdb")
    {
        return Err(format!("{}: the output must be a .vdb file", out.display()));
    }
    let mut m = load(model, args)?;
    if m.grid.name().map_err(lib)?.is_empty() {
        let stem = model
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("levelset");
        m.grid.set_name(stem).map_err(lib)?;
    }
    m.grid.write_vdb(out).map_err(lib)?;
    eprintln!(
        "lsg: wrote {} ({} active voxels, voxel size {}{})",
        out.display(),
        m.grid.active_voxel_count(),
        m.grid.voxel_size(),
        m.build_time
            .map(|t| format!(", built in {:.2} s", t.as_secs_f64()))
            .unwrap_or_default()
    );
    Ok(())
}

fn cmd_mesh(a: &MeshArgs) -> CliResult<()> {
    // Checked before the (possibly long) build; the library refuses other extensions too.
    let ext = a
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("stl" | "obj")) {
        return Err(format!(
            "{}: the output must be a .stl or .obj file",
            a.out.display()
        ));
    }
    let m = load(&a.model, &a.build)?;
    let settings = MeshSettings {
        adaptivity: a.adaptivity,
        isovalue: a.level,
    };
    let t = Instant::now();
    let mesh = m.grid.to_mesh(&settings).map_err(lib)?;
    let elapsed = t.elapsed();
    mesh.write_to_path(&a.out).map_err(lib)?;
    // The grid's measure is that of its zero surface: compared only at level 0.
    let grid = if a.level == 0.0 {
        let v = m.grid.measure().map_err(lib)?.volume;
        format!(
            " (grid {v:.4} mm3, {:+.3} %)",
            100.0 * (mesh.volume() / v - 1.0)
        )
    } else {
        String::new()
    };
    say!(
        "meshed {} triangles, {} vertices in {:.1} ms; volume {:.4} mm3{grid}",
        mesh.triangle_count(),
        mesh.vertices().len(),
        elapsed.as_secs_f64() * 1e3,
        mesh.volume()
    )?;
    eprintln!("lsg: wrote {}", a.out.display());
    Ok(())
}

fn slice_format(format: Option<SliceFormat>, out: Option<&Path>) -> SliceFormat {
    format.unwrap_or_else(
        || match out.and_then(|p| p.extension()).and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("svg") => SliceFormat::Svg,
            _ => SliceFormat::Json,
        },
    )
}

fn cmd_slice(a: &SliceArgs) -> CliResult<()> {
    let m = load(&a.model, &a.build)?;
    let plan = match (a.step, a.every) {
        (Some(t), _) => LayerPlan::LayerHeight(t),
        (None, Some(n)) => LayerPlan::EveryNthPlane(n),
        (None, None) => LayerPlan::EveryNthPlane(1),
    };
    if let (Some(f), Some(t)) = (a.from, a.to) {
        if f > t {
            return Err(format!("--from {f} is above --to {t}"));
        }
    }
    let mut settings = SliceSettings::new(a.axis, plan);
    settings.from = a.from;
    settings.to = a.to;
    settings.level = a.level;
    settings.feature_angle_deg = (!a.no_corners).then_some(a.feature_angle);
    settings.extent = m.mesh.as_ref().map(|mesh| mesh_extent(mesh, a.axis));
    let layers = slice_layers(&m.grid, &settings)?;
    let h = m.grid.voxel_size();
    match slice_format(a.format, a.out.as_deref()) {
        SliceFormat::Json => emit(a.out.as_deref(), |w| {
            output::write_slices_json(w, a.axis, h, a.level, &layers)
        }),
        SliceFormat::Svg => {
            let svg = output::slices_svg(a.axis, &layers, &output::SvgOptions::default());
            emit(a.out.as_deref(), |w| {
                w.write_all(svg.as_bytes()).map_err(output::stream_error)
            })
        }
    }
}

/// Writes `text` to `path` atomically (the demo's pictures).
fn write_text(path: &Path, text: &str) -> CliResult<()> {
    write_atomically(path, |w| {
        w.write_all(text.as_bytes())
            .map_err(|source| levelset_grid::Error::Io {
                path: path.to_path_buf(),
                source,
            })
    })
    .map_err(lib)
}

fn cmd_demo(out: &Path) -> CliResult<()> {
    let h = 0.2;
    say!("lsg demo: 60 x 40 x 8 mm plate, 4 through-holes of 8 mm, dome of radius 14 mm; voxel size {h} mm")?;
    let t = Instant::now();
    let spinner = interactive().then(|| {
        let pb = ProgressBar::new_spinner();
        pb.set_message("building the demo part");
        pb.enable_steady_tick(Duration::from_millis(120));
        pb
    });
    let grid = LevelSetGrid::demo_part(h);
    if let Some(pb) = spinner {
        pb.finish_and_clear();
    }
    let mut grid = grid.map_err(lib)?;
    let build_time = t.elapsed();
    let mut rows = grid_figures(&grid)?;
    rows.push(("build time", format!("{:.2} s", build_time.as_secs_f64())));
    print_figures(&rows)?;

    std::fs::create_dir_all(out)
        .map_err(|e| format!("{}: cannot create the output directory: {e}", out.display()))?;
    grid.set_name("demo_part").map_err(lib)?;
    let vdb = out.join("demo.vdb");
    grid.write_vdb(&vdb).map_err(lib)?;
    say!("wrote {}", vdb.display())?;

    let layer = 0.3;
    let mut settings = SliceSettings::new(Axis::Z, LayerPlan::LayerHeight(layer));
    // The part is built from analytic boxes: its exact extent along z is known.
    settings.extent = Some((0.0, 18.0));
    let t = Instant::now();
    let layers = slice_layers(&grid, &settings)?;
    let rings: usize = layers.iter().map(|l| l.contours.len()).sum();
    say!(
        "sliced {} layers of {layer} mm along z in {:.2} s: {rings} contours, {} holes",
        layers.len(),
        t.elapsed().as_secs_f64(),
        layers
            .iter()
            .flat_map(|l| &l.contours)
            .filter(|r| !r.is_clockwise())
            .count()
    )?;
    let json = out.join("slices.json");
    write_atomically(&json, |w| {
        output::write_slices_json(w, Axis::Z, h, 0.0, &layers)
    })
    .map_err(lib)?;
    say!("wrote {}", json.display())?;
    let svg = out.join("slices.svg");
    let pic = output::slices_svg(
        Axis::Z,
        &layers,
        &output::SvgOptions {
            max_layers: 16,
            ..output::SvgOptions::default()
        },
    );
    write_text(&svg, &pic)?;
    say!("wrote {}", svg.display())?;
    paths::demo_paths(&grid, out)?;
    hybrid::demo_cell(out)?;
    Ok(())
}

fn run(cli: Cli) -> CliResult<()> {
    match cli.command {
        Command::Demo { out } => cmd_demo(&out),
        Command::Convert { model, out, build } => cmd_convert(&model, &out, &build),
        Command::Info {
            model,
            build,
            format: InfoFormat::Text,
        } => cmd_info(&model, &build),
        Command::Info { model, build, .. } => hybrid::info_json(&model, &build),
        Command::Check(a) => hybrid::cmd_check(&a),
        Command::Drop(a) => hybrid::cmd_drop(&a),
        Command::Partial(a) => hybrid::cmd_partial(&a),
        Command::Avoid(a) => hybrid::cmd_avoid(&a),
        Command::Remove(a) => hybrid::cmd_remove(&a),
        Command::Slice(a) => cmd_slice(&a),
        Command::Mesh(a) => cmd_mesh(&a),
        Command::Path(a) => paths::cmd_path(&a),
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                let _ = e.print();
                return if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                    ExitCode::from(2)
                } else {
                    ExitCode::SUCCESS
                };
            }
            let text = e.render().to_string();
            let first = text.lines().next().unwrap_or("invalid arguments");
            let first = first.strip_prefix("error: ").unwrap_or(first);
            eprintln!("lsg: error: {first} (see lsg --help)");
            return ExitCode::from(2);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        // stdout was closed (`lsg info part.stl | head -1`): the reader has what it wanted.
        Err(msg) if msg.is_empty() => ExitCode::SUCCESS,
        Err(msg) => {
            // A hostile file can put megabytes into a message (a grid name): keep one line.
            let mut one_line: String = msg.replace('\n', " ").chars().take(1000).collect();
            if one_line.len() < msg.len() {
                one_line.push_str("...");
            }
            eprintln!("lsg: error: {one_line}");
            ExitCode::FAILURE
        }
    }
}
