// Shared by the integration tests: meshes from the golden OFF files and the tables' folder.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};
use tmqa_mesh::{srgb_to_linear, Material, Mesh, Triangle};

/// A mesh from `COFF` text with sRGB colours in [0, 1] (the golden inputs): the colours are
/// stored linear, as the readers store them.
pub fn mesh_from_off(path: &Path) -> Mesh {
    let text = std::fs::read_to_string(path).unwrap();
    let mut words = text.split_whitespace();
    assert_eq!(words.next(), Some("COFF"));
    let mut next = || words.next().unwrap().parse::<f64>().unwrap();
    let (nv, nf) = (next() as usize, next() as usize);
    next();
    let mut mesh = Mesh {
        uvs: vec![Vec2::ZERO],
        normals: vec![Vec3::Z],
        materials: vec![Material::flat("default", [0.8; 3])],
        ..Default::default()
    };
    for _ in 0..nv {
        let p = [next(), next(), next()].map(|x| x as f32);
        let c = [next(), next(), next()].map(|x| srgb_to_linear(x as f32));
        mesh.positions.push(Vec3::from(p));
        mesh.colors.push(Vec3::from(c));
    }
    for _ in 0..nf {
        assert_eq!(next(), 3.0);
        let position = [next(), next(), next()].map(|x| x as u32);
        mesh.triangles.push(Triangle {
            position,
            uv: [0; 3],
            normal: [0; 3],
            material: 0,
        });
    }
    mesh
}

pub fn golden(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(name)
}

/// The LAB2000HL tables the golden tests use: MEPP2's own (its CMDM/resources folder) when
/// `$TMQA_LAB2000HL` names it, else `None`, the tables tmqa ships (iCID's, which MEPP2's
/// print to 4 decimals); the goldens hold with either.
pub fn tables() -> Option<PathBuf> {
    let dir = std::env::var_os(tmqa_cmdm::LAB2000HL_ENV).map(PathBuf::from);
    println!(
        "LAB2000HL tables: {}",
        dir.as_ref()
            .map_or("the embedded ones".to_owned(), |d| d.display().to_string())
    );
    dir
}
