//! Finds OpenVDB (no pkg-config file exists for it on Debian), Boost, TBB and Imath, then
//! compiles the C++ shim in cpp/ with cxx-build. Docs-only builds (docs.rs, or
//! `LEVELSET_GRID_DOCS_ONLY=1`) skip both: rustdoc needs the Rust side of the bridge only.

use std::env;
use std::path::{Path, PathBuf};

/// What to install or set when something is missing: a crates.io user has none of the
/// repository's scripts, so this names the packages and the variables.
const INSTALL_HINT: &[&str] = &[
    "levelset-grid needs OpenVDB 10 or newer with its headers, and TBB, Imath, Boost and Blosc:",
    "  Debian/Ubuntu: sudo apt install libopenvdb-dev libtbb-dev libboost-dev libimath-dev libblosc-dev pkg-config g++",
    "  Fedora:        sudo dnf install openvdb-devel tbb-devel boost-devel imath-devel blosc-devel pkg-config gcc-c++",
    "  Homebrew:      brew install openvdb pkg-config",
    "  elsewhere:     set OPENVDB_ROOT (with include/ and lib/), or OPENVDB_INCLUDE_DIR and OPENVDB_LIB_DIR",
    "  docs only:     LEVELSET_GRID_DOCS_ONLY=1 cargo doc (skips the C++; nothing links)",
];

/// Ends the build with one message of several lines, without a panic. Cargo fails a build
/// whose script logged `cargo::error` lines; exiting with 0 keeps cargo from adding its "failed
/// to run custom build command" dump of the script's output under the message.
fn fail(msg: &str) -> ! {
    println!("cargo::error={msg}");
    for line in INSTALL_HINT {
        println!("cargo::error={line}");
    }
    std::process::exit(0);
}

fn env_path(name: &str) -> Option<PathBuf> {
    println!("cargo:rerun-if-env-changed={name}");
    env::var_os(name).map(PathBuf::from)
}

/// Reads OPENVDB_LIBRARY_{MAJOR,MINOR}_VERSION_NUMBER from version.h.
fn openvdb_version(include: &Path) -> Option<(u32, u32)> {
    let text = std::fs::read_to_string(include.join("openvdb/version.h")).ok()?;
    let number = |key: &str| {
        text.lines()
            .find_map(|l| l.trim().strip_prefix("#define ")?.strip_prefix(key))
            .and_then(|rest| rest.trim().parse().ok())
    };
    Some((
        number("OPENVDB_LIBRARY_MAJOR_VERSION_NUMBER")?,
        number("OPENVDB_LIBRARY_MINOR_VERSION_NUMBER")?,
    ))
}

fn find_openvdb() -> (PathBuf, Option<PathBuf>) {
    let root = env_path("OPENVDB_ROOT");
    let include =
        env_path("OPENVDB_INCLUDE_DIR").or_else(|| root.as_ref().map(|r| r.join("include")));
    let lib = env_path("OPENVDB_LIB_DIR").or_else(|| root.as_ref().map(|r| r.join("lib")));
    let candidates: Vec<PathBuf> = match include {
        Some(dir) => vec![dir],
        None => [
            "/usr/include",
            "/usr/local/include",
            "/opt/homebrew/include",
        ]
        .iter()
        .map(PathBuf::from)
        .collect(),
    };
    for dir in &candidates {
        if let Some((major, minor)) = openvdb_version(dir) {
            if major < 10 {
                fail(&format!(
                    "OpenVDB {major}.{minor} found in {}, but 10.0 or newer is needed",
                    dir.display()
                ));
            }
            return (dir.clone(), lib);
        }
    }
    let searched: Vec<String> = candidates.iter().map(|d| d.display().to_string()).collect();
    fail(&format!(
        "OpenVDB headers (openvdb/version.h) not found in {}",
        searched.join(", ")
    ));
}

/// Whether to skip OpenVDB and the C++: docs.rs sets DOCS_RS (its builders have no OpenVDB),
/// users who only want `cargo doc` set LEVELSET_GRID_DOCS_ONLY=1. The cxx bridge's Rust side
/// still compiles, so rustdoc sees every item; only linking would fail, and docs never link.
fn docs_only() -> bool {
    println!("cargo:rerun-if-env-changed=LEVELSET_GRID_DOCS_ONLY");
    env_path("DOCS_RS").is_some()
        || env::var("LEVELSET_GRID_DOCS_ONLY").is_ok_and(|v| !v.is_empty() && v != "0")
}

fn main() {
    if docs_only() {
        return;
    }
    let (include, lib) = find_openvdb();
    let boost = ["/usr/include", "/usr/local/include"]
        .iter()
        .map(PathBuf::from)
        .chain(env_path("BOOST_ROOT").map(|r| r.join("include")))
        .chain(Some(include.clone()))
        .any(|d| d.join("boost/version.hpp").exists());
    if !boost {
        fail("the Boost headers (boost/version.hpp) are missing: OpenVDB's headers include them");
    }

    let mut includes = vec![include];
    for name in ["tbb", "Imath"] {
        match pkg_config::Config::new().probe(name) {
            Ok(found) => includes.extend(found.include_paths),
            Err(e) => fail(&format!("pkg-config cannot find {name}: {e}")),
        }
    }
    if let Some(dir) = &lib {
        println!("cargo:rustc-link-search=native={}", dir.display());
    }
    println!("cargo:rustc-link-lib=openvdb");

    let mut build = cxx_build::bridge("src/ffi.rs");
    // OpenVDB's headers assert on every voxel access (leaf buffer, node masks); the assertions
    // also block inlining. They follow Rust's debug assertions, as the library itself is built
    // with NDEBUG.
    if env::var_os("CARGO_CFG_DEBUG_ASSERTIONS").is_none() {
        build.define("NDEBUG", None);
    }
    // Every .cc file in cpp/ is part of the shim (sorted, so that builds are reproducible).
    let mut sources: Vec<PathBuf> = std::fs::read_dir("cpp")
        .map(|dir| dir.filter_map(|e| Some(e.ok()?.path())).collect())
        .unwrap_or_default();
    sources.retain(|p| p.extension().is_some_and(|e| e == "cc"));
    sources.sort();
    build
        .files(&sources)
        .includes(&includes)
        .std("c++17")
        // The AVX-512 kernels give the scalar kernels' results bit for bit: no mul+add may
        // become an FMA, which rounds once instead of twice.
        .flag("-ffp-contract=off")
        // sqrt without the errno branch, so that it inlines and vectorises (errno is never read).
        .flag("-fno-math-errno")
        .flag_if_supported("-Wno-deprecated-declarations")
        .flag_if_supported("-Wno-unused-parameter")
        .opt_level(3);
    // The AVX-512 kernels are built with GCC only; the tests ask whether runtime detection
    // must find them.
    let compiler = build.get_compiler();
    if compiler.is_like_gnu() && !compiler.is_like_clang() {
        println!("cargo:rustc-env=LEVELSET_GRID_CXX_IS_GCC=1");
    }
    build.compile("levelset_grid_shim");

    for f in ["cpp", "src/ffi.rs"] {
        println!("cargo:rerun-if-changed={f}");
    }
}
