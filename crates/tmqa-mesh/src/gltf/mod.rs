//! glTF 2.0 input (`.gltf` with its files, or `.glb`) as asset pipelines write it:
//! Draco-compressed primitives (`KHR_draco_mesh_compression`, decoded by Google's Draco
//! through `tmqa-draco` when the crate is built with the `draco` feature), quantized
//! attributes (`KHR_mesh_quantization`), meshopt-compressed buffer views
//! (`EXT_meshopt_compression`, `KHR_meshopt_compression`), sparse accessors, WebP textures
//! (`EXT_texture_webp`), KTX2 + Basis Universal textures (`KHR_texture_basisu`), and the
//! base colour texture's UV set and `KHR_texture_transform`. An extension that would change
//! the geometry or the texture mapping and is not one of these is an error, never ignored.
//! [`draco_glb`] writes the GLB stimuli (module `write`).
//!
//! What is kept is what a stimulus needs: triangles of the default scene (or the first
//! scene) with every node's world transform applied to the positions (a mirroring one
//! reversing the winding), the UV set the base colour texture samples, transformed as its
//! `KHR_texture_transform` says and then with V
//! flipped to OBJ's convention (v' = 1 - v: glTF's origin is the image's top-left corner,
//! OBJ's its bottom-left), each material's base colour texture times its factor (baked into
//! the texture's pixels) as the diffuse albedo, and the vertex colours `COLOR_0` (RGB, see [`Mesh::colors`]). Normals are recomputed (smooth), as for distorted stimuli. Identical
//! positions and UVs are welded, as the OBJ reader does, so that seams are shared positions
//! with several UVs.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{Mat4, Vec2, Vec3};

use crate::obj::first_equal;
use crate::{LoadOptions, Material, Mesh, MeshError, MissingTexture, Texture, Triangle};

mod accessor;
mod extensions;
mod meshopt;
mod validate;
mod write;
use accessor::Views;
use extensions::UvMapping;
use validate::Layout;
pub use write::{draco_glb, DracoPrimitive, EncodedImage};

const DRACO_EXTENSION: &str = "KHR_draco_mesh_compression";

