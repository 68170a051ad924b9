//! The hybrid-cell commands: `lsg check`, `drop`, `avoid`, `partial`, `remove`, and
//! `info --format json`.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use glam::{DVec2, DVec3};
use levelset_grid::levelset_cam::{AvoidSettings, CheckSettings, Part};
use levelset_grid::{
    Axis, BuildState, CellSettings, CollisionModel, CollisionSettings, Cutter, CuttingTool,
    HybridCell, LayerPlan, LevelSetGrid, MeshSettings, Pose, SliceSettings, StockShape,
};

use crate::output::{self, SvgOptions};
use crate::{bar, bar_progress, kind, lib, load, read_mesh, BuildArgs, CliResult, Kind};

/// The tool of a hybrid command.
#[derive(Args, Debug, Clone)]
pub struct ToolArgs {
    /// Cutter: `ball:D[:L]`, `flat:D[:L]` or `bull:D:r[:L]` (mm; L, the stick-out, defaults to 5·D).
    #[arg(long, value_name = "SPEC")]
    tool: String,
    /// Holder: D:H (mm), a cylinder whose bottom face sits at the stick-out.
    #[arg(long, value_name = "D:H")]
    holder: Option<String>,
}

impl ToolArgs {
    fn tool(&self) -> CliResult<CuttingTool> {
        let cutter = self.tool.parse().map_err(|e| format!("--tool: {e}"))?;
        let holder = self
            .holder
            .as_deref()
            .map(str::parse)
            .transpose()
            .map_err(|e| format!("--holder: {e}"))?;
        Ok(CuttingTool::new(cutter, holder))
    }
}

