use std::sync::{Mutex, OnceLock};

use bytemuck::{Pod, Zeroable};
use image::{GrayImage, RgbImage, RgbaImage};
use serde::Serialize;

use crate::conditions::srgb_to_linear;
use crate::gpu_mesh::{texture_view, Vertex};
use crate::{Camera, Conditions, GpuMesh, Light, Lighting, Mode, RenderError, Surface, CONDITIONS};

const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Which device renders, for the JSON sidecar and error reports.
#[derive(Clone, Debug, Serialize)]
pub struct AdapterInfo {
    pub name: String,
    pub backend: String,
    pub driver: String,
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct FrameUniform {
    clip_from_object: [[f32; 4]; 4],
    view_from_object: [[f32; 4]; 4],
    light_direction: [f32; 4],
    params: [f32; 4],
    spot_position: [f32; 4],
    spot_axis: [f32; 4],
    surface: [f32; 4],
}

/// Render targets of one size and the frame's uniform, kept between frames so that
/// steady-state rendering allocates nothing.
struct Targets {
    width: u32,
    height: u32,
    color: wgpu::TextureView,
    resolve: wgpu::Texture,
    resolve_view: wgpu::TextureView,
    depth: wgpu::TextureView,
    readback: wgpu::Buffer,
    padded_row: u32,
    frame_buffer: wgpu::Buffer,
    frame_group: wgpu::BindGroup,
}

/// An open headless device with the shading pipeline, rendering under the canonical conditions
/// unless [`Renderer::with_lighting`] sets others. Create one per process and reuse it:
/// opening the device and compiling the pipeline is most of the first frame's cost.
pub struct Renderer {
    pub(crate) device: wgpu::Device,
    pub(crate) queue: wgpu::Queue,
    pub(crate) material_layout: wgpu::BindGroupLayout,
    pub(crate) sampler: wgpu::Sampler,
    pub(crate) white_texture: wgpu::TextureView,
    frame_layout: wgpu::BindGroupLayout,
    shader: wgpu::ShaderModule,
    pipeline_layout: wgpu::PipelineLayout,
    /// For meshes without and with vertex colours, each made at its first frame under the
    /// renderer's lighting (most processes never draw a coloured mesh).
    pipelines: [OnceLock<wgpu::RenderPipeline>; 2],
    sample_count: u32,
    targets: Mutex<Option<Targets>>,
    info: AdapterInfo,
    lighting: Lighting,
}

impl Renderer {
    /// Opens Vulkan (Lavapipe on a CPU-only machine) or, when no Vulkan adapter exists, GL,
    /// with the default [`Conditions::msaa_samples`](crate::Conditions::msaa_samples).
    pub fn new() -> Result<Self, RenderError> {
        Self::with_samples(CONDITIONS.msaa_samples)
    }

