//! OBJ + MTL input and output. Geometry is read by a parallel reader of our own (module
//! `parallel`), or by `tobj` for every file that reader does not take; material libraries by
//! tobj.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{Vec2, Vec3};

use crate::{Material, Mesh, MeshError, Texture, Triangle};
use tmqa_io::atomic_write;

mod float;
mod parallel;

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
    load_obj_with(path, options, Reader::Parallel { chunks: None })
}

/// Which reader parses an OBJ's geometry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Reader {
    /// The parallel reader ([`parallel::read`]) in this many chunks (`None`: as many as suit
    /// the file's size and the machine), falling back to tobj for any file it does not take.
    Parallel { chunks: Option<usize> },
    /// tobj's parse with the strict line scan beside it, as every file the parallel reader
    /// does not take is read: the parallel reader's reference in its tests.
    #[cfg(test)]
    Tobj,
}

fn load_obj_with(path: &Path, options: LoadOptions, reader: Reader) -> Result<Mesh, MeshError> {
    let text = read_text(path, "an OBJ file")?;
    let parsed = match reader {
        Reader::Parallel { chunks } => parallel::read(path, &text, chunks, options),
        #[cfg(test)]
        Reader::Tobj => None,
    };
    let Geometry {
        mut mesh,
        libraries,
        materials,
        scan,
        objects_without_uvs,
        loaded_materials,
    } = match parsed {
        Some(geometry) => geometry,
        None => read_with_tobj(path, &text)?,
    };
    mesh.materials = match loaded_materials {
        Some(loaded) => loaded?,
        None => load_materials(&libraries, &materials, options)?,
    };
    check_materials_in_use(path, &libraries, &materials, &objects_without_uvs, &scan)?;
    let default_material = mesh.materials.len() as u32;
    let mut needs_default = false;
    for t in &mut mesh.triangles {
        if t.material == u32::MAX {
            t.material = default_material;
            needs_default = true;
        }
    }
    if needs_default {
        mesh.materials
            .push(Material::flat("default", DEFAULT_DIFFUSE));
    }
    if let Some(i) = mesh.positions.iter().position(|p| !p.is_finite()) {
        let line = find_line(&text, |kind, fields| {
            kind == "v"
                && fields
                    .iter()
                    .take(3)
                    .any(|f| !f.parse::<f32>().is_ok_and(f32::is_finite))
        });
        return Err(MeshError::Parse {
            path: path.into(),
            line,
            message: format!(
                "vertex coordinate is not a finite number ({:?})",
                mesh.positions[i]
            ),
        });
    }
    if mesh.uvs.iter().any(|p| !p.is_finite()) {
        let line = find_line(&text, |kind, fields| {
            kind == "vt"
                && fields
                    .iter()
                    .take(2)
                    .any(|f| !f.parse::<f32>().is_ok_and(f32::is_finite))
        });
        return Err(MeshError::Parse {
            path: path.into(),
            line,
            message: "texture coordinate is not a finite number".into(),
        });
    }
    mesh.validate().map_err(|message| MeshError::Parse {
        path: path.into(),
        line: None,
        message,
    })?;
    mesh.check_has_area().map_err(|message| MeshError::Empty {
        path: path.into(),
        message,
    })?;
    mesh.source_files = std::iter::once(path.to_path_buf())
        .chain(libraries.into_iter().map(|(library, _)| library))
        .chain(
            mesh.materials
                .iter()
                .filter_map(|m| m.texture.as_ref().map(|t| t.path.clone())),
        )
        .collect();
    Ok(mesh)
}

/// What a reader makes of an OBJ's text before its materials are loaded.
struct Geometry {
    /// Positions (welded), colours, UVs (welded), normals and triangles; each triangle's
    /// `material` is tobj's material id (`u32::MAX`: none), `materials` is empty.
    mesh: Mesh,
    /// Each material library and how many materials it added (see [`parse_with_libraries`]).
    libraries: Vec<(PathBuf, usize)>,
    /// The libraries' materials, in tobj's order (its material ids).
    materials: Vec<tobj::Material>,
    scan: LineScan,
    /// tobj's material id of each object (a run of faces between `o`, `g` and `usemtl`
    /// changes) whose faces have no texture coordinates, in file order.
    objects_without_uvs: Vec<Option<usize>>,
    /// [`load_materials`] of `libraries` and `materials`, where the reader made it (the
    /// parallel reader does, while it welds).
    loaded_materials: Option<Result<Vec<Material>, MeshError>>,
}

