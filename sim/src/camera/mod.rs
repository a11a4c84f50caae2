//! The synthetic Asus Xtion: the twin's current state rendered with wgpu into colour, metric
//! depth and instance ids from the camera pose in the scene, through the sensor's geometry and
//! noise model ([`noise`]), as an [`RgbdFrame`] that perception reads like a real one.

pub mod gpu;
pub mod noise;

use crate::fixtures::{Role, cell_boxes};
use crate::objects::{InstanceSpec, LidKind, Mesh, Pattern, Shape, mesh as shapes};
use crate::visual::robot_visuals;
use crate::world::{SharedWorld, World, lock};
use gpu::{Frame, Item, Renderer, View};
use nalgebra::{Isometry3, Matrix4, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use std::collections::BTreeMap;
use twinpick_frame::{Camera, CameraError, DepthImage, RgbImage, RgbdFrame};

pub use crate::scene::camera::{AxialModel, CameraConfig, LightConfig, NoiseConfig};
pub use gpu::RenderError;

fn columns(m: &Matrix4<f64>) -> [[f32; 4]; 4] {
    let mut out = [[0.0; 4]; 4];
    for (c, col) in out.iter_mut().enumerate() {
        for (r, v) in col.iter_mut().enumerate() {
            *v = m[(r, c)] as f32;
        }
    }
    out
}

fn pattern_code(p: Pattern) -> u32 {
    match p {
        Pattern::Plain => 0,
        Pattern::Band => 1,
        Pattern::Stripes => 2,
        Pattern::Checker => 3,
        Pattern::Speckle => 4,
        Pattern::Seams => 5,
    }
}

fn rgb(c: [f64; 3]) -> [f32; 3] {
    c.map(|v| v as f32)
}

/// How an object instance is drawn: its colours and pattern, and the traits its shape allows.
fn object_item(mesh: usize, world_from_model: [[f32; 4]; 4], spec: &InstanceSpec, id: u32) -> Item {
    let look = &spec.appearance;
    let mut item = Item {
        accent: rgb(look.accent),
        pattern: pattern_code(look.pattern),
        pattern_scale_m: look.pattern_scale_m as f32,
        band_centre_m: (spec.shape.height_m() / 2.0) as f32,
        gloss: look.gloss as f32,
        ..Item::plain(mesh, world_from_model, rgb(look.colour), id)
    };
    if let (Some(lid), Shape::Cylinder { radius_m, .. }) = (&look.lid, &spec.shape) {
        item.lid = match lid.kind {
            LidKind::PullTab => 1,
            LidKind::Ridged => 2,
        };
        item.lid_colour = rgb(lid.colour);
        item.lid_radius_m = *radius_m as f32;
    }
    if let Some(stem) = &look.stem {
        item.stem_colour = rgb(stem.colour);
        item.stem_radius_m = stem.radius_m as f32;
    }
    if let Some(cap) = &look.cap {
        item.cap_colour = rgb(cap.colour);
        item.cap_from_m = (spec.shape.height_m() - cap.height_m) as f32;
    }
    item
}

/// A drawable part of the robot: which body carries it, where, and its mesh.
#[derive(Debug, Clone)]
struct RobotPart {
    body: usize,
    body_from_part: Isometry3<f64>,
    mesh: usize,
    colour: [f32; 3],
}

/// The synthetic Xtion over a shared world. Ids in the id image: 0 background, 1 the cell
/// (belt, rails, bin, floor), 2 the robot, 100 + i object i.
pub struct XtionSim {
    world: SharedWorld,
    pub config: CameraConfig,
    renderer: Renderer,
    fixtures: Vec<Item>,
    robot: Vec<RobotPart>,
    object_meshes: BTreeMap<(String, String), usize>,
    frames: u64,
    render_wall_s: f64,
}

impl std::fmt::Debug for XtionSim {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("XtionSim")
            .field("renderer", &self.renderer)
            .field("frames", &self.frames)
            .finish_non_exhaustive()
    }
}

pub const ID_CELL: u32 = 1;
pub const ID_ROBOT: u32 = 2;
pub const ID_FIRST_OBJECT: u32 = 100;

fn unit_box() -> Mesh {
    shapes::cuboid([1.0, 1.0, 1.0]).shifted([0.0, 0.0, -0.5])
}

fn fixture_item(centre: Vector3<f64>, yaw: f64, size: [f64; 3], colour: [f32; 3]) -> Item {
    let m = Isometry3::from_parts(
        Translation3::from(centre),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
    )
    .to_homogeneous()
        * Matrix4::new_nonuniform_scaling(&Vector3::from(size));
    Item::plain(0, columns(&m), colour, ID_CELL)
}

