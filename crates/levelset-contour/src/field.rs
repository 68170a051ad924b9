//! The sampled-field abstraction and the dense row-major field.

use crate::ContourError;

/// Value of lattice points outside a field's domain when nothing else is configured: large and
/// positive ("outside" at every level), yet small enough that the saddle decider's products
/// stay finite in f64.
pub const DEFAULT_OUTSIDE: f64 = f32::MAX as f64;

/// A scalar field sampled on the integer lattice `(i, j)` (index space; the caller maps to
/// world coordinates, e.g. `origin + p * h`).
///
/// Values below a level are material ("inside"), values at or above it are outside.
pub trait ScalarField {
    /// Value at lattice point `(i, j)`. Points outside the field's domain must return a positive
    /// ("outside") value so that rings close at the border (virtual padding).
    fn value(&self, i: i32, j: i32) -> f64;

    /// Calls `f(i, j)` for every candidate cell; cell `(i, j)` spans lattice points `i..=i+1`,
    /// `j..=j+1`. Must include every cell that has a sign change at any level inside
    /// [`band`](Self::band). The order must be deterministic.
    fn for_each_candidate_cell(&self, f: &mut dyn FnMut(i32, i32));

    /// Like [`for_each_candidate_cell`](Self::for_each_candidate_cell) for one `level`: may
    /// leave out cells that have no sign change at that level (the tracer calls this). The
    /// default gives every candidate.
    fn for_each_candidate_cell_at(&self, level: f64, f: &mut dyn FnMut(i32, i32)) {
        let _ = level;
        self.for_each_candidate_cell(f);
    }

    /// About how many cell edges the contours cross, or 0 if unknown: the tracer sizes its
    /// record of visited crossings with it, rather than growing it step by step.
    fn crossing_estimate(&self) -> usize {
        0
    }

    /// Open interval of levels the field represents faithfully (a level set:
    /// `(-background, +background)`); `None` = unbounded.
    fn band(&self) -> Option<(f64, f64)> {
        None
    }

    /// The four corner values of cell `(i, j)` in counter-clockwise order starting at the
    /// lower left: `[(i, j), (i+1, j), (i+1, j+1), (i, j+1)]`. Override when one lookup can
    /// serve all four (the tracer calls this once per visited cell).
    fn cell_corners(&self, i: i32, j: i32) -> [f64; 4] {
        [
            self.value(i, j),
            self.value(i + 1, j),
            self.value(i + 1, j + 1),
            self.value(i, j + 1),
        ]
    }
}

/// A dense row-major field of `width × height` samples stored as `f32` (what OpenVDB holds);
/// `values[0]` sits at lattice point `origin`, `values[x + width * y]` at
/// `origin + (x, y)`. Points outside read as [`outside`](Self::outside).
#[derive(Debug, Clone, PartialEq)]
pub struct DenseField {
    origin: [i32; 2],
    width: usize,
    height: usize,
    values: Vec<f32>,
    band: Option<(f64, f64)>,
    outside: Option<f64>,
}

impl DenseField {
    /// Wraps `values` (row-major, `width * height` of them) with `values[0]` at lattice `origin`.
    ///
    /// # Errors
    /// [`ContourError::SizeMismatch`] when `values.len() != width * height`;
    /// [`ContourError::OffLattice`] when the block comes within [`LATTICE_MARGIN`] of the ends
    /// of the i32 lattice.
    pub fn new(
        origin: [i32; 2],
        width: usize,
        height: usize,
        values: Vec<f32>,
    ) -> Result<Self, ContourError> {
        if width.checked_mul(height) != Some(values.len()) {
            return Err(ContourError::SizeMismatch {
                width,
                height,
                len: values.len(),
            });
        }
        check_lattice(origin, width, height)?;
        Ok(Self::from_parts(origin, width, height, values))
    }

    /// A field without band or explicit outside value; `values.len()` is `width * height`.
    fn from_parts(origin: [i32; 2], width: usize, height: usize, values: Vec<f32>) -> Self {
        Self {
            origin,
            width,
            height,
            values,
            band: None,
            outside: None,
        }
    }

    /// Samples `f(i, j)` at every lattice point of the `width × height` block at `origin`.
    ///
    /// # Errors
    /// [`ContourError::OffLattice`] when the block comes within [`LATTICE_MARGIN`] of the ends
    /// of the i32 lattice (as for [`DenseField::new`]); `f` is not called then.
    pub fn from_fn(
        origin: [i32; 2],
        width: usize,
        height: usize,
        mut f: impl FnMut(i32, i32) -> f32,
    ) -> Result<Self, ContourError> {
        check_lattice(origin, width, height)?;
        let mut values = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                values.push(f(origin[0] + x as i32, origin[1] + y as i32));
            }
        }
        Ok(Self::from_parts(origin, width, height, values))
    }

    /// Declares the open band of faithful levels; unless set explicitly, the outside value
    /// becomes `hi`.
    pub fn with_band(mut self, lo: f64, hi: f64) -> Self {
        self.band = Some((lo, hi));
        self
    }

    /// Sets the value read outside the domain (must exceed every level traced).
    ///
    /// # Errors
    /// [`ContourError::InvalidOutside`] if `outside` is not finite and positive.
    pub fn with_outside(mut self, outside: f64) -> Result<Self, ContourError> {
        self.outside = Some(checked_outside(outside)?);
        Ok(self)
    }

    /// Value read outside the domain: the explicit one, else the band's upper end, else
    /// [`DEFAULT_OUTSIDE`].
    pub fn outside(&self) -> f64 {
        resolve_outside(self.outside, self.band)
    }

    /// Lattice coordinates of `values[0]`.
    pub fn origin(&self) -> [i32; 2] {
        self.origin
    }

    /// Number of samples per row.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Number of rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The samples, row-major.
    pub fn values(&self) -> &[f32] {
        &self.values
    }

    /// Sample at lattice point `(i, j)`, or `None` outside the domain.
    #[inline]
    pub fn get(&self, i: i32, j: i32) -> Option<f32> {
        let x = usize::try_from(i64::from(i) - i64::from(self.origin[0])).ok()?;
        let y = usize::try_from(i64::from(j) - i64::from(self.origin[1])).ok()?;
        (x < self.width && y < self.height).then(|| self.values[x + self.width * y])
    }
}

