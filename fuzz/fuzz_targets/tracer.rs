//! The contour tracer on arbitrary fields: the input chooses the size (up to 40 × 40), the
//! origin (near 0 or at the i32 lattice's edges), the band, the level and the options, and its
//! remaining bytes are the samples (any f32: NaN, infinities, subnormals). Every case ends in
//! rings or an error; fields of moderate finite values, the lattice's edges included, must give
//! closed, simple, disjoint rings wound by nesting (the checkers of the contour crate's tests).
#![no_main]

use levelset_contour::{assemble_polygons, trace, DenseField, TraceOptions, LATTICE_MARGIN};
use libfuzzer_sys::fuzz_target;

#[path = "../../crates/levelset-contour/tests/common/mod.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    if data.len() < 8 {
        return;
    }
    let (head, samples) = data.split_at(8);
    let w = 1 + usize::from(head[0] % 40);
    let h = 1 + usize::from(head[1] % 40);
    // Near 0, or up to the lattice's last allowed points (LATTICE_MARGIN from its ends) and,
    // a quarter of the time, past them (refused).
    let edge = |b: u8, size: usize| {
        let (near, past) = (i32::from(b >> 3 & 7), if b >> 6 == 3 { 2 } else { 0 });
        match b % 4 {
            0 => i32::MAX - LATTICE_MARGIN - size as i32 - near + past,
            1 => i32::MIN + LATTICE_MARGIN + near - past,
            _ => i32::from(b) - 128,
        }
    };
    let origin = [edge(head[2], w), edge(head[3], h)];
    let values: Vec<f32> = (0..w * h)
        .map(|i| {
            let at = 4 * i;
            samples
                .get(at..at + 4)
                .map_or(0.0, |b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        })
        .collect();
    let Ok(mut field) = DenseField::new(origin, w, h, values) else {
        return;
    };
    if head[4] & 1 == 1 {
        field = field.with_band(
            -f64::from(head[4] >> 5) - 0.5,
            f64::from(head[4] >> 1 & 15) + 0.5,
        );
    }
    let level = match head[5] % 4 {
        0 => 0.0,
        1 => f64::from(f32::from_le_bytes([head[5], head[6], head[7], 0])),
        _ => (f64::from(head[5] >> 2) - 32.0) * 0.125,
    };
    let opts = TraceOptions {
        level,
        min_area: if head[6] & 1 == 0 { 0.0 } else { 0.25 },
        feature_angle_deg: match head[7] % 3 {
            0 => None,
            1 => Some(30.0),
            _ => Some(1.0 + 178.0 * f64::from(head[7]) / 255.0),
        },
        distance_unit: (head[6] & 2 == 0).then_some(1.0),
    };
    let Ok(out) = trace(&field, &opts) else {
        return;
    };
    // As in the contour crate's fuzz test: huge values lose crossings to rounding.
    let moderate = field
        .values()
        .iter()
        .all(|v| v.is_finite() && v.abs() < 1e6);
    if moderate && opts.min_area == 0.0 {
        for r in &out.rings {
            common::check_ring_basic(r).unwrap();
        }
        common::check_simple_disjoint(&out.rings).unwrap();
        common::check_winding_parity(&out.rings).unwrap();
    }
    let _ = assemble_polygons(out.rings);
});