/// The geometry as tobj reads it, with the strict line pass ([`scan_lines`]) on a second
/// thread: the two read the same text and are independent; the pass's error comes first,
/// then a library's, then tobj's.
fn read_with_tobj(path: &Path, text: &str) -> Result<Geometry, MeshError> {
    let (scan, (loaded, libraries)) = std::thread::scope(|scope| {
        let scan = scope.spawn(|| scan_lines(path, text));
        let parsed = parse_with_libraries(path, text);
        (scan.join().expect("the line scan does not panic"), parsed)
    });
    let scan = scan?;
    let libraries = libraries?;
    let (models, materials) = loaded.map_err(|e| obj_error(path, text, e))?;
    let mesh = assemble(path, &models)?;
    let objects_without_uvs = models
        .iter()
        .filter(|m| m.mesh.texcoord_indices.is_empty() && !m.mesh.indices.is_empty())
        .map(|m| m.mesh.material_id)
        .collect();
    Ok(Geometry {
        mesh,
        libraries,
        materials: materials.unwrap_or_default(),
        scan,
        objects_without_uvs,
        loaded_materials: None,
    })
}

/// tobj's parse of `text` with its material libraries, each read beside the OBJ, and each
/// library's path and how many materials it added, in the order tobj merges them, so that
/// each material's texture is found beside its own library. A library that cannot be read is
/// the error, naming it.
#[allow(clippy::type_complexity)]
fn parse_with_libraries(
    path: &Path,
    text: &str,
) -> (tobj::LoadResult, Result<Vec<(PathBuf, usize)>, MeshError>) {
    let load = tobj::LoadOptions {
        // Polygons are triangulated in `assemble`, not by tobj's fan (see `polygon_triangles`).
        triangulate: false,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let dir = path.parent().unwrap_or(Path::new("")).to_path_buf();
    // tobj takes the library loader as `Fn`.
    let libraries: std::cell::RefCell<Vec<(PathBuf, usize)>> = Default::default();
    let library_error: std::cell::RefCell<Option<MeshError>> = Default::default();
    let loaded = tobj::load_obj_buf(&mut text.as_bytes(), &load, |mtl_name| {
        let mtl_path = dir.join(mtl_name);
        match read_library(&mtl_path) {
            Ok(library) => {
                libraries.borrow_mut().push((mtl_path, library.0.len()));
                Ok(library)
            }
            Err(e) => {
                library_error.borrow_mut().get_or_insert(e);
                Err(tobj::LoadError::OpenFileFailed)
            }
        }
    });
    let libraries = match library_error.into_inner() {
        Some(e) => Err(e),
        None => Ok(libraries.into_inner()),
    };
    (loaded, libraries)
}

/// A material library as tobj reads it: its materials, and each name's index among them.
type Library = <tobj::MTLLoadResult as IntoIterator>::Item;

fn read_library(mtl_path: &Path) -> Result<Library, MeshError> {
    let text = read_mtl_text(mtl_path)?;
    tobj::load_mtl_buf(&mut text.as_bytes()).map_err(|e| MeshError::Parse {
        path: mtl_path.into(),
        line: None,
        message: format!("cannot read the material library: {e}"),
    })
}

/// An OBJ or MTL file's text: read, or mapped when it is large (`tmqa_io::mapped`, in a
/// process that opted in).
pub(crate) enum Text {
    Read(String),
    /// A mapping checked to be UTF-8 from `start` (past a byte-order mark) to its end.
    Mapped {
        mapping: tmqa_io::mapped::Mapping,
        start: usize,
    },
}

impl std::ops::Deref for Text {
    type Target = str;

    fn deref(&self) -> &str {
        match self {
            Text::Read(text) => text,
            // SAFETY: checked to be UTF-8 when it was mapped (`read_text`); the mapping is
            // read-only, and a file truncated under it ends the process before a byte is read.
            Text::Mapped { mapping, start } => unsafe {
                std::str::from_utf8_unchecked(&mapping[*start..])
            },
        }
    }
}

/// The file as text: UTF-8 (OBJ and MTL are ASCII in practice; UTF-8 names are kept), a
/// leading byte-order mark dropped.
pub(crate) fn read_text(path: &Path, what: &str) -> Result<Text, MeshError> {
    let not_utf8 = |bytes: &[u8], e: std::str::Utf8Error| {
        let offset = e.valid_up_to();
        let line = bytes[..offset].iter().filter(|&&b| b == b'\n').count() + 1;
        MeshError::Parse {
            path: path.into(),
            line: Some(line),
            message: format!("not {what}: not UTF-8 text (byte {offset})"),
        }
    };
    const BOM: &str = "\u{feff}";
    if let Some(mapping) = tmqa_io::mapped::map(path).map_err(|e| MeshError::io(path, e))? {
        std::str::from_utf8(&mapping).map_err(|e| not_utf8(&mapping, e))?;
        let start = if mapping.starts_with(BOM.as_bytes()) {
            BOM.len()
        } else {
            0
        };
        return Ok(Text::Mapped { mapping, start });
    }
    let bytes = read_bytes(path).map_err(|e| MeshError::io(path, e))?;
    let mut text = String::from_utf8(bytes).map_err(|e| not_utf8(e.as_bytes(), e.utf8_error()))?;
    if text.starts_with(BOM) {
        text.drain(..BOM.len());
    }
    Ok(Text::Read(text))
}

/// The file's bytes, as `std::fs::read` reads them; a large file in two halves on two threads
/// (copying a 100 MB scan out of the page cache, and the page faults of its buffer, took a
/// tenth of its load on one).
fn read_bytes(path: &Path) -> std::io::Result<Vec<u8>> {
    use std::io::{Read, Seek, SeekFrom};
    const IN_HALVES_FROM_BYTES: u64 = 8 << 20;
    let mut file = std::fs::File::open(path)?;
    let len = file.metadata()?.len();
    if len < IN_HALVES_FROM_BYTES {
        return std::fs::read(path);
    }
    let mut bytes = vec![0u8; len as usize];
    let half = bytes.len() / 2;
    let (first, second) = bytes.split_at_mut(half);
    std::thread::scope(|scope| {
        let second = scope.spawn(|| {
            let mut file = std::fs::File::open(path)?;
            file.seek(SeekFrom::Start(half as u64))?;
            file.read_exact(second)
        });
        file.read_exact(first)?;
        second.join().expect("reading does not panic")
    })?;
    // Whatever was appended while the halves were read (std::fs::read reads to the end).
    file.seek(SeekFrom::Start(len))?;
    file.read_to_end(&mut bytes)?;
    Ok(bytes)
}

/// A material library's text, read as [`read_text`] reads an OBJ. A file with no `newmtl` is
/// not a material library (an `mtllib` pointing at the wrong file): it would leave every face
/// grey without a word.
fn read_mtl_text(path: &Path) -> Result<String, MeshError> {
    let text = read_text(path, "a material library")?;
    if !text
        .lines()
        .any(|l| l.split_whitespace().next() == Some("newmtl"))
    {
        return Err(MeshError::Parse {
            path: path.into(),
            line: None,
            message: "not a material library: it defines no material (no newmtl line)".into(),
        });
    }
    let mut out = String::with_capacity(text.len());
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let keyword = words.next().unwrap_or("");
        let values: Vec<&str> = words.collect();
        // A colour statement is `K? r g b`, or `K? r` meaning grey (the MTL format); tobj
        // panics on two values, so they are checked here.
        let colour = matches!(keyword, "Ka" | "Kd" | "Ks" | "Ke")
            && values.iter().all(|v| v.parse::<f32>().is_ok());
        match values.len() {
            1 if colour => out += &format!("{keyword} {0} {0} {0}", values[0]),
            0 | 2 if colour => {
                let message = format!(
                    "{keyword} has {} values; a colour has 3 (or 1 for grey)",
                    values.len()
                );
                return Err(MeshError::Parse {
                    path: path.into(),
                    line: Some(n + 1),
                    message,
                });
            }
            _ => out += line,
        }
        out.push('\n');
    }
    Ok(out)
}