#[derive(Args, Debug)]
pub struct CheckArgs {
    /// The model: .stl or .obj (or a .vdb whose exterior band reaches the tool's radius).
    model: PathBuf,
    #[command(flatten)]
    build: BuildArgs,
    #[command(flatten)]
    tool: ToolArgs,
    /// Poses: CSV with header `x,y,z[,ax,ay,az]` (tip and axis; the axis defaults to +z).
    #[arg(long, value_name = "POSES.csv")]
    poses: PathBuf,
    /// Verdicts CSV (default: stdout): index,collides,clearance,part.
    #[arg(short = 'o', long = "out", value_name = "OUT")]
    out: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct DropArgs {
    /// The model: .stl or .obj (or a .vdb whose exterior band reaches the tool's radius).
    model: PathBuf,
    #[command(flatten)]
    build: BuildArgs,
    #[command(flatten)]
    tool: ToolArgs,
    /// Points: CSV with header x,y.
    #[arg(
        long,
        value_name = "XY.csv",
        conflicts_with = "raster",
        required_unless_present = "raster"
    )]
    points: Option<PathBuf>,
    /// A raster over the part's bounding box with this spacing (mm).
    #[arg(long, value_name = "STEP", value_parser = crate::positive)]
    raster: Option<f64>,
    /// Tip height where the tool meets no material (default: the part's lowest point).
    #[arg(long, value_name = "Z", value_parser = crate::finite, allow_negative_numbers = true)]
    floor: Option<f64>,
    /// Cutter locations CSV (default: stdout): x,y,z.
    #[arg(short = 'o', long = "out", value_name = "OUT")]
    out: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct AvoidArgs {
    /// The model: .stl or .obj (or a .vdb whose exterior band reaches the tool's radius).
    model: PathBuf,
    #[command(flatten)]
    build: BuildArgs,
    #[command(flatten)]
    tool: ToolArgs,
    /// The planned path: CSV with header x,y,z (tip positions, axis +z, straight moves).
    #[arg(long, value_name = "PATH.csv")]
    path: PathBuf,
    /// Clearance above the drop-cutter height of lifted points (mm).
    #[arg(long, value_name = "MM", default_value_t = 1.0, value_parser = crate::positive)]
    clearance: f64,
    /// Spacing of the drop-cutter samples along colliding moves (mm).
    #[arg(long, value_name = "MM", default_value_t = 0.5, value_parser = crate::positive)]
    spacing: f64,
    /// Also writes the poses every MM along the avoided path's moves (for checkers).
    #[arg(long = "sample-every", value_name = "MM", value_parser = crate::positive, requires = "samples")]
    sample_every: Option<f64>,
    /// Where the sampled poses go (CSV x,y,z,ax,ay,az).
    #[arg(long, value_name = "POSES.csv")]
    samples: Option<PathBuf>,
    /// The avoided path (default: stdout): x,y,z,lifted.
    #[arg(short = 'o', long = "out", value_name = "OUT")]
    out: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct PartialArgs {
    /// The model: .stl, .obj or .vdb.
    model: PathBuf,
    #[command(flatten)]
    build: BuildArgs,
    /// Build front: the part is built up to this coordinate along the axis.
    #[arg(long = "up-to", value_name = "Z", value_parser = crate::finite, allow_negative_numbers = true)]
    up_to: f64,
    /// Build axis.
    #[arg(long, default_value = "z", value_parser = crate::parse_axis)]
    axis: Axis,
    /// Writes the partial part as a .vdb.
    #[arg(short = 'o', long = "out", value_name = "PARTIAL.vdb")]
    out: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct RemoveArgs {
    /// The model or stock: .stl, .obj or .vdb.
    model: PathBuf,
    #[command(flatten)]
    build: BuildArgs,
    /// Cutter: `ball:D[:L]`, `flat:D[:L]` or `bull:D:r[:L]` (mm; L, the stick-out, defaults to 5·D).
    #[arg(long, value_name = "SPEC")]
    tool: String,
    /// Moves: CSV with header `x0,y0,z0,x1,y1,z1` (straight tip moves, axis +z).
    #[arg(long, value_name = "MOVES.csv")]
    moves: PathBuf,
    /// Machines a stock around the model instead of the model: `box:MARGIN`,
    /// `cylinder:MARGIN[:AXIS]` (mm; axis z by default), or a mesh or .vdb file. Warns when the
    /// stock does not contain the model.
    #[arg(long, value_name = "STOCK")]
    stock: Option<String>,
    /// Writes the machined grid as a .vdb.
    #[arg(short = 'o', long = "out", value_name = "OUT.vdb")]
    out: Option<PathBuf>,
}

/// The grids for tool queries: built for the tool from a mesh, or read from a .vdb.
fn collision_model(
    model: &Path,
    build: &BuildArgs,
    tool: &CuttingTool,
) -> CliResult<(CollisionModel, (DVec3, DVec3))> {
    let t = Instant::now();
    let (m, bbox) = match kind(model)? {
        Kind::Mesh => {
            let mesh = read_mesh(model, build.scale)?;
            let (lo, hi) = mesh.bbox();
            let m = CollisionModel::for_tool(&mesh, tool, &CollisionSettings::new(build.voxel))
                .map_err(lib)?;
            (m, (lo.as_dvec3(), hi.as_dvec3()))
        }
        Kind::Vdb => {
            let g = LevelSetGrid::read_vdb(model, build.grid.as_deref()).map_err(lib)?;
            let bbox = g
                .world_bbox()
                .map_err(lib)?
                .ok_or_else(|| format!("{}: empty grid", model.display()))?;
            (CollisionModel::from_grids(&g, None).map_err(lib)?, bbox)
        }
    };
    m.require_reach(tool).map_err(lib)?;
    eprintln!(
        "lsg: distances to {:.2} mm ({:.1} MiB) built in {:.2} s",
        m.reach(),
        m.memory_bytes() as f64 / f64::from(1u32 << 20),
        t.elapsed().as_secs_f64()
    );
    Ok((m, bbox))
}

/// Reads a CSV of numbers with the named columns (more may follow, `optional` may be absent):
/// one row of `needed` (+ `optional` when present) values per line. Errors name the line and
/// the column.
fn read_numbers(
    path: &Path,
    needed: &[&str],
    optional: &[&str],
) -> CliResult<(Vec<Vec<f64>>, bool)> {
    let mut r = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let header = r
        .headers()
        .map_err(|e| format!("{}: {e}", path.display()))?
        .clone();
    let col = |name: &str| header.iter().position(|h| h == name);
    let mut cols = Vec::new();
    for name in needed {
        cols.push(col(name).ok_or_else(|| {
            format!(
                "{}: line 1: missing column `{name}` (header: {})",
                path.display(),
                header.iter().collect::<Vec<_>>().join(",")
            )
        })?);
    }
    let with_optional = optional.iter().all(|n| col(n).is_some());
    if with_optional {
        cols.extend(optional.iter().filter_map(|n| col(n)));
    }
    let mut rows = Vec::new();
    for rec in r.records() {
        let rec = rec.map_err(|e| format!("{}: {e}", path.display()))?;
        let line = rec.position().map_or(0, |p| p.line());
        let mut row = Vec::with_capacity(cols.len());
        for &c in &cols {
            let name = &header[c];
            let s = rec.get(c).ok_or_else(|| {
                format!(
                    "{}: line {line}: column `{name}` is missing",
                    path.display()
                )
            })?;
            let x: f64 = s
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .ok_or_else(|| {
                    format!(
                        "{}: line {line}, column `{name}`: `{s}` is not a finite number",
                        path.display()
                    )
                })?;
            row.push(x);
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(format!("{}: no rows", path.display()));
    }
    Ok((rows, with_optional))
}

fn write_csv(
    out: Option<&Path>,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> CliResult<()> {
    crate::emit(out, |w| {
        write(w).map_err(|source| levelset_grid::Error::Io {
            path: out.map_or_else(|| PathBuf::from("-"), Path::to_path_buf),
            source,
        })
    })
}

fn settings() -> CheckSettings {
    CheckSettings::default()
}

pub fn cmd_check(a: &CheckArgs) -> CliResult<()> {
    let tool = a.tool.tool()?;
    let (rows, tilted) = read_numbers(&a.poses, &["x", "y", "z"], &["ax", "ay", "az"])?;
    let poses = rows
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let axis = if tilted {
                DVec3::new(r[3], r[4], r[5])
            } else {
                DVec3::Z
            };
            Pose::new(DVec3::new(r[0], r[1], r[2]), axis)
                .map_err(|e| format!("{}: pose {i} (line {}): {e}", a.poses.display(), i + 2))
        })
        .collect::<CliResult<Vec<_>>>()?;
    let (model, _) = collision_model(&a.model, &a.build, &tool)?;
    let (pb, progress) = bar_progress(poses.len() as u64, "checking");
    let t = Instant::now();
    let verdicts = model
        .check(
            &tool,
            &poses,
            &CheckSettings {
                progress,
                ..settings()
            },
        )
        .map_err(lib)?;
    let elapsed = t.elapsed();
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    let hits = verdicts.iter().filter(|v| v.collides).count();
    eprintln!(
        "checked {} poses in {:.1} ms ({hits} colliding: {} cutter, {} holder)",
        poses.len(),
        elapsed.as_secs_f64() * 1e3,
        verdicts.iter().filter(|v| v.part == Part::Cutter).count(),
        verdicts.iter().filter(|v| v.part == Part::Holder).count(),
    );
    write_csv(a.out.as_deref(), |w| {
        writeln!(w, "index,collides,clearance,part")?;
        for (i, v) in verdicts.iter().enumerate() {
            writeln!(
                w,
                "{i},{},{:.6},{}",
                u8::from(v.collides),
                v.clearance,
                v.part.name()
            )?;
        }
        Ok(())
    })
}

pub fn cmd_drop(a: &DropArgs) -> CliResult<()> {
    let tool = a.tool.tool()?;
    let (model, (lo, hi)) = collision_model(&a.model, &a.build, &tool)?;
    let xy: Vec<DVec2> = match (&a.points, a.raster) {
        (Some(p), _) => read_numbers(p, &["x", "y"], &[])?
            .0
            .iter()
            .map(|r| DVec2::new(r[0], r[1]))
            .collect(),
        (None, Some(step)) => {
            let nx = ((hi.x - lo.x) / step).floor() as usize + 1;
            let ny = ((hi.y - lo.y) / step).floor() as usize + 1;
            if nx.saturating_mul(ny) > 50_000_000 {
                return Err(format!(
                    "--raster {step}: {nx} × {ny} points is more than 50 million"
                ));
            }
            (0..ny)
                .flat_map(|j| {
                    (0..nx).map(move |i| DVec2::new(lo.x + i as f64 * step, lo.y + j as f64 * step))
                })
                .collect()
        }
        (None, None) => return Err("give --points or --raster".into()),
    };
    let floor = a.floor.unwrap_or(lo.z);
    let start = hi.z.max(floor) + 1.0;
    let (pb, progress) = bar_progress(xy.len() as u64, "dropping");
    let t = Instant::now();
    let cl = model
        .drop(
            &tool,
            &xy,
            start,
            floor,
            &CheckSettings {
                progress,
                ..settings()
            },
        )
        .map_err(lib)?;
    let elapsed = t.elapsed();
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    eprintln!(
        "dropped {} points in {:.1} ms",
        xy.len(),
        elapsed.as_secs_f64() * 1e3
    );
    write_csv(a.out.as_deref(), |w| {
        writeln!(w, "x,y,z")?;
        for d in &cl {
            writeln!(w, "{:.6},{:.6},{:.6}", d.tip.x, d.tip.y, d.tip.z)?;
        }
        Ok(())
    })
}

pub fn cmd_avoid(a: &AvoidArgs) -> CliResult<()> {
    let tool = a.tool.tool()?;
    let path: Vec<DVec3> = read_numbers(&a.path, &["x", "y", "z"], &[])?
        .0
        .iter()
        .map(|r| DVec3::new(r[0], r[1], r[2]))
        .collect();
    if let Some(i) = path.windows(2).position(|w| w[0] == w[1]) {
        return Err(format!(
            "{}: move {i} (lines {} and {}) has zero length",
            a.path.display(),
            i + 2,
            i + 3
        ));
    }
    let (model, (_, hi)) = collision_model(&a.model, &a.build, &tool)?;
    let mut s = AvoidSettings::new(a.clearance, hi.z + 1.0 + tool.length());
    s.spacing = a.spacing;
    let t = Instant::now();
    let out = model
        .avoid(&tool, &path, DVec3::Z, &settings(), &s)
        .map_err(lib)?;
    eprintln!(
        "avoided {} moves in {:.1} ms: {} colliding, {} points lifted, {} retracts, result {}",
        path.len().saturating_sub(1),
        t.elapsed().as_secs_f64() * 1e3,
        out.colliding_moves,
        out.lifted.iter().filter(|&&l| l).count(),
        out.retracts,
        if out.all_clear {
            "checked clear"
        } else {
            "NOT clear"
        }
    );
    if let (Some(step), Some(file)) = (a.sample_every, &a.samples) {
        write_csv(Some(file), |w| {
            writeln!(w, "x,y,z,ax,ay,az")?;
            for m in out.points.windows(2) {
                let n = ((m[1] - m[0]).length() / step).ceil().max(1.0) as usize;
                for i in 0..n {
                    let p = m[0].lerp(m[1], i as f64 / n as f64);
                    writeln!(w, "{:.6},{:.6},{:.6},0,0,1", p.x, p.y, p.z)?;
                }
            }
            if let Some(p) = out.points.last() {
                writeln!(w, "{:.6},{:.6},{:.6},0,0,1", p.x, p.y, p.z)?;
            }
            Ok(())
        })?;
    }
    write_csv(a.out.as_deref(), |w| {
        writeln!(w, "x,y,z,lifted")?;
        for (p, l) in out.points.iter().zip(&out.lifted) {
            writeln!(w, "{:.6},{:.6},{:.6},{}", p.x, p.y, p.z, u8::from(*l))?;
        }
        Ok(())
    })?;
    if out.all_clear {
        Ok(())
    } else {
        Err("the avoided path still collides (see the counts above)".into())
    }
}

pub fn cmd_partial(a: &PartialArgs) -> CliResult<()> {
    let m = load(&a.model, &a.build)?;
    let t = Instant::now();
    let mut state = BuildState::new(&m.grid, a.axis).map_err(lib)?;
    state.deposit_to(a.up_to).map_err(lib)?;
    let elapsed = t.elapsed();
    let measures = state.partial().measure().map_err(lib)?;
    let whole = m.grid.measure().map_err(lib)?;
    say!(
        "partial volume {:.4} mm3 (of {:.4} mm3; built {:.1} % of the height) up to {} = {} in {:.1} ms",
        measures.volume,
        whole.volume,
        100.0 * state.built_fraction(),
        ["x", "y", "z"][a.axis.index()],
        a.up_to,
        elapsed.as_secs_f64() * 1e3
    )?;
    if let Some(out) = &a.out {
        state.partial().write_vdb(out).map_err(lib)?;
    }
    Ok(())
}

pub fn cmd_remove(a: &RemoveArgs) -> CliResult<()> {
    let cutter: Cutter = a.tool.parse().map_err(|e| format!("--tool: {e}"))?;
    let (rows, _) = read_numbers(&a.moves, &["x0", "y0", "z0", "x1", "y1", "z1"], &[])?;
    let moves = rows
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let (p, q) = (DVec3::new(r[0], r[1], r[2]), DVec3::new(r[3], r[4], r[5]));
            if p == q {
                return Err(format!(
                    "{}: move {i} (line {}) has zero length",
                    a.moves.display(),
                    i + 2
                ));
            }
            Pose::new(p, DVec3::Z)
                .map(|p| (p, q))
                .map_err(|e| format!("{}: move {i} (line {}): {e}", a.moves.display(), i + 2))
        })
        .collect::<CliResult<Vec<_>>>()?;
    let mut m = load(&a.model, &a.build)?;
    if let Some(spec) = &a.stock {
        let stock = stock(spec, &m.grid, &a.build)?;
        let uncovered = stock.uncovered_volume(&m.grid).map_err(lib)?;
        if uncovered > 0.0 {
            eprintln!(
                "lsg: warning: the stock does not contain the model: {uncovered:.3} mm3 of it lie outside"
            );
        }
        m.grid = stock;
    }
    let before = m.grid.measure().map_err(lib)?.volume;
    // Batches of moves are one sweep each (cheaper than move by move); a long file is cut into
    // about a hundred of them for the progress bar.
    let chunk = (moves.len() / 100).max(256);
    let pb = bar(moves.len() as u64, "removing");
    let t = Instant::now();
    let mut removed = 0.0;
    for batch in moves.chunks(chunk) {
        removed += m.grid.remove_swept(&cutter, batch).map_err(lib)?.volume;
        if let Some(pb) = &pb {
            pb.inc(batch.len() as u64);
        }
    }
    let elapsed = t.elapsed();
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    eprintln!(
        "removed {} moves in {:.1} ms",
        moves.len(),
        elapsed.as_secs_f64() * 1e3
    );
    let after = m.grid.measure().map_err(lib)?.volume;
    if removed == 0.0 {
        eprintln!("lsg: warning: no move reached material");
    }
    say!(
        "removed volume {removed:.4} mm3 (volume {before:.4} -> {after:.4} mm3 by the grid's measure)"
    )?;
    if let Some(out) = &a.out {
        m.grid.write_vdb(out).map_err(lib)?;
    }
    Ok(())
}

