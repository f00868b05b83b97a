//! Embeds an ONNX Runtime library into `tmqa`, so that every user gets the fast inference
//! backend without installing anything (`tmqa_metric::backend::EmbeddedLibrary`); the
//! executable still links only the C library, since ONNX Runtime is opened at run time.
//!
//! Which library: `$TMQA_EMBED_ONNXRUNTIME` when set (a path; empty or `0` embeds none), else
//! the one `tmqa` itself would find at run time (`$ORT_DYLIB_PATH`, then the onnxruntime
//! wheel of the active or the project's Python environment, `~/.local`, the system's library
//! folders). Nothing is downloaded here: `scripts/onnxruntime-lib` fetches the wheel for
//! `scripts/demo` when the machine has none. Without a library (or without `gzip`) `tmqa` is
//! built as before and falls back to tract at run time, saying so.

#[path = "../tmqa-metric/src/backend/library_search.rs"]
mod library_search;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

const CHOICE_ENV: &str = "TMQA_EMBED_ONNXRUNTIME";

fn main() {
    for var in [
        CHOICE_ENV,
        "ORT_DYLIB_PATH",
        "TMQA_VENV",
        "VIRTUAL_ENV",
        "HOME",
    ] {
        println!("cargo:rerun-if-env-changed={var}");
    }
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=../../scripts/venv-path");
    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let embedded = chosen_library().and_then(|library| {
        println!("cargo:rerun-if-changed={}", library.display());
        match compress(&library, &out_dir) {
            Ok(code) => Some(code),
            Err(why) => {
                println!("cargo:warning=tmqa will not carry ONNX Runtime: {why}");
                None
            }
        }
    });
    let code = embedded.unwrap_or_else(|| {
        println!("cargo:warning=no libonnxruntime.so to embed (set {CHOICE_ENV}, or run python/train/setup_venv.sh): tmqa will use tract unless it finds one at run time");
        "None".to_owned()
    });
    std::fs::write(
        out_dir.join("embedded_onnxruntime.rs"),
        format!("const EMBEDDED: Option<tmqa_metric::backend::EmbeddedLibrary> = {code};\n"),
    )
    .expect("OUT_DIR is writable");
}

fn chosen_library() -> Option<PathBuf> {
    if let Some(choice) = std::env::var_os(CHOICE_ENV) {
        if choice.is_empty() || choice == "0" {
            return None;
        }
        let path = PathBuf::from(choice);
        assert!(
            path.is_file(),
            "{CHOICE_ENV}={} is not a file",
            path.display()
        );
        return Some(path);
    }
    if let Some(path) = std::env::var_os("ORT_DYLIB_PATH").map(PathBuf::from) {
        return path.is_file().then_some(path);
    }
    let venv_under_home = std::fs::read_to_string("../../scripts/venv-path").ok()?;
    library_search::first_library(&library_search::environment_dirs(venv_under_home.trim()))
}

/// Writes the library, gzip-compressed, into `out_dir` and returns the `EmbeddedLibrary`
/// expression that includes it. `gzip` rather than a Rust encoder: build scripts are built
/// without optimisation, and the library is tens of megabytes.
fn compress(library: &Path, out_dir: &Path) -> Result<String, String> {
    let bytes = std::fs::read(library).map_err(|e| format!("{}: {e}", library.display()))?;
    let file_name = library
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| format!("{}: the file name is not UTF-8", library.display()))?;
    let gz_path = out_dir.join("libonnxruntime.gz");
    let output = std::fs::File::create(&gz_path).map_err(|e| e.to_string())?;
    let status = Command::new("gzip")
        .args(["-6", "-n", "-c"])
        .arg(library)
        .stdout(output)
        .stderr(Stdio::inherit())
        .status()
        .map_err(|e| format!("cannot run gzip: {e}"))?;
    if !status.success() {
        return Err(format!("gzip of {} failed ({status})", library.display()));
    }
    println!("cargo:rustc-env=TMQA_EMBEDDED_ONNXRUNTIME={file_name}");
    Ok(format!(
        "Some(tmqa_metric::backend::EmbeddedLibrary {{ file_name: {file_name:?}, gzip: include_bytes!({gz:?}), len: {len}, hash: {hash:#x} }})",
        gz = gz_path.display().to_string(),
        len = bytes.len(),
        hash = library_search::fnv1a64(&bytes),
    ))
}
