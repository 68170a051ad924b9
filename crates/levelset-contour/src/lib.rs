//! Oriented contours of sampled 2D scalar fields: modified marching squares after
//! Inui et al. (2020), polygon assembly and simplification. Pure Rust, no OpenVDB.
//!
//! # Frame and conventions
//!
//! Everything is in **lattice index space**: sample `(i, j)` sits at point `(i, j)`, u to the
//! right, v up; the caller maps to world coordinates (e.g. `ring.map(|p| origin + p * h)`).
//! A sample below the level is material (inside); at or above it, outside (exact zeros count
//! as outside). Material lies on the **right** of every ring's direction of travel, so outer
//! boundaries are **clockwise** (negative shoelace area) and holes counter-clockwise. Rings
//! are closed implicitly (first point not repeated), have at least 3 points, are simple and
//! never touch each other.
//!
//! Fields: [`DenseField`] (row-major samples) and [`TiledField`] (sparse 8×8 tiles, the shape
//! of an OpenVDB narrow band, traced in time proportional to its dense tiles); implement
//! [`ScalarField`] for anything else.
//!
//! # Example
//!
//! ```
//! use levelset_contour::{assemble_polygons, trace, DenseField, TraceOptions};
//!
//! // Signed distance to a circle of radius 10 around (16, 16), band (-3, 3).
//! let disc = DenseField::from_fn([0, 0], 33, 33, |i, j| {
//!     let (x, y) = (f64::from(i) - 16.0, f64::from(j) - 16.0);
//!     ((x * x + y * y).sqrt() - 10.0).clamp(-3.0, 3.0) as f32
//! })
//! .unwrap()
//! .with_band(-3.0, 3.0);
//!
//! let contours = trace(&disc, &TraceOptions::default()).unwrap();
//! assert_eq!(contours.rings.len(), 1);
//! assert!(contours.rings[0].is_clockwise()); // an outer boundary
//!
//! let polygons = assemble_polygons(contours.rings);
//! let area = polygons[0].area();
//! assert!((area - std::f64::consts::PI * 100.0).abs() < 1.0);
//!
//! // Level -2: the contour 2 cells inside the surface.
//! let inner = trace(&disc, &TraceOptions::at_level(-2.0)).unwrap();
//! assert!((inner.rings[0].signed_area().abs() - std::f64::consts::PI * 64.0).abs() < 1.0);
//! // Outside the band there is nothing faithful to trace.
//! assert!(trace(&disc, &TraceOptions::at_level(3.5)).is_err());
//! ```

#![deny(missing_docs)]

mod cases;
mod error;
mod field;
#[cfg(feature = "geo")]
mod geo;
mod hash;
mod polygon;
mod ring;
mod simplify;
mod tiled;
mod trace;

pub use error::ContourError;
pub use field::{DenseField, ScalarField, DEFAULT_OUTSIDE, LATTICE_MARGIN};
#[cfg(feature = "geo")]
pub use geo::to_multi_polygon;
/// The geo-types the conversions produce (feature `geo`), for callers on another version.
#[cfg(feature = "geo")]
pub use geo_types;
pub use glam::DVec2;
pub use polygon::{assemble_polygons, Polygon};
pub use ring::{BBox, Ring};
pub use simplify::simplify_rings;
pub use tiled::{Tile, TiledField, MAX_TILE_POSITIONS, TILE};
pub use trace::{
    trace, Contours, TraceOptions, CORNER_MARGIN, DEFAULT_FEATURE_ANGLE_DEG, DEFAULT_MIN_AREA,
    EDGE_MARGIN, FRAGMENT_AREA, HIDDEN_SLOPE, MERGE_DISTANCE,
};

/// The README's example, compiled as a doctest so that it stays true.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
