//! Compiles the JPEG shim against libjpeg-turbo (Debian's libjpeg62-turbo-dev), linked
//! statically so that the `tmqa` binary needs no libjpeg at run time. `JPEG_LIB_DIR` and
//! `JPEG_INCLUDE_DIR` override where it is looked for.

use std::path::PathBuf;

fn main() {
    let include =
        PathBuf::from(std::env::var("JPEG_INCLUDE_DIR").unwrap_or_else(|_| "/usr/include".into()));
    let lib_dir = PathBuf::from(
        std::env::var("JPEG_LIB_DIR").unwrap_or_else(|_| "/usr/lib/x86_64-linux-gnu".into()),
    );
    println!("cargo:rerun-if-env-changed=JPEG_INCLUDE_DIR");
    println!("cargo:rerun-if-env-changed=JPEG_LIB_DIR");
    println!("cargo:rerun-if-changed=native/jpeg_shim.c");
    if !include.join("jpeglib.h").exists() || !lib_dir.join("libjpeg.a").exists() {
        panic!(
            "libjpeg-turbo not found (looked for {}/jpeglib.h and {}/libjpeg.a): \
             install Debian's libjpeg62-turbo-dev or set JPEG_INCLUDE_DIR and JPEG_LIB_DIR",
            include.display(),
            lib_dir.display()
        );
    }
    cc::Build::new()
        .include(&include)
        .file("native/jpeg_shim.c")
        .compile("tmqa_jpeg_shim");
    println!("cargo:rustc-link-search=native={}", lib_dir.display());
    println!("cargo:rustc-link-lib=static=jpeg");
}
