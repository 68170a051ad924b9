//! A check of a whole .vdb stream before OpenVDB reads it (issue 15).
//!
//! OpenVDB 10's reader trusts the sizes in its input: a raw blosc chunk is read into its leaf
//! buffer before its length is compared with the buffer (`bloscFromStream`), strings and chunks
//! are allocated at their declared lengths, and a bool is read from any byte. This module
//! walks the stream exactly as `io::File::open` and `File::readGrid` will (header, file
//! metadata, grid descriptors, each grid's compression flags, metadata, transform, topology and
//! leaf buffers) and refuses everything OpenVDB would trust wrongly, naming the byte offset.
//!
//! What is checked, against OpenVDB 10.0's io (Archive.cc, File.cc, Compression.h, the tree
//! nodes' `readTopology`/`readBuffers`):
//! - file format versions 222 to 224 (OpenVDB 6 to 10), with or without grid offsets;
//! - every length (strings, metadata, chunks) within the bytes that remain, every count bounded
//!   by the bytes its entries need, bools 0 or 1;
//! - the trees of `Tree_float_5_4_3` grids (float grids, optionally saved as half floats) in
//!   full: root tiles and children (aligned, sorted, unique), internal nodes' child and value
//!   masks (disjoint) and compressed values, leaf masks (the copy before each leaf buffer equals
//!   the topology's) and leaf values;
//! - each chunk: raw chunks have exactly the destination's size; blosc chunks have a 16-byte
//!   header whose uncompressed size (`nbytes`) is the destination's and whose compressed size
//!   (`cbytes`) is the chunk's length (blosc 1.21 bounds its reads by `cbytes` and its writes
//!   by the destination, so its own checks then hold); zip chunks are inflated here (flate2)
//!   and must end exactly at the destination's size;
//! - grids of other types: their compression flags, metadata and transform (all that the
//!   reader touches when it skips them); a file without grid offsets is read whole by OpenVDB,
//!   so there every grid must be a float grid;
//! - an allocation bound: what OpenVDB will allocate for the nodes, buffers and metadata, by
//!   the declared sizes, must stay within [`ALLOC_FACTOR`] × the file's size +
//!   [`ALLOC_CONSTANT`].

/// What a file may make the reader allocate, per byte of the file. Valid level sets need at
/// most about 33 (an internal node of 32,768 entries is 270 KB in memory and 8 KB in a file).
pub(crate) const ALLOC_FACTOR: u64 = 64;
/// What a file may make the reader allocate beyond [`ALLOC_FACTOR`] × its size.
pub(crate) const ALLOC_CONSTANT: u64 = 64 << 20;

const MAGIC: u64 = 0x5644_4220;
const COMPRESS_ZIP: u32 = 0x1;
const COMPRESS_ACTIVE_MASK: u32 = 0x2;
const COMPRESS_BLOSC: u32 = 0x4;
const FLOAT_TREE: &str = "Tree_float_5_4_3";
const HALF_SUFFIX: &str = "_HalfFloat";

// Memory OpenVDB takes for each node (NodeUnion entries of 8 bytes, two masks, a header).
const ROOT_ENTRY_BYTES: u64 = 80;
const INTERNAL5_BYTES: u64 = 32768 * 8 + 2 * 4096 + 64;
const INTERNAL4_BYTES: u64 = 4096 * 8 + 2 * 512 + 64;
const LEAF_BYTES: u64 = 512 * 4 + 128;

/// A check that failed: where and what.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Invalid {
    /// Byte offset in the file.
    pub offset: u64,
    /// What is wrong there.
    pub what: String,
}

impl std::fmt::Display for Invalid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} (at byte {})", self.what, self.offset)
    }
}

/// What a valid file holds, as far as the check saw (the tests read it).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
#[cfg_attr(not(test), allow(dead_code))]
pub(crate) struct Summary {
    /// Leaf nodes over all float trees.
    pub leaves: u64,
    /// Estimated bytes OpenVDB allocates reading every float tree.
    pub alloc: u64,
}

type R<T> = Result<T, Invalid>;

