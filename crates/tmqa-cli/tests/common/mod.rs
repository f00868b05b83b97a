//! What the CLI's integration tests share: running the built `tmqa`, reading what it printed,
//! and writing a textured source for it to read.

// Each test file is its own crate and uses only part of these helpers.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use tmqa_mesh::Mesh;

/// The built `tmqa` with `args`, ready to run (more arguments, variables or stdin may follow).
pub fn command(args: &[&str]) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_tmqa"));
    // Mesa's device-selection layer prints XDG_RUNTIME_DIR errors on headless machines.
    command.args(args).env("NODEVICE_SELECT", "1");
    command
}

/// `tmqa` with `args`, run to its end.
pub fn tmqa(args: &[&str]) -> Output {
    command(args).output().unwrap()
}

pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Fails the test, with the exit code and stderr, unless `run` succeeded.
pub fn assert_ok(run: &Output) {
    assert!(
        run.status.success(),
        "exit {:?}: {}",
        run.status.code(),
        text(&run.stderr)
    );
}

/// `run`, once [`assert_ok`] has passed.
pub fn ok(run: Output) -> Output {
    assert_ok(&run);
    run
}

/// What a successful `--json` run printed.
pub fn printed_json(run: &Output) -> serde_json::Value {
    assert_ok(run);
    serde_json::from_slice(&run.stdout).unwrap()
}

/// Writes `mesh` as `dir/<name>.obj` + MTL, its first material's texture as
/// `dir/<name>_texture.png` (not `<name>.png`, which is what a render of it would be called);
/// returns the OBJ's path.
pub fn write_textured(mesh: &Mesh, dir: &Path, name: &str) -> PathBuf {
    let texture = format!("{name}_texture.png");
    let image = &mesh.materials[0].texture.as_ref().unwrap().image;
    image.save(dir.join(&texture)).unwrap();
    let obj = dir.join(format!("{name}.obj"));
    tmqa_mesh::write_obj(mesh, &obj, &[Some(texture)], false).unwrap();
    obj
}

/// What `tmqa score --json reference distorted` printed.
pub fn score_json(reference: &Path, distorted: &Path) -> serde_json::Value {
    printed_json(&tmqa(&[
        "score",
        "--json",
        reference.to_str().unwrap(),
        distorted.to_str().unwrap(),
    ]))
}