/// Checks what tobj lets through, in one pass over the lines: every face line has at least
/// three vertices, all of one form (`v`, `v/vt`, `v//vn` or `v/vt/vn`), so that a file cut off
/// in the middle of a face, or a mangled one, is an error instead of a face silently dropped.
/// Vertex colours (`v x y z r g b`) are checked here too: tobj stores the colours it finds in
/// a list of their own, so one vertex without a colour, or with a colour that is not a number,
/// would shift every later colour onto the wrong vertex.
fn scan_lines(path: &Path, text: &str) -> Result<LineScan, MeshError> {
    let mut usemtl = Vec::new();
    let mut uv_faces: HashMap<String, UvFaces> = HashMap::new();
    // The first vertex line with a colour and the first without one.
    let (mut coloured, mut uncoloured) = (None, None);
    for (n, line) in text.lines().enumerate() {
        let bad = |message: String| MeshError::Parse {
            path: path.into(),
            line: Some(n + 1),
            message,
        };
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let fields: Vec<&str> = words.collect();
                match fields.len() {
                    3 | 4 => {
                        uncoloured.get_or_insert(n + 1);
                    }
                    6 => {
                        coloured.get_or_insert(n + 1);
                        for field in &fields[3..] {
                            if !field.parse::<f32>().is_ok_and(|c| (0.0..=1.0).contains(&c)) {
                                return Err(bad(format!("bad vertex colour '{field}': colour components must be numbers from 0 to 1")));
                            }
                        }
                    }
                    k => {
                        return Err(bad(format!(
                            "bad vertex line: {k} numbers, expected x y z, x y z w or x y z r g b"
                        )));
                    }
                }
                if let (Some(with), Some(without)) = (coloured, uncoloured) {
                    return Err(bad(format!("vertex colours on some vertices only (line {with} has one, line {without} has none): every vertex needs one, or none may have one")));
                }
            }
            Some("f") => {
                let corners: Vec<&str> = words.collect();
                if corners.len() < 3 {
                    return Err(bad(format!(
                        "bad face line: a face needs at least 3 vertices, this one has {}",
                        corners.len()
                    )));
                }
                let form = |corner: &str| -> Option<[bool; 3]> {
                    let mut parts = corner.split('/');
                    let mut present = [false; 3];
                    for (slot, part) in parts.by_ref().take(3).enumerate() {
                        if slot == 0 || !part.is_empty() {
                            part.parse::<i64>().ok()?;
                            present[slot] = true;
                        }
                    }
                    let slashes = corner.matches('/').count();
                    // `v/` and `v/vt/` are cut-off corners, not forms.
                    let complete = match slashes {
                        0 => true,
                        1 => present[1],
                        2 => present[2],
                        _ => false,
                    };
                    (parts.next().is_none() && complete).then_some(present)
                };
                let first = form(corners[0]);
                let material = usemtl.last().map_or("", |(name, _): &(String, usize)| name);
                let lines = uv_faces.entry(material.to_string()).or_default();
                match first {
                    Some([_, true, _]) => lines.with.get_or_insert(n + 1),
                    _ => lines.without.get_or_insert(n + 1),
                };
                for corner in &corners {
                    let this = form(corner).ok_or_else(|| bad(format!("bad face line: vertex '{corner}' is not of the form v, v/vt, v//vn or v/vt/vn")))?;
                    if Some(this) != first {
                        return Err(bad(format!(
                            "bad face line: vertices '{}' and '{corner}' are of different forms",
                            corners[0]
                        )));
                    }
                }
            }
            Some("usemtl") => usemtl.push((
                line.trim_start()["usemtl".len()..].trim().to_string(),
                n + 1,
            )),
            _ => {}
        }
    }
    Ok(LineScan { usemtl, uv_faces })
}

