//! The offscreen wgpu renderer behind the synthetic Xtion: meshes uploaded once, one draw per
//! visible item with its pose and look in a storage buffer, four targets read back per frame.

use crate::objects::Mesh;
use std::fmt;

/// A view of the scene: world to camera (optical frame), intrinsics and image size, light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// Column-major 4x4, world to camera.
    pub camera_from_world: [[f32; 4]; 4],
    pub fx: f32,
    pub fy: f32,
    pub cx: f32,
    pub cy: f32,
    pub width: u32,
    pub height: u32,
    pub near_m: f32,
    pub far_m: f32,
    /// Towards the light, world frame, and its intensity.
    pub light_direction: [f32; 3],
    pub light_intensity: f32,
    pub light_colour: [f32; 3],
    pub ambient: f32,
}

/// One thing to draw: a mesh, its pose and its look.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Item {
    pub mesh: usize,
    /// Column-major 4x4, model to world.
    pub world_from_model: [[f32; 4]; 4],
    pub colour: [f32; 3],
    pub accent: [f32; 3],
    /// 0 plain, 1 band, 2 stripes, 3 checker, 4 speckle, 5 seams.
    pub pattern: u32,
    pub pattern_scale_m: f32,
    /// Height of the shape's centre over its footprint: where a band sits and seams cross.
    pub band_centre_m: f32,
    /// Specular strength in [0, 1].
    pub gloss: f32,
    /// How the flat ends look: 0 like the body, 1 a drink can's, 2 a food can's.
    pub lid: u32,
    pub lid_colour: [f32; 3],
    /// Radius of the lidded ends, metres.
    pub lid_radius_m: f32,
    pub stem_colour: [f32; 3],
    /// Radius of a stem at the top of the vertical axis; 0: none.
    pub stem_radius_m: f32,
    pub cap_colour: [f32; 3],
    /// Height over the footprint where a bottle's cap begins; 0: no cap.
    pub cap_from_m: f32,
    /// Written to the id image (0: background).
    pub id: u32,
}

impl Item {
    /// One colour all over: no pattern, highlight, lid, stem or cap.
    pub fn plain(mesh: usize, world_from_model: [[f32; 4]; 4], colour: [f32; 3], id: u32) -> Item {
        Item {
            mesh,
            world_from_model,
            colour,
            accent: colour,
            pattern: 0,
            pattern_scale_m: 1.0,
            band_centre_m: 0.0,
            gloss: 0.0,
            lid: 0,
            lid_colour: [0.0; 3],
            lid_radius_m: 0.0,
            stem_colour: [0.0; 3],
            stem_radius_m: 0.0,
            cap_colour: [0.0; 3],
            cap_from_m: 0.0,
            id,
        }
    }
}

/// What one frame gives back, row-major, `width * height` each.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
    /// Metric z along the optical axis; 0 where nothing was drawn.
    pub depth_m: Vec<f32>,
    pub ids: Vec<u32>,
    /// |cos| of the angle between the surface normal and the viewing ray.
    pub cos_view: Vec<f32>,
}

#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(
        "no GPU adapter ({0}): install a Vulkan driver; without a GPU, Mesa's software driver \
         (Debian: apt-get install mesa-vulkan-drivers)"
    )]
    NoAdapter(String),
    #[error("GPU device: {0}")]
    Device(String),
    #[error("reading the frame back: {0}")]
    Readback(String),
}

struct Targets {
    width: u32,
    height: u32,
    colour: wgpu::Texture,
    depth_m: wgpu::Texture,
    ids: wgpu::Texture,
    cos_view: wgpu::Texture,
    zbuffer: wgpu::Texture,
    readback: wgpu::Buffer,
}

struct GpuMesh {
    first_index: u32,
    index_count: u32,
    base_vertex: i32,
}

pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipeline: wgpu::RenderPipeline,
    /// Depth only, no fragment stage: the projector's view for shadows.
    depth_pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    camera: wgpu::Buffer,
    items: wgpu::Buffer,
    items_capacity: usize,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    meshes: Vec<GpuMesh>,
    targets: Option<Targets>,
    pub adapter_name: String,
}