/// Checks an explicit outside value (shared by the field types): finite and positive.
pub(crate) fn checked_outside(outside: f64) -> Result<f64, ContourError> {
    if outside.is_finite() && outside > 0.0 {
        Ok(outside)
    } else {
        Err(ContourError::InvalidOutside(outside))
    }
}

/// Lattice points a dense field keeps free at each end of the i32 range: the tracer walks
/// the ring of cells around the field and reads a few samples beyond a cell (feature lines,
/// saddle deciders, hidden bands), all in i32 arithmetic.
pub const LATTICE_MARGIN: i32 = 8;

/// [`ContourError::OffLattice`] unless a `width × height` block at `origin` keeps
/// [`LATTICE_MARGIN`] lattice points free at both ends of the i32 range on both axes.
fn check_lattice(origin: [i32; 2], width: usize, height: usize) -> Result<(), ContourError> {
    if fits_lattice(origin[0], width) && fits_lattice(origin[1], height) {
        Ok(())
    } else {
        Err(ContourError::OffLattice {
            origin,
            width,
            height,
        })
    }
}

/// Whether `size` samples from `origin` keep [`LATTICE_MARGIN`] lattice points free at both
/// ends of the i32 range.
fn fits_lattice(origin: i32, size: usize) -> bool {
    let end = i64::try_from(size)
        .ok()
        .and_then(|n| i64::from(origin).checked_add(n));
    i64::from(origin) >= i64::from(i32::MIN) + i64::from(LATTICE_MARGIN)
        && end.is_some_and(|e| e <= i64::from(i32::MAX) - i64::from(LATTICE_MARGIN))
}

/// The outside value in force: the explicit one, else the band's upper end, else
/// [`DEFAULT_OUTSIDE`].
pub(crate) fn resolve_outside(outside: Option<f64>, band: Option<(f64, f64)>) -> f64 {
    outside.or(band.map(|b| b.1)).unwrap_or(DEFAULT_OUTSIDE)
}

impl ScalarField for DenseField {
    #[inline]
    fn value(&self, i: i32, j: i32) -> f64 {
        self.get(i, j).map_or_else(|| self.outside(), f64::from)
    }

    /// All cells with at least one corner in the domain (the padding ring included), row by row.
    fn for_each_candidate_cell(&self, f: &mut dyn FnMut(i32, i32)) {
        if self.width == 0 || self.height == 0 {
            return;
        }
        let [ox, oy] = self.origin;
        for j in oy - 1..oy + self.height as i32 {
            for i in ox - 1..ox + self.width as i32 {
                f(i, j);
            }
        }
    }

    fn band(&self) -> Option<(f64, f64)> {
        self.band
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn size_mismatch_is_an_error() {
        assert!(matches!(
            DenseField::new([0, 0], 2, 2, vec![0.0; 3]),
            Err(ContourError::SizeMismatch { len: 3, .. })
        ));
    }

    #[test]
    fn blocks_leaving_the_lattice_are_errors() {
        let off = |origin: [i32; 2], w: usize, h: usize| {
            matches!(
                DenseField::new(origin, w, h, vec![0.0; w * h]),
                Err(ContourError::OffLattice { .. })
            )
        };
        let (lo, hi) = (i32::MIN + LATTICE_MARGIN, i32::MAX - LATTICE_MARGIN);
        assert!(off([lo - 1, 0], 2, 2));
        assert!(off([0, lo - 1], 2, 2));
        assert!(off([hi - 1, 0], 2, 2));
        assert!(off([0, 0], usize::MAX, 0));
        assert!(!off([lo, 0], 2, 2));
        assert!(!off([hi - 2, hi - 2], 2, 2));
    }

    #[test]
    fn outside_reads_padding_value() {
        let f = DenseField::new([-1, 2], 2, 1, vec![-1.0, 2.0]).unwrap();
        assert_eq!(f.value(-1, 2), -1.0);
        assert_eq!(f.value(0, 2), 2.0);
        assert_eq!(f.value(1, 2), DEFAULT_OUTSIDE);
        assert_eq!(f.with_band(-3.0, 3.0).value(-2, 2), 3.0);
    }

    #[test]
    fn candidates_include_padding_ring() {
        let f = DenseField::new([0, 0], 2, 3, vec![0.0; 6]).unwrap();
        let mut cells = Vec::new();
        f.for_each_candidate_cell(&mut |i, j| cells.push((i, j)));
        assert_eq!(cells.len(), 3 * 4);
        assert_eq!(cells[0], (-1, -1));
        assert_eq!(*cells.last().unwrap(), (1, 2));
    }
}
