//! The fast backend: ONNX Runtime through `ort`, loaded at run time (`load-dynamic`).
//!
//! Nothing is downloaded at build time; the user supplies `libonnxruntime.so`, normally the
//! one inside PyPI's `onnxruntime` wheel. [`find_library`] says where it is looked for.
//! ONNX Runtime threads each run itself, so a batch goes in whole.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use ort::session::{builder::GraphOptimizationLevel, Session};
use ort::value::TensorRef;

use super::Backend;
use crate::contract::{
    FEATURES_INPUT, FEATURE_OUTPUTS, HEAD_DIST_INPUTS, HEAD_OUTPUT, HEAD_REF_INPUTS, PATCH_SIZE,
};
use crate::error::{MetricError, Result};
use crate::features::{Features, Layer};
use crate::model::{Graph, OnnxModel};

/// Environment variable naming the library file; it wins over every other place.
pub const DYLIB_ENV: &str = "ORT_DYLIB_PATH";

fn backend_error(message: impl std::fmt::Display) -> MetricError {
    MetricError::Backend {
        backend: "onnxruntime",
        message: message.to_string(),
    }
}

/// Where `libonnxruntime.so*` is looked for, in order: `$ORT_DYLIB_PATH` (only there when it
/// is set); the executable's directory; the `onnxruntime/capi/` folder of the site-packages
/// of the active Python environment (`$VIRTUAL_ENV`), of the project's environment made by
/// `python/train/setup_venv.sh` (`$TMQA_VENV`, default `~/` + `scripts/venv-path`) and of the user's
/// `~/.local`; `/usr/local/lib`, `/usr/lib/x86_64-linux-gnu` and `/usr/lib`.
pub fn find_library() -> Result<PathBuf> {
    if let Some(path) = std::env::var_os(DYLIB_ENV) {
        let path = PathBuf::from(path);
        return if path.is_file() {
            Ok(path)
        } else {
            Err(backend_error(format!(
                "{DYLIB_ENV}={} is not a file",
                path.display()
            )))
        };
    }
    let mut dirs: Vec<PathBuf> = Vec::new();
    if let Some(exe_dir) = std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(Path::to_path_buf))
    {
        dirs.push(exe_dir);
    }
    let home = std::env::var_os("HOME").map(PathBuf::from);
    let project_venv = std::env::var_os("TMQA_VENV")
        .map(PathBuf::from)
        .or_else(|| {
            home.as_ref()
                .map(|h| h.join(tmqa_conditions::default_venv_under_home()))
        });
    let site_packages_roots = [
        std::env::var_os("VIRTUAL_ENV").map(|v| PathBuf::from(v).join("lib")),
        project_venv.map(|v| v.join("lib")),
        home.map(|h| h.join(".local/lib")),
    ];
    for lib in site_packages_roots.into_iter().flatten() {
        for python in read_dir_sorted(&lib)
            .into_iter()
            .filter(|p| file_name_starts(p, "python3"))
        {
            dirs.push(python.join("site-packages/onnxruntime/capi"));
        }
    }
    dirs.extend(["/usr/local/lib", "/usr/lib/x86_64-linux-gnu", "/usr/lib"].map(PathBuf::from));
    dirs.iter()
        .flat_map(|dir| read_dir_sorted(dir))
        .find(|p| file_name_starts(p, "libonnxruntime.so") && p.is_file())
        .ok_or_else(|| {
            backend_error(format!(
                "libonnxruntime.so not found (set {DYLIB_ENV}, or `pip install onnxruntime>=1.{}` into the active virtual environment)",
                ort::MINOR_VERSION
            ))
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

/// The loaded library: its environment (which sessions are created in) and version.
struct Runtime {
    environment: ort::environment::Environment,
    version: String,
}

/// Loads the library once per process; later calls get the first outcome (ONNX Runtime
/// cannot be unloaded or swapped within a process).
fn runtime() -> Result<&'static Runtime> {
    static RUNTIME: OnceLock<std::result::Result<Runtime, String>> = OnceLock::new();
    let loaded = RUNTIME.get_or_init(|| {
        let path = find_library().map_err(|e| match e {
            MetricError::Backend { message, .. } => message,
            other => other.to_string(),
        })?;
        let cannot = |e: &dyn std::fmt::Display| format!("cannot use {}: {e}", path.display());
        let environment = ort::init_from(&path)
            .map_err(|e| cannot(&e))?
            .with_name("tmqa")
            .build()
            .map_err(|e| cannot(&e))?;
        // The release branch in the build info names the version; a wheel's file name
        // (libonnxruntime.so.1.32.0) does too when the build info does not.
        let from_info = ort::info().split(',').find_map(|part| {
            part.trim()
                .strip_prefix("git-branch=rel-")
                .map(str::to_owned)
        });
        let from_name = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_prefix("libonnxruntime.so."))
            .map(str::to_owned);
        let version = from_info
            .or(from_name)
            .unwrap_or_else(|| "(unknown version)".to_owned());
        Ok(Runtime {
            environment,
            version,
        })
    });
    loaded.as_ref().map_err(|message| MetricError::Backend {
        backend: "onnxruntime",
        message: message.clone(),
    })
}

