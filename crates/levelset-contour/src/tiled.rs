//! A sparse field of 8×8 tiles, the shape of an OpenVDB leaf layer cut by a plane.

use crate::field::{checked_outside, resolve_outside, DenseField, ScalarField};
use crate::ContourError;

/// Tile edge length in lattice points.
pub const TILE: i32 = 8;

/// The most tile positions a [`TiledField`]'s bounding box may span: 2³² slots of 4 bytes.
pub const MAX_TILE_POSITIONS: u64 = 1 << 32;

/// One 8×8 block of samples. Local index of lattice point `(i, j)` is
/// `i.rem_euclid(8) + 8 * j.rem_euclid(8)`.
#[derive(Debug, Clone, PartialEq)]
pub enum Tile {
    /// 64 samples, row-major.
    Dense(Box<[f32; 64]>),
    /// Every sample has this value (an inactive OpenVDB tile or region).
    Constant(f32),
}

impl Tile {
    #[inline]
    fn at(&self, local: usize) -> f32 {
        match self {
            Tile::Dense(v) => v[local],
            Tile::Constant(c) => *c,
        }
    }
}

/// A sparse tiled field: 8×8 tiles keyed by tile coordinate (lattice point `(i, j)` lies in
/// tile `(i.div_euclid(8), j.div_euclid(8))`). Points in no tile read as
/// [`outside`](Self::outside).
///
/// Regions in no tile are taken to hold no sign change against their neighbours: a level-set
/// section lists only the tiles near the band and the constant tiles beside them, and the
/// untouched regions further away (deep inside or far outside) continue the sign of the
/// constant tiles they border. So a border with a region in no tile is never a candidate.
/// [`TiledField::from_dense`] wraps its domain in a margin of outside tiles to keep the dense
/// field's border padding.
///
/// Candidate cells (see [`ScalarField::for_each_candidate_cell`]): every cell with at least
/// one corner in a [`Tile::Dense`] tile, plus cells straddling two present non-dense tiles
/// of different values; tiles row by row (`ty`, then `tx`). Enumeration costs 64 cells per
/// dense tile plus a sweep over the constant tiles (no cells for those whose neighbours agree).
///
/// Storage: the tiles in insertion order, and a grid of 4-byte slots over the bounding box of
/// the tiles, so that a lookup is an index, not a hash (the tracer looks tiles up at every
/// step). The grid grows as tiles arrive outside it, at least doubling so that inserts stay
/// amortized O(1); [`with_extent`](Self::with_extent) sizes it once. Memory is 4 bytes per
/// 8×8 block of the bounding box plus the tiles.
#[derive(Debug, Clone, Default)]
pub struct TiledField {
    /// Tile coordinate of slot 0, and the slot grid's width and height in tiles.
    origin: [i32; 2],
    size: [usize; 2],
    /// Row-major by `ty`: 1 + index into `tiles`, or 0 for no tile.
    slots: Vec<u32>,
    tiles: Vec<([i32; 2], Tile)>,
    band: Option<(f64, f64)>,
    outside: Option<f64>,
}

/// What the candidate sweep needs to know about a tile.
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    /// A dense tile and its side of the level being traced (`Mixed` when unknown).
    Dense(Side),
    Constant(f32),
}

impl Kind {
    fn side(self, level: f64) -> Side {
        match self {
            Kind::Dense(s) => s,
            Kind::Constant(c) => side_of(c, level),
        }
    }
}

#[inline]
fn tile_of(i: i32, j: i32) -> ([i32; 2], usize) {
    (
        [i.div_euclid(TILE), j.div_euclid(TILE)],
        (i.rem_euclid(TILE) + TILE * j.rem_euclid(TILE)) as usize,
    )
}

impl TiledField {
    /// An empty field with the given band of faithful levels.
    pub fn new(band: Option<(f64, f64)>) -> Self {
        Self {
            band,
            ..Self::default()
        }
    }

    /// Sets the value of points in no tile (must exceed every level traced).
    ///
    /// # Errors
    /// [`ContourError::InvalidOutside`] if `outside` is not finite and positive.
    pub fn with_outside(mut self, outside: f64) -> Result<Self, ContourError> {
        self.outside = Some(checked_outside(outside)?);
        Ok(self)
    }