/// What [`scan_lines`] found out about the file's materials.
struct LineScan {
    /// Each `usemtl`'s material name and line.
    usemtl: Vec<(String, usize)>,
    /// Per material name (empty before the first `usemtl`): where its faces with and without
    /// texture coordinates first appear.
    uv_faces: HashMap<String, UvFaces>,
}

/// The first face line with texture coordinates (`v/vt`, `v/vt/vn`) and the first without.
#[derive(Default)]
struct UvFaces {
    with: Option<usize>,
    without: Option<usize>,
}

/// Fails on material use that would render wrongly without a word: a `usemtl` naming a
/// material no library defines (its faces would be grey), and faces of a textured material
/// that have no texture coordinates, all of them or some (they would show one texel's colour).
fn check_materials_in_use(
    path: &Path,
    libraries: &[(PathBuf, usize)],
    materials: &[tobj::Material],
    objects_without_uvs: &[Option<usize>],
    scan: &LineScan,
) -> Result<(), MeshError> {
    for material in materials {
        let textured = material
            .diffuse_texture
            .as_deref()
            .is_some_and(|t| !texture_file_name(t).is_empty());
        let lines = scan.uv_faces.get(&material.name);
        if let Some(UvFaces {
            with: Some(with),
            without: Some(without),
        }) = lines.filter(|_| textured)
        {
            return Err(MeshError::Parse {
                path: path.into(),
                line: Some(*without),
                message: format!("faces of material '{}' mix vertices with texture coordinates (line {with}) and without (this line), but the material has a texture: the faces without would show one texel's colour; give every face of a textured material v/vt indices", material.name),
            });
        }
    }
    for (name, line) in &scan.usemtl {
        if materials.iter().any(|m| &m.name == name) {
            continue;
        }
        if libraries.is_empty() {
            // No library at all: there is nothing to look the name up in, and the faces get
            // the default colour, as every viewer does.
            eprintln!("warning: {}:{line}: usemtl '{name}' but the file has no mtllib; using the default grey", path.display());
            continue;
        }
        let searched: Vec<String> = libraries
            .iter()
            .map(|(l, _)| l.display().to_string())
            .collect();
        return Err(MeshError::Parse {
            path: path.into(),
            line: Some(*line),
            message: format!(
                "usemtl '{name}': no such material in {}",
                searched.join(", ")
            ),
        });
    }
    for material_id in objects_without_uvs {
        let Some(material) = material_id.and_then(|id| materials.get(id)) else {
            continue;
        };
        let textured = material
            .diffuse_texture
            .as_deref()
            .is_some_and(|t| !texture_file_name(t).is_empty());
        if textured {
            return Err(MeshError::Parse {
                path: path.into(),
                line: None,
                message: format!("faces of material '{}' have no texture coordinates (vt), but the material has a texture", material.name),
            });
        }
    }
    Ok(())
}