/// `lsg demo`'s hybrid cell: the demo part deposited with a 0.4 mm allowance and finished
/// every 6 mm (0.3 mm voxels, 0.75 mm stepover, `ball:6:30` with a `20:40` holder), its
/// volume against the design, SVG sections per round, an STL of the result and the time per
/// stage.
pub fn demo_cell(out: &Path) -> CliResult<()> {
    let h = 0.3;
    let t = Instant::now();
    let tool = CuttingTool::new(
        "ball:6:30".parse().map_err(|e| format!("{e}"))?,
        Some("20:40".parse().map_err(|e| format!("{e}"))?),
    );
    let design = LevelSetGrid::demo_part(h).map_err(lib)?;
    let model = CollisionModel::for_demo_part(&tool, h).map_err(lib)?;
    let mut settings = CellSettings::new(tool);
    settings.stepover = 0.75;
    settings.finish_every = 20;
    let mut cell = HybridCell::new(&design, settings).map_err(lib)?;
    let setup = t.elapsed();
    say!("hybrid cell ({h} mm voxels): deposit 0.3 mm layers with 0.4 mm allowance, finish every 6 mm")?;
    let mut pictures = Vec::new();
    let mut lines = Vec::new();
    let report = cell
        .run(&model, |round, state| {
            lines.push(format!(
                "  front {:5.2} mm: {:4} paths, {:5} moves ({} colliding), removed {:7.2} mm3, volume {:8.1} mm3",
                round.front, round.paths, round.moves, round.colliding_moves, round.removed, round.volume
            ));
            let mut plan = SliceSettings::new(Axis::Z, LayerPlan::LayerHeight(1.5));
            plan.extent = Some((0.0, round.front));
            pictures.push(state.partial().slice(&plan));
        })
        .map_err(lib)?;
    for l in &lines {
        say!("{l}")?;
    }
    for (i, layers) in pictures.into_iter().enumerate() {
        let layers = layers.map_err(lib)?;
        let svg = output::slices_svg(Axis::Z, &layers, &SvgOptions::default());
        crate::write_text(&out.join(format!("cell-round-{i}.svg")), &svg)?;
    }
    let stl = out.join("cell-finished.stl");
    let t_mesh = Instant::now();
    cell.workpiece()
        .partial()
        .to_mesh(&MeshSettings::default())
        .and_then(|m| m.write_to_path(&stl))
        .map_err(lib)?;
    let mesh_time = t_mesh.elapsed();
    let err = 100.0 * (report.final_volume - report.design_volume) / report.design_volume;
    say!(
        "  finished {:.1} mm3 against the design's {:.1} mm3 ({err:+.2} %; the blank was {:.1} mm3)",
        report.final_volume, report.design_volume, report.blank_volume
    )?;
    let s = |d: std::time::Duration| format!("{:.2} s", d.as_secs_f64());
    print_stage_times(&[
        ("grids", s(setup)),
        ("deposits", s(report.times.deposit)),
        ("paths", s(report.times.paths)),
        ("checks, avoidance", s(report.times.avoid)),
        ("removal", s(report.times.remove)),
        ("mesh", s(mesh_time)),
    ])?;
    say!("wrote {} and cell-round-*.svg", stl.display())?;
    Ok(())
}

