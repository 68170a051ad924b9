//! Byte-flip mutants of a .vdb file through `lsg info`, each in its own process under a 3 GB
//! address-space limit: reports signals (crashes, aborts), panics and peak memory. The seed is
//! the calibration cube converted by `lsg convert` when LSG_MODELS names the models (else a
//! grid of its size). OpenVDB 10's reader trusts the stream (issue 15): before the check in
//! src/vdb_validate.rs, 59 of these 3,000 mutants corrupted the heap. It takes minutes, so it
//! is not part of the default run:
//!
//! ```text
//! LSG_MODELS=../shared/models cargo test -p lsg --test fuzz_vdb -- --ignored --nocapture
//! LSG_FUZZ_MUTANTS=N (800), LSG_FUZZ_SEED=S (0): mutants S..S+N
//! ```

use std::os::unix::process::ExitStatusExt;
use std::path::PathBuf;
use std::process::Command;

use glam::DVec3;
use levelset_grid::LevelSetGrid;

/// xorshift64*: seeded, reproducible mutants without a dependency.
struct Rng(u64);

impl Rng {
    fn below(&mut self, n: usize) -> usize {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 32) as usize % n
    }
}

/// `seed`'s mutant of `bytes`: 1 to 8 bytes flipped or overwritten.
fn mutant(bytes: &[u8], seed: u64) -> Vec<u8> {
    let mut rng = Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
    let mut b = bytes.to_vec();
    for _ in 0..1 + rng.below(8) {
        let i = rng.below(b.len());
        b[i] = if rng.below(2) == 0 {
            b[i] ^ (1 << rng.below(8))
        } else {
            [0u8, 0xff, 0x7f, 0x80][rng.below(4)]
        };
    }
    b
}

#[test]
#[ignore = "minutes of subprocesses; run by hand (see the module docs)"]
fn mutated_vdb_files_through_lsg_info() {
    let have = |tool: &str| Command::new(tool).arg("--version").output().is_ok();
    if !(have("prlimit") && std::path::Path::new("/usr/bin/time").exists()) {
        println!("skipped: needs prlimit and GNU time (/usr/bin/time)");
        return;
    }
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("lsg-fuzz-vdb");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // The calibration cube converted by `lsg convert` (LSG_MODELS), else a grid of its size:
    // a 20 mm cube at 0.5 mm.
    let seed_file = dir.join("cube.vdb");
    let model = std::env::var_os("LSG_MODELS")
        .map(|d| PathBuf::from(d).join("calibration_cube.stl"))
        .filter(|p| p.exists());
    match model {
        Some(stl) => {
            let out = Command::new(env!("CARGO_BIN_EXE_lsg"))
                .arg("convert")
                .arg(&stl)
                .arg(&seed_file)
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            println!("seed: lsg convert {}", stl.display());
        }
        None => LevelSetGrid::cuboid(DVec3::ZERO, DVec3::splat(20.0), 0.5, 3.0)
            .unwrap()
            .write_vdb(&seed_file)
            .unwrap(),
    }
    let bytes = std::fs::read(&seed_file).unwrap();
    let n: u64 = std::env::var("LSG_FUZZ_MUTANTS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(800);
    // LSG_FUZZ_SEED=S starts at mutant S (the default run is mutants 0..N).
    let first: u64 = std::env::var("LSG_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let (mut read, mut signals, mut peak_kb, mut big) = (0, Vec::new(), 0u64, Vec::new());
    let mut panics = Vec::new();
    for s in first..first + n {
        let path = dir.join("mutant.vdb");
        std::fs::write(&path, mutant(&bytes, s)).unwrap();
        let out = Command::new("prlimit")
            .arg("--as=3000000000")
            .args(["/usr/bin/time", "-f", "maxrss %M"])
            .arg(env!("CARGO_BIN_EXE_lsg"))
            .arg("info")
            .arg(&path)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        let kb: u64 = stderr
            .lines()
            .filter_map(|l| l.strip_prefix("maxrss "))
            .find_map(|v| v.trim().parse().ok())
            .unwrap_or(0);
        peak_kb = peak_kb.max(kb);
        if kb > 2 << 20 {
            std::fs::copy(&path, dir.join(format!("big-{s}.vdb"))).unwrap();
            big.push(s);
        }
        // GNU time reports a signalled child as "Command terminated by signal N".
        let signalled = out.status.signal().is_some() || stderr.contains("terminated by signal");
        if signalled {
            std::fs::copy(&path, dir.join(format!("crash-{s}.vdb"))).unwrap();
            signals.push(s);
        }
        if stderr.contains("panicked") || out.status.code() == Some(101) {
            std::fs::copy(&path, dir.join(format!("panic-{s}.vdb"))).unwrap();
            panics.push(s);
        }
        read += usize::from(out.status.success());
    }
    println!(
        "{n} mutants from {first}: {read} read, {} signals {signals:?}, {} panics {panics:?}, {} above 2 GB {big:?}, peak RSS {} MB (those files kept in {})",
        signals.len(),
        panics.len(),
        big.len(),
        peak_kb >> 10,
        dir.display()
    );
    assert!(signals.is_empty() && panics.is_empty() && big.is_empty());
}
