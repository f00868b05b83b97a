//! Where a `libonnxruntime.so` is looked for, and the hash that names an embedded copy. Used
//! by the run-time search ([`super::find_library`]) and by `tmqa-cli`'s build script, which
//! embeds the library this search finds into the executable (the build script includes this
//! file by path, so it depends on `std` alone).

use std::path::{Path, PathBuf};

/// The folders searched after `$ORT_DYLIB_PATH`, the executable's folder and the embedded
/// copy, in order: the `onnxruntime/capi/` folder of the site-packages of the active Python
/// environment (`$VIRTUAL_ENV`), of the project's environment (`$TMQA_VENV`, default
/// `~/` + `venv_under_home`, which is `scripts/venv-path`) and of the user's `~/.local`; then
/// `/usr/local/lib`, `/usr/lib/x86_64-linux-gnu` and `/usr/lib`.
pub fn environment_dirs(venv_under_home: &str) -> Vec<PathBuf> {
    let home = std::env::var_os("HOME").map(PathBuf::from);
    let project_venv = std::env::var_os("TMQA_VENV")
        .map(PathBuf::from)
        .or_else(|| home.as_ref().map(|h| h.join(venv_under_home)));
    let site_packages_roots = [
        std::env::var_os("VIRTUAL_ENV").map(|v| PathBuf::from(v).join("lib")),
        project_venv.map(|v| v.join("lib")),
        home.map(|h| h.join(".local/lib")),
    ];
    let mut dirs = Vec::new();
    for lib in site_packages_roots.into_iter().flatten() {
        for python in read_dir_sorted(&lib)
            .into_iter()
            .filter(|p| file_name_starts(p, "python3"))
        {
            dirs.push(python.join("site-packages/onnxruntime/capi"));
        }
    }
    dirs.extend(["/usr/local/lib", "/usr/lib/x86_64-linux-gnu", "/usr/lib"].map(PathBuf::from));
    dirs
}

/// The first `libonnxruntime.so*` file in `dirs` (each folder's entries in name order).
pub fn first_library(dirs: &[PathBuf]) -> Option<PathBuf> {
    dirs.iter()
        .flat_map(|dir| read_dir_sorted(dir))
        .find(|p| file_name_starts(p, "libonnxruntime.so") && p.is_file())
}

/// 64-bit FNV-1a of `bytes`: names an embedded library's cache folder and checks its
/// extraction (a cache key and a check against damage, not against an adversary).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |hash, &b| {
        (hash ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn read_dir_sorted(dir: &Path) -> Vec<PathBuf> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| rd.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    entries.sort();
    entries
}

fn file_name_starts(path: &Path, prefix: &str) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.starts_with(prefix))
}