/// Checks the whole of `bytes`, a .vdb file, as OpenVDB 10 will read it.
pub(crate) fn validate(bytes: &[u8]) -> R<Summary> {
    let mut c = Cursor {
        b: bytes,
        pos: 0,
        end: bytes.len(),
    };
    let mut alloc = Alloc::default();
    let magic = c.u64("the magic number")?;
    if magic != MAGIC {
        return Err(c.bad_at(0, "not a VDB file (no VDB magic number)"));
    }
    let version = c.u32("the file format version")?;
    if !(222..=224).contains(&version) {
        return Err(c.bad_at(
            8,
            format!("file format version {version}: only 222 to 224 (OpenVDB 6 to 10) are read"),
        ));
    }
    c.u32("the library major version")?;
    c.u32("the library minor version")?;
    let has_offsets = c.u8("the grid offsets flag")? != 0;
    let uuid_at = c.pos;
    let uuid = c.take(36, "the file UUID")?;
    if !is_uuid(uuid) {
        return Err(c.bad_at(
            uuid_at,
            "the file UUID is not 36 hexadecimal digits and hyphens",
        ));
    }
    meta_map(&mut c, &mut alloc)?;
    let count_at = c.pos;
    let count = c.i32("the grid count")?;
    // A descriptor is at least three string lengths and three offsets.
    if count < 0 || count as u64 * 36 > c.left() {
        return Err(c.bad_at(
            count_at,
            format!("grid count {count} exceeds what the file holds"),
        ));
    }
    let mut summary = Summary::default();
    for _ in 0..count {
        c.string("a grid name")?;
        let type_at = c.pos;
        let grid_type = c.string("a grid type")?;
        let instance = !c.string("an instance parent name")?.is_empty();
        let grid_type = grid_type
            .strip_suffix(HALF_SUFFIX.as_bytes())
            .unwrap_or(grid_type);
        let float = grid_type == FLOAT_TREE.as_bytes();
        let pos_at = c.pos;
        let grid_pos = c.i64("a grid position")?;
        let block_pos = c.i64("a grid's block position")?;
        let end_pos = c.i64("a grid's end position")?;
        if !has_offsets {
            // OpenVDB reads every grid of such a file in full.
            if !float && !instance {
                return Err(c.bad_at(
                    type_at,
                    format!(
                        "grid type {}: a file without grid offsets may hold only float grids",
                        String::from_utf8_lossy(grid_type)
                    ),
                ));
            }
            c.end = bytes.len();
            let grid = grid(&mut c, float && !instance, &mut alloc)?;
            summary.leaves += grid.leaves;
            continue;
        }
        let len = bytes.len() as i64;
        if end_pos > len {
            return Err(c.bad_at(
                pos_at + 16,
                format!("truncated: a grid ends at byte {end_pos} but the file has {len} bytes"),
            ));
        }
        if grid_pos != c.pos as i64 || end_pos < grid_pos {
            return Err(c.bad_at(
                pos_at,
                format!(
                    "grid position {grid_pos} and end {end_pos} do not enclose the grid that \
                     follows its descriptor at byte {}",
                    c.pos
                ),
            ));
        }
        c.end = end_pos as usize;
        let grid = grid(&mut c, float && !instance, &mut alloc)?;
        summary.leaves += grid.leaves;
        if let Some(buffers) = grid.buffers_at {
            if block_pos != buffers as i64 || c.pos != c.end {
                return Err(c.bad_at(
                    pos_at + 8,
                    format!(
                        "the grid's buffers start at byte {buffers} and end at byte {}, its \
                         descriptor says {block_pos} and {end_pos}",
                        c.pos
                    ),
                ));
            }
        }
        // Grids whose trees are not read are skipped to their end, as OpenVDB seeks.
        c.pos = c.end;
        c.end = bytes.len();
    }
    summary.alloc = alloc.total();
    let limit = ALLOC_FACTOR
        .saturating_mul(bytes.len() as u64)
        .saturating_add(ALLOC_CONSTANT);
    if summary.alloc > limit {
        return Err(c.bad_at(
            0,
            format!(
                "reading it would allocate about {} MiB, more than {ALLOC_FACTOR} x its size + \
                 {} MiB",
                summary.alloc >> 20,
                ALLOC_CONSTANT >> 20
            ),
        ));
    }
    Ok(summary)
}

fn is_uuid(b: &[u8]) -> bool {
    b.iter().enumerate().all(|(i, &c)| {
        if matches!(i, 8 | 13 | 18 | 23) {
            c == b'-'
        } else {
            c.is_ascii_hexdigit()
        }
    })
}

/// Allocations: what stays (nodes, metadata) and the largest temporary buffer.
#[derive(Default)]
struct Alloc {
    kept: u64,
    temporary: u64,
}

impl Alloc {
    fn keep(&mut self, n: u64) {
        self.kept = self.kept.saturating_add(n);
    }
    fn temporary(&mut self, n: u64) {
        self.temporary = self.temporary.max(n);
    }
    fn total(&self) -> u64 {
        self.kept.saturating_add(self.temporary)
    }
}

struct Cursor<'a> {
    b: &'a [u8],
    pos: usize,
    /// Where the current region (a grid with offsets, else the file) ends.
    end: usize,
}

impl<'a> Cursor<'a> {
    fn left(&self) -> u64 {
        (self.end - self.pos) as u64
    }

    fn bad_at(&self, offset: usize, what: impl Into<String>) -> Invalid {
        Invalid {
            offset: offset as u64,
            what: what.into(),
        }
    }

    fn bad(&self, what: impl Into<String>) -> Invalid {
        self.bad_at(self.pos, what)
    }

    fn take(&mut self, n: u64, what: &str) -> R<&'a [u8]> {
        if n > self.left() {
            let whose = if self.end == self.b.len() {
                "the file"
            } else {
                "its grid"
            };
            return Err(self.bad(format!(
                "corrupt: a length field of {n} runs past the end of its grid or of the file \
                 ({what}: {} bytes left in {whose})",
                self.left()
            )));
        }
        let s = &self.b[self.pos..self.pos + n as usize];
        self.pos += n as usize;
        Ok(s)
    }

    fn array<const N: usize>(&mut self, what: &str) -> R<[u8; N]> {
        if (N as u64) > self.left() {
            return Err(self.bad(format!(
                "truncated: {what} ({N} bytes) runs past the end of its grid or of the file"
            )));
        }
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N as u64, what)?);
        Ok(a)
    }

    fn u8(&mut self, what: &str) -> R<u8> {
        Ok(self.array::<1>(what)?[0])
    }
    fn u32(&mut self, what: &str) -> R<u32> {
        self.array(what).map(u32::from_le_bytes)
    }
    fn i32(&mut self, what: &str) -> R<i32> {
        self.array(what).map(i32::from_le_bytes)
    }
    fn u64(&mut self, what: &str) -> R<u64> {
        self.array(what).map(u64::from_le_bytes)
    }
    fn i64(&mut self, what: &str) -> R<i64> {
        self.array(what).map(i64::from_le_bytes)
    }

    /// A bool as C++ reads it: any byte but 0 or 1 is undefined behaviour there.
    fn bool(&mut self, what: &str) -> R<bool> {
        match self.u8(what)? {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(self.bad_at(self.pos - 1, format!("{what}: bool byte {b} (not 0 or 1)"))),
        }
    }

    /// OpenVDB's `readString`: a u32 length, then the bytes.
    fn string(&mut self, what: &str) -> R<&'a [u8]> {
        let n = self.u32(what)?;
        self.take(u64::from(n), what)
    }
}

