//! Every mesh uploaded once, into one vertex and one index buffer; an item draws its mesh's
//! range of indices.

use super::pipelines::VERTEX_FLOATS;
use super::scene::bytes_of_f32;
use crate::objects::Mesh;

pub(super) struct GpuMesh {
    pub first_index: u32,
    pub index_count: u32,
    pub base_vertex: i32,
}

pub(super) struct Meshes {
    pub vertices: wgpu::Buffer,
    pub indices: wgpu::Buffer,
    pub ranges: Vec<GpuMesh>,
}

pub(super) fn upload(device: &wgpu::Device, queue: &wgpu::Queue, meshes: &[Mesh]) -> Meshes {
    let mut vertex_data: Vec<f32> = Vec::new();
    let mut index_data: Vec<u32> = Vec::new();
    let mut ranges = Vec::with_capacity(meshes.len());
    for mesh in meshes {
        let base_vertex = (vertex_data.len() / VERTEX_FLOATS) as i32;
        for ((p, n), uv) in mesh.positions.iter().zip(&mesh.normals).zip(&mesh.uvs) {
            vertex_data.extend_from_slice(p);
            vertex_data.extend_from_slice(n);
            vertex_data.extend_from_slice(uv);
        }
        let first_index = index_data.len() as u32;
        index_data.extend(mesh.triangles.iter().flatten());
        ranges.push(GpuMesh {
            first_index,
            index_count: (mesh.triangles.len() * 3) as u32,
            base_vertex,
        });
    }
    let buffer = |label, bytes: &[u8], usage| {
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
    Meshes {
        vertices: buffer(
            "vertices",
            &bytes_of_f32(&vertex_data),
            wgpu::BufferUsages::VERTEX,
        ),
        indices: buffer("indices", &index_bytes, wgpu::BufferUsages::INDEX),
        ranges,
    }
}
