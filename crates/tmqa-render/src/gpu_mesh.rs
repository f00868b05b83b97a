use std::collections::HashMap;
use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use tmqa_mesh::Mesh;
use wgpu::util::DeviceExt;

use crate::mipmap::levels_below;
use crate::{RenderError, Renderer};

/// What every mesh draws with: 32 bytes. Vertex colours, which few meshes have, are a second
/// stream ([`GpuMesh::colour_buffer`]), so that the others fetch and interpolate no colour.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(crate) struct Vertex {
    position: [f32; 3],
    normal: [f32; 3],
    uv: [f32; 2],
}

impl Vertex {
    pub(crate) const ATTRIBUTES: [wgpu::VertexAttribute; 3] =
        wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2];
    /// The colour stream's attribute: linear RGB, one per vertex.
    pub(crate) const COLOUR_ATTRIBUTES: [wgpu::VertexAttribute; 1] =
        wgpu::vertex_attr_array![3 => Float32x3];
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct MaterialParams {
    diffuse: [f32; 4],
    flags: [f32; 4],
}

/// A draw call: the indices of one material's triangles.
pub(crate) struct DrawRange {
    pub indices: std::ops::Range<u32>,
    pub bind_group: wgpu::BindGroup,
}

/// A mesh uploaded to the device: one vertex per distinct (position, UV) corner, so a UV seam
/// splits its vertices and nothing else does; triangles ordered by material; one bind group
/// per material.
pub struct GpuMesh {
    pub(crate) vertex_buffer: wgpu::Buffer,
    /// The linear RGB colour of each vertex, when the mesh has vertex colours.
    pub(crate) colour_buffer: Option<wgpu::Buffer>,
    pub(crate) index_buffer: wgpu::Buffer,
    pub(crate) draws: Vec<DrawRange>,
    pub triangle_count: usize,
    /// The vertices are the mesh's positions times 2^-`position_exponent`
    /// ([`Mesh::position_exponent`]; 0 for every real model).
    pub(crate) position_exponent: i32,
}

impl Renderer {
    /// Uploads `mesh`: its geometry with smooth normals (see [`crate::Conditions::normals`])
    /// and each distinct texture once, with its mip chain.
    pub fn upload(&self, mesh: &Mesh) -> Result<GpuMesh, RenderError> {
        mesh.validate().map_err(RenderError::Request)?;
        // A model at the edge of f32's range is drawn rescaled by a power of two, so that its
        // normals and its normalisation do not overflow or underflow.
        let position_exponent = mesh.position_exponent();
        let rescaled;
        let mesh = if position_exponent == 0 {
            mesh
        } else {
            rescaled = mesh.with_positions_scaled(-position_exponent);
            &rescaled
        };
        let normals = mesh.smooth_normals();
        let mut order: Vec<usize> = (0..mesh.triangles.len()).collect();
        order.sort_by_key(|&i| mesh.triangles[i].material);
        let (vertices, colours, indices) = corner_vertices(mesh, &order, &normals);
        let vertex_buffer = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("tmqa vertices"),
                contents: bytemuck::cast_slice(&vertices),
                usage: wgpu::BufferUsages::VERTEX,
            });
        let colour_buffer = (!mesh.colors.is_empty()).then(|| {
            self.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("tmqa vertex colours"),
                    contents: bytemuck::cast_slice(&colours),
                    usage: wgpu::BufferUsages::VERTEX,
                })
        });
        let index_buffer = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("tmqa indices"),
                contents: bytemuck::cast_slice(&indices),
                usage: wgpu::BufferUsages::INDEX,
            });

        // Materials often share one image (the tea set's ten parts): upload each image once.
        let mut views: HashMap<*const image::RgbaImage, wgpu::TextureView> = HashMap::new();
        let mut draws = Vec::new();
        let mut start = 0usize;
        while start < order.len() {
            let material = mesh.triangles[order[start]].material;
            let end = start
                + order[start..]
                    .iter()
                    .take_while(|&&i| mesh.triangles[i].material == material)
                    .count();
            let m = &mesh.materials[material as usize];
            let view = match &m.texture {
                Some(texture) => views
                    .entry(Arc::as_ptr(&texture.image))
                    .or_insert_with(|| {
                        texture_view(
                            &self.device,
                            &self.queue,
                            &fit_device(texture, self.device.limits().max_texture_dimension_2d),
                        )
                    })
                    .clone(),
                None => self.white_texture.clone(),
            };
            let params = MaterialParams {
                diffuse: [m.diffuse[0], m.diffuse[1], m.diffuse[2], 1.0],
                flags: [m.texture.is_some() as u32 as f32, 0.0, 0.0, 0.0],
            };
            let uniform = self
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("tmqa material"),
                    contents: bytemuck::bytes_of(&params),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
            let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("tmqa material"),
                layout: &self.material_layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: uniform.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(&view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: wgpu::BindingResource::Sampler(&self.sampler),
                    },
                ],
            });
            draws.push(DrawRange {
                indices: (start as u32 * 3)..(end as u32 * 3),
                bind_group,
            });
            start = end;
        }
        Ok(GpuMesh {
            vertex_buffer,
            colour_buffer,
            index_buffer,
            draws,
            triangle_count: mesh.triangles.len(),
            position_exponent,
        })
    }
}