impl fmt::Debug for Renderer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Renderer")
            .field("adapter", &self.adapter_name)
            .field("meshes", &self.meshes.len())
            .finish_non_exhaustive()
    }
}

const COLOUR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_M: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
const IDS: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
const ZBUFFER: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Every mesh is closed and wound counter-clockwise seen from outside, and the projection keeps
/// the camera frame's handedness (y down in the image is y up in clip space, seen from behind),
/// so outside faces stay counter-clockwise. Culling the inside halves what the rasteriser shades.
const PRIMITIVE: wgpu::PrimitiveState = wgpu::PrimitiveState {
    topology: wgpu::PrimitiveTopology::TriangleList,
    strip_index_format: None,
    front_face: wgpu::FrontFace::Ccw,
    cull_mode: Some(wgpu::Face::Back),
    unclipped_depth: false,
    polygon_mode: wgpu::PolygonMode::Fill,
    conservative: false,
};
/// Size of one item in the storage buffer: a 4x4 matrix and six vec4.
const ITEM_BYTES: usize = 16 * 4 + 6 * 16;
const CAMERA_BYTES: usize = 16 * 4 + 4 * 16;

fn bytes_of_f32(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

impl Renderer {
    /// A renderer for `meshes` (drawn by index in [`Item::mesh`]).
    pub fn new(meshes: &[Mesh]) -> Result<Renderer, RenderError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends: wgpu::Backends::VULKAN,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            ..Default::default()
        }))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let adapter_name = adapter.get_info().name;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("xtion"),
            required_limits: wgpu::Limits::downlevel_defaults(),
            ..Default::default()
        }))
        .map_err(|e| RenderError::Device(e.to_string()))?;

        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("xtion shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("xtion bindings"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: true },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("xtion layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let vertex_layout = wgpu::VertexBufferLayout {
            array_stride: 8 * 4,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2],
        };
        let target = |format| {
            Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })
        };
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("xtion pipeline"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(vertex_layout.clone())],
            },
            primitive: PRIMITIVE,
            depth_stencil: Some(wgpu::DepthStencilState {
                format: ZBUFFER,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[
                    target(COLOUR),
                    target(DEPTH_M),
                    target(IDS),
                    target(DEPTH_M),
                ],
            }),
            multiview_mask: None,
            cache: None,
        });

        let depth_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("xtion depth pipeline"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(vertex_layout.clone())],
            },
            primitive: PRIMITIVE,
            depth_stencil: Some(wgpu::DepthStencilState {
                format: ZBUFFER,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: None,
            multiview_mask: None,
            cache: None,
        });

        let mut vertex_data: Vec<f32> = Vec::new();
        let mut index_data: Vec<u32> = Vec::new();
        let mut gpu_meshes = Vec::with_capacity(meshes.len());
        for mesh in meshes {
            let base_vertex = (vertex_data.len() / 8) as i32;
            for ((p, n), uv) in mesh.positions.iter().zip(&mesh.normals).zip(&mesh.uvs) {
                vertex_data.extend_from_slice(p);
                vertex_data.extend_from_slice(n);
                vertex_data.extend_from_slice(uv);
            }
            let first_index = index_data.len() as u32;
            index_data.extend(mesh.triangles.iter().flatten());
            gpu_meshes.push(GpuMesh {
                first_index,
                index_count: (mesh.triangles.len() * 3) as u32,
                base_vertex,
            });
        }
        let upload = |label, bytes: &[u8], usage| {
            let buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: (bytes.len().max(16) as u64).next_multiple_of(4),
                usage: usage | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            queue.write_buffer(&buffer, 0, bytes);
            buffer
        };
        let index_bytes: Vec<u8> = index_data.iter().flat_map(|i| i.to_le_bytes()).collect();
        let vertices = upload(
            "vertices",
            &bytes_of_f32(&vertex_data),
            wgpu::BufferUsages::VERTEX,
        );
        let indices = upload("indices", &index_bytes, wgpu::BufferUsages::INDEX);
        let camera = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("camera"),
            size: CAMERA_BYTES as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let items_capacity = 64;
        let items = Self::items_buffer(&device, items_capacity);
        Ok(Renderer {
            device,
            queue,
            pipeline,
            depth_pipeline,
            layout,
            camera,
            items,
            items_capacity,
            vertices,
            indices,
            meshes: gpu_meshes,
            targets: None,
            adapter_name,
        })
    }

    fn items_buffer(device: &wgpu::Device, capacity: usize) -> wgpu::Buffer {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("items"),
            size: (capacity * ITEM_BYTES) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    fn targets(&mut self, width: u32, height: u32) -> &Targets {
        if self
            .targets
            .as_ref()
            .is_none_or(|t| t.width != width || t.height != height)
        {
            let texture = |label, format, usage| {
                self.device.create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: wgpu::Extent3d {
                        width,
                        height,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
            };
            let out = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
            let row = u64::from(width * 4).next_multiple_of(256);
            self.targets = Some(Targets {
                width,
                height,
                colour: texture("colour", COLOUR, out),
                depth_m: texture("depth", DEPTH_M, out),
                ids: texture("ids", IDS, out),
                cos_view: texture("cos_view", DEPTH_M, out),
                zbuffer: texture("zbuffer", ZBUFFER, out),
                readback: self.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("readback"),
                    size: row * u64::from(height) * 4,
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                }),
            });
        }
        self.targets
            .as_ref()
            .unwrap_or_else(|| unreachable!("just made"))
    }

    /// Renders `items` as `view` sees them.
    pub fn render(&mut self, view: &View, items: &[Item]) -> Result<Frame, RenderError> {
        self.render_planes(view, items, false)
    }

    /// Renders and reads back the depth image only (the other planes come back empty).
    pub fn render_depth(&mut self, view: &View, items: &[Item]) -> Result<Frame, RenderError> {
        self.render_planes(view, items, true)
    }

    fn render_planes(
        &mut self,
        view: &View,
        items: &[Item],
        depth_only: bool,
    ) -> Result<Frame, RenderError> {
        let mut camera: Vec<f32> = view.camera_from_world.iter().flatten().copied().collect();
        camera.extend([view.fx, view.fy, view.cx, view.cy]);
        camera.extend([
            view.width as f32,
            view.height as f32,
            view.near_m,
            view.far_m,
        ]);
        camera.extend(view.light_direction);
        camera.push(view.light_intensity);
        camera.extend(view.light_colour);
        camera.push(view.ambient);
        self.queue
            .write_buffer(&self.camera, 0, &bytes_of_f32(&camera));
        let drawn: Vec<&Item> = items
            .iter()
            .filter(|i| i.mesh < self.meshes.len())
            .collect();
        if drawn.len() > self.items_capacity {
            self.items_capacity = drawn.len().next_power_of_two();
            self.items = Self::items_buffer(&self.device, self.items_capacity);
        }
        let mut data: Vec<f32> = Vec::with_capacity(drawn.len() * ITEM_BYTES / 4);
        for item in &drawn {
            data.extend(item.world_from_model.iter().flatten());
            data.extend(item.colour);
            data.push(item.gloss);
            data.extend(item.accent);
            data.push(item.pattern as f32);
            data.extend([
                item.pattern_scale_m,
                item.band_centre_m,
                item.id as f32,
                item.lid_radius_m,
            ]);
            data.extend(item.lid_colour);
            data.push(item.lid as f32);
            data.extend(item.stem_colour);
            data.push(item.stem_radius_m);
            data.extend(item.cap_colour);
            data.push(item.cap_from_m);
        }
        if !data.is_empty() {
            self.queue
                .write_buffer(&self.items, 0, &bytes_of_f32(&data));
        }
        let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("xtion bindings"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.camera.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: self.items.as_entire_binding(),
                },
            ],
        });
        let (width, height) = (view.width, view.height);
        self.targets(width, height);
        let t = self
            .targets
            .as_ref()
            .unwrap_or_else(|| unreachable!("made above"));
        let views = [&t.colour, &t.depth_m, &t.ids, &t.cos_view]
            .map(|tex| tex.create_view(&wgpu::TextureViewDescriptor::default()));
        let zview = t
            .zbuffer
            .create_view(&wgpu::TextureViewDescriptor::default());
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        {
            let clear = |view| {
                Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })
            };
            let colour_attachments = [
                clear(&views[0]),
                clear(&views[1]),
                clear(&views[2]),
                clear(&views[3]),
            ];
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("xtion"),
                color_attachments: if depth_only { &[] } else { &colour_attachments },
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &zview,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: if depth_only {
                            wgpu::StoreOp::Store
                        } else {
                            wgpu::StoreOp::Discard
                        },
                    }),
                    stencil_ops: None,
                }),
                ..Default::default()
            });
            pass.set_pipeline(if depth_only {
                &self.depth_pipeline
            } else {
                &self.pipeline
            });
            pass.set_bind_group(0, &bind_group, &[]);
            pass.set_vertex_buffer(0, self.vertices.slice(..));
            pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
            for (k, item) in drawn.iter().enumerate() {
                let mesh = &self.meshes[item.mesh];
                if mesh.index_count == 0 {
                    continue;
                }
                let range = mesh.first_index..mesh.first_index + mesh.index_count;
                pass.draw_indexed(range, mesh.base_vertex, k as u32..k as u32 + 1);
            }
        }
        let row = (width * 4).next_multiple_of(256);
        let plane = u64::from(row) * u64::from(height);
        let planes = [&t.colour, &t.depth_m, &t.ids, &t.cos_view];
        for (k, tex) in planes.iter().enumerate() {
            if depth_only && k != 1 {
                continue;
            }
            // Depth only: the z-buffer itself goes into the depth plane.
            let (texture, aspect) = if depth_only {
                (&t.zbuffer, wgpu::TextureAspect::DepthOnly)
            } else {
                (*tex, wgpu::TextureAspect::All)
            };
            encoder.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: &t.readback,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: plane * k as u64,
                        bytes_per_row: Some(row),
                        rows_per_image: Some(height),
                    },
                },
                wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
            );
        }
        self.queue.submit([encoder.finish()]);
        let slice = t.readback.slice(..);
        let (sender, receiver) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = sender.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        receiver
            .recv()
            .map_err(|e| RenderError::Readback(e.to_string()))?
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        let n = (width * height) as usize;
        let mut frame = Frame {
            width,
            height,
            rgb: Vec::with_capacity(if depth_only { 0 } else { n * 3 }),
            depth_m: Vec::with_capacity(n),
            ids: Vec::with_capacity(if depth_only { 0 } else { n }),
            cos_view: Vec::with_capacity(if depth_only { 0 } else { n }),
        };
        {
            let mapped = slice
                .get_mapped_range()
                .map_err(|e| RenderError::Readback(e.to_string()))?;
            let rows = |plane_index: u64| {
                let start = (plane * plane_index) as usize;
                let used = (width * 4) as usize;
                (0..height as usize)
                    .map(move |y| start + y * row as usize..start + y * row as usize + used)
            };
            let word = |c: &[u8]| [c[0], c[1], c[2], c[3]];
            let (near, far) = (view.near_m, view.far_m);
            for r in rows(1) {
                let values = mapped[r]
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes(word(c)));
                if depth_only {
                    // The z-buffer holds far (Z - near) / (Z (far - near)); 1 is the clear.
                    frame.depth_m.extend(values.map(|d| {
                        if d >= 1.0 {
                            0.0
                        } else {
                            far * near / (far - d * (far - near))
                        }
                    }));
                } else {
                    frame.depth_m.extend(values);
                }
            }
            if !depth_only {
                for r in rows(0) {
                    for c in mapped[r].chunks_exact(4) {
                        frame.rgb.extend_from_slice(&c[..3]);
                    }
                }
                for r in rows(2) {
                    frame.ids.extend(
                        mapped[r]
                            .chunks_exact(4)
                            .map(|c| u32::from_le_bytes(word(c))),
                    );
                }
                for r in rows(3) {
                    frame.cos_view.extend(
                        mapped[r]
                            .chunks_exact(4)
                            .map(|c| f32::from_le_bytes(word(c))),
                    );
                }
            }
        }
        t.readback.unmap();
        Ok(frame)
    }
}