    /// Value of points in no tile: the explicit one, else the band's upper end, else
    /// [`DEFAULT_OUTSIDE`](crate::DEFAULT_OUTSIDE).
    pub fn outside(&self) -> f64 {
        resolve_outside(self.outside, self.band)
    }

    /// Sizes the slot grid for tiles with coordinates in `lo ..= hi` (inclusive; a capacity
    /// hint: tiles outside still grow it).
    ///
    /// # Errors
    /// [`ContourError::TooManyTiles`] as [`insert`](Self::insert).
    pub fn with_extent(mut self, lo: [i32; 2], hi: [i32; 2]) -> Result<Self, ContourError> {
        if lo[0] <= hi[0] && lo[1] <= hi[1] {
            self.grow_to(lo, hi)?;
        }
        Ok(self)
    }

    /// Inserts (or replaces, returning the old one) the tile at tile coordinate `key`.
    ///
    /// # Errors
    /// [`ContourError::TooManyTiles`] when the tiles' bounding box would exceed
    /// [`MAX_TILE_POSITIONS`] (for a square, 2¹⁹ lattice points per side): 16 GiB of slots,
    /// far beyond any section a grid can hold. The field is unchanged then.
    pub fn insert(&mut self, key: [i32; 2], tile: Tile) -> Result<Option<Tile>, ContourError> {
        let slot = match self.slot(key) {
            Some(s) => s,
            None => {
                let (lo, hi) = self.grown_bounds(key);
                self.grow_to(lo, hi)?;
                self.slot(key).expect("grown to hold the key")
            }
        };
        Ok(match self.slots[slot] {
            0 => {
                self.tiles.push((key, tile));
                // At most one tile per slot, and slots are at most 2^32.
                self.slots[slot] = self.tiles.len() as u32;
                None
            }
            n => Some(std::mem::replace(&mut self.tiles[n as usize - 1].1, tile)),
        })
    }

    /// Slot index of tile `key`, if inside the grid.
    #[inline]
    fn slot(&self, key: [i32; 2]) -> Option<usize> {
        let x = usize::try_from(i64::from(key[0]) - i64::from(self.origin[0])).ok()?;
        let y = usize::try_from(i64::from(key[1]) - i64::from(self.origin[1])).ok()?;
        (x < self.size[0] && y < self.size[1]).then(|| y * self.size[0] + x)
    }

    /// Index into `tiles` of the tile at `key`.
    #[inline]
    fn index(&self, key: [i32; 2]) -> Option<usize> {
        let n = self.slots[self.slot(key)?];
        (n != 0).then(|| n as usize - 1)
    }

    /// Bounds holding the current grid and `key`, extended past `key` by the grid's size along
    /// each axis it grows in (amortized doubling).
    fn grown_bounds(&self, key: [i32; 2]) -> ([i32; 2], [i32; 2]) {
        if self.slots.is_empty() {
            return (key, key);
        }
        let mut lo = self.origin;
        let mut hi = [0, 1].map(|a| self.origin[a] + self.size[a] as i32 - 1);
        for a in 0..2 {
            let extra = self.size[a] as i32;
            if key[a] < lo[a] {
                lo[a] = key[a].saturating_sub(extra);
            } else if key[a] > hi[a] {
                hi[a] = key[a].saturating_add(extra);
            }
        }
        (lo, hi)
    }