    /// Like [`Renderer::new`] with `samples` MSAA samples per pixel (1 or 4). One sample is
    /// about three times faster on Lavapipe, whose cost is dominated by rasterising samples,
    /// at the price of aliased silhouettes and texture edges.
    pub fn with_samples(samples: u32) -> Result<Self, RenderError> {
        if samples != 1 && samples != 4 {
            return Err(RenderError::Request(format!(
                "{samples} MSAA samples: use 1 or 4"
            )));
        }
        // Lavapipe frees and allocates tens of megabytes in every frame.
        tmqa_io::keep_freed_memory();
        let (adapter, _instance) = [wgpu::Backends::VULKAN, wgpu::Backends::GL]
            .into_iter()
            .find_map(|backends| {
                let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
                    backends,
                    flags: wgpu::InstanceFlags::empty(),
                    ..wgpu::InstanceDescriptor::new_without_display_handle()
                });
                let options = wgpu::RequestAdapterOptions {
                    power_preference: wgpu::PowerPreference::HighPerformance,
                    force_fallback_adapter: false,
                    compatible_surface: None,
                    apply_limit_buckets: false,
                };
                pollster::block_on(instance.request_adapter(&options))
                    .ok()
                    .map(|a| (a, instance))
            })
            .ok_or_else(|| RenderError::NoAdapter {
                tried: "Vulkan, GL".into(),
            })?;
        let adapter_info = adapter.get_info();
        let info = AdapterInfo {
            name: adapter_info.name.clone(),
            backend: format!("{:?}", adapter_info.backend),
            driver: format!("{} {}", adapter_info.driver, adapter_info.driver_info)
                .trim()
                .to_string(),
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("tmqa"),
            required_features: wgpu::Features::empty(),
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        }))
        .map_err(|e| RenderError::Device(format!("{} ({}): {e}", info.name, info.backend)))?;

        let msaa_ok = adapter
            .get_texture_format_features(COLOR_FORMAT)
            .flags
            .sample_count_supported(samples);
        let sample_count = if msaa_ok { samples } else { 1 };

        let uniform_entry = |binding, visibility| wgpu::BindGroupLayoutEntry {
            binding,
            visibility,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("tmqa frame"),
            entries: &[uniform_entry(0, wgpu::ShaderStages::VERTEX_FRAGMENT)],
        });
        let material_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("tmqa material"),
            entries: &[
                uniform_entry(0, wgpu::ShaderStages::FRAGMENT),
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("tmqa shading"),
            source: wgpu::ShaderSource::Wgsl(
                (Mode::wgsl_constants() + include_str!("shader.wgsl")).into(),
            ),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("tmqa"),
            bind_group_layouts: &[Some(&frame_layout), Some(&material_layout)],
            immediate_size: 0,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("tmqa trilinear repeat"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            address_mode_w: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        let white_texture = texture_view(
            &device,
            &queue,
            &image::RgbaImage::from_pixel(1, 1, image::Rgba([255; 4])),
        );
        Ok(Renderer {
            device,
            queue,
            material_layout,
            sampler,
            white_texture,
            frame_layout,
            shader,
            pipeline_layout,
            pipelines: Default::default(),
            sample_count,
            targets: Mutex::new(None),
            info,
            lighting: Lighting::CANONICAL,
        })
    }

    pub fn adapter_info(&self) -> &AdapterInfo {
        &self.info
    }

    /// This renderer with another light or material (paper section 5.5's robustness test);
    /// a parameter out of range is a [`RenderError::Request`] naming it.
    pub fn with_lighting(mut self, lighting: Lighting) -> Result<Self, RenderError> {
        lighting.validate().map_err(RenderError::Request)?;
        self.lighting = lighting;
        self.pipelines = Default::default();
        Ok(self)
    }

    pub fn lighting(&self) -> Lighting {
        self.lighting
    }

    /// The conditions this renderer applies: [`CONDITIONS`] with its actual sample count, the
    /// direction towards its light (at the reference's centre, for a spot) and the light's
    /// diffuse factor (diffuse x intensity); under [`Lighting::CANONICAL`] exactly
    /// [`CONDITIONS`]' values.
    pub fn conditions(&self) -> Conditions {
        Conditions {
            msaa_samples: self.sample_count,
            light_direction_view: self.lighting.direction_view(Camera::orbit_distance()),
            diffuse: CONDITIONS.diffuse * self.lighting.intensity,
            ..CONDITIONS
        }
    }

    /// Renders `mesh` seen by `camera` into an 8-bit sRGB image of `width` x `height`.
    pub fn render(
        &self,
        mesh: &GpuMesh,
        camera: &Camera,
        mode: Mode,
        width: u32,
        height: u32,
    ) -> Result<RgbImage, RenderError> {
        let rgba = self.render_rgba(mesh, camera, mode, width, height)?;
        Ok(match mode {
            Mode::Mask => {
                let mask = object_mask(&rgba);
                let rgb = mask.as_raw().iter().flat_map(|&m| [m; 3]).collect();
                RgbImage::from_raw(width, height, rgb).expect("3 bytes a pixel")
            }
            _ => drop_alpha(&rgba),
        })
    }

    /// The [`Mode::Full`] render and the object mask (255 object, 0 background; what
    /// [`Mode::Mask`] renders, in one channel) from one pass: the mask is the resolved
    /// coverage that the alpha channel carries.
    pub fn render_with_mask(
        &self,
        mesh: &GpuMesh,
        camera: &Camera,
        width: u32,
        height: u32,
    ) -> Result<(RgbImage, GrayImage), RenderError> {
        let rgba = self.render_rgba(mesh, camera, Mode::Full, width, height)?;
        Ok((drop_alpha(&rgba), object_mask(&rgba)))
    }

    /// Draws a small textured square at `width` x `height` and discards it, so that the
    /// pipeline and Lavapipe's rasteriser code for it are compiled, and the render targets
    /// made, before the first real frame: a one-pair score does this while its meshes load.
    /// The frames after it are the same bytes as without it.
    pub fn warm_up(&self, width: u32, height: u32) -> Result<(), RenderError> {
        use tmqa_mesh::procedural::{checker, quad, texture};
        // A power-of-two texture with a mip chain, as most models have: llvmpipe compiles a
        // rasteriser variant per kind of texture, and a 1 x 1 one would get a variant of its own.
        let material = tmqa_mesh::Material {
            name: "warm-up".into(),
            diffuse: [1.0; 3],
            texture: Some(texture("warm-up", checker(4, 2))),
        };
        let square = quad(1.0, 1, material);
        let gpu = self.upload(&square)?;
        let camera = Camera::from_reference(&square, crate::View::MAIN);
        self.render_rgba(&gpu, &camera, Mode::Full, width, height)
            .map(drop)
    }

    /// The resolved render, with the fraction of each pixel's samples that the object covers
    /// in alpha (the background clears to alpha 0, every fragment writes 1).
    fn render_rgba(
        &self,
        mesh: &GpuMesh,
        camera: &Camera,
        mode: Mode,
        width: u32,
        height: u32,
    ) -> Result<RgbaImage, RenderError> {
        let max = tmqa_conditions::viewing::MAX_RENDER_SIDE;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(RenderError::Request(format!(
                "image size {width}x{height} is outside 1..{max}"
            )));
        }
        let mut guard = self
            .targets
            .lock()
            .map_err(|_| RenderError::Render("render targets poisoned".into()))?;
        if !guard
            .as_ref()
            .is_some_and(|t| t.width == width && t.height == height)
        {
            *guard = Some(self.create_targets(width, height));
        }
        let targets = guard.as_ref().expect("targets were just created");

        let view_from_object = camera.view_from_scaled_object(mesh.position_exponent);
        let clip_from_object =
            camera.clip_from_view(width as f32 / height as f32) * view_from_object;
        let lighting = self.lighting.shader(camera.distance);
        let frame = FrameUniform {
            clip_from_object: clip_from_object.to_cols_array_2d(),
            view_from_object: view_from_object.to_cols_array_2d(),
            light_direction: lighting.light,
            params: [
                CONDITIONS.ambient,
                lighting.diffuse,
                mode.shader_id(),
                lighting.surface_model,
            ],
            spot_position: lighting.spot_position,
            spot_axis: lighting.spot_axis,
            surface: lighting.surface,
        };
        self.queue
            .write_buffer(&targets.frame_buffer, 0, bytemuck::bytes_of(&frame));

        let background = if mode == Mode::Mask {
            wgpu::Color::TRANSPARENT
        } else {
            let [r, g, b] = CONDITIONS.background_srgb.map(|c| srgb_to_linear(c) as f64);
            wgpu::Color { r, g, b, a: 0.0 }
        };
        let (view, resolve_target) = if self.sample_count > 1 {
            (&targets.color, Some(&targets.resolve_view))
        } else {
            (&targets.resolve_view, None)
        };
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("tmqa"),
            });
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("tmqa"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(background),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &targets.depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            let coloured = mesh.colour_buffer.is_some();
            pass.set_pipeline(self.pipelines[coloured as usize].get_or_init(|| {
                shading_pipeline(
                    &self.device,
                    &self.pipeline_layout,
                    &self.shader,
                    self.sample_count,
                    self.lighting,
                    coloured,
                )
            }));
            if let Some(colours) = &mesh.colour_buffer {
                pass.set_vertex_buffer(1, colours.slice(..));
            }
            pass.set_bind_group(0, &targets.frame_group, &[]);
            pass.set_vertex_buffer(0, mesh.vertex_buffer.slice(..));
            pass.set_index_buffer(mesh.index_buffer.slice(..), wgpu::IndexFormat::Uint32);
            for draw in &mesh.draws {
                pass.set_bind_group(1, &draw.bind_group, &[]);
                pass.draw_indexed(draw.indices.clone(), 0, 0..1);
            }
        }
        encoder.copy_texture_to_buffer(
            targets.resolve.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &targets.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(targets.padded_row),
                    rows_per_image: Some(height),
                },
            },
            wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
        );
        self.queue.submit([encoder.finish()]);

        let slice = targets.readback.slice(..);
        let (sender, receiver) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = sender.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Render(e.to_string()))?;
        receiver
            .recv()
            .map_err(|e| RenderError::Render(e.to_string()))?
            .map_err(|e| RenderError::Render(e.to_string()))?;
        let mut image = RgbaImage::new(width, height);
        {
            let data = slice
                .get_mapped_range()
                .map_err(|e| RenderError::Render(e.to_string()))?;
            for (y, row) in image.chunks_exact_mut(width as usize * 4).enumerate() {
                row.copy_from_slice(&data[y * targets.padded_row as usize..][..width as usize * 4]);
            }
        }
        targets.readback.unmap();
        Ok(image)
    }

    fn create_targets(&self, width: u32, height: u32) -> Targets {
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let texture = |label, format, sample_count, usage| {
            self.device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size,
                mip_level_count: 1,
                sample_count,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let attachment = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let color = texture("tmqa color", COLOR_FORMAT, self.sample_count, attachment)
            .create_view(&Default::default());
        let resolve = texture(
            "tmqa resolve",
            COLOR_FORMAT,
            1,
            attachment | wgpu::TextureUsages::COPY_SRC,
        );
        let resolve_view = resolve.create_view(&Default::default());
        let depth = texture("tmqa depth", DEPTH_FORMAT, self.sample_count, attachment)
            .create_view(&Default::default());
        let padded_row = (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("tmqa readback"),
            size: padded_row as u64 * height as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("tmqa frame"),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("tmqa frame"),
            layout: &self.frame_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: frame_buffer.as_entire_binding(),
            }],
        });
        Targets {
            width,
            height,
            color,
            resolve,
            resolve_view,
            depth,
            readback,
            padded_row,
            frame_buffer,
            frame_group,
        }
    }
}

