//! What the renderer is given and gives back: the view (camera pose, intrinsics, light), the
//! items to draw with their looks, and the frame's planes; and how the first two are laid out
//! in the buffers the shader reads.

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

impl View {
    /// The uniform the shader reads: the 4x4, then intrinsics, image size and clip range,
    /// light direction and intensity, light colour and ambient.
    pub(super) fn uniform(&self) -> Vec<u8> {
        let mut camera: Vec<f32> = self.camera_from_world.iter().flatten().copied().collect();
        camera.extend([self.fx, self.fy, self.cx, self.cy]);
        camera.extend([
            self.width as f32,
            self.height as f32,
            self.near_m,
            self.far_m,
        ]);
        camera.extend(self.light_direction);
        camera.push(self.light_intensity);
        camera.extend(self.light_colour);
        camera.push(self.ambient);
        bytes_of_f32(&camera)
    }
}

impl Item {
    /// The item's record in the storage buffer: its 4x4 and six vec4 of looks, as the shader
    /// declares them.
    pub(super) fn write_record(&self, data: &mut Vec<f32>) {
        data.extend(self.world_from_model.iter().flatten());
        data.extend(self.colour);
        data.push(self.gloss);
        data.extend(self.accent);
        data.push(self.pattern as f32);
        data.extend([
            self.pattern_scale_m,
            self.band_centre_m,
            self.id as f32,
            self.lid_radius_m,
        ]);
        data.extend(self.lid_colour);
        data.push(self.lid as f32);
        data.extend(self.stem_colour);
        data.push(self.stem_radius_m);
        data.extend(self.cap_colour);
        data.push(self.cap_from_m);
    }
}

/// Size of one item in the storage buffer: a 4x4 matrix and six vec4.
pub(super) const ITEM_BYTES: usize = 16 * 4 + 6 * 16;
pub(super) const CAMERA_BYTES: usize = 16 * 4 + 4 * 16;

pub(super) fn bytes_of_f32(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}