    /// Re-lays the slot grid over `lo ..= hi` united with the current grid.
    fn grow_to(&mut self, mut lo: [i32; 2], mut hi: [i32; 2]) -> Result<(), ContourError> {
        if !self.slots.is_empty() {
            for a in 0..2 {
                lo[a] = lo[a].min(self.origin[a]);
                hi[a] = hi[a].max(self.origin[a] + self.size[a] as i32 - 1);
            }
        }
        let size = [0, 1].map(|a| (i64::from(hi[a]) - i64::from(lo[a]) + 1) as u64);
        let positions = size[0] * size[1]; // each below 2^32: no overflow
        if positions > MAX_TILE_POSITIONS {
            return Err(ContourError::TooManyTiles { positions });
        }
        let (total, size) = (positions as usize, size.map(|n| n as usize));
        let mut slots = vec![0u32; total];
        for (row, old) in self.slots.chunks_exact(self.size[0].max(1)).enumerate() {
            let y = (i64::from(self.origin[1]) + row as i64 - i64::from(lo[1])) as usize;
            let x = (i64::from(self.origin[0]) - i64::from(lo[0])) as usize;
            slots[y * size[0] + x..][..old.len()].copy_from_slice(old);
        }
        self.origin = lo;
        self.size = size;
        self.slots = slots;
        Ok(())
    }

    /// The tile at tile coordinate `key`.
    #[inline]
    pub fn tile(&self, key: [i32; 2]) -> Option<&Tile> {
        self.index(key).map(|n| &self.tiles[n].1)
    }

    /// Number of tiles.
    pub fn tile_count(&self) -> usize {
        self.tiles.len()
    }

    /// Tile coordinates in candidate order: by `ty`, then `tx`.
    pub fn tile_keys(&self) -> Vec<[i32; 2]> {
        self.slots
            .iter()
            .filter(|&&n| n != 0)
            .map(|&n| self.tiles[n as usize - 1].0)
            .collect()
    }

    /// Sample at lattice point `(i, j)`, or `None` if no tile holds it.
    #[inline]
    pub fn get(&self, i: i32, j: i32) -> Option<f32> {
        let (key, local) = tile_of(i, j);
        self.tile(key).map(|t| t.at(local))
    }

    /// Converts a dense field (tests, small inputs): every 8×8 block touching the domain
    /// becomes a tile, points of the block outside the domain take the outside value, and
    /// blocks of one value become [`Tile::Constant`]. Reads identically to `dense` everywhere.
    ///
    /// # Errors
    /// [`ContourError::TooManyTiles`] for a field too long and thin for the slot grid.
    pub fn from_dense(dense: &DenseField) -> Result<Self, ContourError> {
        let mut out = Self {
            band: dense.band(),
            outside: Some(dense.outside()),
            ..Self::default()
        };
        if dense.width() == 0 || dense.height() == 0 {
            return Ok(out);
        }
        let [ox, oy] = dense.origin();
        let (lo, _) = tile_of(ox, oy);
        let (hi, _) = tile_of(
            ox + dense.width() as i32 - 1,
            oy + dense.height() as i32 - 1,
        );
        let outside = Tile::Constant(dense.outside() as f32);
        for ty in lo[1] - 1..=hi[1] + 1 {
            for tx in lo[0] - 1..=hi[0] + 1 {
                if ty < lo[1] || ty > hi[1] || tx < lo[0] || tx > hi[0] {
                    out.insert([tx, ty], outside.clone())?;
                    continue;
                }
                let mut v = Box::new([0f32; 64]);
                for (n, s) in v.iter_mut().enumerate() {
                    let i = tx * TILE + n as i32 % TILE;
                    let j = ty * TILE + n as i32 / TILE;
                    *s = dense.value(i, j) as f32;
                }
                out.insert([tx, ty], compact(v))?;
            }
        }
        Ok(out)
    }

    fn is_dense(&self, key: [i32; 2]) -> bool {
        matches!(self.tile(key), Some(Tile::Dense(_)))
    }

    /// Cells with a corner in dense tile `[tx, ty]` that no other dense tile emits: the tile's
    /// own 64 cells (lower-left corner inside), plus the column to its left and the row below
    /// when the tiles holding those cells' lower-left corners are not dense. A cell is emitted
    /// by the first dense tile among its corner tiles in the order lower-left, lower-right,
    /// upper-left, upper-right, so each comes exactly once. The 49 cells wholly inside the
    /// tile come first, row by row, then [the others](Self::dense_tile_border_cells).
    fn dense_tile_cells(&self, tx: i32, ty: i32, f: &mut dyn FnMut(i32, i32)) {
        let (x0, y0) = (tx * TILE, ty * TILE);
        for j in y0..y0 + TILE - 1 {
            for i in x0..x0 + TILE - 1 {
                f(i, j);
            }
        }
        self.dense_tile_border_cells(tx, ty, f);
    }