impl XtionSim {
    /// A camera over `world`, configured by its scene's `[camera]` table.
    pub fn new(world: SharedWorld) -> Result<XtionSim, crate::Error> {
        let w = lock(&world);
        let config = w.scene().camera.clone();
        let mut meshes = vec![unit_box()];
        // Every instance of every family, so objects that appear later need no upload.
        let mut object_meshes = BTreeMap::new();
        for family in &w.catalog().families {
            for instance in &family.spec.instances {
                object_meshes.insert(
                    (family.name().to_string(), instance.name.clone()),
                    meshes.len(),
                );
                meshes.push(shapes::shape_mesh(&instance.shape));
            }
        }
        let mut robot = Vec::new();
        for visual in robot_visuals(&w)? {
            robot.push(RobotPart {
                body: visual.body,
                body_from_part: visual.body_from_mesh,
                mesh: meshes.len(),
                colour: visual.colour,
            });
            meshes.push(visual.mesh);
        }
        let fixtures = Self::fixture_items(&w);
        drop(w);
        let renderer = Renderer::new(&meshes)?;
        Ok(XtionSim {
            world,
            config,
            renderer,
            fixtures,
            robot,
            object_meshes,
            frames: 0,
            render_wall_s: 0.0,
        })
    }

    pub fn adapter_name(&self) -> &str {
        &self.renderer.adapter_name
    }

    fn fixture_items(w: &World) -> Vec<Item> {
        cell_boxes(w.scene())
            .iter()
            .map(|b| {
                let colour = match b.role {
                    Role::Belt => [0.12, 0.12, 0.13],
                    Role::Rail => [0.55, 0.56, 0.58],
                    Role::Bin => [0.15, 0.3, 0.65],
                    Role::RejectBin => [0.6, 0.25, 0.15],
                    _ => [0.45, 0.43, 0.40],
                };
                fixture_item(b.centre, b.yaw, b.size, colour)
            })
            .collect()
    }

    /// What to draw, nearest things first so the z-test spares the belt and floor under them.
    fn items(&self, w: &World) -> Vec<Item> {
        let mut items = Vec::with_capacity(self.fixtures.len() + self.robot.len() + 16);
        for part in &self.robot {
            let pose = w
                .rig()
                .link_pose(w.bodies(), part.body, &part.body_from_part);
            items.push(Item::plain(
                part.mesh,
                columns(&pose.to_homogeneous()),
                part.colour,
                ID_ROBOT,
            ));
        }
        for id in 0..w.object_count() {
            let (Some(model), Some(pose)) = (w.object_model(id), w.object_pose(id)) else {
                continue;
            };
            let Some(&mesh) = self
                .object_meshes
                .get(&(model.family.clone(), model.instance.clone()))
            else {
                continue;
            };
            items.push(object_item(
                mesh,
                columns(&pose.to_homogeneous()),
                &model.spec,
                ID_FIRST_OBJECT + id as u32,
            ));
        }
        items.extend_from_slice(&self.fixtures);
        items
    }

    fn view(&self, base_from_camera: &Isometry3<f64>) -> View {
        let k = &self.config.intrinsics;
        let l = &self.config.light;
        View {
            camera_from_world: columns(&base_from_camera.inverse().to_homogeneous()),
            fx: k.fx as f32,
            fy: k.fy as f32,
            cx: k.cx as f32,
            cy: k.cy as f32,
            width: k.width,
            height: k.height,
            near_m: self.config.near_m as f32,
            far_m: self.config.far_m as f32,
            light_direction: l.direction.map(|v| v as f32),
            light_intensity: l.intensity as f32,
            light_colour: l.colour.map(|v| v as f32),
            ambient: l.ambient as f32,
        }
    }

    /// Which camera pixels the projector lights: each pixel's point, seen from the projector
    /// (the camera moved by `projector_offset_m` in its own frame), must be the nearest thing
    /// the projector sees along that ray.
    fn lit(&mut self, frame: &Frame, items: &[Item]) -> Result<Vec<bool>, RenderError> {
        let offset = Vector3::from(self.config.noise.projector_offset_m);
        let base_from_projector = self.config.base_from_camera() * Translation3::from(offset);
        let view = self.view(&base_from_projector);
        let projector = self.renderer.render_depth(&view, items)?;
        let k = self.config.intrinsics;
        let tol = self.config.noise.shadow_tolerance_m as f32;
        let (w, h) = (k.width as usize, k.height as usize);
        let mut lit = vec![false; w * h];
        lit.par_chunks_mut(w).enumerate().for_each(|(v, row)| {
            for (u, slot) in row.iter_mut().enumerate() {
                let z = frame.depth_m[v * w + u];
                if z <= 0.0 {
                    continue;
                }
                let p = k.back_project(u as f64, v as f64, f64::from(z));
                let q = Vector3::from(p) - offset;
                if q.z <= 0.0 {
                    continue;
                }
                let pu = (k.fx * q.x / q.z + k.cx).round();
                let pv = (k.fy * q.y / q.z + k.cy).round();
                if pu < 0.0 || pv < 0.0 || pu >= w as f64 || pv >= h as f64 {
                    continue;
                }
                let seen = projector.depth_m[pv as usize * w + pu as usize];
                *slot = seen > 0.0 && (q.z as f32) <= seen + tol;
            }
        });
        Ok(lit)
    }