/// Loads a `.gltf` or `.glb` file; `options` says what an unreadable texture does.
pub fn load_gltf(path: &Path, options: LoadOptions) -> Result<Mesh, MeshError> {
    let mapped = tmqa_io::mapped::map(path).map_err(|e| MeshError::io(path, e))?;
    let read;
    let bytes: &[u8] = match &mapped {
        Some(mapping) => mapping,
        None => {
            read = std::fs::read(path).map_err(|e| MeshError::io(path, e))?;
            &read
        }
    };
    let parse = |message: String| MeshError::Parse {
        path: path.into(),
        line: None,
        message,
    };
    if bytes.is_empty() {
        return Err(parse("the file is empty".into()));
    }
    let is_glb = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    if is_glb && !bytes.starts_with(b"glTF") {
        return Err(parse(
            "not a binary glTF: the file does not start with the magic bytes 'glTF'".into(),
        ));
    }
    // Parsed without the crate's validation, which rejects the Draco extension it does not
    // know; `validate` runs the same rules and skips only that one.
    let gltf = ::gltf::Gltf::from_slice_without_validation(bytes)
        .map_err(|e| parse(format!("not a valid glTF file: {e}")))?;
    // Extensions first: an unsupported one can make a file that is valid with it look broken
    // without it (EXT_texture_webp's textures have no core `source`).
    for note in extensions::check_used(&gltf).map_err(parse)? {
        eprintln!("note: {}: {note}", path.display());
    }
    validate::check_document(&gltf, DRACO_EXTENSION).map_err(parse)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let buffers = load_buffers(path, dir, &gltf)?;
    let buffer_names: Vec<String> = gltf
        .buffers()
        .map(|b| match b.source() {
            ::gltf::buffer::Source::Bin => "the GLB's binary chunk".to_string(),
            ::gltf::buffer::Source::Uri(uri) => dir.join(percent_decode(uri)).display().to_string(),
        })
        .collect();
    validate::check_buffers(&gltf, &buffers, &buffer_names).map_err(parse)?;
    let views = Views {
        buffers: &buffers,
        decoded: meshopt::decode_views(&gltf, &buffers).map_err(parse)?,
    };
    let quantized = gltf
        .extensions_used()
        .any(|e| e == extensions::QUANTIZATION);
    let buffer_files: Vec<PathBuf> = gltf
        .buffers()
        .filter_map(|b| match b.source() {
            ::gltf::buffer::Source::Uri(uri) => Some(dir.join(percent_decode(uri))),
            ::gltf::buffer::Source::Bin => None,
        })
        .collect();
    let scene = gltf
        .default_scene()
        .or_else(|| gltf.scenes().next())
        .ok_or_else(|| parse("has no scene".into()))?;
    // The textures decode on a second thread while the geometry is read: a Draco primitive
    // decodes on one core.
    let (builder, mut images) = std::thread::scope(|scope| {
        let images = scope.spawn(|| decode_scene_images(path, dir, &gltf, &scene, &buffers));
        let builder = read_scene(&gltf, &scene, &views, quantized).map_err(parse);
        (builder, images.join().expect("decoding does not panic"))
    });
    let builder = builder?;
    let materials = load_materials(
        path,
        dir,
        &gltf,
        &buffers,
        &builder.materials_used,
        &mut images,
        options,
    )?;
    let mut mesh = builder.finish(materials);
    if mesh.triangles.is_empty() {
        return Err(MeshError::Empty {
            path: path.into(),
            message: "no triangles in the scene".into(),
        });
    }
    mesh.compute_smooth_normals();
    mesh.validate().map_err(parse)?;
    mesh.check_has_area().map_err(|message| MeshError::Empty {
        path: path.into(),
        message,
    })?;
    mesh.source_files = std::iter::once(path.to_path_buf())
        .chain(buffer_files)
        // Every image file the glTF names (a texture's own path may name no file: see
        // `with_factor`).
        .chain(
            gltf.images()
                .filter(|image| {
                    matches!(image.source(), ::gltf::image::Source::Uri { uri, .. } if !uri.starts_with("data:"))
                })
                .map(|image| image_path(path, dir, &image)),
        )
        .collect();
    Ok(mesh)
}

/// The bytes of every buffer: the GLB's binary chunk, or files beside the `.gltf`.
fn load_buffers(path: &Path, dir: &Path, gltf: &::gltf::Gltf) -> Result<Vec<Vec<u8>>, MeshError> {
    gltf.buffers()
        .map(|buffer| match buffer.source() {
            // A meshopt fallback buffer holds no data: every view of it is decoded from another.
            ::gltf::buffer::Source::Bin if meshopt::is_fallback(&buffer) => Ok(Vec::new()),
            ::gltf::buffer::Source::Bin => gltf.blob.clone().ok_or_else(|| MeshError::Parse {
                path: path.into(),
                line: None,
                message: "refers to a binary chunk it does not have".into(),
            }),
            ::gltf::buffer::Source::Uri(uri) => read_uri(path, dir, uri),
        })
        .collect()
}

/// Reads a file a glTF refers to (relative to the glTF, percent-escapes decoded). Only files
/// in the glTF's folder tree are read: an absolute path, another scheme or a `..` that
/// climbs out of the folder is refused, so that a file handed to tmqa cannot make it read
/// (and score as geometry) files elsewhere on the machine.
fn read_uri(path: &Path, dir: &Path, uri: &str) -> Result<Vec<u8>, MeshError> {
    let refuse = |message: String| MeshError::Parse {
        path: path.into(),
        line: None,
        message,
    };
    if uri.starts_with("data:") {
        return Err(refuse(
            "embedded data URIs are not supported; use a .glb".into(),
        ));
    }
    let relative = percent_decode(uri);
    if uri.contains("://") || Path::new(&relative).is_absolute() || climbs_out(Path::new(&relative))
    {
        return Err(refuse(format!("the uri '{uri}' points outside the glTF's folder; only files beside it or below it are read")));
    }
    let file = dir.join(relative);
    std::fs::read(&file).map_err(|e| MeshError::io(file, e))
}