    /// The cells of [`dense_tile_cells`](Self::dense_tile_cells) with a corner in another
    /// tile: the tile's top row and right column, and the left column and bottom row it owns.
    fn dense_tile_border_cells(&self, tx: i32, ty: i32, f: &mut dyn FnMut(i32, i32)) {
        let (x0, y0) = (tx * TILE, ty * TILE);
        let left = !self.is_dense([tx - 1, ty]);
        let below = !self.is_dense([tx, ty - 1]);
        if below && !self.is_dense([tx - 1, ty - 1]) && left {
            f(x0 - 1, y0 - 1);
        }
        if below {
            for i in x0..x0 + TILE - 1 {
                f(i, y0 - 1);
            }
            if !self.is_dense([tx + 1, ty - 1]) {
                f(x0 + TILE - 1, y0 - 1);
            }
        }
        for j in y0..y0 + TILE {
            if left {
                f(x0 - 1, j);
            }
            if j == y0 + TILE - 1 {
                for i in x0..x0 + TILE {
                    f(i, j);
                }
            } else {
                f(x0 + TILE - 1, j);
            }
        }
    }

    /// [`dense_tile_cells`](Self::dense_tile_cells) without the cells whose four corners lie
    /// on one side of the level: the tracer would find no crossing in them. `inside[dy][dx]`
    /// holds a bit per sample (`< level`) of tile `[tx + dx - 1, ty + dy - 1]`, or of the
    /// outside value where no tile is. A tile wholly on one side (`own`) also skips the cells
    /// that only reach absent tiles: no border with a region in no tile is a candidate.
    fn dense_tile_cells_at(
        &self,
        tx: i32,
        ty: i32,
        own: Side,
        around: &[[Option<Side>; 3]; 3],
        inside: &[[u64; 3]; 3],
        f: &mut dyn FnMut(i32, i32),
    ) {
        let differs = |s: Option<Side>| s.is_some_and(|s| s != own);
        if own != Side::Mixed && !around.iter().flatten().any(|&s| differs(s)) {
            return;
        }
        let (x0, y0) = (tx * TILE, ty * TILE);
        let bit = |i: i32, j: i32| {
            let (dx, dy) = ((i - x0).div_euclid(TILE) + 1, (j - y0).div_euclid(TILE) + 1);
            let n = (i - x0).rem_euclid(TILE) + TILE * (j - y0).rem_euclid(TILE);
            (inside[dy as usize][dx as usize] >> n) & 1
        };
        // Cells wholly inside: corner bits by shifts, a bit per cell whose corners differ.
        let m = inside[1][1];
        let (any, all) = (m | m >> 1 | m >> 8 | m >> 9, m & m >> 1 & m >> 8 & m >> 9);
        let mut cells = any & !all & 0x007f_7f7f_7f7f_7f7f; // lower-left corner at li, lj < 7
        while cells != 0 {
            let n = cells.trailing_zeros() as i32;
            f(x0 + n % TILE, y0 + n / TILE);
            cells &= cells - 1;
        }
        self.dense_tile_border_cells(tx, ty, &mut |i, j| {
            if own != Side::Mixed {
                let reaches =
                    [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
                        .iter()
                        .any(|&(ci, cj)| {
                            let dx = (ci - x0).div_euclid(TILE) + 1;
                            let dy = (cj - y0).div_euclid(TILE) + 1;
                            differs(around[dy as usize][dx as usize])
                        });
                if !reaches {
                    return;
                }
            }
            let corners =
                bit(i, j) | bit(i + 1, j) << 1 | bit(i, j + 1) << 2 | bit(i + 1, j + 1) << 3;
            if corners != 0 && corners != 0b1111 {
                f(i, j);
            }
        });
    }

    /// Boundary cells of constant tile `[tx, ty]` whose corners differ and touch no dense tile.
    fn flat_border_cells(&self, tx: i32, ty: i32, out: &mut Vec<(i32, i32)>) {
        let (x0, y0) = (tx * TILE, ty * TILE);
        let border = (x0 - 1..x0 + TILE).flat_map(|i| {
            (y0 - 1..y0 + TILE)
                .filter(move |&j| {
                    i == x0 - 1 || i == x0 + TILE - 1 || j == y0 - 1 || j == y0 + TILE - 1
                })
                .map(move |j| (i, j))
        });
        for (i, j) in border {
            let corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let keys = corners.map(|(ci, cj)| tile_of(ci, cj).0);
            if keys.iter().any(|&k| self.is_dense(k)) {
                continue;
            }
            let v = self.cell_corners(i, j);
            if v.iter().any(|&x| x != v[0]) {
                out.push((i, j));
            }
        }
    }
}

/// Collapses a block of identical samples to a constant tile.
fn compact(v: Box<[f32; 64]>) -> Tile {
    if v.iter().all(|&x| x.to_bits() == v[0].to_bits()) {
        Tile::Constant(v[0])
    } else {
        Tile::Dense(v)
    }
}

/// Where a tile lies relative to a level.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Side {
    Inside,
    Outside,
    Mixed,
}

