//! The world sampled as it steps: the arm and gripper as their URDF meshes, posed; every
//! object's true pose; the gripper's opening and the force its fingers press with; the TCP's
//! way. The cell's fixtures and the robot's meshes are logged once.

use super::convert::{bytes, colour, transform};
use super::rerun::{self, RecordingStream};
use super::{Clock, RecordConfig, SharedClock, at, clock, log};
use twinpick_sim::World;
use twinpick_sim::fixtures::{Role, cell_boxes};
use twinpick_sim::objects::{Mesh, shape_mesh};
use twinpick_sim::visual::{RobotVisual, robot_visuals};
use twinpick_sim::world::StepListener;

fn mesh(m: &Mesh, rgb: [f32; 3]) -> rerun::Mesh3D {
    rerun::Mesh3D::new(m.positions.iter().copied())
        .with_triangle_indices(m.triangles.iter().copied())
        .with_vertex_normals(m.normals.iter().copied())
        .with_albedo_factor(rerun::Rgba32::from(bytes(rgb)))
}

fn robot_path(k: usize, v: &RobotVisual) -> String {
    format!("world/robot/{k:02}_{}", v.link)
}

/// The belt, rails, bin and floor, and the robot's meshes (posed later by the sampler).
pub fn log_cell(stream: &RecordingStream, c: &mut Clock, w: &World) -> twinpick_sim::Result<()> {
    for (k, b) in cell_boxes(w.scene()).iter().enumerate() {
        let (name, rgb) = match b.role {
            Role::Belt => ("belt", [0.12, 0.12, 0.13]),
            Role::Rail => ("rail", [0.55, 0.56, 0.58]),
            Role::Bin => ("bin", [0.15, 0.3, 0.65]),
            Role::RejectBin => ("reject_bin", [0.6, 0.25, 0.15]),
            _ => ("floor", [0.45, 0.43, 0.40]),
        };
        let q = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, b.yaw).coords;
        log(
            stream,
            c,
            &format!("world/cell/{k:02}_{name}"),
            &rerun::Boxes3D::from_centers_and_half_sizes(
                [[b.centre.x as f32, b.centre.y as f32, b.centre.z as f32]],
                [b.size.map(|s| (s / 2.0) as f32)],
            )
            .with_quaternions([rerun::Quaternion::from_xyzw([
                q.x as f32, q.y as f32, q.z as f32, q.w as f32,
            ])])
            .with_colors([colour(rgb)])
            .with_fill_mode(rerun::FillMode::Solid),
            true,
        );
    }
    for (k, v) in robot_visuals(w)?.iter().enumerate() {
        log(stream, c, &robot_path(k, v), &mesh(&v.mesh, v.colour), true);
    }
    Ok(())
}

/// Posts the world to the recording every `pose_every_s` of sim time, as it steps.
pub struct Sampler {
    stream: RecordingStream,
    clock: SharedClock,
    visuals: Vec<(String, RobotVisual)>,
    every_s: f64,
    next_s: f64,
    objects_shown: usize,
}

impl Sampler {
    pub fn new(
        stream: RecordingStream,
        clock: SharedClock,
        w: &World,
        config: RecordConfig,
    ) -> twinpick_sim::Result<Self> {
        let visuals = robot_visuals(w)?
            .into_iter()
            .enumerate()
            .map(|(k, mut v)| {
                // The meshes were logged once; only where they are is needed from here on.
                v.mesh = Mesh::default();
                (robot_path(k, &v), v)
            })
            .collect();
        Ok(Sampler {
            stream,
            clock,
            visuals,
            every_s: config.pose_every_s.max(w.dt()),
            next_s: w.time_s(),
            objects_shown: 0,
        })
    }
}

impl StepListener for Sampler {
    fn stepped(&mut self, w: &World) {
        let now = w.time_s();
        if now + 1e-9 < self.next_s {
            return;
        }
        self.next_s = now + self.every_s;
        let mut c = clock(&self.clock);
        at(&self.stream, &c, now);
        let stream = &self.stream;
        for (path, v) in &self.visuals {
            log(stream, &mut c, path, &transform(&v.pose(w)), false);
        }
        // Objects that appeared since: their meshes, once (temporal, so that the next trial's
        // clearing takes them away).
        while self.objects_shown < w.object_count() {
            let id = self.objects_shown;
            if let Some(model) = w.object_model(id) {
                let rgb = model.spec.appearance.colour.map(|v| v as f32);
                log(
                    stream,
                    &mut c,
                    &format!("world/objects/{id:02}_{}/mesh", model.family),
                    &mesh(&shape_mesh(&model.spec.shape), rgb),
                    false,
                );
            }
            self.objects_shown += 1;
        }
        for id in 0..w.object_count() {
            if let (Some(model), Some(pose)) = (w.object_model(id), w.object_pose(id)) {
                log(
                    stream,
                    &mut c,
                    &format!("world/objects/{id:02}_{}", model.family),
                    &transform(&pose),
                    false,
                );
            }
        }
        let tcp = w.tcp_pose().translation.vector;
        c.executed.push([tcp.x as f32, tcp.y as f32, tcp.z as f32]);
        let limits = w.finger_limits();
        let fingers = w.finger_positions();
        if !fingers.is_empty() {
            // 1 wide open, 0 at the closed stop.
            let opening = fingers
                .iter()
                .zip(&limits)
                .map(|(q, (open, closed))| (closed - q) / (closed - open))
                .sum::<f64>()
                / fingers.len() as f64;
            log(
                stream,
                &mut c,
                "gripper/opening",
                &rerun::Scalars::single(opening),
                false,
            );
        }
        let force: f64 = (0..w.object_count())
            .flat_map(|id| w.contacts_of(id))
            .filter(|(what, _)| what.contains("finger"))
            .map(|(_, f)| f)
            .sum();
        log(
            stream,
            &mut c,
            "gripper/force_n",
            &rerun::Scalars::single(force),
            false,
        );
    }
}
