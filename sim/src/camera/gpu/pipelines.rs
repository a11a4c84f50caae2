//! The shader's two pipelines, described once: the camera's, writing colour, metric depth,
//! instance ids and viewing angle, and the projector's, depth only, for shadows. Both read the
//! same bindings (the view's uniform and the items' records) and the same vertices.

pub(super) const COLOUR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
pub(super) const DEPTH_M: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
pub(super) const IDS: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
pub(super) const ZBUFFER: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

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

/// Position, normal and texture coordinate: eight floats a vertex.
pub(super) const VERTEX_FLOATS: usize = 8;

pub(super) struct Pipelines {
    pub layout: wgpu::BindGroupLayout,
    /// Colour, depth, ids and viewing angle.
    pub camera: wgpu::RenderPipeline,
    /// Depth only, no fragment stage: the projector's view for shadows.
    pub depth_only: wgpu::RenderPipeline,
}

fn buffer_entry(binding: u32, ty: wgpu::BufferBindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

pub(super) fn build(device: &wgpu::Device) -> Pipelines {
    let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("xtion shader"),
        source: wgpu::ShaderSource::Wgsl(include_str!("../shader.wgsl").into()),
    });
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("xtion bindings"),
        entries: &[
            buffer_entry(0, wgpu::BufferBindingType::Uniform),
            buffer_entry(1, wgpu::BufferBindingType::Storage { read_only: true }),
        ],
    });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("xtion layout"),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let target = |format| {
        Some(wgpu::ColorTargetState {
            format,
            blend: None,
            write_mask: wgpu::ColorWrites::ALL,
        })
    };
    let camera_targets = [
        target(COLOUR),
        target(DEPTH_M),
        target(IDS),
        target(DEPTH_M),
    ];
    let pipeline = |label, targets: Option<&[Option<wgpu::ColorTargetState>]>| {
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(label),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: (VERTEX_FLOATS * 4) as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2],
                })],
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
            fragment: targets.map(|targets| wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets,
            }),
            multiview_mask: None,
            cache: None,
        })
    };
    Pipelines {
        camera: pipeline("xtion pipeline", Some(&camera_targets)),
        depth_only: pipeline("xtion depth pipeline", None),
        layout,
    }
}