fn print_stage_times(rows: &[(&str, String)]) -> CliResult<()> {
    for (name, v) in rows {
        say!("  {name:<18} {v}")?;
    }
    Ok(())
}

/// The stock of `lsg remove --stock`: a shape around the part, or a model of its own.
fn stock(spec: &str, part: &LevelSetGrid, build: &BuildArgs) -> CliResult<LevelSetGrid> {
    let parts: Vec<&str> = spec.split(':').collect();
    let margin = |s: &str| {
        s.parse::<f64>()
            .ok()
            .filter(|m| m.is_finite() && *m >= 0.0)
            .ok_or_else(|| format!("--stock {spec}: the margin `{s}` is not a number >= 0"))
    };
    let shape = match parts.as_slice() {
        ["box", m] => Some((StockShape::Box, margin(m)?)),
        ["cylinder", m] => Some((StockShape::Cylinder(Axis::Z), margin(m)?)),
        ["cylinder", m, axis] => Some((
            StockShape::Cylinder(
                crate::parse_axis(axis).map_err(|e| format!("--stock {spec}: {e}"))?,
            ),
            margin(m)?,
        )),
        _ => None,
    };
    match shape {
        Some((shape, margin)) => LevelSetGrid::stock(part, shape, margin).map_err(lib),
        None if Path::new(spec).exists() => Ok(load(Path::new(spec), build)?.grid),
        None => Err(format!(
            "--stock {spec}: expected box:MARGIN, cylinder:MARGIN[:AXIS] or an existing mesh or .vdb file"
        )),
    }
}