/// The vertex, vertex colour (empty for a mesh without colours) and index streams of `mesh`'s
/// triangles taken in `order`. Sharing vertices between triangles (instead of three per
/// triangle) divides the vertex work by about six on a closed mesh.
fn corner_vertices(
    mesh: &Mesh,
    order: &[usize],
    normals: &[glam::Vec3],
) -> (Vec<Vertex>, Vec<[f32; 3]>, Vec<u32>) {
    // Most positions have a single UV: remember the first vertex made for each position and
    // only consult the map for the seam corners that differ from it.
    let mut first_vertex = vec![u32::MAX; mesh.positions.len()];
    let mut seam_vertices: HashMap<(u32, u32), u32> = HashMap::new();
    let mut vertices: Vec<Vertex> =
        Vec::with_capacity(mesh.positions.len() + mesh.positions.len() / 8);
    let mut colours = Vec::with_capacity(if mesh.colors.is_empty() {
        0
    } else {
        vertices.capacity()
    });
    let mut indices = Vec::with_capacity(order.len() * 3);
    let mut first_uv = vec![u32::MAX; mesh.positions.len()];
    for &i in order {
        let t = &mesh.triangles[i];
        for c in 0..3 {
            let (p, uv) = (t.position[c], t.uv[c]);
            let mut make = || {
                vertices.push(Vertex {
                    position: mesh.positions[p as usize].to_array(),
                    normal: normals[p as usize].to_array(),
                    uv: mesh.uvs[uv as usize].to_array(),
                });
                if let Some(colour) = mesh.colors.get(p as usize) {
                    colours.push(colour.to_array());
                }
                vertices.len() as u32 - 1
            };
            let index = if first_vertex[p as usize] == u32::MAX {
                let v = make();
                first_vertex[p as usize] = v;
                first_uv[p as usize] = uv;
                v
            } else if first_uv[p as usize] == uv {
                first_vertex[p as usize]
            } else {
                *seam_vertices.entry((p, uv)).or_insert_with(make)
            };
            indices.push(index);
        }
    }
    (vertices, colours, indices)
}

/// The texture as the device can hold it: one with a side over the device's limit is
/// downscaled (Lanczos, aspect kept) with a warning, since rendering it at all beats refusing
/// a valid mesh; it would be minified by the mipmaps anyway at the paper's image sizes.
fn fit_device(
    texture: &tmqa_mesh::Texture,
    max_side: u32,
) -> std::borrow::Cow<'_, image::RgbaImage> {
    let (width, height) = texture.image.dimensions();
    if width <= max_side && height <= max_side {
        return std::borrow::Cow::Borrowed(&texture.image);
    }
    let scale = f64::from(max_side) / f64::from(width.max(height));
    let fit = |side: u32| ((f64::from(side) * scale).round() as u32).clamp(1, max_side);
    let (new_width, new_height) = (fit(width), fit(height));
    eprintln!(
        "warning: {}: texture of {width} x {height} is over the graphics device's limit of {max_side}; downscaled to {new_width} x {new_height}",
        texture.path.display()
    );
    std::borrow::Cow::Owned(image::imageops::resize(
        &*texture.image,
        new_width,
        new_height,
        image::imageops::FilterType::Lanczos3,
    ))
}

/// Uploads an sRGB texture with its full mip chain.
pub(crate) fn texture_view(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    image: &image::RgbaImage,
) -> wgpu::TextureView {
    let below = levels_below(image.width(), image.height(), image.as_raw());
    let base = (image.width(), image.height(), &image.as_raw()[..]);
    let levels: Vec<(u32, u32, &[u8])> = std::iter::once(base)
        .chain(below.iter().map(|l| (l.width, l.height, &l.rgba[..])))
        .collect();
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("tmqa albedo"),
        size: wgpu::Extent3d {
            width: image.width(),
            height: image.height(),
            depth_or_array_layers: 1,
        },
        mip_level_count: levels.len() as u32,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8UnormSrgb,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (mip, &(width, height, rgba)) in levels.iter().enumerate() {
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: mip as u32,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            rgba,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(width * 4),
                rows_per_image: Some(height),
            },
            wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
        );
    }
    texture.create_view(&wgpu::TextureViewDescriptor::default())
}