fn side_of(v: f32, level: f64) -> Side {
    if f64::from(v) < level {
        Side::Inside
    } else {
        Side::Outside
    }
}

impl TiledField {
    /// Every candidate cell, or for `Some(level)` those that can change sign at that level.
    fn candidates(&self, level: Option<f64>, f: &mut dyn FnMut(i32, i32)) {
        // For a level: a bit per sample below it, per tile (absent tiles read as outside); a
        // dense tile's side of the level follows from its bits.
        let inside_bits = |tile: &Tile, level: f64| match tile {
            Tile::Dense(v) => v.iter().enumerate().fold(0u64, |m, (n, &x)| {
                m | (u64::from(f64::from(x) < level) << n)
            }),
            Tile::Constant(c) => 0u64.wrapping_sub(u64::from(f64::from(*c) < level)),
        };
        let masks: Vec<u64> = match level {
            Some(l) => self.tiles.iter().map(|(_, t)| inside_bits(t, l)).collect(),
            None => Vec::new(),
        };
        let absent_bits = level.map_or(0, |l| 0u64.wrapping_sub(u64::from(self.outside() < l)));
        let kinds: Vec<Kind> = self
            .tiles
            .iter()
            .enumerate()
            .map(|(n, (_, tile))| match tile {
                Tile::Dense(_) => Kind::Dense(match masks.get(n) {
                    Some(0) => Side::Outside,
                    Some(&u64::MAX) => Side::Inside,
                    _ => Side::Mixed,
                }),
                Tile::Constant(c) => Kind::Constant(*c),
            })
            .collect();
        let [w, h] = self.size;
        // Index of the tile at slot (x - 1, y - 1) of the grid, so that x, y may reach one slot
        // beyond the grid on either side.
        let tile_at = |x: usize, y: usize| -> Option<usize> {
            let x = x.checked_sub(1).filter(|&x| x < w)?;
            let y = y.checked_sub(1).filter(|&y| y < h)?;
            let n = self.slots[y * w + x];
            (n != 0).then(|| n as usize - 1)
        };
        let kind_at = |x: usize, y: usize| tile_at(x, y).map(|t| kinds[t]);
        let bits_at = |x: usize, y: usize| tile_at(x, y).map_or(absent_bits, |t| masks[t]);
        let mut flat = Vec::new();
        for y in 0..h {
            let ty = self.origin[1] + y as i32;
            for (x, &n) in self.slots[y * w..(y + 1) * w].iter().enumerate() {
                if n == 0 {
                    continue;
                }
                let tx = self.origin[0] + x as i32;
                let kind = kinds[n as usize - 1];
                // windows[dy][dx]: the tile at (tx + dx - 1, ty + dy - 1).
                let windows: [[Option<Kind>; 3]; 3] =
                    std::array::from_fn(|dy| std::array::from_fn(|dx| kind_at(x + dx, y + dy)));
                match kind {
                    Kind::Dense(side) => match level {
                        None => self.dense_tile_cells(tx, ty, f),
                        Some(level) => {
                            let around = windows.map(|w| w.map(|k| k.map(|k| k.side(level))));
                            let inside: [[u64; 3]; 3] = std::array::from_fn(|dy| {
                                std::array::from_fn(|dx| bits_at(x + dx, y + dy))
                            });
                            self.dense_tile_cells_at(tx, ty, side, &around, &inside, f)
                        }
                    },
                    Kind::Constant(_) => {
                        let differs = windows
                            .iter()
                            .flatten()
                            .flatten()
                            .any(|&n| !matches!(n, Kind::Dense(_)) && n != kind);
                        if differs {
                            self.flat_border_cells(tx, ty, &mut flat);
                        }
                    }
                }
            }
        }
        // Borders between flat regions are rare; sort so each cell comes once, in order.
        flat.sort_unstable_by_key(|&(i, j)| (j, i));
        flat.dedup();
        for (i, j) in flat {
            f(i, j);
        }
    }
}

