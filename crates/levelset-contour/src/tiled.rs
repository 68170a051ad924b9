//! A sparse field of 8×8 tiles, the shape of an OpenVDB leaf layer cut by a plane.

use crate::field::{checked_outside, resolve_outside, DenseField, ScalarField};
use crate::hash::{pack, FxHashMap};

/// Tile edge length in lattice points.
pub const TILE: i32 = 8;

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
/// of different values; tiles row by row (`ty`, then `tx`). Enumeration costs 64 cells per dense tile plus a sequential sweep over the
/// constant tiles (no lookups for those whose neighbours agree).
#[derive(Debug, Clone, Default)]
pub struct TiledField {
    tiles: FxHashMap<u64, Tile>,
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

/// Monotone cursor over one row of tiles sorted by `tx`.
struct RowCursor<'a> {
    row: &'a [([i32; 2], Kind)],
    pos: usize,
}

impl RowCursor<'_> {
    /// Kinds of tiles `tx - 1 ..= tx + 1` in this row; calls must come with increasing `tx`.
    fn window(&mut self, tx: i32) -> [Option<Kind>; 3] {
        while self.pos < self.row.len() && self.row[self.pos].0[0] < tx - 1 {
            self.pos += 1;
        }
        let mut out = [None; 3];
        for &(k, kind) in self.row[self.pos..]
            .iter()
            .take_while(|(k, _)| k[0] <= tx + 1)
        {
            out[(k[0] - (tx - 1)) as usize] = Some(kind);
        }
        out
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
    /// # Panics
    /// If `outside` is not finite and positive.
    pub fn with_outside(mut self, outside: f64) -> Self {
        self.outside = Some(checked_outside(outside));
        self
    }

    /// Value of points in no tile: the explicit one, else the band's upper end, else
    /// [`DEFAULT_OUTSIDE`](crate::DEFAULT_OUTSIDE).
    pub fn outside(&self) -> f64 {
        resolve_outside(self.outside, self.band)
    }

    /// Inserts (or replaces, returning the old one) the tile at tile coordinate `key`.
    pub fn insert(&mut self, key: [i32; 2], tile: Tile) -> Option<Tile> {
        self.tiles.insert(pack(key[0], key[1]), tile)
    }

    /// The tile at tile coordinate `key`.
    pub fn tile(&self, key: [i32; 2]) -> Option<&Tile> {
        self.tiles.get(&pack(key[0], key[1]))
    }

    /// Number of tiles.
    pub fn tile_count(&self) -> usize {
        self.tiles.len()
    }

    /// Tile coordinates in candidate order: by `ty`, then `tx`.
    pub fn tile_keys(&self) -> Vec<[i32; 2]> {
        self.sorted(None).into_iter().map(|(k, _)| k).collect()
    }

    /// Tiles with their kinds, sorted by `ty`, then `tx`.
    /// Tiles sorted by `(ty, tx)`; for `Some(level)` dense tiles carry their side of it.
    fn sorted(&self, level: Option<f64>) -> Vec<([i32; 2], Kind)> {
        let mut v: Vec<([i32; 2], Kind)> = self
            .tiles
            .iter()
            .map(|(&packed, tile)| {
                let key = [(packed >> 32) as u32 as i32, packed as u32 as i32];
                let kind = match tile {
                    Tile::Dense(v) => Kind::Dense(level.map_or(Side::Mixed, |l| dense_side(v, l))),
                    Tile::Constant(c) => Kind::Constant(*c),
                };
                (key, kind)
            })
            .collect();
        v.sort_unstable_by_key(|&(k, _)| (k[1], k[0]));
        v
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
    pub fn from_dense(dense: &DenseField) -> Self {
        let mut out = Self {
            band: dense.band(),
            outside: Some(dense.outside()),
            ..Self::default()
        };
        if dense.width() == 0 || dense.height() == 0 {
            return out;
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
                    out.insert([tx, ty], outside.clone());
                    continue;
                }
                let mut v = Box::new([0f32; 64]);
                for (n, s) in v.iter_mut().enumerate() {
                    let i = tx * TILE + n as i32 % TILE;
                    let j = ty * TILE + n as i32 / TILE;
                    *s = dense.value(i, j) as f32;
                }
                out.insert([tx, ty], compact(v));
            }
        }
        out
    }

    fn is_dense(&self, key: [i32; 2]) -> bool {
        matches!(self.tile(key), Some(Tile::Dense(_)))
    }

    /// Cells with a corner in dense tile `[tx, ty]` that no other dense tile emits: the tile's
    /// own 64 cells (lower-left corner inside), plus the column to its left and the row below
    /// when the tiles holding those cells' lower-left corners are not dense. A cell is emitted
    /// by the first dense tile among its corner tiles in the order lower-left, lower-right,
    /// upper-left, upper-right, so each comes exactly once.
    fn dense_tile_cells(&self, tx: i32, ty: i32, f: &mut dyn FnMut(i32, i32)) {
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
            for i in x0..x0 + TILE {
                f(i, j);
            }
        }
    }

    /// [`dense_tile_cells`](Self::dense_tile_cells) without the cells whose corners all lie
    /// in tiles on this tile's side (`own`) of the level, or in absent tiles. `around[dy][dx]`
    /// is the side of tile `[tx + dx - 1, ty + dy - 1]`.
    fn dense_tile_cells_at(
        &self,
        tx: i32,
        ty: i32,
        own: Side,
        around: &[[Option<Side>; 3]; 3],
        level: f64,
        f: &mut dyn FnMut(i32, i32),
    ) {
        if own == Side::Mixed {
            return self.mixed_tile_cells(tx, ty, level, f);
        }
        let differs = |s: Option<Side>| s.is_some_and(|s| s != own);
        if !around.iter().flatten().any(|&s| differs(s)) {
            return;
        }
        let (x0, y0) = (tx * TILE, ty * TILE);
        self.dense_tile_cells(tx, ty, &mut |i, j| {
            // Cells whose corners all lie in this tile cannot reach another one.
            if (x0..x0 + TILE - 1).contains(&i) && (y0..y0 + TILE - 1).contains(&j) {
                return;
            }
            let reaches =
                [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
                    .iter()
                    .any(|&(ci, cj)| {
                        let dx = (ci - x0).div_euclid(TILE) + 1;
                        let dy = (cj - y0).div_euclid(TILE) + 1;
                        differs(around[dy as usize][dx as usize])
                    });
            if reaches {
                f(i, j);
            }
        });
    }

    /// [`dense_tile_cells`](Self::dense_tile_cells) of a tile with samples on both sides of
    /// `level`, without the cells inside the tile whose four corners lie on one side: one bit
    /// per sample decides them, so only cells the contour can cross reach the tracer.
    fn mixed_tile_cells(&self, tx: i32, ty: i32, level: f64, f: &mut dyn FnMut(i32, i32)) {
        let Some(Tile::Dense(v)) = self.tile([tx, ty]) else {
            return self.dense_tile_cells(tx, ty, f);
        };
        let inside = v.iter().enumerate().fold(0u64, |m, (n, &x)| {
            m | (u64::from(f64::from(x) < level) << n)
        });
        let (x0, y0) = (tx * TILE, ty * TILE);
        self.dense_tile_cells(tx, ty, &mut |i, j| {
            let (li, lj) = (i - x0, j - y0);
            if (0..TILE - 1).contains(&li) && (0..TILE - 1).contains(&lj) {
                let n = (li + TILE * lj) as u32;
                let corners = (inside >> n) & 0b11 | ((inside >> (n + TILE as u32)) & 0b11) << 2;
                if corners == 0 || corners == 0b1111 {
                    return;
                }
            }
            f(i, j);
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

fn dense_side(v: &[f32; 64], level: f64) -> Side {
    let first = side_of(v[0], level);
    if v.iter().all(|&x| side_of(x, level) == first) {
        first
    } else {
        Side::Mixed
    }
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
        let tiles = self.sorted(level);
        // Rows of equal ty, so neighbours are found by sweeping, not hashing.
        let rows: Vec<&[([i32; 2], Kind)]> = tiles.chunk_by(|a, b| a.0[1] == b.0[1]).collect();
        let mut flat = Vec::new();
        for (r, row) in rows.iter().enumerate() {
            let ty = row[0].0[1];
            let adjacent = |d: i32, step: isize| {
                let k = r.checked_add_signed(step)?;
                rows.get(k).copied().filter(|w| w[0].0[1] == ty + d)
            };
            let mut cursors = [adjacent(-1, -1), Some(*row), adjacent(1, 1)]
                .map(|w| w.map(|row| RowCursor { row, pos: 0 }));
            for &([tx, _], kind) in row.iter() {
                let windows = cursors
                    .each_mut()
                    .map(|c| c.as_mut().map_or([None; 3], |c| c.window(tx)));
                match kind {
                    Kind::Dense(side) => match level {
                        None => self.dense_tile_cells(tx, ty, f),
                        Some(level) => {
                            let around = windows.map(|w| w.map(|k| k.map(|k| k.side(level))));
                            self.dense_tile_cells_at(tx, ty, side, &around, level, f)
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
        f.insert([-1, 0], dense_tile(0.0));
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
    fn candidates_cover_dense_neighbourhoods_exactly_once() {
        let mut f = TiledField::new(Some((-3.0, 3.0)));
        for key in [[0, 0], [1, 0], [1, 1], [3, -2], [2, 2]] {
            f.insert(key, dense_tile(-30.0));
        }
        f.insert([0, 1], Tile::Constant(-3.0));
        f.insert([-1, 1], Tile::Constant(3.0)); // a border between two constants
        f.insert([0, 5], Tile::Constant(-3.0)); // beside nothing: no border with absent tiles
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
            .with_band(-2.0, 2.0);
        let t = TiledField::from_dense(&d);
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
