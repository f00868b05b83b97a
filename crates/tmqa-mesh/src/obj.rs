//! OBJ + MTL input (through `tobj`) and output.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{Vec2, Vec3};

use crate::{atomic_write, Material, Mesh, MeshError, Texture, Triangle};

/// What to do when a material names a texture file that cannot be read.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MissingTexture {
    /// Fail with an error naming the MTL file and the texture (the default: a silently
    /// untextured stimulus would be scored as heavily distorted).
    #[default]
    Error,
    /// Warn on stderr and render the material with its `Kd` colour.
    UseKd,
}

#[derive(Clone, Copy, Debug, Default)]
pub struct LoadOptions {
    pub missing_texture: MissingTexture,
}

/// Colour of faces that have no material at all (OBJ without `usemtl`).
const DEFAULT_DIFFUSE: [f32; 3] = [0.8, 0.8, 0.8];

/// Loads an OBJ file with its MTL libraries and diffuse textures.
///
/// Polygons are triangulated, negative (relative) indices resolved, identical positions
/// welded (tobj splits the file per object and material; welding restores the shared
/// vertices, which simplification and quantization need), and UVs kept as they are, including
/// outside [0, 1]. Normals are taken from the file when every face has them, else computed.
pub fn load_obj(path: &Path, options: LoadOptions) -> Result<Mesh, MeshError> {
    let text = std::fs::read_to_string(path).map_err(|e| MeshError::io(path, e))?;
    let load = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let dir = path.parent().unwrap_or(Path::new("")).to_path_buf();
    let mtl_files: std::cell::RefCell<Vec<PathBuf>> = Default::default();
    let (models, materials) = tobj::load_obj_buf(&mut text.as_bytes(), &load, |mtl_name| {
        let mtl_path = dir.join(mtl_name);
        mtl_files.borrow_mut().push(mtl_path.clone());
        tobj::load_mtl(&mtl_path)
    })
    .map_err(|e| obj_error(path, &text, e))?;
    let mtl_files = mtl_files.into_inner();
    let materials = match materials {
        Ok(m) => m,
        Err(e) => {
            let mtl = mtl_files.last().cloned().unwrap_or_else(|| path.to_path_buf());
            return Err(MeshError::Parse { path: mtl, line: None, message: format!("cannot load the material library: {e}") });
        }
    };
    let mtl_path = mtl_files.last().cloned().unwrap_or_else(|| path.with_extension("mtl"));
    let mut mesh = assemble(path, &models)?;
    mesh.materials = load_materials(&mtl_path, &materials, options)?;
    let default_material = mesh.materials.len() as u32;
    let mut needs_default = false;
    for t in &mut mesh.triangles {
        if t.material == u32::MAX {
            t.material = default_material;
            needs_default = true;
        }
    }
    if needs_default {
        mesh.materials.push(Material::flat("default", DEFAULT_DIFFUSE));
    }
    if let Some(i) = mesh.positions.iter().position(|p| !p.is_finite()) {
        let line = find_line(&text, |kind, fields| kind == "v" && fields.iter().take(3).any(|f| !f.parse::<f32>().is_ok_and(f32::is_finite)));
        return Err(MeshError::Parse { path: path.into(), line, message: format!("vertex coordinate is not a finite number ({:?})", mesh.positions[i]) });
    }
    if mesh.uvs.iter().any(|p| !p.is_finite()) {
        let line = find_line(&text, |kind, fields| kind == "vt" && fields.iter().take(2).any(|f| !f.parse::<f32>().is_ok_and(f32::is_finite)));
        return Err(MeshError::Parse { path: path.into(), line, message: "texture coordinate is not a finite number".into() });
    }
    mesh.validate().map_err(|message| MeshError::Parse { path: path.into(), line: None, message })?;
    Ok(mesh)
}