impl ScalarField for TiledField {
    #[inline]
    fn value(&self, i: i32, j: i32) -> f64 {
        self.get(i, j).map_or_else(|| self.outside(), f64::from)
    }

    fn for_each_candidate_cell(&self, f: &mut dyn FnMut(i32, i32)) {
        self.candidates(None, f);
    }

    /// For one level, dense tiles lying wholly on one side of it (common: a plane through a
    /// thin plate cuts leaves all over its area) give only the cells that reach a tile on the
    /// other side, so the scan grows with the contour, not with the band's area in the plane.
    fn for_each_candidate_cell_at(&self, level: f64, f: &mut dyn FnMut(i32, i32)) {
        self.candidates(Some(level), f);
    }

    /// Eight per dense tile: a contour through a tile crosses about one edge per column or
    /// row (in the slicing benchmarks, larger estimates gained nothing more).
    fn crossing_estimate(&self) -> usize {
        8 * self
            .tiles
            .iter()
            .filter(|(_, t)| matches!(t, Tile::Dense(_)))
            .count()
    }

    fn band(&self) -> Option<(f64, f64)> {
        self.band
    }

    /// One tile lookup when the cell lies inside a tile (49 of 64 cells).
    #[inline]
    fn cell_corners(&self, i: i32, j: i32) -> [f64; 4] {
        let (key, local) = tile_of(i, j);
        if i.rem_euclid(TILE) < TILE - 1 && j.rem_euclid(TILE) < TILE - 1 {
            let Some(tile) = self.tile(key) else {
                return [self.outside(); 4];
            };
            let t = TILE as usize;
            [local, local + 1, local + 1 + t, local + t].map(|n| f64::from(tile.at(n)))
        } else {
            [
                self.value(i, j),
                self.value(i + 1, j),
                self.value(i + 1, j + 1),
                self.value(i, j + 1),
            ]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    fn dense_tile(seed: f32) -> Tile {
        let mut v = Box::new([0f32; 64]);
        for (n, s) in v.iter_mut().enumerate() {
            *s = seed + n as f32;
        }
        Tile::Dense(v)
    }

    #[test]
    fn lookup_uses_euclidean_tiles() {
        let mut f = TiledField::new(None);
        f.insert([-1, 0], dense_tile(0.0)).unwrap();
        assert_eq!(f.get(-8, 0), Some(0.0));
        assert_eq!(f.get(-1, 1), Some(15.0));
        assert_eq!(f.get(0, 0), None);
        assert_eq!(f.value(0, 0), crate::DEFAULT_OUTSIDE);
        assert_eq!(
            f.cell_corners(-8, 0),
            [0.0, 1.0, 9.0, 8.0],
            "fast path agrees with value()"
        );
    }

    #[test]
    fn a_bounding_box_beyond_the_slot_limit_is_an_error_and_changes_nothing() {
        let mut f = TiledField::new(None);
        f.insert([0, 0], Tile::Constant(1.0)).unwrap();
        let far = [i32::MAX / 2, i32::MAX / 2];
        assert!(matches!(
            f.insert(far, Tile::Constant(2.0)),
            Err(ContourError::TooManyTiles { positions }) if positions > MAX_TILE_POSITIONS
        ));
        assert_eq!(f.tile_count(), 1);
        assert_eq!(f.tile([0, 0]), Some(&Tile::Constant(1.0)));
        assert!(TiledField::new(None).with_outside(-1.0).is_err());
        assert!(TiledField::new(None).with_outside(f64::NAN).is_err());
    }

    #[test]
    fn slot_grid_grows_in_any_direction_and_keeps_every_tile() {
        let keys = [
            [3, 1],
            [-40, 2],
            [7, -9],
            [0, 300],
            [-2, -2],
            [3, 1],
            [1000, 5],
        ];
        let mut f = TiledField::new(None);
        for (n, &k) in keys.iter().enumerate() {
            let old = f.insert(k, Tile::Constant(n as f32)).unwrap();
            assert_eq!(old.is_some(), n == 5, "the repeated key replaces");
        }
        assert_eq!(f.tile_count(), 6);
        assert_eq!(f.tile([3, 1]), Some(&Tile::Constant(5.0)));
        for (n, &k) in keys.iter().enumerate().filter(|&(n, _)| n != 0) {
            assert_eq!(f.tile(k), Some(&Tile::Constant(n as f32)), "{k:?}");
        }
        assert_eq!(f.tile([4, 1]), None);
        assert_eq!(f.tile([i32::MIN, i32::MAX]), None);
        let mut sorted: Vec<[i32; 2]> = keys[1..].to_vec();
        sorted.sort_by_key(|k| (k[1], k[0]));
        assert_eq!(f.tile_keys(), sorted, "row by row");
        let sized = TiledField::new(None).with_extent([-5, -5], [5, 5]).unwrap();
        assert_eq!(sized.tile_count(), 0);
    }

    #[test]
    fn candidates_cover_dense_neighbourhoods_exactly_once() {
        let mut f = TiledField::new(Some((-3.0, 3.0)));
        for key in [[0, 0], [1, 0], [1, 1], [3, -2], [2, 2]] {
            f.insert(key, dense_tile(-30.0)).unwrap();
        }
        f.insert([0, 1], Tile::Constant(-3.0)).unwrap();
        f.insert([-1, 1], Tile::Constant(3.0)).unwrap(); // a border between two constants
        f.insert([0, 5], Tile::Constant(-3.0)).unwrap(); // beside nothing: no border with absent tiles
        let mut got = Vec::new();
        f.for_each_candidate_cell(&mut |i, j| got.push((i, j)));
        let unique: BTreeSet<_> = got.iter().copied().collect();
        assert_eq!(unique.len(), got.len(), "no duplicates");
        // Brute force: cells with a corner in a dense tile.
        let mut want = BTreeSet::new();
        for j in -30..40 {
            for i in -30..40 {
                let touches = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
                    .iter()
                    .any(|&(a, b)| f.is_dense(tile_of(a, b).0));
                if touches {
                    want.insert((i, j));
                }
            }
        }
        assert!(want.is_subset(&unique));
        // The extra cells are the border between the two constant tiles, none near [0, 5].
        for c in unique.difference(&want) {
            let v = f.cell_corners(c.0, c.1);
            assert!(v.iter().any(|&x| x != v[0]));
            assert!(c.1 < 30, "cell {c:?} borders the lone tile [0, 5]");
        }
        assert!(unique.len() > want.len());
    }

    #[test]
    fn from_dense_reads_identically_and_compacts() {
        let d = DenseField::from_fn([-8, 0], 32, 24, |i, j| if i + j > 30 { 1.0 } else { -1.0 })
            .unwrap()
            .with_band(-2.0, 2.0);
        let t = TiledField::from_dense(&d).unwrap();
        for j in -10..30 {
            for i in -10..30 {
                assert_eq!(t.value(i, j), d.value(i, j));
                assert_eq!(t.cell_corners(i, j), d.cell_corners(i, j));
            }
        }
        assert!(t
            .tile_keys()
            .iter()
            .any(|&k| matches!(t.tile(k), Some(Tile::Constant(_)))));
    }
}