/// The shading pipeline under `lighting` for meshes with vertex colours (`coloured`) or
/// without: the same shader, whose coloured entry points read the second vertex stream.
fn shading_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    shader: &wgpu::ShaderModule,
    sample_count: u32,
    lighting: Lighting,
    coloured: bool,
) -> wgpu::RenderPipeline {
    let constants = [
        (
            "SPOT_LIGHT",
            f64::from(u8::from(matches!(lighting.light, Light::Spot(_)))),
        ),
        (
            "METALLIC_ROUGHNESS",
            f64::from(u8::from(matches!(
                lighting.surface,
                Surface::MetallicRoughness { .. }
            ))),
        ),
    ];
    let compilation_options = wgpu::PipelineCompilationOptions {
        constants: &constants,
        ..Default::default()
    };
    let vertices = wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<Vertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &Vertex::ATTRIBUTES,
    };
    let colours = wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<[f32; 3]>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &Vertex::COLOUR_ATTRIBUTES,
    };
    let (label, vs, fs, buffers) = if coloured {
        (
            "tmqa shading, vertex colours",
            "vs_coloured",
            "fs_coloured",
            &[Some(vertices), Some(colours)][..],
        )
    } else {
        ("tmqa shading", "vs_main", "fs_main", &[Some(vertices)][..])
    };
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module: shader,
            entry_point: Some(vs),
            compilation_options: compilation_options.clone(),
            buffers,
        },
        // No culling: scans are often open and inconsistently wound.
        primitive: wgpu::PrimitiveState {
            cull_mode: None,
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: wgpu::MultisampleState {
            count: sample_count,
            ..Default::default()
        },
        fragment: Some(wgpu::FragmentState {
            module: shader,
            entry_point: Some(fs),
            compilation_options,
            targets: &[Some(COLOR_FORMAT.into())],
        }),
        multiview_mask: None,
        cache: None,
    })
}

fn drop_alpha(rgba: &RgbaImage) -> RgbImage {
    let mut rgb = vec![0; rgba.as_raw().len() / 4 * 3];
    for (to, from) in rgb.chunks_exact_mut(3).zip(rgba.as_raw().chunks_exact(4)) {
        to.copy_from_slice(&from[..3]);
    }
    RgbImage::from_raw(rgba.width(), rgba.height(), rgb).expect("3 bytes a pixel")
}

/// 255 where the resolved coverage (alpha, linear even in an sRGB target) reaches
/// [`Conditions::coverage_alpha_threshold`], else 0.
fn object_mask(rgba: &RgbaImage) -> GrayImage {
    let mask = rgba
        .as_raw()
        .chunks_exact(4)
        .map(|pixel| {
            if pixel[3] >= CONDITIONS.coverage_alpha_threshold {
                255
            } else {
                0
            }
        })
        .collect();
    GrayImage::from_raw(rgba.width(), rgba.height(), mask).expect("1 byte a pixel")
}
