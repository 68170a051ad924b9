//! Hash keys for lattice coordinates. The tracer hashes packed integer keys on its hot path,
//! where SipHash's DoS resistance buys nothing; rustc-hash's Fx hash (version 2, whose finish
//! mixes the high bits down, so bucket bits depend on both coordinates) is several times faster.

pub(crate) use rustc_hash::FxHashSet;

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
        let h = rustc_hash::FxBuildHasher;
        let low = |i, j| h.hash_one(pack(i, j)) & 0xff;
        assert!((0..64).any(|i| low(i, 0) != low(0, 0)));
        assert!((0..64).any(|j| low(0, j) != low(0, 0)));
    }
}