/// A metadata map (`MetaMap::readMeta`); returns the last `is_saved_as_half_float` entry.
fn meta_map(c: &mut Cursor, alloc: &mut Alloc) -> R<Option<bool>> {
    let at = c.pos;
    let count = c.u32("a metadata count")?;
    // Each entry is at least three u32 lengths.
    if u64::from(count) * 12 > c.left() {
        return Err(c.bad_at(
            at,
            format!(
                "corrupt: a length field of {count} entries runs past the end of its grid or of \
                 the file (a metadata count)"
            ),
        ));
    }
    let mut half = None;
    for _ in 0..count {
        let name = c.string("a metadata name")?;
        let type_name = c.string("a metadata type")?;
        let size_at = c.pos;
        let size = c.u32("a metadata size")?;
        let fixed = match type_name {
            b"bool" => Some(1),
            b"float" | b"int32" | b"ptidx32" => Some(4),
            b"double" | b"int64" | b"ptidx64" | b"vec2i" | b"vec2s" => Some(8),
            b"vec3i" | b"vec3s" => Some(12),
            b"vec2d" | b"vec4i" | b"vec4s" => Some(16),
            b"vec3d" => Some(24),
            b"vec4d" => Some(32),
            b"mat4s" => Some(64),
            b"mat4d" => Some(128),
            _ => None,
        };
        // Typed metadata is read at its type's size whatever the size field says.
        if let Some(n) = fixed {
            if size != n {
                return Err(c.bad_at(
                    size_at,
                    format!(
                        "metadata of type {} has size {size}, not {n}",
                        String::from_utf8_lossy(type_name)
                    ),
                ));
            }
        }
        let value_at = c.pos;
        if type_name == b"__delayedload" {
            delayed_load(c, size, alloc)?;
        } else {
            c.take(u64::from(size), "a metadata value")?;
        }
        alloc.keep(name.len() as u64 + type_name.len() as u64 + u64::from(size) + 128);
        if type_name == b"bool" && c.b[value_at] > 1 {
            return Err(c.bad_at(value_at, format!("bool metadata byte {}", c.b[value_at])));
        }
        if name == b"is_saved_as_half_float" {
            if type_name != b"bool" {
                return Err(c.bad_at(value_at, "is_saved_as_half_float is not a bool"));
            }
            half = Some(c.b[value_at] == 1);
        }
    }
    Ok(half)
}

/// `DelayedLoadMetadata::readValue`: a count, then per leaf a mask byte and an i64 size,
/// each array raw or blosc-compressed.
fn delayed_load(c: &mut Cursor, size: u32, alloc: &mut Alloc) -> R<()> {
    if size == 0 {
        return Ok(());
    }
    let start = c.pos;
    let count = u64::from(c.u32("a delayed-load count")?);
    for (elem, what) in [(1u64, "delayed-load masks"), (8, "delayed-load sizes")] {
        let at = c.pos;
        let bytes = c.u32(what)?;
        if elem == 8 && bytes == u32::MAX {
            break; // no sizes
        }
        if bytes == 0 {
            c.take(count * elem, what)?;
        } else {
            let chunk = c.take(u64::from(bytes), what)?;
            // OpenVDB accepts blosc's padding of small arrays to 128 bytes.
            let nbytes = blosc_header(chunk).map(|h| h.0);
            let expected = count * elem;
            if nbytes == Some(128) && expected <= 128 {
                blosc_check(chunk, 128).map_err(|w| c.bad_at(at, format!("{what}: {w}")))?;
            } else {
                blosc_check(chunk, expected).map_err(|w| c.bad_at(at, format!("{what}: {w}")))?;
            }
        }
        alloc.keep(count * elem + 160);
    }
    let total = (c.pos - start) as u64;
    if total > u64::from(size) {
        return Err(c.bad_at(
            start,
            format!("delayed-load metadata of {total} bytes in a field of {size}"),
        ));
    }
    // OpenVDB skips what it does not know of the field.
    c.take(u64::from(size) - total, "delayed-load metadata")?;
    Ok(())
}

/// A blosc chunk's (nbytes, cbytes) header fields.
fn blosc_header(chunk: &[u8]) -> Option<(u64, u64)> {
    let h = chunk.get(..16)?;
    let nbytes = u32::from_le_bytes(h[4..8].try_into().ok()?);
    let cbytes = u32::from_le_bytes(h[12..16].try_into().ok()?);
    Some((u64::from(nbytes), u64::from(cbytes)))
}

fn blosc_check(chunk: &[u8], expected: u64) -> Result<(), String> {
    let (nbytes, cbytes) = blosc_header(chunk).ok_or_else(|| {
        format!(
            "blosc chunk of {} bytes, shorter than its header",
            chunk.len()
        )
    })?;
    if nbytes != expected || cbytes != chunk.len() as u64 {
        return Err(format!(
            "blosc chunk of {} bytes declares {cbytes} compressed and {nbytes} uncompressed \
             bytes; {expected} expected",
            chunk.len()
        ));
    }
    Ok(())
}

fn transform(c: &mut Cursor, depth: u32) -> R<()> {
    let at = c.pos;
    let map = c.string("a transform type")?;
    let size = match map {
        b"AffineMap" | b"UnitaryMap" => 128,
        b"ScaleMap" | b"UniformScaleMap" => 120,
        b"TranslationMap" => 24,
        b"ScaleTranslateMap" | b"UniformScaleTranslateMap" => 144,
        b"NonlinearFrustumMap" if depth == 0 => {
            // A bounding box, taper and depth, then its second (linear) map.
            c.take(64, "a frustum map")?;
            return transform(c, 1);
        }
        _ => {
            return Err(c.bad_at(
                at,
                format!("unknown transform map {}", String::from_utf8_lossy(map)),
            ))
        }
    };
    c.take(size, "a transform map")?;
    Ok(())
}