    /// Wall seconds spent rendering and modelling the sensor, over every frame so far.
    pub fn render_wall_s(&self) -> f64 {
        self.render_wall_s
    }

    /// One frame as the sensor gives it, and the perfect render's instance ids beside it.
    pub fn capture_with_ids(&mut self) -> Result<(RgbdFrame, Vec<u32>), RenderError> {
        let started = std::time::Instant::now();
        let result = self.render_frame();
        self.render_wall_s += started.elapsed().as_secs_f64();
        result
    }

    fn render_frame(&mut self) -> Result<(RgbdFrame, Vec<u32>), RenderError> {
        let world = self.world.clone();
        let w = lock(&world);
        let items = self.items(&w);
        let time = w.time_s();
        let holes = w.depth_holes_share();
        drop(w);
        let view = self.view(&self.config.base_from_camera());
        let frame = self.renderer.render(&view, &items)?;
        let lit = if self.config.noise.shadows {
            Some(self.lit(&frame, &items)?)
        } else {
            None
        };
        self.frames += 1;
        let k = self.config.intrinsics;
        let depth = noise::apply(
            &self.config.noise,
            self.frames,
            &noise::Perfect {
                width: k.width as usize,
                height: k.height as usize,
                fx: k.fx,
                depth_m: &frame.depth_m,
                cos_view: &frame.cos_view,
                lit: lit.as_deref(),
            },
        );
        let mut depth = depth;
        if let Some(share) = holes {
            punch_holes(&mut depth, &frame.ids, k.width as usize, share, self.frames);
        }
        let depth_mm: Vec<u16> = depth
            .iter()
            .map(|z| (f64::from(*z) * 1000.0).round().clamp(0.0, 65535.0) as u16)
            .collect();
        let rgb = RgbImage {
            width: k.width,
            height: k.height,
            pixels: frame
                .rgb
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect(),
        };
        let rgbd = RgbdFrame::new(k, DepthImage::Millimetres(depth_mm), Some(rgb), time)
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        Ok((rgbd, frame.ids))
    }
}

/// Side of the square blocks an injected fault takes an object's depth away in, pixels: holes
/// as a dark or shiny patch gives them, not a salt of single pixels a filter would fill.
const HOLE_BLOCK_PX: usize = 8;

/// Takes the depth away from `share` of the blocks over the objects' pixels (drawn afresh each
/// frame), leaving the belt's and the robot's.
fn punch_holes(depth_m: &mut [f32], ids: &[u32], width: usize, share: f64, frame: u64) {
    if width == 0 {
        return;
    }
    let blocks_across = width.div_ceil(HOLE_BLOCK_PX) as u64;
    for (i, (z, id)) in depth_m.iter_mut().zip(ids).enumerate() {
        if *id < ID_FIRST_OBJECT {
            continue;
        }
        let (u, v) = (
            (i % width / HOLE_BLOCK_PX) as u64,
            (i / width / HOLE_BLOCK_PX) as u64,
        );
        let block = v * blocks_across + u;
        let draw = twinpick_rng::SplitMix64::new(frame.wrapping_mul(0x9e37_79b9) ^ block).unit();
        if draw < share {
            *z = 0.0;
        }
    }
}

impl Camera for XtionSim {
    /// A frame, unless an injected dropout has the stream down: then the capture fails as a
    /// stalled device's read does, and takes no sim time (the caller's clock says how long it
    /// waits before it asks again).
    fn capture(&mut self) -> Result<RgbdFrame, CameraError> {
        if lock(&self.world).camera_dark_until().is_some() {
            return Err(CameraError::Disconnected(
                "the stream stopped sending frames".into(),
            ));
        }
        self.capture_with_ids()
            .map(|(frame, _)| frame)
            .map_err(|e| CameraError::Device(e.to_string()))
    }
}
