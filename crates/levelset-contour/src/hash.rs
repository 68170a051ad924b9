//! A tiny Fx-style hasher (the multiply-rotate hash used inside rustc) for integer keys.
//!
//! The tracer's hash keys are packed lattice coordinates; SipHash's DoS resistance buys nothing
//! there and costs several times more per lookup on the hot path.

use std::collections::{HashMap, HashSet};
use std::hash::{BuildHasherDefault, Hasher};

/// Fx hasher state: one word, folded with a rotate, xor and multiply per input word.
#[derive(Default, Clone, Copy)]
pub(crate) struct FxHasher {
    hash: u64,
}

const SEED: u64 = 0x51_7c_c1_b7_27_22_0a_95;

impl FxHasher {
    #[inline]
    fn add(&mut self, word: u64) {
        self.hash = (self.hash.rotate_left(5) ^ word).wrapping_mul(SEED);
    }
}

impl Hasher for FxHasher {
    #[inline]
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.add(u64::from_le_bytes(word));
        }
    }

    #[inline]
    fn write_u64(&mut self, n: u64) {
        self.add(n);
    }

    /// The multiply only mixes upward, so the low bits (the bucket index) would depend on the
    /// low input bits alone — for packed `(i, j)` keys, on `j` only. Rotating brings the
    /// well-mixed high bits down (as rustc-hash 2 does).
    #[inline]
    fn finish(&self) -> u64 {
        self.hash.rotate_left(26)
    }
}

pub(crate) type FxBuild = BuildHasherDefault<FxHasher>;
pub(crate) type FxHashMap<K, V> = HashMap<K, V, FxBuild>;
pub(crate) type FxHashSet<K> = HashSet<K, FxBuild>;

/// Packs two lattice coordinates into one hash key.
#[inline]
pub(crate) fn pack(i: i32, j: i32) -> u64 {
    (u64::from(i as u32) << 32) | u64::from(j as u32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::hash::BuildHasher;

    #[test]
    fn bucket_bits_depend_on_both_coordinates() {
        let h = FxBuild::default();
        let low = |i, j| h.hash_one(pack(i, j)) & 0xff;
        assert!((0..64).any(|i| low(i, 0) != low(0, 0)));
        assert!((0..64).any(|j| low(0, j) != low(0, 0)));
    }
}
