//! The scenario's marker calibration in the twin: the routine the real cell runs, on the
//! twin's parts in this process or served over TCP, compared with the camera's true pose.

use super::summary::CalibrationReport;
use super::trials::{Backend, served};
use crate::cell::Clock;
use crate::cell::calibrate::{MarkerCalibration, MarkerGuard, calibrate_with_marker};
use crate::cell::sight::Perceiver;
use crate::error::Result;
use crate::hardware::connect_to_twin;
use crate::scenario::{CalibrationMethodName, Scenario};
use crate::twin::TwinParts;
use nalgebra::Isometry3;
use twinpick_perception::Camera;
use twinpick_robot::{Arm, Calibration};
use twinpick_sim::World;
use twinpick_sim::server::TwinServer;
use twinpick_sim::world::{SharedWorld, lock, share};

/// The scenario's marker routine in a world with the belt clear, as on the real cell; with
/// the camera's true pose to compare against. `perceiver` is posed at the cell's drawn camera
/// mount: what the routine looks with before it moves.
pub fn calibrate_with_marker_in_twin(
    scenario: &Scenario,
    seed: u64,
    backend: Backend,
    perceiver: &Perceiver,
) -> Result<(MarkerCalibration, Isometry3<f64>)> {
    let world = share(World::new(scenario.clear_belt_scene(seed))?);
    let fit = calibrate_with_marker_in(&world, scenario, backend, perceiver)?;
    let truth = lock(&world).scene().camera.base_from_camera();
    Ok((fit, truth))
}

/// The scenario's marker routine in `world` as it is, objects and all.
pub fn calibrate_with_marker_in(
    world: &SharedWorld,
    scenario: &Scenario,
    backend: Backend,
    perceiver: &Perceiver,
) -> Result<MarkerCalibration> {
    let guard = MarkerGuard::for_cell(perceiver, &scenario.cell)?;
    let routine = |camera: &mut dyn Camera, arm: &mut dyn Arm, clock: &mut dyn Clock| {
        let (marker, timeout) = (
            &scenario.calibration.marker,
            scenario.cell.motion.move_timeout_s,
        );
        calibrate_with_marker(camera, arm, clock, marker, &guard, timeout)
    };
    Ok(match backend {
        Backend::InProcess => {
            let mut p = TwinParts::new(world)?;
            routine(&mut p.camera, &mut p.arm, &mut p.clock)?
        }
        Backend::Served { speed, .. } => {
            let server = TwinServer::start(world.clone(), &served(speed))
                .map_err(|e| crate::Error::Served(e.to_string()))?;
            let mut p = connect_to_twin(&server, &scenario.cell)?;
            routine(&mut p.camera, &mut p.arm, &mut p.clock)?
        }
    })
}

/// The calibration the cell will use, as the scenario says to get it, its report, and the
/// camera's true pose.
pub(super) fn calibrate(
    scenario: &Scenario,
    seed: u64,
    backend: Backend,
    perceiver: &Perceiver,
) -> Result<(Calibration, CalibrationReport, Isometry3<f64>)> {
    match scenario.calibration.method {
        CalibrationMethodName::File => {
            let truth = scenario.clear_belt_scene(seed).camera.base_from_camera();
            // A scenario with method = "file" and no file is refused when it is read.
            let path = scenario.calibration.file.clone().unwrap_or_default();
            let calibration = Calibration::load(&path)?;
            let report = CalibrationReport::new("file", &calibration, Vec::new(), &truth);
            Ok((calibration, report, truth))
        }
        CalibrationMethodName::Marker => {
            let (fit, truth) = calibrate_with_marker_in_twin(scenario, seed, backend, perceiver)?;
            let report = CalibrationReport::of_marker(&fit, &truth);
            Ok((fit.calibration, report, truth))
        }
    }
}
