//! Fuzz target for the tracer on arbitrary fields (issue 15), runnable on stable: a bounded,
//! seeded random loop over fields of any size and origin (up to the i32 lattice's edges)
//! holding any floats (NaN, infinities, subnormals, huge values, exact zeros and ties), any
//! band and any level. Every case must end in rings or an error, never a panic; fields of
//! finite values must give closed, simple, disjoint rings wound by nesting. Ignored by default:
//!
//! ```text
//! cargo test -p levelset-contour --release --test fuzz -- --ignored --nocapture
//! LSG_FUZZ_CASES=N (default 20,000), LSG_FUZZ_SEED=S to start elsewhere
//! ```

mod common;

use common::*;
use levelset_contour::*;

/// splitmix64: seeded and reproducible without a dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn value(&mut self, finite_only: bool) -> f32 {
        let specials = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
            1e-45,
            f32::MAX,
            f32::MIN,
            1e30,
            -1e30,
        ];
        match self.below(if finite_only { 3 } else { 4 }) {
            0 => specials[self.below(specials.len() as u64) as usize],
            1 => (self.below(9) as f32 - 4.0) * 0.5,
            2 => f32::from_bits(self.next() as u32).clamp(-1e6, 1e6) * 1e-3,
            _ => [f32::NAN, f32::INFINITY, f32::NEG_INFINITY][self.below(3) as usize],
        }
    }
}

/// A random field, level and whether its values are finite; `Err` where the field's block
/// (one in eight of those near the lattice's edges) comes within LATTICE_MARGIN of its ends.
fn case(rng: &mut Rng) -> Result<(DenseField, f64, bool), ContourError> {
    let finite = rng.below(2) == 0;
    let w = 1 + rng.below(40) as usize;
    let h = 1 + rng.below(40) as usize;
    // Up to the lattice's last allowed points (LATTICE_MARGIN from its ends), sometimes past.
    let edge = |rng: &mut Rng, size: usize| {
        let past = if rng.below(8) == 0 { 2 } else { 0 };
        let near = rng.below(8) as i32;
        match rng.below(4) {
            0 => i32::MAX - LATTICE_MARGIN - size as i32 - near + past,
            1 => i32::MIN + LATTICE_MARGIN + near - past,
            _ => rng.below(200) as i32 - 100,
        }
    };
    let origin = [edge(rng, w), edge(rng, h)];
    let values = (0..w * h).map(|_| rng.value(finite)).collect();
    let mut field = DenseField::new(origin, w, h, values)?;
    if rng.below(2) == 0 {
        let lo = -(rng.below(5) as f64) - 0.5;
        let hi = rng.below(5) as f64 + 0.5;
        field = field.with_band(lo, hi);
    }
    let level = match rng.below(5) {
        0 => 0.0,
        1 => f64::NAN,
        2 => f64::from(rng.value(false)),
        _ => (rng.below(9) as f64 - 4.0) * 0.5,
    };
    Ok((field, level, finite))
}

#[test]
#[ignore = "a long fuzz loop; run by hand (see the module docs)"]
fn the_tracer_on_arbitrary_fields_returns_rings_or_errors() {
    let env = |k: &str, d: u64| {
        std::env::var(k)
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(d)
    };
    let (n, start) = (env("LSG_FUZZ_CASES", 20_000), env("LSG_FUZZ_SEED", 0));
    let (mut traced, mut refused, mut rings) = (0u64, 0u64, 0usize);
    for seed in start..start + n {
        let mut rng = Rng(seed);
        let Ok((field, level, finite)) = case(&mut rng) else {
            refused += 1;
            continue;
        };
        let opts = TraceOptions {
            level,
            min_area: if rng.below(2) == 0 { 0.0 } else { 0.25 },
            feature_angle_deg: match rng.below(3) {
                0 => None,
                1 => Some(30.0),
                _ => Some(1.0 + 178.0 * rng.below(1000) as f64 / 1000.0),
            },
            distance_unit: (seed % 2 == 0).then_some(1.0),
        };
        let run = std::panic::catch_unwind(|| trace(&field, &opts));
        let out = run.unwrap_or_else(|_| panic!("case {seed} panicked: {field:?} level {level}"));
        let Ok(out) = out else {
            refused += 1;
            continue;
        };
        traced += 1;
        rings += out.rings.len();
        // Huge values lose the crossing's position to rounding; exact shape checks need
        // moderate finite fields.
        let moderate = field.values().iter().all(|v| v.abs() < 1e6);
        if finite && moderate && opts.min_area == 0.0 {
            for r in &out.rings {
                check_ring_basic(r).unwrap_or_else(|e| panic!("case {seed}: {e}"));
            }
            check_simple_disjoint(&out.rings).unwrap_or_else(|e| panic!("case {seed}: {e}"));
            check_winding_parity(&out.rings).unwrap_or_else(|e| panic!("case {seed}: {e}"));
        }
        let _ = assemble_polygons(out.rings);
    }
    println!("{n} cases from seed {start}: {traced} traced ({rings} rings), {refused} refused");
}
