//! Fuzzing the OBJ, MTL and glTF readers (a proptest-based fuzz target, bounded in time so
//! that it runs in CI): valid seed files, mutated at random (bytes flipped, inserted or cut,
//! lines duplicated or dropped, tokens swapped for hostile ones), must load or fail with an
//! error that names a file, and never panic or hang. `TMQA_FUZZ_CASES` sets the number of
//! cases per reader (default 20000, about 15 s each on 2 cores).

use std::path::Path;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};

/// A load that takes longer than this is a hang (a valid seed loads in milliseconds).
const HANG_LIMIT: Duration = Duration::from_secs(20);

const OBJ: &str = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0.5\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\nusemtl tex\nf 1/1/1 2/2/1 3/3/1 4/4/1\nf -4/-4/-1 -2/-2/-1 -1/-1/-1\n";
const MTL: &str = "newmtl tex\nKd 0.8 0.8 0.8\nmap_Kd -s 1 1 1 tex.png\nnewmtl flat\nKd 1 0 0\n";

/// Tokens a mutation may insert: the values and keywords that have broken readers before.
const HOSTILE: [&str; 16] = [
    "f",
    "v",
    "vt",
    "usemtl nosuch",
    "mtllib ../../m.mtl",
    "nan",
    "-0",
    "1e39",
    "-2147483649",
    "4294967296",
    "/",
    "//",
    "\u{feff}",
    "\n",
    "0",
    "99999999",
];

fn png() -> Vec<u8> {
    let image = image::RgbaImage::from_fn(8, 8, |x, y| {
        image::Rgba([(x * 30) as u8, (y * 30) as u8, 90, 255])
    });
    let mut bytes = Vec::new();
    image
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .unwrap();
    bytes
}

/// One change to a file's bytes.
#[derive(Clone, Debug)]
enum Mutation {
    Flip {
        at: usize,
        byte: u8,
    },
    Insert {
        at: usize,
        token: usize,
    },
    Cut {
        at: usize,
        len: usize,
    },
    Truncate {
        at: usize,
    },
    DuplicateLine {
        at: usize,
    },
    /// Swap a number for another (indices, counts, offsets in JSON; coordinates in OBJ).
    Renumber {
        at: usize,
        value: i64,
    },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(at, byte)| Mutation::Flip { at, byte }),
        (any::<usize>(), 0..HOSTILE.len()).prop_map(|(at, token)| Mutation::Insert { at, token }),
        (any::<usize>(), 1usize..40).prop_map(|(at, len)| Mutation::Cut { at, len }),
        any::<usize>().prop_map(|at| Mutation::Truncate { at }),
        any::<usize>().prop_map(|at| Mutation::DuplicateLine { at }),
        (
            any::<usize>(),
            prop_oneof![-3i64..20, Just(u32::MAX as i64), Just(1 << 40), Just(-1)]
        )
            .prop_map(|(at, value)| Mutation::Renumber { at, value }),
    ]
}

fn apply(bytes: &mut Vec<u8>, mutation: &Mutation) {
    let len = bytes.len().max(1);
    match *mutation {
        Mutation::Flip { at, byte } => {
            if !bytes.is_empty() {
                bytes[at % len] = byte;
            }
        }
        Mutation::Insert { at, token } => {
            let at = at % (bytes.len() + 1);
            bytes.splice(at..at, format!(" {} ", HOSTILE[token]).into_bytes());
        }
        Mutation::Cut { at, len: n } => {
            let at = at % len;
            let end = (at + n).min(bytes.len());
            bytes.drain(at.min(end)..end);
        }
        Mutation::Truncate { at } => bytes.truncate(at % len),
        Mutation::DuplicateLine { at } => {
            let lines: Vec<&[u8]> = bytes.split(|&b| b == b'\n').collect();
            let line = lines[at % lines.len()].to_vec();
            bytes.extend(b"\n");
            bytes.extend(line);
        }
        Mutation::Renumber { at, value } => {
            let digits: Vec<usize> = (0..bytes.len())
                .filter(|&i| {
                    bytes[i].is_ascii_digit() && (i == 0 || !bytes[i - 1].is_ascii_digit())
                })
                .collect();
            if let Some(&start) = digits.get(at % digits.len().max(1)) {
                let end = (start..bytes.len())
                    .find(|&i| !bytes[i].is_ascii_digit())
                    .unwrap_or(bytes.len());
                bytes.splice(start..end, value.to_string().into_bytes());
            }
        }
    }
}