pub struct OrtBackend {
    version: &'static str,
    // `Session::run` needs `&mut`; each graph is run by one caller at a time and uses all
    // cores itself.
    features: Mutex<Session>,
    head: Mutex<Session>,
}

fn session(runtime: &Runtime, graph: &Graph) -> Result<Session> {
    let threads = std::thread::available_parallelism().map_or(1, usize::from);
    let build = || -> ort::Result<Session> {
        Session::builder(&runtime.environment)?
            .with_optimization_level(GraphOptimizationLevel::Level3)?
            .with_log_level(ort::logging::LogLevel::Error)?
            .with_intra_threads(threads)?
            // Spinning workers of one session, idle between runs, take the cores from the
            // other session's runs (bench/notes.md has the measurement). Without spinning
            // both run at full speed.
            .with_intra_op_spinning(false)?
            .commit_from_memory(&graph.bytes)
    };
    build().map_err(|err| graph.error(format!("ONNX Runtime cannot load it: {err}")))
}

impl OrtBackend {
    pub fn new(model: &OnnxModel) -> Result<Self> {
        let runtime = runtime()?;
        Ok(Self {
            version: &runtime.version,
            features: Mutex::new(session(runtime, &model.features)?),
            head: Mutex::new(session(runtime, &model.head)?),
        })
    }
}

impl Backend for OrtBackend {
    fn name(&self) -> String {
        format!("onnxruntime {}", self.version)
    }

    fn features(&self, patches: &[f32], count: usize) -> Result<Features> {
        let side = PATCH_SIZE as usize;
        let input =
            TensorRef::from_array_view(([count, 3, side, side], patches)).map_err(backend_error)?;
        let mut session = self
            .features
            .lock()
            .expect("a panicking run poisoned the session");
        let outputs = session
            .run(ort::inputs![FEATURES_INPUT => input])
            .map_err(backend_error)?;
        let layers = FEATURE_OUTPUTS
            .iter()
            .map(|&name| {
                let (shape, data) = outputs[name]
                    .try_extract_tensor::<f32>()
                    .map_err(backend_error)?;
                let shape: [usize; 4] = shape
                    .iter()
                    .map(|&d| d as usize)
                    .collect::<Vec<_>>()
                    .try_into()
                    .map_err(|_| backend_error(format!("{name} of shape {shape:?} is not NCHW")))?;
                Ok(Layer {
                    shape,
                    data: data.to_vec(),
                })
            })
            .collect::<Result<_>>()?;
        Ok(Features { count, layers })
    }

    fn distances(&self, reference: &Features, distorted: &Features) -> Result<Vec<f32>> {
        let names = HEAD_REF_INPUTS.iter().chain(&HEAD_DIST_INPUTS);
        let layers = reference.layers.iter().chain(&distorted.layers);
        let inputs = names
            .zip(layers)
            .map(|(&name, layer)| {
                let tensor = TensorRef::from_array_view((layer.shape, layer.data.as_slice()))
                    .map_err(backend_error)?;
                Ok((name, tensor))
            })
            .collect::<Result<Vec<_>>>()?;
        let mut session = self
            .head
            .lock()
            .expect("a panicking run poisoned the session");
        let outputs = session.run(inputs).map_err(backend_error)?;
        let (_, data) = outputs[HEAD_OUTPUT]
            .try_extract_tensor::<f32>()
            .map_err(backend_error)?;
        Ok(data.to_vec())
    }
}
