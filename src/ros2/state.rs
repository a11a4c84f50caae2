//! The twin's robot as robot_state_publisher and the UR driver give it: joint states by the
//! URDF's names, and a transform for every joint of the URDF, arm and gripper, from the
//! physics' link poses (so the fingers are where the simulated ones are).

use super::BridgeError;
use nalgebra::Isometry3;
use twinpick_robot::description::RobotDescription;
use twinpick_ros2::msg::{JointState, TfMessage, Time, TransformStamped};
use twinpick_ros2::robot::{joint_state, transform};
use twinpick_sim::World;

/// The frame the robot's base frame is named as in the world (REP 105's fixed frame).
pub const WORLD_FRAME: &str = "world";

#[derive(Debug, Clone)]
struct JointFrame {
    parent: String,
    child: String,
    fixed: bool,
}

/// What the robot's messages are made from.
#[derive(Debug, Clone)]
pub struct RobotFrames {
    joints: Vec<JointFrame>,
    root: String,
    names: Vec<String>,
    /// The URDF, arm and gripper as one robot, with mesh paths made absolute.
    pub description: String,
}

impl RobotFrames {
    /// From the world's arm and gripper URDFs.
    pub fn new(w: &World) -> Result<RobotFrames, BridgeError> {
        let robot = &w.scene().robot;
        let arm = RobotDescription::from_file(&robot.urdf)?;
        let tool = RobotDescription::from_file(&robot.gripper_urdf)?;
        let description = joined_urdf(&robot.urdf, &robot.gripper_urdf, &robot.mount_link, &tool)?;
        let whole = arm.with_tool(tool, &robot.mount_link)?;
        let joints = whole
            .joints
            .iter()
            .map(|j| JointFrame {
                parent: j.parent.clone(),
                child: j.child.clone(),
                fixed: j.kind.is_fixed(),
            })
            .collect();
        let rig = w.rig();
        let names = rig
            .arm
            .iter()
            .chain(&rig.fingers)
            .map(|&d| rig.dofs[d].joint.name.clone())
            .collect();
        Ok(RobotFrames {
            joints,
            root: whole.root()?.to_string(),
            names,
            description,
        })
    }

    /// The arm's six joints then the fingers', positions and velocities.
    pub fn joint_state(&self, w: &World, stamp: Time) -> JointState {
        let mut positions = w.joint_positions().to_vec();
        positions.extend(w.finger_positions());
        let mut velocities = w.joint_velocities().to_vec();
        velocities.extend(w.finger_velocities());
        joint_state(stamp, &self.names, &positions, &velocities)
    }

    fn link_pose(w: &World, link: &str) -> Option<Isometry3<f64>> {
        let rig = w.rig();
        let (body, body_from_link) = rig.model.links.get(link)?;
        Some(rig.link_pose(w.bodies(), *body, body_from_link))
    }

    /// Each joint's child in its parent, the fixed joints' (`fixed` true) or the moving ones'.
    pub fn transforms(&self, w: &World, stamp: Time, fixed: bool) -> TfMessage {
        let mut transforms = Vec::new();
        if fixed {
            transforms.push(transform(
                stamp,
                WORLD_FRAME,
                &self.root,
                &w.rig().world_from_root,
            ));
        }
        for j in self.joints.iter().filter(|j| j.fixed == fixed) {
            if let (Some(parent), Some(child)) =
                (Self::link_pose(w, &j.parent), Self::link_pose(w, &j.child))
            {
                transforms.push(transform(
                    stamp,
                    &j.parent,
                    &j.child,
                    &(parent.inverse() * child),
                ));
            }
        }
        TfMessage { transforms }
    }
}

/// The objects' true poses in the world frame, each named `FAMILY/ID`.
pub fn truth(w: &World, stamp: Time) -> TfMessage {
    let transforms: Vec<TransformStamped> = (0..w.object_count())
        .filter_map(|id| {
            let model = w.object_model(id)?;
            let pose = w.object_pose(id)?;
            Some(transform(
                stamp,
                WORLD_FRAME,
                &format!("{}/{id}", model.family),
                &pose,
            ))
        })
        .collect();
    TfMessage { transforms }
}

/// The arm's URDF with the gripper's links and joints added and a fixed joint bolting its
/// root to `mount_link`: `/robot_description` is one robot. Mesh paths are made absolute
/// (`file://`), so a viewer on this machine finds them.
fn joined_urdf(
    arm: &std::path::Path,
    gripper: &std::path::Path,
    mount_link: &str,
    tool: &RobotDescription,
) -> Result<String, BridgeError> {
    let read = |path: &std::path::Path| {
        std::fs::read_to_string(path).map_err(|source| BridgeError::Read {
            path: path.to_path_buf(),
            source,
        })
    };
    let arm_text = absolute_mesh_paths(&read(arm)?, arm);
    let tool_text = absolute_mesh_paths(&read(gripper)?, gripper);
    let body = |text: &str| -> Option<String> {
        let start = text.find("<robot")?;
        let open_end = start + text[start..].find('>')? + 1;
        let close = text.rfind("</robot>")?;
        Some(text[open_end..close].to_string())
    };
    let (Some(tool_body), Some(close)) = (body(&tool_text), arm_text.rfind("</robot>")) else {
        return Err(BridgeError::Urdf(format!(
            "{} or {}: expected a <robot> element",
            arm.display(),
            gripper.display()
        )));
    };
    let root = tool.root()?;
    Ok(format!(
        "{}{tool_body}  <joint name=\"{mount_link}-{root}\" type=\"fixed\"><parent link=\"{mount_link}\"/><child link=\"{root}\"/><origin xyz=\"0 0 0\" rpy=\"0 0 0\"/></joint>\n</robot>\n",
        &arm_text[..close]
    ))
}

/// `text` with each relative `filename="..."` made a `file://` URL against `urdf`'s folder;
/// URLs (`package://`, `file://`) and absolute paths are kept, absolute ones as URLs.
fn absolute_mesh_paths(text: &str, urdf: &std::path::Path) -> String {
    let dir = urdf.parent().unwrap_or(std::path::Path::new("."));
    let dir = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
    let mut parts = text.split("filename=\"");
    let mut out = parts.next().unwrap_or_default().to_string();
    for part in parts {
        out.push_str("filename=\"");
        if part.starts_with('/') {
            out.push_str("file://");
        } else if !part.contains("://") || part.find("://") > part.find('"') {
            out.push_str(&format!("file://{}/", dir.display()));
        }
        out.push_str(part);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::absolute_mesh_paths;

    #[test]
    fn mesh_paths_become_urls_against_the_files_folder() {
        let text = r#"<mesh filename="meshes/a.obj"/><mesh filename="package://ur/b.dae"/><mesh filename="/x/c.stl"/>"#;
        let out = absolute_mesh_paths(text, std::path::Path::new("/nowhere/robot.urdf"));
        assert_eq!(
            out,
            r#"<mesh filename="file:///nowhere/meshes/a.obj"/><mesh filename="package://ur/b.dae"/><mesh filename="file:///x/c.stl"/>"#
        );
    }
}