/// Merges tobj's per-object meshes into one mesh with welded positions and UVs. Vertex
/// colours (`v x y z r g b`, checked by [`scan_lines`]) are read as sRGB-encoded values, the
/// way the tools that write them (MeshLab, Blender, photogrammetry exporters) store their
/// 8-bit display colours divided by 255, and turned into the linear colours of [`Mesh::colors`];
/// two vertices at one point with different colours stay two.
fn assemble(path: &Path, models: &[tobj::Model]) -> Result<Mesh, MeshError> {
    let mut mesh = Mesh::default();
    let mut position_ids: WeldMap<([u32; 3], [u32; 3])> = WeldMap::default();
    let mut uv_ids: WeldMap<[u32; 2]> = WeldMap::default();
    let every_face_has_normals = models.iter().all(|m| !m.mesh.normal_indices.is_empty());
    for model in models {
        let m = &model.mesh;
        let colour = |k: usize| {
            m.vertex_color
                .get(3 * k..3 * k + 3)
                .map(|c| Vec3::new(c[0], c[1], c[2]).map(crate::srgb_to_linear))
        };
        let positions: Vec<u32> = m
            .positions
            .chunks_exact(3)
            .enumerate()
            .map(|(k, p)| (p, colour(k)))
            .map(|(p, colour)| {
                let key = (
                    [p[0].to_bits(), p[1].to_bits(), p[2].to_bits()],
                    colour.unwrap_or(Vec3::ZERO).to_array().map(f32::to_bits),
                );
                *position_ids.entry(key).or_insert_with(|| {
                    mesh.positions.push(Vec3::new(p[0], p[1], p[2]));
                    mesh.colors.extend(colour);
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
            mesh.normals.extend(
                m.normals
                    .chunks_exact(3)
                    .map(|n| Vec3::new(n[0], n[1], n[2]).normalize_or(Vec3::Z)),
            );
        }
        let material = m.material_id.map_or(u32::MAX, |id| id as u32);
        // tobj leaves `face_arities` empty when every face is a triangle.
        let faces = if m.face_arities.is_empty() {
            m.indices.len() / 3
        } else {
            m.face_arities.len()
        };
        let mut first_corner = 0usize;
        for f in 0..faces {
            let arity = m.face_arities.get(f).map_or(3, |&a| a as usize);
            let face = first_corner;
            first_corner += arity;
            for corners in polygon_triangles(arity) {
                let corner = |stream: &[u32], c: usize| stream[face + corners[c]] as usize;
                let mut t = Triangle {
                    position: [0; 3],
                    uv: [0; 3],
                    normal: [0; 3],
                    material,
                };
                for c in 0..3 {
                    t.position[c] = positions[corner(&m.indices, c)];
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
    }
    if mesh.triangles.is_empty() {
        return Err(MeshError::Empty {
            path: path.into(),
            message: "no faces".into(),
        });
    }
    if mesh.uvs.is_empty() {
        mesh.uvs.push(Vec2::ZERO);
    }
    if !every_face_has_normals {
        mesh.compute_smooth_normals();
    }
    Ok(mesh)
}

/// The welding maps of tobj's path and of the parallel reader's UVs: a value's bits to its
/// index. Only lookups are made (indices follow the order of first use), so the hasher changes
/// no result.
pub(crate) type WeldMap<K> = HashMap<K, u32, std::hash::BuildHasherDefault<WeldHasher>>;

/// For each of `count` elements, the first element with an equal key (itself where none comes
/// before it): welding by value is then one array lookup per corner.
///
/// The elements are sorted by their keys' hashes, so that equal keys end up next to each
/// other, instead of being inserted into a [`WeldMap`]. For the 500k positions of a 1M-face
/// OBJ, the map's cache misses made welding them take twice as long. Elements whose hashes
/// agree are then sorted by their keys (stably: in element order), so no choice of keys
/// makes this worse than a sort.
pub(crate) fn first_equal<K: std::hash::Hash + Ord>(
    count: usize,
    key: impl Fn(usize) -> K,
) -> Vec<u32> {
    use std::hash::BuildHasher;
    let hasher = std::hash::BuildHasherDefault::<WeldHasher>::default();
    // The hash's upper half above the element's index, in element order.
    let by_hash = sort_by_upper_half(
        (0..count)
            .map(|i| hasher.hash_one(key(i)) & !u64::from(u32::MAX) | i as u64)
            .collect(),
    );
    let mut first: Vec<u32> = (0..count as u32).collect();
    let mut same_hash: Vec<u32> = Vec::new();
    for run in by_hash
        .chunk_by(|a, b| a >> 32 == b >> 32)
        .filter(|run| run.len() > 1)
    {
        same_hash.clear();
        same_hash.extend(run.iter().map(|&entry| entry as u32));
        // Mostly one value's repeats (a UV that ten corners share): all equal to the first.
        let leader_key = key(same_hash[0] as usize);
        if same_hash[1..]
            .iter()
            .all(|&i| key(i as usize) == leader_key)
        {
            for &i in &same_hash[1..] {
                first[i as usize] = same_hash[0];
            }
            continue;
        }
        same_hash.sort_by_key(|&i| key(i as usize));
        for equal in same_hash.chunk_by(|&a, &b| key(a as usize) == key(b as usize)) {
            for &i in &equal[1..] {
                first[i as usize] = equal[0];
            }
        }
    }
    first
}

/// `entries` sorted by their upper 32 bits, stably: a least-significant-digit radix sort, in
/// four passes of a byte each (a comparison sort of a 1M-face OBJ's positions took a tenth of
/// its load).
fn sort_by_upper_half(entries: Vec<u64>) -> Vec<u64> {
    let mut from = entries;
    let mut to = vec![0u64; from.len()];
    for shift in [32, 40, 48, 56] {
        let digit = |entry: u64| (entry >> shift) as usize & 0xff;
        let mut starts = [0usize; 256];
        for &entry in &from {
            starts[digit(entry)] += 1;
        }
        let mut next = 0;
        for start in &mut starts {
            (*start, next) = (next, next + *start);
        }
        for &entry in &from {
            let slot = &mut starts[digit(entry)];
            to[*slot] = entry;
            *slot += 1;
        }
        std::mem::swap(&mut from, &mut to);
    }
    from
}

/// A multiply-rotate hasher (as rustc's FxHash), of the welding maps and of [`first_equal`]:
/// the keys are a file's float bits, so the denial-of-service resistance of the default SipHash
/// buys nothing, and it took a sixth of a large scan's load.
#[derive(Default)]
pub(crate) struct WeldHasher(u64);

impl WeldHasher {
    fn add(&mut self, word: u64) {
        self.0 = (self.0.rotate_left(5) ^ word).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

impl std::hash::Hasher for WeldHasher {
    fn write(&mut self, bytes: &[u8]) {
        let mut words = bytes.chunks_exact(8);
        for word in &mut words {
            self.add(u64::from_le_bytes(word.try_into().expect("8 bytes")));
        }
        let rest = words.remainder();
        if !rest.is_empty() {
            let mut word = [0u8; 8];
            word[..rest.len()].copy_from_slice(rest);
            self.add(u64::from_le_bytes(word));
        }
    }
    fn write_usize(&mut self, n: usize) {
        self.add(n as u64);
    }
    fn finish(&self) -> u64 {
        // The multiply moves input bits only upwards, so without this fold the low bits (the
        // table's bucket) of a UV key came from its u alone: a `--qt 8` stimulus has 256 of
        // those, and its 100k-face OBJ took 0.3 s of probing. SplitMix64's finalizer sends
        // every bit into every bit.
        let mut h = self.0;
        h = (h ^ (h >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        h = (h ^ (h >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        h ^ (h >> 31)
    }
}

/// The triangles of a polygon of `n` corners, as corner numbers. Small polygons are fanned
/// from their first corner, as tobj and most tools do (quads become (0 1 2) (0 2 3)). A large
/// one is cut as a zig-zag strip instead: a fan would give its first corner a valence of `n`,
/// and the simplifier, which revisits every face around a vertex it collapses, would take
/// quadratic time on it.
fn polygon_triangles(n: usize) -> Vec<[usize; 3]> {
    const LARGEST_FAN: usize = 32;
    if n <= LARGEST_FAN {
        return (1..n.saturating_sub(1)).map(|k| [0, k, k + 1]).collect();
    }
    let (mut low, mut high) = (0usize, n - 1);
    let mut triangles = Vec::with_capacity(n - 2);
    let mut from_low = true;
    while high - low > 1 {
        if from_low {
            triangles.push([low, low + 1, high]);
            low += 1;
        } else {
            triangles.push([low, high - 1, high]);
            high -= 1;
        }
        from_low = !from_low;
    }
    triangles
}

fn uv_origin(mesh: &mut Mesh, uv_ids: &mut WeldMap<[u32; 2]>) -> u32 {
    *uv_ids.entry([0, 0]).or_insert_with(|| {
        mesh.uvs.push(Vec2::ZERO);
        mesh.uvs.len() as u32 - 1
    })
}

fn load_materials(
    libraries: &[(PathBuf, usize)],
    materials: &[tobj::Material],
    options: LoadOptions,
) -> Result<Vec<Material>, MeshError> {
    let library_of = libraries
        .iter()
        .flat_map(|(path, count)| std::iter::repeat_n(path.as_path(), *count));
    materials
        .iter()
        .zip(library_of)
        .map(|(m, mtl)| {
            let dir = mtl.parent().unwrap_or(Path::new(""));
            let mut material = Material::flat(m.name.clone(), m.diffuse.unwrap_or(DEFAULT_DIFFUSE));
            if let Some(spec) = m.diffuse_texture.as_deref().filter(|t| !t.trim().is_empty() && texture_file_name(t).is_empty()) {
                return Err(MeshError::Parse {
                    path: mtl.into(),
                    line: None,
                    message: format!("material '{}': map_Kd `{}` has options and no file name", m.name, spec.trim()),
                });
            }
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

/// The file name of a texture statement: `map_Kd` may carry options before it (the MTL
/// format's texture map options, e.g. `-s 1 1 1 -bm 0.5 tex.png`), each with a known number of
/// values; what follows the options is the name, spaces included.
fn texture_file_name(spec: &str) -> &str {
    let mut rest = spec.trim();
    while rest.starts_with('-') {
        let (option, after) = split_word(rest);
        // (values always present, values that may follow when numeric)
        let (required, optional) = match option {
            "-blendu" | "-blendv" | "-bm" | "-boost" | "-cc" | "-clamp" | "-imfchan"
            | "-texres" | "-type" => (1, 0),
            "-mm" => (2, 0),
            "-o" | "-s" | "-t" => (1, 2),
            _ => (0, 0),
        };
        rest = after;
        for _ in 0..required {
            rest = split_word(rest).1;
        }
        for _ in 0..optional {
            // A number is an option's value even at the end: `-s 1 1 1` names no file (an
            // error), not a texture called `1`.
            let (value, after) = split_word(rest);
            if value.parse::<f32>().is_err() {
                break;
            }
            rest = after;
        }
    }
    rest
}

/// The first whitespace-separated word of `text` and what follows it, trimmed.
fn split_word(text: &str) -> (&str, &str) {
    match text.split_once(char::is_whitespace) {
        Some((word, rest)) => (word, rest.trim_start()),
        None => (text, ""),
    }
}

/// Decodes a texture file into 8-bit RGBA. The format is taken from the file's content, so
/// a PNG named `.jpg` still loads; an unsupported or corrupt file is an error.
pub(crate) fn load_texture(path: &Path) -> Result<Texture, String> {
    let image = crate::read_image(path, crate::MAX_TEXTURE_PIXELS)?;
    Ok(Texture {
        path: path.into(),
        image: Arc::new(image.into_rgba8()),
    })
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
                f.split('/')
                    .nth(slot)
                    .filter(|s| !s.is_empty())
                    .is_some_and(|s| match s.parse::<i64>() {
                        Ok(i) => i == 0 || i > c[slot] || -i > c[slot],
                        Err(_) => true,
                    })
            })
    };
    let (line, what) = match err {
        E::FaceVertexOutOfBounds => (
            find_line(text, |k, f| out_of_range(k, f, 0)),
            "a face refers to a vertex that does not exist".to_string(),
        ),
        E::FaceTexCoordOutOfBounds => (
            find_line(text, |k, f| out_of_range(k, f, 1)),
            "a face refers to a texture coordinate that does not exist".into(),
        ),
        E::FaceNormalOutOfBounds => (
            find_line(text, |k, f| out_of_range(k, f, 2)),
            "a face refers to a normal that does not exist".into(),
        ),
        E::PositionParseError => (
            find_line(text, |k, f| {
                k == "v" && (f.len() < 3 || f.iter().take(3).any(|x| x.parse::<f32>().is_err()))
            }),
            "bad vertex line".into(),
        ),
        E::TexcoordParseError => (
            find_line(text, |k, f| {
                k == "vt" && (f.is_empty() || f.iter().take(2).any(|x| x.parse::<f32>().is_err()))
            }),
            "bad texture coordinate line".into(),
        ),
        E::NormalParseError => (
            find_line(text, |k, f| {
                k == "vn" && (f.len() < 3 || f.iter().take(3).any(|x| x.parse::<f32>().is_err()))
            }),
            "bad normal line".into(),
        ),
        E::FaceParseError | E::InvalidPolygon => (
            find_line(text, |k, f| {
                k == "f"
                    && (f.len() < 3
                        || f.iter().any(|x| {
                            x.split('/')
                                .next()
                                .is_none_or(|i| i.parse::<i64>().is_err())
                        }))
            }),
            "bad face line".into(),
        ),
        other => (None, format!("cannot parse OBJ: {other}")),
    };
    MeshError::Parse {
        path: path.into(),
        line,
        message: what,
    }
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

/// Writes `mesh` as OBJ, with an MTL of the same stem beside it; vertex colours, when the
/// mesh has them, as `v x y z r g b` in sRGB (see [`load_obj`]).
///
/// `texture_names[i]` is what material `i`'s `map_Kd` says (a path relative to the MTL);
/// the caller writes the texture files themselves. Normals are written when asked.
pub fn write_obj(
    mesh: &Mesh,
    obj_path: &Path,
    texture_names: &[Option<String>],
    with_normals: bool,
) -> Result<(), MeshError> {
    let mtl_path = obj_path.with_extension("mtl");
    let mtl_name = mtl_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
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
        if mesh.colors.is_empty() {
            for p in &mesh.positions {
                writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
            }
        } else {
            // sRGB-encoded, as `load_obj` reads them.
            for (p, c) in mesh.positions.iter().zip(&mesh.colors) {
                let [r, g, b] = c.to_array().map(crate::linear_to_srgb);
                writeln!(w, "v {} {} {} {r} {g} {b}", p.x, p.y, p.z)?;
            }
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
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::hash::BuildHasher;

    use super::{first_equal, WeldMap};

    /// The welding map's answer, to compare [`first_equal`] with: each key's first element.
    fn first_by_map<K: std::hash::Hash + Eq>(keys: &[K]) -> Vec<u32> {
        let mut first = std::collections::HashMap::new();
        (0..keys.len() as u32)
            .map(|i| *first.entry(&keys[i as usize]).or_insert(i))
            .collect()
    }

    #[test]
    fn the_radix_sort_orders_by_the_upper_half_and_keeps_ties_in_order() {
        let mut state = 7u64;
        let entries: Vec<u64> = (0..5000u64)
            .map(|i| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                // Few distinct upper halves, so that ties are many.
                (state >> 58) << 32 | i
            })
            .collect();
        let mut expected = entries.clone();
        expected.sort_by_key(|&e| e >> 32);
        assert_eq!(super::sort_by_upper_half(entries), expected);
    }

    #[test]
    fn first_equal_finds_each_keys_first_element() {
        // Few distinct values among many elements, as a welded mesh's corners have.
        let mut state = 1u64;
        let keys: Vec<[u32; 2]> = (0..20_000)
            .map(|_| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                [(state >> 33) as u32 % 97, (state >> 50) as u32 % 89]
            })
            .collect();
        let first = first_equal(keys.len(), |i| keys[i]);
        assert_eq!(first, first_by_map(&keys));
        assert_eq!(first[..4], [0, 1, 2, 3]);
        assert!(first.iter().enumerate().any(|(i, &f)| f as usize != i));
    }

    /// Keys that all hash alike (as keys chosen against the hasher could) are still told
    /// apart by their values.
    #[test]
    fn first_equal_separates_unequal_keys_of_one_hash() {
        #[derive(PartialEq, Eq, PartialOrd, Ord)]
        struct Colliding(u32);
        impl std::hash::Hash for Colliding {
            fn hash<H: std::hash::Hasher>(&self, _: &mut H) {}
        }
        let values = [5, 3, 5, 9, 3, 3, 0, 9, 5];
        let keys: Vec<Colliding> = values.iter().map(|&v| Colliding(v)).collect();
        assert_eq!(
            first_equal(keys.len(), |i| &keys[i]),
            [0, 1, 0, 3, 1, 1, 6, 3, 0]
        );
    }

    /// A hash table picks a key's bucket by the hash's low bits, and a multiply moves bits
    /// only upwards: without a final fold, a UV key's low bits came from its u coordinate
    /// alone, and `tmqa distort --qt 8` leaves 256 of those, so a 100k-face stimulus's UVs
    /// shared a few hundred buckets (0.3 s of probing). 4,096 UVs of an 8-bit grid must fall
    /// into about as many buckets as random hashes would (4,096 (1 - 1/e) = 2,589 expected).
    #[test]
    fn quantized_uvs_spread_over_the_buckets() {
        let hasher = WeldMap::<[u32; 2]>::default().hasher().clone();
        let level = |k: u32| (k as f32 / 255.0).to_bits();
        let buckets: std::collections::HashSet<u64> = (0..4096u32)
            .map(|k| hasher.hash_one([level(k % 64 * 4), level(k / 64 * 4)]) & 0xfff)
            .collect();
        assert!(
            buckets.len() > 2400,
            "4,096 quantized UVs fell into {} of 4,096 buckets",
            buckets.len()
        );
    }
}