/// Loads `main` on a thread, failing on a panic, a hang, or an error that names no file
/// (every [`tmqa_mesh::MeshError`] carries the path of the file it is about).
fn load_checked(dir: &Path, main: &str) -> Result<(), TestCaseError> {
    let path = dir.join(main);
    let (send, receive) = mpsc::channel();
    std::thread::spawn(move || {
        let outcome = std::panic::catch_unwind(|| {
            tmqa_mesh::load_mesh(&path, Default::default()).map(|_| ())
        });
        let _ = send.send(outcome);
    });
    let fail = |why: String| {
        // Keep the failing case for a developer to look at.
        if let Some(keep) = std::env::var_os("TMQA_FUZZ_KEEP") {
            let _ = std::fs::create_dir_all(&keep);
            for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
                let _ = std::fs::copy(entry.path(), Path::new(&keep).join(entry.file_name()));
            }
        }
        Err(TestCaseError::fail(why))
    };
    match receive.recv_timeout(HANG_LIMIT) {
        Err(_) => fail(format!("loading {main} did not finish in {HANG_LIMIT:?}")),
        Ok(Err(panic)) => {
            let what = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            fail(format!("loading {main} panicked: {what}"))
        }
        Ok(Ok(Ok(()))) => Ok(()),
        Ok(Ok(Err(error))) => {
            use tmqa_mesh::MeshError as E;
            let named = match &error {
                E::Io { path, .. }
                | E::Parse { path, .. }
                | E::Empty { path, .. }
                | E::Write { path, .. } => path,
                E::Texture { mtl, .. } => mtl,
            };
            if named.as_os_str().is_empty()
                || !error.to_string().contains(&named.display().to_string())
            {
                return fail(format!("the error names no file: {error}"));
            }
            Ok(())
        }
    }
}

fn cases() -> u32 {
    std::env::var("TMQA_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20000)
}

/// Runs `cases()` mutated versions of `seed` (file name -> bytes; `main` is loaded, `target`
/// is the one mutated) and reports how many loaded and how many were refused.
fn fuzz(reader: &str, seed: &[(&str, Vec<u8>)], main: &str, targets: &[&str]) {
    // Silence the default hook's report of a caught panic; a panic still fails the case.
    std::panic::set_hook(Box::new(|_| {}));
    let start = Instant::now();
    let mut runner = TestRunner::new(Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    });
    let loaded = std::cell::Cell::new(0u32);
    let strategy = (
        0..targets.len(),
        proptest::collection::vec(mutation(), 1..6),
    );
    let result = runner.run(&strategy, |(target, mutations)| {
        let dir = tempfile::tempdir().unwrap();
        for (name, bytes) in seed {
            let mut bytes = bytes.clone();
            if *name == targets[target] {
                mutations.iter().for_each(|m| apply(&mut bytes, m));
            }
            std::fs::write(dir.path().join(name), bytes).unwrap();
        }
        load_checked(dir.path(), main)?;
        if tmqa_mesh::load_mesh(&dir.path().join(main), Default::default()).is_ok() {
            loaded.set(loaded.get() + 1);
        }
        Ok(())
    });
    let _ = std::panic::take_hook();
    println!(
        "fuzz {reader}: {} cases in {:.1} s, {} loaded, {} refused with an error naming the file, {}",
        cases(),
        start.elapsed().as_secs_f64(),
        loaded.get(),
        cases() - loaded.get(),
        if result.is_ok() { "no panic, no hang".to_string() } else { "FAILED".to_string() }
    );
    if let Err(e) = result {
        panic!("fuzzing the {reader} reader found: {e}");
    }
}

#[test]
fn mutated_obj_files_load_or_fail_cleanly() {
    fuzz(
        "OBJ",
        &[
            ("m.obj", OBJ.into()),
            ("m.mtl", MTL.into()),
            ("tex.png", png()),
        ],
        "m.obj",
        &["m.obj"],
    );
}

#[test]
fn mutated_mtl_files_and_textures_load_or_fail_cleanly() {
    fuzz(
        "MTL",
        &[
            ("m.obj", OBJ.into()),
            ("m.mtl", MTL.into()),
            ("tex.png", png()),
        ],
        "m.obj",
        &["m.mtl", "tex.png"],
    );
}

#[test]
fn mutated_gltf_files_load_or_fail_cleanly() {
    let (json, bin) = tmqa_mesh::procedural::quad_gltf("q.bin", "tex.png");
    fuzz(
        "glTF",
        &[
            ("q.gltf", json.into_bytes()),
            ("q.bin", bin),
            ("tex.png", png()),
        ],
        "q.gltf",
        &["q.gltf", "q.bin"],
    );
}