struct Grid {
    leaves: u64,
    /// Where the leaf buffers start (for a grid whose tree is read).
    buffers_at: Option<usize>,
}

/// Stream settings for a grid's chunks.
#[derive(Clone, Copy)]
struct Chunks {
    compression: u32,
    half: bool,
}

/// One grid from its compression flags on (`Archive::readGrid`); its tree only if `tree`.
fn grid(c: &mut Cursor, tree: bool, alloc: &mut Alloc) -> R<Grid> {
    let at = c.pos;
    let compression = c.u32("a grid's compression flags")?;
    if compression & !(COMPRESS_ZIP | COMPRESS_ACTIVE_MASK | COMPRESS_BLOSC) != 0 {
        return Err(c.bad_at(at, format!("unknown compression flags {compression:#x}")));
    }
    let half = meta_map(c, alloc)?.unwrap_or(false);
    transform(c, 0)?;
    if !tree {
        return Ok(Grid {
            leaves: 0,
            buffers_at: None,
        });
    }
    let k = Chunks { compression, half };
    let at = c.pos;
    let buffers = c.i32("the tree's buffer count")?;
    if buffers != 1 {
        return Err(c.bad_at(at, format!("tree buffer count {buffers}, not 1")));
    }
    c.take(4, "the background")?;
    let at = c.pos;
    let tiles = u64::from(c.u32("the root tile count")?);
    let children = u64::from(c.u32("the root child count")?);
    // A tile is 17 bytes, a child at least its origin and two 4096-byte masks.
    if tiles * 17 + children * (12 + 8192 + 1) > c.left() {
        return Err(c.bad_at(
            at,
            format!("{tiles} root tiles and {children} children exceed what the grid holds"),
        ));
    }
    alloc.keep((tiles + children) * ROOT_ENTRY_BYTES);
    let mut keys = Vec::with_capacity(tiles as usize);
    for _ in 0..tiles {
        let at = c.pos;
        let origin = coord(c)?;
        c.take(4, "a root tile value")?;
        c.bool("a root tile's active flag")?;
        aligned(c, at, origin)?;
        keys.push(origin);
    }
    keys.sort_unstable();
    if keys.windows(2).any(|w| w[0] == w[1]) {
        return Err(c.bad_at(at, "two root tiles share an origin"));
    }
    // Children in the root's map order (sorted by origin): the buffers follow that order.
    let mut nodes = Vec::with_capacity(children as usize);
    let mut last: Option<[i32; 3]> = None;
    for _ in 0..children {
        let at = c.pos;
        let origin = coord(c)?;
        aligned(c, at, origin)?;
        if last.is_some_and(|l| l >= origin) || keys.binary_search(&origin).is_ok() {
            return Err(c.bad_at(at, "root children out of order or sharing an origin"));
        }
        last = Some(origin);
        nodes.push(internal5(c, k, alloc)?);
    }
    let buffers_at = c.pos;
    let mut leaves = 0;
    for masks in nodes.iter().flatten().flatten() {
        let at = c.pos;
        if c.take(64, "a leaf's value mask")? != masks.as_slice() {
            return Err(c.bad_at(at, "a leaf's value mask differs from its topology's"));
        }
        values(c, k, 512, count_on(masks), 64, alloc, "a leaf buffer")?;
        leaves += 1;
    }
    Ok(Grid {
        leaves,
        buffers_at: Some(buffers_at),
    })
}

fn coord(c: &mut Cursor) -> R<[i32; 3]> {
    Ok([
        c.i32("an origin")?,
        c.i32("an origin")?,
        c.i32("an origin")?,
    ])
}

fn aligned(c: &Cursor, at: usize, o: [i32; 3]) -> R<()> {
    if o.iter().any(|v| v & 4095 != 0) {
        return Err(c.bad_at(
            at,
            format!("root entry origin {o:?} is not a multiple of 4096"),
        ));
    }
    Ok(())
}

fn count_on(mask: &[u8]) -> u64 {
    mask.iter().map(|b| u64::from(b.count_ones())).sum()
}

/// The child and value masks of an internal node, checked disjoint; returns the child mask.
fn masks<'a>(c: &mut Cursor<'a>, n: u64) -> R<(&'a [u8], &'a [u8])> {
    let at = c.pos;
    let child = c.take(n / 8, "an internal node's child mask")?;
    let value = c.take(n / 8, "an internal node's value mask")?;
    if child.iter().zip(value).any(|(a, b)| a & b != 0) {
        return Err(c.bad_at(
            at,
            "an internal node has a child and a tile at one position",
        ));
    }
    Ok((child, value))
}

fn bits(mask: &[u8]) -> impl Iterator<Item = usize> + '_ {
    (0..mask.len() * 8).filter(|&i| mask[i / 8] >> (i % 8) & 1 == 1)
}

type LeafMasks = Vec<[u8; 64]>;

fn internal5(c: &mut Cursor, k: Chunks, alloc: &mut Alloc) -> R<Vec<LeafMasks>> {
    alloc.keep(INTERNAL5_BYTES);
    let (child, value) = masks(c, 32768)?;
    let on = count_on(value);
    values(c, k, 32768, on, 4096, alloc, "an internal node's values")?;
    let n = count_on(child);
    // Each child needs its two 512-byte masks.
    if n * 1024 > c.left() {
        return Err(c.bad(format!("{n} internal children exceed what the grid holds")));
    }
    let mut out = Vec::with_capacity(n as usize);
    for _ in bits(child) {
        out.push(internal4(c, k, alloc)?);
    }
    Ok(out)
}