/// Merges tobj's per-object meshes into one mesh with welded positions and UVs.
fn assemble(path: &Path, models: &[tobj::Model]) -> Result<Mesh, MeshError> {
    let mut mesh = Mesh::default();
    let mut position_ids: HashMap<[u32; 3], u32> = HashMap::new();
    let mut uv_ids: HashMap<[u32; 2], u32> = HashMap::new();
    let every_face_has_normals = models.iter().all(|m| !m.mesh.normal_indices.is_empty());
    for model in models {
        let m = &model.mesh;
        let positions: Vec<u32> = m
            .positions
            .chunks_exact(3)
            .map(|p| {
                let key = [p[0].to_bits(), p[1].to_bits(), p[2].to_bits()];
                *position_ids.entry(key).or_insert_with(|| {
                    mesh.positions.push(Vec3::new(p[0], p[1], p[2]));
                    mesh.positions.len() as u32 - 1
                })
            })
            .collect();
        let uvs: Vec<u32> = m
            .texcoords
            .chunks_exact(2)
            .map(|t| {
                let key = [t[0].to_bits(), t[1].to_bits()];
                *uv_ids.entry(key).or_insert_with(|| {
                    mesh.uvs.push(Vec2::new(t[0], t[1]));
                    mesh.uvs.len() as u32 - 1
                })
            })
            .collect();
        let normal_base = mesh.normals.len() as u32;
        if every_face_has_normals {
            mesh.normals.extend(m.normals.chunks_exact(3).map(|n| Vec3::new(n[0], n[1], n[2]).normalize_or(Vec3::Z)));
        }
        let material = m.material_id.map_or(u32::MAX, |id| id as u32);
        for (k, corners) in m.indices.chunks_exact(3).enumerate() {
            let corner = |stream: &[u32], c: usize| stream[3 * k + c] as usize;
            let mut t = Triangle { position: [0; 3], uv: [0; 3], normal: [0; 3], material };
            for c in 0..3 {
                t.position[c] = positions[corners[c] as usize];
                if !m.texcoord_indices.is_empty() {
                    t.uv[c] = uvs[corner(&m.texcoord_indices, c)];
                }
                if every_face_has_normals {
                    t.normal[c] = normal_base + corner(&m.normal_indices, c) as u32;
                }
            }
            if m.texcoord_indices.is_empty() {
                t.uv = [uv_origin(&mut mesh, &mut uv_ids); 3];
            }
            mesh.triangles.push(t);
        }
    }
    if mesh.triangles.is_empty() {
        return Err(MeshError::Empty { path: path.into(), message: "no faces".into() });
    }
    if mesh.uvs.is_empty() {
        mesh.uvs.push(Vec2::ZERO);
    }
    if !every_face_has_normals {
        mesh.compute_smooth_normals();
    }
    Ok(mesh)
}

fn uv_origin(mesh: &mut Mesh, uv_ids: &mut HashMap<[u32; 2], u32>) -> u32 {
    *uv_ids.entry([0, 0]).or_insert_with(|| {
        mesh.uvs.push(Vec2::ZERO);
        mesh.uvs.len() as u32 - 1
    })
}

fn load_materials(mtl: &Path, materials: &[tobj::Material], options: LoadOptions) -> Result<Vec<Material>, MeshError> {
    let dir = mtl.parent().unwrap_or(Path::new(""));
    materials
        .iter()
        .map(|m| {
            let mut material = Material::flat(m.name.clone(), m.diffuse.unwrap_or(DEFAULT_DIFFUSE));
            if let Some(name) = m.diffuse_texture.as_deref().map(texture_file_name).filter(|n| !n.is_empty()) {
                let texture_path = dir.join(name);
                match load_texture(&texture_path) {
                    Ok(texture) => material.texture = Some(texture),
                    Err(reason) => match options.missing_texture {
                        MissingTexture::Error => {
                            return Err(MeshError::Texture { mtl: mtl.into(), material: m.name.clone(), texture: texture_path, reason })
                        }
                        MissingTexture::UseKd => eprintln!(
                            "warning: {}: texture {} of material '{}' cannot be read ({reason}); using Kd",
                            mtl.display(),
                            texture_path.display(),
                            m.name
                        ),
                    },
                }
            }
            Ok(material)
        })
        .collect()
}

/// `map_Kd` may carry options before the file name (`-s 1 1 1 -bm 0.5 tex.png`); the file
/// name is what follows the last option. Names with spaces without options are kept whole.
fn texture_file_name(spec: &str) -> &str {
    let spec = spec.trim();
    if !spec.starts_with('-') {
        return spec;
    }
    spec.rsplit(char::is_whitespace).next().unwrap_or(spec)
}

/// Decodes a texture file into 8-bit RGBA. The format is taken from the file's content, so
/// a PNG named `.jpg` still loads; an unsupported or corrupt file is an error.
pub(crate) fn load_texture(path: &Path) -> Result<Texture, String> {
    let reader = image::ImageReader::open(path).map_err(|e| e.to_string())?;
    let reader = reader.with_guessed_format().map_err(|e| e.to_string())?;
    let image = reader.decode().map_err(|e| e.to_string())?;
    Ok(Texture { path: path.into(), image: Arc::new(image.into_rgba8()) })
}

