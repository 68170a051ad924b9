//! `lsg path` and the demo's path outputs.

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use glam::DVec3;
use levelset_grid::{Axis, LevelSetGrid};

use crate::{BuildArgs, CliResult};

#[derive(Args, Debug)]
pub struct PathArgs {
    /// The model: .stl, .obj or .vdb.
    pub model: PathBuf,
    #[command(flatten)]
    pub build: BuildArgs,
    /// Sectioning axis.
    #[arg(long, default_value = "y", value_parser = crate::parse_axis)]
    pub axis: Axis,
    /// Every N-th voxel plane.
    #[arg(long, value_name = "N", default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..))]
    pub every: u32,
    /// Tool axis O_t (need not be unit length).
    #[arg(long = "tool-axis", value_name = "X,Y,Z", default_value = "0,0,1", value_parser = parse_vec3, allow_negative_numbers = true)]
    pub tool_axis: DVec3,
    /// Largest angle between a surface normal and the tool axis, degrees (0..=180).
    #[arg(long = "max-angle", value_name = "DEG", default_value_t = 89.0, value_parser = parse_angle)]
    pub max_angle: f64,
    /// Simplification tolerance (world units).
    #[arg(long, value_name = "TOL", value_parser = crate::positive)]
    pub simplify: Option<f64>,
    /// Output format (default: from the -o extension, else json).
    #[arg(long, value_enum)]
    pub format: Option<PathFormat>,
    /// Output file (default: stdout).
    #[arg(short = 'o', long = "out", value_name = "OUT")]
    pub out: Option<PathBuf>,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathFormat {
    Json,
    Csv,
    Svg,
}

fn parse_vec3(s: &str) -> Result<DVec3, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("expected X,Y,Z, got `{s}`"));
    }
    let mut v = [0.0; 3];
    for (slot, p) in v.iter_mut().zip(&parts) {
        *slot = p
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("`{p}` is not a finite number"))?;
    }
    let v = DVec3::from_array(v);
    if v.length() < 1e-12 {
        return Err("the tool axis must not be zero".into());
    }
    Ok(v)
}

fn parse_angle(s: &str) -> Result<f64, String> {
    let x: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number"))?;
    if x.is_finite() && (0.0..=180.0).contains(&x) {
        Ok(x)
    } else {
        Err(format!("must be between 0 and 180 degrees, got {s}"))
    }
}

/// `lsg path`: not available until the library's surface-pathing module lands.
pub fn cmd_path(a: &PathArgs) -> CliResult<()> {
    let _ = (
        &a.model,
        &a.build,
        a.axis,
        a.every,
        a.tool_axis,
        a.max_angle,
        a.simplify,
        a.format,
        &a.out,
    );
    Err(
        "surface paths are not available in this build (the library has no pathing module yet)"
            .into(),
    )
}

/// The demo's path.json and path.svg, once pathing exists; a note until then.
pub fn demo_paths(grid: &LevelSetGrid, out: &Path) -> CliResult<()> {
    let _ = (grid, out);
    println!("paths: skipped (the library has no surface-pathing module yet)");
    Ok(())
}