/// Whether a relative path's `..` components climb above its starting folder.
fn climbs_out(relative: &Path) -> bool {
    let mut depth = 0i32;
    for component in relative.components() {
        match component {
            std::path::Component::ParentDir => depth -= 1,
            std::path::Component::Normal(_) => depth += 1,
            _ => {}
        }
        if depth < 0 {
            return true;
        }
    }
    false
}

fn percent_decode(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = bytes
            .get(i + 1..i + 3)
            .and_then(|h| std::str::from_utf8(h).ok())
            .and_then(|h| u8::from_str_radix(h, 16).ok());
        match (bytes[i], hex) {
            (b'%', Some(byte)) => {
                out.push(byte);
                i += 3;
            }
            (b, _) => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// One primitive as a triangle soup: per corner, a position (model space), a UV (read in
/// glTF's convention, then texture transform applied and V flipped to OBJ's) and a linear RGB
/// colour.
struct Corners {
    positions: Vec<[f32; 3]>,
    uvs: Option<Vec<[f32; 2]>>,
    colours: Option<Vec<[f32; 3]>>,
    /// Three indices into `positions`/`uvs` per triangle.
    triangles: Vec<[u32; 3]>,
}

fn read_primitive(
    gltf: &::gltf::Gltf,
    primitive: &::gltf::Primitive,
    views: &Views,
    mapping: &UvMapping,
    quantized: bool,
) -> Result<Corners, String> {
    if primitive.mode() != ::gltf::mesh::Mode::Triangles {
        return Err(format!(
            "primitive mode {:?} is not supported (only triangles)",
            primitive.mode()
        ));
    }
    let mut corners = match primitive.extension_value(DRACO_EXTENSION) {
        Some(draco) => read_draco_primitive(gltf, draco, views.buffers, mapping.set)?,
        None => read_accessors(primitive, views, mapping.set, quantized)?,
    };
    if let Some(uvs) = &mut corners.uvs {
        uvs.iter_mut().for_each(|uv| *uv = mapping.to_obj(*uv));
    }
    if let Some(colours) = &mut corners.colours {
        if colours.len() != corners.positions.len() {
            return Err(format!(
                "a primitive has {} COLOR_0 values for {} vertices",
                colours.len(),
                corners.positions.len()
            ));
        }
        // Draco dequantizes every component on the range of the widest one, so a decoded
        // colour can overshoot 0..1 by up to half a quantization step (1.0003 at 10 bits):
        // that much is clamped, as the OBJ writer clamps; anything farther is bad data.
        const DEQUANTIZATION_SLACK: f32 = 1.0 / 256.0;
        let near = |x: &f32| (-DEQUANTIZATION_SLACK..=1.0 + DEQUANTIZATION_SLACK).contains(x);
        if let Some((i, c)) = colours
            .iter()
            .enumerate()
            .find(|(_, c)| !c.iter().all(near))
        {
            return Err(format!(
                "COLOR_0 of vertex {i} is {c:?}; colour components must be numbers from 0 to 1"
            ));
        }
        colours
            .iter_mut()
            .for_each(|c| *c = c.map(|x| x.clamp(0.0, 1.0)));
    }
    Ok(corners)
}

/// The RGB of each element of a COLOR_0 accessor (vec3 or vec4, whose alpha is dropped: see
/// [`Mesh::colors`]).
fn read_colours(accessor: &::gltf::Accessor, views: &Views) -> Result<Vec<[f32; 3]>, String> {
    validate::check_accessor(accessor, &Layout::colour(accessor.dimensions()), false)?;
    accessor::read_f32::<3>(accessor, views)
}

fn read_accessors(
    primitive: &::gltf::Primitive,
    views: &Views,
    uv_set: u32,
    quantized: bool,
) -> Result<Corners, String> {
    let position = primitive
        .get(&::gltf::Semantic::Positions)
        .ok_or("a primitive has no POSITION attribute")?;
    validate::check_accessor(&position, &Layout::POSITION, quantized)?;
    let positions = accessor::read_f32::<3>(&position, views)?;
    let uvs = match primitive.get(&::gltf::Semantic::TexCoords(uv_set)) {
        Some(uv) => {
            validate::check_accessor(&uv, &Layout::texcoord(uv_set), quantized)?;
            Some(accessor::read_f32::<2>(&uv, views)?)
        }
        None => None,
    };
    let colours = primitive
        .get(&::gltf::Semantic::Colors(0))
        .map(|c| read_colours(&c, views))
        .transpose()?;
    let indices: Vec<u32> = match primitive.indices() {
        Some(indices) => {
            validate::check_accessor(&indices, &Layout::INDICES, quantized)?;
            accessor::read_indices(&indices, views)?
        }
        None => (0..positions.len() as u32).collect(),
    };
    if let Some(&i) = indices.iter().find(|&&i| i as usize >= positions.len()) {
        return Err(format!(
            "a primitive's index {i} refers to a vertex that does not exist (it has {})",
            positions.len()
        ));
    }
    if uvs.as_ref().is_some_and(|u| u.len() != positions.len()) {
        return Err("a primitive's texture coordinates do not match its vertices in number".into());
    }
    Ok(Corners {
        positions,
        uvs,
        colours,
        triangles: indices
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect(),
    })
}

#[cfg(feature = "draco")]
fn read_draco_primitive(
    gltf: &::gltf::Gltf,
    extension: &::gltf::json::Value,
    buffers: &[Vec<u8>],
    uv_set: u32,
) -> Result<Corners, String> {
    let view_index = extension
        .get("bufferView")
        .and_then(|v| v.as_u64())
        .ok_or("the Draco extension has no bufferView")? as usize;
    let view = gltf
        .views()
        .nth(view_index)
        .ok_or("the Draco extension's bufferView does not exist")?;
    let data = buffers
        .get(view.buffer().index())
        .and_then(|b| b.get(view.offset()..view.offset() + view.length()))
        .ok_or("the Draco bufferView lies outside its buffer")?;
    let attribute = |name: &str| {
        extension
            .get("attributes")
            .and_then(|a| a.get(name))
            .and_then(|v| v.as_u64())
            .map(|v| v as u32)
    };
    let ids = tmqa_draco::AttributeIds {
        position: attribute("POSITION"),
        uv: attribute(&format!("TEXCOORD_{uv_set}")),
        colour: attribute("COLOR_0"),
    };
    let decoded = tmqa_draco::decode(data, ids).map_err(|e| e.to_string())?;
    // Without the UV set or the colours in the extension there are none, even if the
    // stream happens to hold some.
    let uvs = if ids.uv.is_some() { decoded.uvs } else { None };
    let colours = if ids.colour.is_some() {
        decoded.colours
    } else {
        None
    };
    Ok(Corners {
        positions: decoded.positions,
        uvs,
        colours,
        triangles: decoded.faces,
    })
}

#[cfg(not(feature = "draco"))]
fn read_draco_primitive(
    _: &::gltf::Gltf,
    _: &::gltf::json::Value,
    _: &[Vec<u8>],
    _: u32,
) -> Result<Corners, String> {
    Err("the file is Draco-compressed and tmqa-mesh was built without its `draco` feature".into())
}

/// Every primitive of `scene`, read into a [`Builder`]; `Err` says what is wrong.
fn read_scene(
    gltf: &::gltf::Gltf,
    scene: &::gltf::Scene,
    views: &Views,
    quantized: bool,
) -> Result<Builder, String> {
    let mut builder = Builder::default();
    let mut stack: Vec<(::gltf::Node, Mat4)> = scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
    while let Some((node, parent)) = stack.pop() {
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if let Some(mesh) = node.mesh() {
            for primitive in mesh.primitives() {
                let mapping = extensions::base_colour_mapping(primitive.material())?;
                let corners = read_primitive(gltf, &primitive, views, &mapping, quantized)?;
                // A texture without its coordinates would be drawn as one texel's colour.
                let textured = primitive
                    .material()
                    .pbr_metallic_roughness()
                    .base_color_texture()
                    .is_some();
                if textured && corners.uvs.is_none() {
                    return Err(format!(
                        "a primitive of mesh {} has no TEXCOORD_{}, which its material's base colour texture reads",
                        mesh.index(),
                        mapping.set
                    ));
                }
                builder.add(corners, &world, primitive.material().index());
            }
        }
        stack.extend(node.children().map(|c| (c, world)));
    }
    Ok(builder)
}

/// The base colour images of the materials of `scene`'s primitives, decoded (or why not), by
/// image index; [`load_materials`] takes them from here as it would decode them.
fn decode_scene_images(
    path: &Path,
    dir: &Path,
    gltf: &::gltf::Gltf,
    scene: &::gltf::Scene,
    buffers: &[Vec<u8>],
) -> HashMap<usize, Result<Texture, String>> {
    let mut images = HashMap::new();
    let mut stack: Vec<::gltf::Node> = scene.nodes().collect();
    while let Some(node) = stack.pop() {
        for primitive in node.mesh().iter().flat_map(|mesh| mesh.primitives()) {
            let texture = primitive
                .material()
                .pbr_metallic_roughness()
                .base_color_texture();
            // An image that cannot be found is left to `load_materials`, which says why.
            if let Some(image) =
                texture.and_then(|info| extensions::texture_image(gltf, &info.texture()).ok())
            {
                images
                    .entry(image.index())
                    .or_insert_with(|| load_image(path, dir, &image, buffers));
            }
        }
        stack.extend(node.children());
    }
    images
}

/// Welds corners of all primitives into one mesh. Every position gets a colour (white, the
/// specification's default, for a primitive without COLOR_0), and a position with two colours
/// stays two positions; the colours are dropped at the end when no primitive had any.
///
/// The primitives' vertices are kept one after the other and welded at the end, each value's
/// id given in the order the vertices first hold it ([`first_equal`]).
#[derive(Default)]
struct Builder {
    /// Every vertex of the primitives added: its position (in the scene) and colour, as bits.
    vertices: Vec<([u32; 3], [u32; 3])>,
    /// Every vertex's texture coordinates, as bits ((0, 0) in a primitive without any).
    vertex_uvs: Vec<[u32; 2]>,
    /// Each triangle's vertices (indices into `vertices`) and its material.
    triangles: Vec<([u32; 3], u32)>,
    has_colours: bool,
    /// glTF material index (`None`: the default material) for each of our materials.
    materials_used: Vec<Option<usize>>,
}

impl Builder {
    fn add(&mut self, corners: Corners, world: &Mat4, material: Option<usize>) {
        let material_id = match self.materials_used.iter().position(|&m| m == material) {
            Some(i) => i,
            None => {
                self.materials_used.push(material);
                self.materials_used.len() - 1
            }
        } as u32;
        self.has_colours |= corners.colours.is_some();
        let first = self.vertices.len() as u32;
        let count = corners.positions.len();
        self.vertices
            .extend(corners.positions.iter().enumerate().map(|(i, p)| {
                let p = world.transform_point3(Vec3::from_array(*p));
                let colour = corners.colours.as_ref().map_or([1.0; 3], |c| c[i]);
                (p.to_array().map(f32::to_bits), colour.map(f32::to_bits))
            }));
        match &corners.uvs {
            Some(uvs) => self
                .vertex_uvs
                .extend(uvs.iter().map(|t| t.map(f32::to_bits))),
            None => self.vertex_uvs.extend(std::iter::repeat_n([0; 2], count)),
        }
        // A mirroring transform (negative determinant) reverses the winding: glTF 2.0
        // specification, section 3.7.2 (meshes), the determinant of a node's global transform
        // says whether its triangles are counter-clockwise (positive) or clockwise. Reordering
        // the corners keeps our convention (counter-clockwise is the outside) and so the
        // normals computed from the winding pointing out.
        let mirrored = world.determinant() < 0.0;
        self.triangles.extend(corners.triangles.iter().map(|t| {
            let t = if mirrored { [t[0], t[2], t[1]] } else { *t };
            (t.map(|i| first + i), material_id)
        }));
    }

    fn finish(self, materials: Vec<Material>) -> Mesh {
        let mut mesh = Mesh {
            materials,
            ..Mesh::default()
        };
        // Positions and texture coordinates are welded independently: one on each of two
        // threads.
        let ((position_ids, (positions, colours)), (uv_ids, uvs)) = std::thread::scope(|scope| {
            let uvs = scope.spawn(|| {
                let mut uvs = Vec::new();
                let ids = welded_ids(&self.vertex_uvs, |t| {
                    uvs.push(Vec2::from_array(t.map(f32::from_bits)));
                });
                (ids, uvs)
            });
            let (mut positions, mut colours) = (Vec::new(), Vec::new());
            let ids = welded_ids(&self.vertices, |&(p, colour)| {
                positions.push(Vec3::from_array(p.map(f32::from_bits)));
                colours.push(Vec3::from_array(colour.map(f32::from_bits)));
            });
            (
                (ids, (positions, colours)),
                uvs.join().expect("welding does not panic"),
            )
        });
        (mesh.positions, mesh.colors, mesh.uvs) = (positions, colours, uvs);
        mesh.triangles = self
            .triangles
            .iter()
            .map(|&(t, material)| {
                let position = t.map(|v| position_ids[v as usize]);
                Triangle {
                    position,
                    uv: t.map(|v| uv_ids[v as usize]),
                    normal: position,
                    material,
                }
            })
            .collect();
        if !self.has_colours {
            mesh.colors.clear();
        }
        if mesh.uvs.is_empty() {
            mesh.uvs.push(Vec2::ZERO);
        }
        mesh
    }
}

/// Each value's welded id, in the order the values first appear; `new` is called with each
/// value as it first appears.
fn welded_ids<K: std::hash::Hash + Ord>(values: &[K], mut new: impl FnMut(&K)) -> Vec<u32> {
    let first = first_equal(values.len(), |i| &values[i]);
    let mut ids = Vec::with_capacity(values.len());
    let mut count = 0;
    for (i, &f) in first.iter().enumerate() {
        // An earlier equal value has its id already.
        let id = if f as usize == i {
            new(&values[i]);
            count += 1;
            count - 1
        } else {
            ids[f as usize]
        };
        ids.push(id);
    }
    ids
}

/// Our materials, in the order of `used`: base colour factor and texture of each.
fn load_materials(
    path: &Path,
    dir: &Path,
    gltf: &::gltf::Gltf,
    buffers: &[Vec<u8>],
    used: &[Option<usize>],
    decoded: &mut HashMap<usize, Result<Texture, String>>,
    options: LoadOptions,
) -> Result<Vec<Material>, MeshError> {
    let mut images: HashMap<usize, Texture> = HashMap::new();
    used.iter()
        .map(|&index| {
            let Some(material) = index.and_then(|i| gltf.materials().nth(i)) else {
                return Ok(Material::flat("default", [1.0; 3]));
            };
            let name = material.name().map_or_else(|| format!("material{}", material.index().unwrap_or(0)), str::to_string);
            let pbr = material.pbr_metallic_roughness();
            let [r, g, b, _] = pbr.base_color_factor();
            let mut out = Material::flat(name.clone(), [r, g, b]);
            if let Some(info) = pbr.base_color_texture() {
                let image = extensions::texture_image(gltf, &info.texture()).map_err(|message| MeshError::Parse { path: path.into(), line: None, message })?;
                if let std::collections::hash_map::Entry::Vacant(slot) = images.entry(image.index()) {
                    let loaded = decoded
                        .remove(&image.index())
                        .unwrap_or_else(|| load_image(path, dir, &image, buffers));
                    match loaded {
                        Ok(texture) => {
                            slot.insert(texture);
                        }
                        Err(reason) => match options.missing_texture {
                            MissingTexture::Error => {
                                return Err(MeshError::Texture { mtl: path.into(), material: name, texture: image_path(path, dir, &image), reason })
                            }
                            MissingTexture::UseKd => eprintln!("warning: {}: texture of material '{name}' cannot be read ({reason}); using its base colour", path.display()),
                        },
                    }
                }
                out.texture = images
                    .get(&image.index())
                    .map(|texture| with_factor(texture, [r, g, b]));
            }
            Ok(out)
        })
        .collect()
}

/// `texture` times the material's base colour factor, as the glTF 2.0 specification
/// (section 3.9.2) defines the base colour; tmqa's materials take the texture alone as the
/// albedo, so a factor other than white is baked into the pixels (in linear light, each
/// channel through a table of its 256 values). The baked texture's path names no file, so
/// that the distortions start from these pixels rather than from the unmultiplied file.
fn with_factor(texture: &Texture, factor: [f32; 3]) -> Texture {
    if factor == [1.0; 3] {
        return texture.clone();
    }
    let table: [[u8; 256]; 3] = std::array::from_fn(|c| {
        std::array::from_fn(|v| {
            let linear = crate::srgb_to_linear(v as f32 / 255.0) * factor[c];
            (crate::linear_to_srgb(linear) * 255.0).round() as u8
        })
    });
    let mut image = (*texture.image).clone();
    for pixel in image.pixels_mut() {
        for c in 0..3 {
            pixel.0[c] = table[c][pixel.0[c] as usize];
        }
    }
    let mut path = texture.path.clone().into_os_string();
    path.push(format!(
        "#baseColorFactor({},{},{})",
        factor[0], factor[1], factor[2]
    ));
    Texture {
        path: path.into(),
        image: Arc::new(image),
    }
}

/// The file an image came from, or `<gltf>#image<i>` for an embedded one.
fn image_path(path: &Path, dir: &Path, image: &::gltf::Image) -> PathBuf {
    match image.source() {
        ::gltf::image::Source::Uri { uri, .. } if !uri.starts_with("data:") => {
            dir.join(percent_decode(uri))
        }
        _ => PathBuf::from(format!("{}#image{}", path.display(), image.index())),
    }
}

fn load_image(
    path: &Path,
    dir: &Path,
    image: &::gltf::Image,
    buffers: &[Vec<u8>],
) -> Result<Texture, String> {
    let bytes: Vec<u8> = match image.source() {
        ::gltf::image::Source::View { view, .. } => buffers
            .get(view.buffer().index())
            .and_then(|b| b.get(view.offset()..view.offset() + view.length()))
            .ok_or("the image's bufferView lies outside its buffer")?
            .to_vec(),
        ::gltf::image::Source::Uri { uri, .. } => {
            read_uri(path, dir, uri).map_err(|e| e.to_string())?
        }
    };
    let decoded = crate::decode_image(&bytes, crate::MAX_TEXTURE_PIXELS)?;
    Ok(Texture {
        path: image_path(path, dir, image),
        image: Arc::new(decoded.into_rgba8()),
    })
}