/// Turns a tobj error into one that names the file and, where a scan finds it, the line.
fn obj_error(path: &Path, text: &str, err: tobj::LoadError) -> MeshError {
    use tobj::LoadError as E;
    let counts = std::cell::Cell::new([0i64; 3]);
    let out_of_range = |kind: &str, fields: &[&str], slot: usize| {
        let mut c = counts.get();
        match kind {
            "v" => c[0] += 1,
            "vt" => c[1] += 1,
            "vn" => c[2] += 1,
            _ => {}
        }
        counts.set(c);
        kind == "f"
            && fields.iter().any(|f| {
                f.split('/').nth(slot).filter(|s| !s.is_empty()).is_some_and(|s| match s.parse::<i64>() {
                    Ok(i) => i == 0 || i > c[slot] || -i > c[slot],
                    Err(_) => true,
                })
            })
    };
    let (line, what) = match err {
        E::FaceVertexOutOfBounds => (find_line(text, |k, f| out_of_range(k, f, 0)), "a face refers to a vertex that does not exist".to_string()),
        E::FaceTexCoordOutOfBounds => (find_line(text, |k, f| out_of_range(k, f, 1)), "a face refers to a texture coordinate that does not exist".into()),
        E::FaceNormalOutOfBounds => (find_line(text, |k, f| out_of_range(k, f, 2)), "a face refers to a normal that does not exist".into()),
        E::PositionParseError => (find_line(text, |k, f| k == "v" && (f.len() < 3 || f.iter().take(3).any(|x| x.parse::<f32>().is_err()))), "bad vertex line".into()),
        E::TexcoordParseError => (find_line(text, |k, f| k == "vt" && (f.is_empty() || f.iter().take(2).any(|x| x.parse::<f32>().is_err()))), "bad texture coordinate line".into()),
        E::NormalParseError => (find_line(text, |k, f| k == "vn" && (f.len() < 3 || f.iter().take(3).any(|x| x.parse::<f32>().is_err()))), "bad normal line".into()),
        E::FaceParseError | E::InvalidPolygon => (find_line(text, |k, f| k == "f" && (f.len() < 3 || f.iter().any(|x| x.split('/').next().is_none_or(|i| i.parse::<i64>().is_err())))), "bad face line".into()),
        other => (None, format!("cannot parse OBJ: {other}")),
    };
    MeshError::Parse { path: path.into(), line, message: what }
}

/// The 1-based number of the first line whose keyword and fields match `bad`.
fn find_line(text: &str, mut bad: impl FnMut(&str, &[&str]) -> bool) -> Option<usize> {
    text.lines().enumerate().find_map(|(n, line)| {
        let mut words = line.split_whitespace();
        let kind = words.next()?;
        let fields: Vec<&str> = words.collect();
        bad(kind, &fields).then_some(n + 1)
    })
}

/// Writes `mesh` as OBJ, with an MTL of the same stem beside it.
///
/// `texture_names[i]` is what material `i`'s `map_Kd` says (a path relative to the MTL);
/// the caller writes the texture files themselves. Normals are written when asked.
pub fn write_obj(mesh: &Mesh, obj_path: &Path, texture_names: &[Option<String>], with_normals: bool) -> Result<(), MeshError> {
    let mtl_path = obj_path.with_extension("mtl");
    let mtl_name = mtl_path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    atomic_write(&mtl_path, |w| {
        for (i, m) in mesh.materials.iter().enumerate() {
            writeln!(w, "newmtl {}", m.name)?;
            writeln!(w, "Kd {} {} {}", m.diffuse[0], m.diffuse[1], m.diffuse[2])?;
            if let Some(Some(name)) = texture_names.get(i) {
                writeln!(w, "map_Kd {name}")?;
            }
            writeln!(w)?;
        }
        Ok(())
    })?;
    atomic_write(obj_path, |w| {
        writeln!(w, "# written by tmqa {}", env!("CARGO_PKG_VERSION"))?;
        writeln!(w, "mtllib {mtl_name}")?;
        for p in &mesh.positions {
            writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
        }
        for t in &mesh.uvs {
            writeln!(w, "vt {} {}", t.x, t.y)?;
        }
        if with_normals {
            for n in &mesh.normals {
                writeln!(w, "vn {} {} {}", n.x, n.y, n.z)?;
            }
        }
        let mut order: Vec<usize> = (0..mesh.triangles.len()).collect();
        order.sort_by_key(|&i| mesh.triangles[i].material);
        let mut current = u32::MAX;
        for i in order {
            let t = &mesh.triangles[i];
            if t.material != current {
                current = t.material;
                writeln!(w, "usemtl {}", mesh.materials[current as usize].name)?;
            }
            write!(w, "f")?;
            for c in 0..3 {
                let (p, uv, n) = (t.position[c] + 1, t.uv[c] + 1, t.normal[c] + 1);
                if with_normals {
                    write!(w, " {p}/{uv}/{n}")?;
                } else {
                    write!(w, " {p}/{uv}")?;
                }
            }
            writeln!(w)?;
        }
        Ok(())
    })
}
