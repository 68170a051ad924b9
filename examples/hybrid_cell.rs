//! A hybrid cell end to end on the built-in demo part: deposit with a machining allowance,
//! finish the built surfaces every few layers (paths, checks with tool and holder, avoidance,
//! removal), deposit on the machined part, and compare the result with the design.
//!
//! `cargo run --release --example hybrid_cell [OUT_DIR] [VOXEL_MM]` (default `hybrid-cell-out`,
//! 0.2 mm).

use std::time::Instant;

use levelset_grid::{
    CellSettings, CollisionModel, CuttingTool, HybridCell, LevelSetGrid, MeshSettings,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "hybrid-cell-out".into());
    std::fs::create_dir_all(&out)?;
    let h: f64 = match std::env::args().nth(2) {
        Some(v) => v.parse()?,
        None => 0.2,
    };
    let tool = CuttingTool::new("ball:6:30".parse()?, Some("20:40".parse()?));
    let t = Instant::now();
    let design = LevelSetGrid::demo_part(h)?;
    let model = CollisionModel::for_demo_part(&tool, h)?;
    let mut cell = HybridCell::new(&design, CellSettings::new(tool))?;
    println!(
        "design and collision grids in {:.2} s",
        t.elapsed().as_secs_f64()
    );
    let mut snapshot = 0;
    let report = cell.run(&model, |round, state| {
        // The part as each round left it, as a mesh any viewer opens (`lsg demo` draws the
        // rounds' sections as SVG pictures; the library writes meshes and grids, not pictures).
        let stl = std::path::Path::new(&out).join(format!("round-{snapshot}.stl"));
        if let Err(e) = state
            .partial()
            .to_mesh(&MeshSettings::default())
            .and_then(|m| m.write_to_path(&stl))
        {
            eprintln!("{}: {e}", stl.display());
        }
        snapshot += 1;
        println!(
            "front {:6.2} mm: {:4} paths, {:6} moves ({} colliding, {} retracts), removed {:8.2} mm3, volume {:9.2} mm3",
            round.front, round.paths, round.moves, round.colliding_moves, round.retracts, round.removed, round.volume
        );
    })?;
    let err = 100.0 * (report.final_volume - report.design_volume) / report.design_volume;
    println!(
        "design {:.1} mm3, blank {:.1} mm3, finished {:.1} mm3 ({err:+.3} %)",
        report.design_volume, report.blank_volume, report.final_volume
    );
    let stl = std::path::Path::new(&out).join("finished.stl");
    cell.workpiece()
        .partial()
        .to_mesh(&MeshSettings::default())?
        .write_to_path(&stl)?;
    println!("wrote {} and round-*.stl", stl.display());
    let t = report.times;
    println!(
        "deposit {:.2} s, paths {:.2} s, checks and avoidance {:.2} s, removal {:.2} s",
        t.deposit.as_secs_f64(),
        t.paths.as_secs_f64(),
        t.avoid.as_secs_f64(),
        t.remove.as_secs_f64()
    );
    Ok(())
}