fn internal4(c: &mut Cursor, k: Chunks, alloc: &mut Alloc) -> R<LeafMasks> {
    alloc.keep(INTERNAL4_BYTES);
    let (child, value) = masks(c, 4096)?;
    let on = count_on(value);
    values(c, k, 4096, on, 512, alloc, "an internal node's values")?;
    let n = count_on(child);
    if n * 64 > c.left() {
        return Err(c.bad(format!("{n} leaves exceed what the grid holds")));
    }
    let mut out = Vec::with_capacity(n as usize);
    for _ in bits(child) {
        out.push(c.array::<64>("a leaf's value mask")?);
        alloc.keep(LEAF_BYTES);
    }
    Ok(out)
}

/// `io::readCompressedValues` into `count` values of which `on` are active; `mask_bytes` is
/// the size of the node's selection mask.
#[allow(clippy::too_many_arguments)]
fn values(
    c: &mut Cursor,
    k: Chunks,
    count: u64,
    on: u64,
    mask_bytes: u64,
    alloc: &mut Alloc,
    what: &str,
) -> R<()> {
    let at = c.pos;
    let meta = c.u8("a node's compression metadata")?;
    if meta > 6 {
        return Err(c.bad_at(at, format!("{what}: compression metadata {meta} (0 to 6)")));
    }
    // One inactive value for 2, 4 and 5, a second for 5; a selection mask for 3, 4 and 5.
    if matches!(meta, 2 | 4 | 5) {
        c.take(4, "an inactive value")?;
    }
    if meta == 5 {
        c.take(4, "an inactive value")?;
    }
    if matches!(meta, 3..=5) {
        c.take(mask_bytes, "a selection mask")?;
    }
    let n = if k.compression & COMPRESS_ACTIVE_MASK != 0 && meta != 6 {
        on
    } else {
        count
    };
    // HalfReader reads nothing for no values.
    if k.half && n == 0 {
        return Ok(());
    }
    let elem = if k.half { 2 } else { 4 };
    let chunk = chunk(c, k.compression, n * elem, what)?;
    alloc.temporary(n * 4 + n * elem + chunk + count * 4);
    Ok(())
}

/// `io::readData` of `nbytes`: returns the bytes of the chunk.
fn chunk(c: &mut Cursor, compression: u32, nbytes: u64, what: &str) -> R<u64> {
    if compression & (COMPRESS_BLOSC | COMPRESS_ZIP) == 0 {
        c.take(nbytes, what)?;
        return Ok(nbytes);
    }
    let at = c.pos;
    let size = c.i64("a chunk size")?;
    if size <= 0 {
        // Raw: OpenVDB's blosc reader reads -size bytes into the buffer before comparing.
        if size.unsigned_abs() != nbytes {
            return Err(c.bad_at(
                at,
                format!(
                    "{what}: a raw chunk of {} bytes for {nbytes}",
                    size.unsigned_abs()
                ),
            ));
        }
        c.take(nbytes, what)?;
        return Ok(nbytes);
    }
    let data = c.take(size as u64, what)?;
    if compression & COMPRESS_BLOSC != 0 {
        blosc_check(data, nbytes).map_err(|w| c.bad_at(at, format!("{what}: {w}")))?;
    } else {
        inflate_check(data, nbytes).map_err(|w| c.bad_at(at, format!("{what}: {w}")))?;
    }
    Ok(size as u64)
}

/// Inflates a zlib stream into `nbytes` and requires it to end there.
fn inflate_check(data: &[u8], nbytes: u64) -> Result<(), String> {
    use flate2::{Decompress, FlushDecompress, Status};
    // One spare byte shows a stream longer than its destination.
    let mut out = vec![0u8; nbytes as usize + 1];
    let mut z = Decompress::new(true);
    let status = z.decompress(data, &mut out, FlushDecompress::Finish);
    match status {
        Ok(Status::StreamEnd) if z.total_out() == nbytes => Ok(()),
        Ok(_) => Err(format!(
            "zip chunk of {} bytes inflates to {}{} bytes, not {nbytes}",
            data.len(),
            z.total_out(),
            if z.total_out() > nbytes { "+" } else { "" }
        )),
        Err(e) => Err(format!("zip chunk of {} bytes: {e}", data.len())),
    }
}

#[cfg(test)]
mod tests {
    //! Files built here byte by byte, in every chunk encoding OpenVDB 10 reads (none, zip,
    //! blosc; raw and compressed chunks; active-mask compression on and off; half floats on
    //! and off; with and without grid offsets): the check accepts them and OpenVDB reads the
    //! values written, so the walk here is OpenVDB's. Then the corruptions it must refuse.

    use super::*;
    use std::io::Write;

    #[derive(Clone, Copy, Debug)]
    struct Spec {
        compression: u32,
        half: bool,
        /// Chunks stored raw (a negative size) in zip and blosc streams.
        raw: bool,
        offsets: bool,
    }

    const H: f64 = 0.5;
    const BG: f32 = 1.5;

    fn s(out: &mut Vec<u8>, v: &[u8]) {
        out.extend((v.len() as u32).to_le_bytes());
        out.extend(v);
    }

    /// An f32 that half floats hold exactly, as a half.
    fn half(v: f32) -> [u8; 2] {
        let b = v.to_bits();
        if v == 0.0 {
            return [0, 0];
        }
        let sign = (b >> 16) & 0x8000;
        let exp = ((b >> 23) & 0xff) as i32 - 127 + 15;
        let h = sign | ((exp as u32) << 10) | ((b >> 13) & 0x3ff);
        (h as u16).to_le_bytes()
    }

    /// Leaf voxel i's value: active for the first 256, stored exactly as a half.
    fn value(i: usize) -> f32 {
        (i as f32 - 128.0) / 1024.0
    }

