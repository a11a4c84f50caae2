//! The offscreen targets of one image size: four colour planes, the z-buffer, and the buffer
//! the planes are copied into to be read back, one plane after the other.

use super::pipelines::{COLOUR, DEPTH_M, IDS, ZBUFFER};

pub(super) struct Targets {
    pub width: u32,
    pub height: u32,
    pub colour: wgpu::Texture,
    pub depth_m: wgpu::Texture,
    pub ids: wgpu::Texture,
    pub cos_view: wgpu::Texture,
    pub zbuffer: wgpu::Texture,
    pub readback: wgpu::Buffer,
}

impl Targets {
    pub fn new(device: &wgpu::Device, width: u32, height: u32) -> Targets {
        let texture = |label, format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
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
        Targets {
            width,
            height,
            colour: texture("colour", COLOUR, out),
            depth_m: texture("depth", DEPTH_M, out),
            ids: texture("ids", IDS, out),
            cos_view: texture("cos_view", DEPTH_M, out),
            zbuffer: texture("zbuffer", ZBUFFER, out),
            readback: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("readback"),
                size: Self::plane_bytes(width, height) * 4,
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            }),
        }
    }

    /// A row of 4-byte texels padded to the 256 bytes a copy's rows must be aligned to.
    pub fn row_bytes(width: u32) -> u32 {
        (width * 4).next_multiple_of(256)
    }

    pub fn plane_bytes(width: u32, height: u32) -> u64 {
        u64::from(Self::row_bytes(width)) * u64::from(height)
    }

    /// The colour planes in readback order: colour, depth, ids, viewing angle.
    pub fn planes(&self) -> [&wgpu::Texture; 4] {
        [&self.colour, &self.depth_m, &self.ids, &self.cos_view]
    }
}
