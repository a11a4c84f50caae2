//! The offscreen wgpu renderer behind the synthetic Xtion: meshes uploaded once, one draw per
//! visible item with its pose and look in a storage buffer, four targets read back per frame.
//! Setting up is split by what is set up: the GPU (`device.rs`), the pipelines, described once
//! (`pipelines.rs`), the meshes (`meshes.rs`) and the targets of an image size (`targets.rs`).

mod device;
mod meshes;
mod pipelines;
mod scene;
mod targets;

pub use crate::error::RenderError;
pub use scene::{Frame, Item, View};

use crate::objects::Mesh;
use meshes::Meshes;
use pipelines::Pipelines;
use scene::{CAMERA_BYTES, ITEM_BYTES, bytes_of_f32};
use std::fmt;
use targets::Targets;

pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipelines: Pipelines,
    camera: wgpu::Buffer,
    items: wgpu::Buffer,
    items_capacity: usize,
    meshes: Meshes,
    targets: Option<Targets>,
    pub adapter_name: String,
}

impl fmt::Debug for Renderer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Renderer")
            .field("adapter", &self.adapter_name)
            .field("meshes", &self.meshes.ranges.len())
            .finish_non_exhaustive()
    }
}

fn items_buffer(device: &wgpu::Device, capacity: usize) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("items"),
        size: (capacity * ITEM_BYTES) as u64,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

impl Renderer {
    /// A renderer for `meshes` (drawn by index in [`Item::mesh`]).
    pub fn new(meshes: &[Mesh]) -> Result<Renderer, RenderError> {
        let gpu = device::open()?;
        let pipelines = pipelines::build(&gpu.device);
        let meshes = meshes::upload(&gpu.device, &gpu.queue, meshes);
        let camera = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("camera"),
            size: CAMERA_BYTES as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let items_capacity = 64;
        Ok(Renderer {
            items: items_buffer(&gpu.device, items_capacity),
            items_capacity,
            device: gpu.device,
            queue: gpu.queue,
            pipelines,
            camera,
            meshes,
            targets: None,
            adapter_name: gpu.adapter_name,
        })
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
        self.queue.write_buffer(&self.camera, 0, &view.uniform());
        let drawn: Vec<&Item> = items
            .iter()
            .filter(|i| i.mesh < self.meshes.ranges.len())
            .collect();
        if drawn.len() > self.items_capacity {
            self.items_capacity = drawn.len().next_power_of_two();
            self.items = items_buffer(&self.device, self.items_capacity);
        }
        let mut data: Vec<f32> = Vec::with_capacity(drawn.len() * ITEM_BYTES / 4);
        for item in &drawn {
            item.write_record(&mut data);
        }
        if !data.is_empty() {
            self.queue
                .write_buffer(&self.items, 0, &bytes_of_f32(&data));
        }
        let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("xtion bindings"),
            layout: &self.pipelines.layout,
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
        if self
            .targets
            .as_ref()
            .is_none_or(|t| t.width != width || t.height != height)
        {
            self.targets = Some(Targets::new(&self.device, width, height));
        }
        let Some(t) = self.targets.as_ref() else {
            unreachable!("made above");
        };
        let views = t
            .planes()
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
                &self.pipelines.depth_only
            } else {
                &self.pipelines.camera
            });
            pass.set_bind_group(0, &bind_group, &[]);
            pass.set_vertex_buffer(0, self.meshes.vertices.slice(..));
            pass.set_index_buffer(self.meshes.indices.slice(..), wgpu::IndexFormat::Uint32);
            for (k, item) in drawn.iter().enumerate() {
                let mesh = &self.meshes.ranges[item.mesh];
                if mesh.index_count == 0 {
                    continue;
                }
                let range = mesh.first_index..mesh.first_index + mesh.index_count;
                pass.draw_indexed(range, mesh.base_vertex, k as u32..k as u32 + 1);
            }
        }
        let row = Targets::row_bytes(width);
        let plane = Targets::plane_bytes(width, height);
        for (k, tex) in t.planes().iter().enumerate() {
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