    fn leaf_mask() -> [u8; 64] {
        let mut m = [0u8; 64];
        m[..32].fill(0xff);
        m
    }

    /// Selection mask of inactive leaf voxels: +background where set, else -background.
    fn selection() -> [u8; 64] {
        let mut m = [0u8; 64];
        for (i, b) in m.iter_mut().enumerate() {
            *b = if i % 2 == 0 { 0x0f } else { 0xf0 };
        }
        m
    }

    fn encode(spec: Spec, data: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        if spec.compression & (COMPRESS_ZIP | COMPRESS_BLOSC) == 0 {
            out.extend(data);
        } else if spec.raw {
            out.extend((-(data.len() as i64)).to_le_bytes());
            out.extend(data);
        } else if spec.compression & COMPRESS_BLOSC != 0 {
            // A memcpyed blosc chunk: its header, then the bytes (blosc's own format 2).
            let n = data.len() as u32;
            let mut chunk = vec![2u8, 1, 0x02, 4];
            chunk.extend(n.to_le_bytes());
            chunk.extend(n.max(1).to_le_bytes());
            chunk.extend((n + 16).to_le_bytes());
            chunk.extend(data);
            out.extend((chunk.len() as i64).to_le_bytes());
            out.extend(chunk);
        } else {
            let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
            z.write_all(data).unwrap();
            let chunk = z.finish().unwrap();
            out.extend((chunk.len() as i64).to_le_bytes());
            out.extend(chunk);
        }
        out
    }

    /// Values of a node: metadata byte `meta`, then what readCompressedValues reads.
    fn node_values(spec: Spec, out: &mut Vec<u8>, all: &[f32], mask: &[u8], meta: u8) {
        out.push(meta);
        if matches!(meta, 3..=5) {
            out.extend(if mask.len() == 64 {
                selection().to_vec()
            } else {
                vec![0; mask.len()]
            });
        }
        let stored: Vec<f32> = if spec.compression & COMPRESS_ACTIVE_MASK != 0 && meta != 6 {
            bits(mask).map(|i| all[i]).collect()
        } else {
            all.to_vec()
        };
        if spec.half && stored.is_empty() {
            return;
        }
        let bytes: Vec<u8> = if spec.half {
            stored.iter().flat_map(|&v| half(v)).collect()
        } else {
            stored.iter().flat_map(|v| v.to_le_bytes()).collect()
        };
        out.extend(encode(spec, &bytes));
    }

    /// A level set of one leaf at the origin, in one file as `spec` says.
    fn file(spec: Spec) -> Vec<u8> {
        let mut f = Vec::new();
        f.extend(MAGIC.to_le_bytes());
        f.extend(224u32.to_le_bytes());
        f.extend(10u32.to_le_bytes());
        f.extend(0u32.to_le_bytes());
        f.push(u8::from(spec.offsets));
        f.extend(b"01234567-89ab-cdef-0123-456789abcdef");
        f.extend(0u32.to_le_bytes()); // file metadata
        f.extend(1i32.to_le_bytes());
        s(&mut f, b"ls");
        s(
            &mut f,
            if spec.half {
                b"Tree_float_5_4_3_HalfFloat"
            } else {
                b"Tree_float_5_4_3"
            },
        );
        s(&mut f, b"");
        let positions = f.len();
        f.extend([0u8; 24]);
        let grid_pos = f.len();
        f.extend(spec.compression.to_le_bytes());
        f.extend((2 + u32::from(spec.half)).to_le_bytes());
        s(&mut f, b"class");
        s(&mut f, b"string");
        s(&mut f, b"level set");
        s(&mut f, b"name");
        s(&mut f, b"string");
        s(&mut f, b"ls");
        if spec.half {
            s(&mut f, b"is_saved_as_half_float");
            s(&mut f, b"bool");
            s(&mut f, &[1]);
        }
        s(&mut f, b"UniformScaleMap");
        for v in [H, H, H, H, H, H, 1.0 / H, 1.0 / H, 1.0 / H] {
            f.extend(v.to_le_bytes());
        }
        for v in [1.0 / (H * H), 1.0 / (H * H), 1.0 / (H * H)] {
            f.extend(v.to_le_bytes());
        }
        for v in [0.5 / H, 0.5 / H, 0.5 / H] {
            f.extend(v.to_le_bytes());
        }
        f.extend(1i32.to_le_bytes());
        f.extend(BG.to_le_bytes());
        f.extend(0u32.to_le_bytes());
        f.extend(1u32.to_le_bytes());
        f.extend([0u8; 12]);
        // Internal nodes: one child at index 0, no active tiles, every value +background.
        for n in [32768usize, 4096] {
            let mut child = vec![0u8; n / 8];
            child[0] = 1;
            f.extend(&child);
            let value = vec![0u8; n / 8];
            f.extend(&value);
            node_values(spec, &mut f, &vec![BG; n], &value, 0);
        }
        f.extend(leaf_mask());
        let block_pos = f.len();
        f.extend(leaf_mask());
        let all: Vec<f32> = (0..512).map(value).collect();
        node_values(spec, &mut f, &all, &leaf_mask(), 3);
        if spec.offsets {
            let end = f.len();
            for (k, v) in [grid_pos, block_pos, end].into_iter().enumerate() {
                f[positions + 8 * k..positions + 8 * k + 8]
                    .copy_from_slice(&(v as i64).to_le_bytes());
            }
        }
        f
    }

    fn specs() -> Vec<Spec> {
        let mut out = Vec::new();
        for compression in [0, COMPRESS_ZIP, COMPRESS_BLOSC] {
            for mask in [0, COMPRESS_ACTIVE_MASK] {
                for half in [false, true] {
                    for raw in [false, true] {
                        for offsets in [true, false] {
                            if raw && compression == 0 {
                                continue;
                            }
                            out.push(Spec {
                                compression: compression | mask,
                                half,
                                raw,
                                offsets,
                            });
                        }
                    }
                }
            }
        }
        out
    }