/// `lsg info --format json`: one object with the grid's figures and measures.
pub fn info_json(model: &Path, args: &BuildArgs) -> CliResult<()> {
    let m = load(model, args)?;
    let g = &m.grid;
    let measures = g.measure().map_err(lib)?;
    let mut o = serde_json::Map::new();
    o.insert("file".into(), model.display().to_string().into());
    o.insert("voxel_size".into(), g.voxel_size().into());
    o.insert("half_width".into(), g.half_width().into());
    o.insert("background".into(), f64::from(g.background()).into());
    o.insert("active_voxels".into(), g.active_voxel_count().into());
    o.insert("leaf_nodes".into(), g.leaf_count().into());
    o.insert("memory_bytes".into(), g.memory_usage().into());
    o.insert("volume_mm3".into(), measures.volume.into());
    o.insert("area_mm2".into(), measures.area.into());
    if let Some((lo, hi)) = g.world_bbox().map_err(lib)? {
        o.insert("bbox_min".into(), lo.to_array().to_vec().into());
        o.insert("bbox_max".into(), hi.to_array().to_vec().into());
    }
    if let Some(mesh) = &m.mesh {
        o.insert("triangles".into(), mesh.triangle_count().into());
        o.insert("closed".into(), mesh.is_closed().into());
    }
    if let Some(r) = &m.sign {
        o.insert("sign_mode".into(), r.used.name().into());
        o.insert("boundary_edges".into(), r.topology.boundary_edges.into());
        o.insert(
            "non_manifold_edges".into(),
            r.topology.non_manifold_edges.into(),
        );
        o.insert("sign_corrected_voxels".into(), r.corrected_voxels().into());
        o.insert("sign_restored_voxels".into(), r.restored_voxels.into());
        o.insert("ambiguous_voxels".into(), r.ambiguous_voxels.into());
        o.insert("joined_voxels".into(), r.joined_voxels.into());
        o.insert("overlapping_shells".into(), r.overlapping_shells.into());
        o.insert("warnings".into(), r.warnings.clone().into());
    }
    if let Some(t) = m.build_time {
        o.insert("build_seconds".into(), t.as_secs_f64().into());
    }
    let text = serde_json::Value::Object(o).to_string();
    crate::emit(None, |w| {
        writeln!(w, "{text}").map_err(|source| levelset_grid::Error::Io {
            path: PathBuf::from("-"),
            source,
        })
    })
}
