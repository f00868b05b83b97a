//! Compiles the C++ shim and links Google's Draco statically, so the `tmqa` binary needs no
//! Draco at run time. The library comes from Debian's `libdraco-dev` (`DRACO_LIB_DIR` and
//! `DRACO_INCLUDE_DIR` override where it is looked for).

use std::path::PathBuf;

fn main() {
    let include =
        PathBuf::from(std::env::var("DRACO_INCLUDE_DIR").unwrap_or_else(|_| "/usr/include".into()));
    let lib_dir = PathBuf::from(
        std::env::var("DRACO_LIB_DIR").unwrap_or_else(|_| "/usr/lib/x86_64-linux-gnu".into()),
    );
    println!("cargo:rerun-if-env-changed=DRACO_INCLUDE_DIR");
    println!("cargo:rerun-if-env-changed=DRACO_LIB_DIR");
    println!("cargo:rerun-if-changed=native/draco_shim.cc");
    if !include.join("draco/compression/encode.h").exists() || !lib_dir.join("libdraco.a").exists()
    {
        panic!(
            "Draco not found (looked for {}/draco/compression/encode.h and {}/libdraco.a): \
             install Debian's libdraco-dev (apt-get install libdraco-dev) or set DRACO_INCLUDE_DIR and DRACO_LIB_DIR",
            include.display(),
            lib_dir.display()
        );
    }
    let mut build = cc::Build::new();
    build
        .cpp(true)
        .std("c++17")
        // linked below, statically
        .cpp_link_stdlib(None)
        .include(&include)
        .file("native/draco_shim.cc")
        // Draco's headers are noisy with unused parameters; they are not ours to fix.
        .flag_if_supported("-Wno-unused-parameter")
        .compile("tmqa_draco_shim");
    let stdcxx_dir = static_libstdcxx_dir(&build);
    println!("cargo:rustc-link-search=native={}", lib_dir.display());
    println!("cargo:rustc-link-lib=static=draco");
    // libstdc++ linked statically too, so that the binary depends on glibc alone.
    println!("cargo:rustc-link-search=native={}", stdcxx_dir.display());
    println!("cargo:rustc-link-lib=static:-bundle=stdc++");
}

/// The folder of the C++ compiler's own `libstdc++.a` (gcc keeps it outside the usual
/// library folders, where rustc cannot find it by itself).
fn static_libstdcxx_dir(build: &cc::Build) -> PathBuf {
    let compiler = build.get_compiler();
    let output = compiler
        .to_command()
        .arg("-print-file-name=libstdc++.a")
        .output()
        .expect("the C++ compiler runs");
    let path = PathBuf::from(String::from_utf8_lossy(&output.stdout).trim());
    if !path.is_absolute() {
        panic!("the C++ compiler has no static libstdc++ (libstdc++.a): install g++ (Debian's libstdc++-12-dev)");
    }
    path.parent().expect("a file has a folder").to_path_buf()
}