    fn temp(bytes: &[u8], tag: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("lsg-vdb-validate-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(format!("{tag}.vdb"));
        std::fs::write(&p, bytes).unwrap();
        p
    }

    #[test]
    fn every_encoding_is_accepted_and_reads_the_values_written() {
        let ijk: Vec<glam::IVec3> = (0..512)
            .map(|i| glam::IVec3::new(i >> 6, (i >> 3) & 7, i & 7))
            .collect();
        for (n, spec) in specs().into_iter().enumerate() {
            let bytes = file(spec);
            let summary = validate(&bytes).unwrap_or_else(|e| panic!("{spec:?}: {e}"));
            assert_eq!(summary.leaves, 1, "{spec:?}");
            assert!(summary.alloc > INTERNAL5_BYTES, "{spec:?}");
            let path = temp(&bytes, &format!("spec-{n}"));
            let g = crate::LevelSetGrid::read_vdb(&path, None)
                .unwrap_or_else(|e| panic!("{spec:?}: {e}"));
            let got = g.values_at(&ijk).unwrap();
            let sel = selection();
            // Inactive values are stored unless active-mask compression leaves them out.
            let all_stored = spec.compression & COMPRESS_ACTIVE_MASK == 0;
            for (i, v) in got.iter().enumerate() {
                let want = if i < 256 || all_stored {
                    value(i)
                } else if sel[i / 8] >> (i % 8) & 1 == 1 {
                    BG
                } else {
                    -BG
                };
                assert_eq!(*v, want, "{spec:?}: voxel {i}");
            }
            assert_eq!(g.active_voxel_count(), 256, "{spec:?}");
        }
    }

    /// `bytes` with `len` bytes at `at` replaced by `with`.
    fn patched(bytes: &[u8], at: usize, with: &[u8]) -> Vec<u8> {
        let mut b = bytes.to_vec();
        b[at..at + with.len()].copy_from_slice(with);
        b
    }

    fn refused(bytes: &[u8], needle: &str) {
        let e = validate(bytes).expect_err(needle);
        assert!(e.what.contains(needle), "{e}");
        // OpenVDB is not reached: read_vdb names the same problem.
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let path = temp(bytes, &format!("refused-{n}"));
        let e = crate::LevelSetGrid::read_vdb(&path, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains(needle) && e.contains("at byte"), "{e}");
    }

    /// Where the leaf buffer's chunk starts (after the leaf mask copy and metadata byte and
    /// selection mask) in a file of `spec`.
    fn leaf_chunk(spec: Spec, bytes: &[u8]) -> usize {
        let mut tail = Vec::new();
        let all: Vec<f32> = (0..512).map(value).collect();
        node_values(spec, &mut tail, &all, &leaf_mask(), 3);
        bytes.len() - tail.len() + 1 + 64
    }

    #[test]
    fn a_raw_blosc_chunk_longer_than_its_leaf_is_refused() {
        // The heap overflow of issue 15: -numCompressedBytes read into a 2 KB leaf buffer.
        let spec = Spec {
            compression: COMPRESS_BLOSC | COMPRESS_ACTIVE_MASK,
            half: false,
            raw: true,
            offsets: true,
        };
        let bytes = file(spec);
        let at = leaf_chunk(spec, &bytes);
        assert_eq!(bytes[at..at + 8], (-1024i64).to_le_bytes());
        refused(
            &patched(&bytes, at, &(-72372i64).to_le_bytes()),
            "raw chunk of 72372 bytes",
        );
        refused(
            &patched(&bytes, at, &i64::MIN.to_le_bytes()),
            "raw chunk of",
        );
    }

    #[test]
    fn chunk_sizes_must_agree_with_their_destination() {
        let blosc = Spec {
            compression: COMPRESS_BLOSC | COMPRESS_ACTIVE_MASK,
            half: false,
            raw: false,
            offsets: true,
        };
        let bytes = file(blosc);
        let at = leaf_chunk(blosc, &bytes);
        // nbytes, then cbytes, then the chunk size beyond the grid.
        refused(
            &patched(&bytes, at + 8 + 4, &2048u32.to_le_bytes()),
            "2048 uncompressed",
        );
        refused(
            &patched(&bytes, at + 8 + 12, &9u32.to_le_bytes()),
            "declares 9 compressed",
        );
        refused(
            &patched(&bytes, at, &(1i64 << 40).to_le_bytes()),
            "length field of",
        );
        refused(
            &patched(&bytes, at, &8i64.to_le_bytes()),
            "shorter than its header",
        );
        let zip = Spec {
            compression: COMPRESS_ZIP,
            ..blosc
        };
        let bytes = file(zip);
        let at = leaf_chunk(zip, &bytes);
        refused(&patched(&bytes, at + 8 + 2, &[0xff; 4]), "zip chunk");
        // A leaf of 512 values: the same stream declared for the 256 active ones inflates past.
        let mut long = file(Spec {
            compression: COMPRESS_ZIP | COMPRESS_ACTIVE_MASK,
            ..zip
        });
        let at = leaf_chunk(
            Spec {
                compression: COMPRESS_ZIP | COMPRESS_ACTIVE_MASK,
                ..zip
            },
            &long,
        );
        let all: Vec<u8> = (0..512).flat_map(|i| value(i).to_le_bytes()).collect();
        long.truncate(at);
        long.extend(encode(zip, &all));
        let p = end_field(&long);
        let end = long.len() as i64;
        long[p..p + 8].copy_from_slice(&end.to_le_bytes());
        refused(&long, "inflates to 1025+ bytes, not 1024");
    }

    /// Where the one grid's descriptor holds its end position.
    fn end_field(bytes: &[u8]) -> usize {
        let at = bytes
            .windows(16)
            .position(|w| w == b"Tree_float_5_4_3")
            .unwrap();
        at + 16 + 4 + 16
    }

    #[test]
    fn structure_that_openvdb_would_trust_is_refused() {
        let spec = Spec {
            compression: COMPRESS_BLOSC | COMPRESS_ACTIVE_MASK,
            half: false,
            raw: true,
            offsets: true,
        };
        let bytes = file(spec);
        let meta = leaf_chunk(spec, &bytes) - 65;
        refused(&patched(&bytes, meta, &[7]), "compression metadata 7");
        let mask = meta - 64;
        refused(&patched(&bytes, mask, &[0x7f]), "differs from its topology");
        let mut counts = BG.to_le_bytes().to_vec();
        counts.extend([0, 0, 0, 0, 1, 0, 0, 0]);
        let root = bytes.windows(12).position(|w| w == counts).unwrap() + 4;
        refused(
            &patched(&bytes, root + 4, &[0, 0, 1, 0]),
            "0 root tiles and 65536 children",
        );
        refused(&patched(&bytes, root + 8, &[1]), "not a multiple of 4096");
        refused(&patched(&bytes, root - 8, &[2]), "buffer count 2");
        let child = root + 20;
        refused(&patched(&bytes, child + 4096, &[1]), "a child and a tile");
        refused(
            &patched(&bytes, 8, &225u32.to_le_bytes()),
            "file format version 225",
        );
        refused(&patched(&bytes, 25, b"g"), "UUID");
        let flags = end_field(&bytes) + 8;
        refused(
            &patched(&bytes, flags, &[0x0c]),
            "unknown compression flags 0xc",
        );
        refused(
            &patched(&bytes, end_field(&bytes), &(1i64 << 20).to_le_bytes()),
            "truncated",
        );
        let map = bytes
            .windows(15)
            .position(|w| w == b"UniformScaleMap")
            .unwrap();
        refused(&patched(&bytes, map, b"X"), "unknown transform map");
    }

    #[test]
    fn a_tile_bool_and_typed_metadata_sizes_are_checked() {
        let spec = Spec {
            compression: COMPRESS_BLOSC | COMPRESS_ACTIVE_MASK,
            half: true,
            raw: false,
            offsets: true,
        };
        let bytes = file(spec);
        let b = bytes.windows(4).position(|w| w == b"bool").unwrap();
        refused(&patched(&bytes, b + 8, &[2]), "bool metadata byte 2");
        refused(&patched(&bytes, b + 4, &[2]), "has size 2, not 1");
    }

    #[test]
    fn delayed_load_metadata_cannot_make_the_reader_allocate_gigabytes() {
        // A delayed-load entry whose blosc header claims a mask of 400 million leaves.
        let spec = Spec {
            compression: COMPRESS_BLOSC | COMPRESS_ACTIVE_MASK,
            half: false,
            raw: false,
            offsets: false,
        };
        let bytes = file(spec);
        let count = bytes.windows(5).position(|w| w == b"class").unwrap() - 8;
        let n = 400_000_000u32;
        let mut entry = Vec::new();
        s(&mut entry, b"file_delayed_load");
        s(&mut entry, b"__delayedload");
        let mut value = Vec::new();
        value.extend(n.to_le_bytes());
        value.extend(32u32.to_le_bytes());
        let mut header = vec![2u8, 1, 0, 1];
        header.extend(n.to_le_bytes());
        header.extend(65536u32.to_le_bytes());
        header.extend(32u32.to_le_bytes());
        header.extend([0u8; 16]);
        value.extend(header);
        value.extend(u32::MAX.to_le_bytes());
        s(&mut entry, &value);
        let mut evil = bytes[..count].to_vec();
        evil.extend(3u32.to_le_bytes());
        evil.extend(entry);
        evil.extend(&bytes[count + 4..]);
        refused(&evil, "would allocate about");
    }

    /// The check's cost on a large valid file: `LSG_VDB_TIMING=file.vdb cargo test --release
    /// --lib -- --ignored --nocapture check_timing` prints medians of 5 of the check alone and
    /// of the whole read (file read, check, OpenVDB).
    #[test]
    #[ignore = "timing on a file named by LSG_VDB_TIMING"]
    fn check_timing() {
        let Some(path) = std::env::var_os("LSG_VDB_TIMING") else {
            return;
        };
        let median = |f: &mut dyn FnMut()| {
            let mut t: Vec<f64> = (0..5)
                .map(|_| {
                    let s = std::time::Instant::now();
                    f();
                    s.elapsed().as_secs_f64()
                })
                .collect();
            t.sort_by(f64::total_cmp);
            t[2]
        };
        let bytes = std::fs::read(&path).unwrap();
        let check = median(&mut || {
            validate(&bytes).unwrap();
        });
        // What read_vdb adds: reading the file into memory, then the check.
        let added = median(&mut || {
            validate(&std::fs::read(&path).unwrap()).unwrap();
        });
        let read = median(&mut || {
            crate::LevelSetGrid::read_vdb(&path, None).unwrap();
        });
        let s = validate(&bytes).unwrap();
        println!(
            "{} bytes, {} leaves: check {:.1} ms, file read + check {:.1} ms, read_vdb {:.1} \
             ms (without them about {:.1} ms: +{:.0}%), estimated allocation {} MiB",
            bytes.len(),
            s.leaves,
            check * 1e3,
            added * 1e3,
            read * 1e3,
            (read - added) * 1e3,
            100.0 * added / (read - added),
            s.alloc >> 20
        );
    }
}
