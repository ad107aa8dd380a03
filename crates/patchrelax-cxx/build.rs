//! Build script of the C++ bridge: compiles the cxx bridges' C++ halves into the static library and copies the
//! generated headers (`rust/cxx.h`, `patchrelax-cxx/src/lib.rs.h`, `patchrelax-cxx/src/recipe.rs.h`) to
//! `<target>/<profile>/cxxbridge/`, a fixed place that usd_plugin's pkg-config file, Makefile and CMake point at.

use std::path::{Path, PathBuf};

fn main() {
    cxx_build::bridges(["src/lib.rs", "src/recipe.rs"]).std("c++17").compile("patchrelax_cxx_bridge");
    println!("cargo:rerun-if-changed=src/lib.rs");
    println!("cargo:rerun-if-changed=src/recipe.rs");

    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    // OUT_DIR = <target>/<profile>/build/patchrelax-cxx-<hash>/out
    let Some(profile_dir) = out_dir.ancestors().nth(3) else { return };
    let generated = out_dir.join("cxxbridge/include");
    let dest = profile_dir.join("cxxbridge");
    copy(&generated.join("rust/cxx.h"), &dest.join("rust/cxx.h"));
    for header in ["lib.rs.h", "recipe.rs.h"] {
        copy(&generated.join("patchrelax-cxx/src").join(header), &dest.join("patchrelax-cxx/src").join(header));
    }
}

fn copy(from: &Path, to: &Path) {
    std::fs::create_dir_all(to.parent().expect("has a parent")).expect("create cxxbridge include dir");
    // Follow symlinks (cxx-build links cxx.h): the copy must stand alone.
    let bytes = std::fs::read(from).unwrap_or_else(|e| panic!("read {}: {e}", from.display()));
    if std::fs::read(to).ok().as_deref() != Some(&bytes[..]) {
        std::fs::write(to, bytes).unwrap_or_else(|e| panic!("write {}: {e}", to.display()));
    }
}
