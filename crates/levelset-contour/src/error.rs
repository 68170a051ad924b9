//! Errors of the tracer.

/// Why [`trace`](crate::trace) or a field's constructor refused a request.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ContourError {
    /// The level lies outside the open interval of levels the field represents faithfully
    /// ([`ScalarField::band`](crate::ScalarField::band)); a narrow-band level set has no
    /// contour there, so an empty result would be a lie.
    #[error("level {level} is outside the field's band ({lo}, {hi})")]
    LevelOutsideBand {
        /// The requested level.
        level: f64,
        /// Lower end of the band (exclusive).
        lo: f64,
        /// Upper end of the band (exclusive).
        hi: f64,
    },
    /// The level is NaN or infinite.
    #[error("level must be finite")]
    NonFiniteLevel,
    /// The field's band is empty or not a number (`lo < hi` must hold).
    #[error("invalid band ({lo}, {hi}): need lo < hi")]
    InvalidBand {
        /// Lower end of the band.
        lo: f64,
        /// Upper end of the band.
        hi: f64,
    },
    /// `min_area` is negative or NaN.
    #[error("min_area must be >= 0, got {0}")]
    InvalidMinArea(f64),
    /// `feature_angle_deg` is not in the open interval (0, 180) degrees.
    #[error("feature angle must be in (0, 180) degrees, got {0}")]
    InvalidFeatureAngle(f64),
    /// `distance_unit` is not finite and positive.
    #[error("distance unit must be finite and > 0, got {0}")]
    InvalidDistanceUnit(f64),
    /// A walk reached an edge crossing that another walk had already used. It cannot happen
    /// when [`ScalarField::value`](crate::ScalarField::value) is a pure function; it guards
    /// against fields whose values change between reads.
    #[error("inconsistent field: edge crossing at lattice ({i}, {j}) reached twice")]
    InconsistentField {
        /// Lattice i of the edge's first endpoint.
        i: i32,
        /// Lattice j of the edge's first endpoint.
        j: i32,
    },
    /// A field's outside value is not finite and positive (it must exceed every level
    /// traced: the outside is outside).
    #[error("outside value must be finite and > 0, got {0}")]
    InvalidOutside(f64),
    /// A [`TiledField`](crate::TiledField)'s tiles would span more than
    /// [`MAX_TILE_POSITIONS`](crate::MAX_TILE_POSITIONS) tile positions.
    #[error("tiles spanning {positions} tile positions exceed the limit of 2^32")]
    TooManyTiles {
        /// Tile positions of the bounding box asked for.
        positions: u64,
    },
    /// A dense field's block comes within [`LATTICE_MARGIN`](crate::LATTICE_MARGIN) lattice
    /// points of either end of the i32 range, where the tracer's walk around it and its reads
    /// beyond a cell would leave the lattice.
    #[error(
        "dense field of {width}x{height} at ({}, {}) comes within {} of the i32 lattice's ends",
        origin[0],
        origin[1],
        crate::LATTICE_MARGIN
    )]
    OffLattice {
        /// Requested origin.
        origin: [i32; 2],
        /// Requested width.
        width: usize,
        /// Requested height.
        height: usize,
    },
    /// A dense field's value count does not match width × height.
    #[error("dense field of {width}x{height} needs {} values, got {len}", width * height)]
    SizeMismatch {
        /// Requested width.
        width: usize,
        /// Requested height.
        height: usize,
        /// Number of values supplied.
        len: usize,
    },
}
