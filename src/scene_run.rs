//! A scene run in the twin: the world on its own for a while (where does everything end up?),
//! or every object picked from its ground-truth pose, one after the other, over several seeds,
//! with each pick and the rate per family. The scripted picks measure the physics (reach,
//! grasp, hold, release) before perception takes part.

use crate::error::{Error, Result};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;
use twinpick_sim::scripted::{PickOutcome, ScriptedPickConfig, pick_all};
use twinpick_sim::{GroundTruth, Scene, World, WorldEvent, share};

/// How to run a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneRun {
    /// Sim time first given to the scene, seconds (so that scheduled objects appear).
    pub seconds: f64,
    /// Runs, with 0, 1, ... added to every random placement's seed.
    pub seeds: u64,
    /// Pick every object after that time, with these settings.
    pub picks: Option<ScriptedPickConfig>,
}

impl Default for SceneRun {
    fn default() -> Self {
        SceneRun {
            seconds: 5.0,
            seeds: 1,
            picks: None,
        }
    }
}

/// The picks of one family, summed over the runs.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct FamilyScore {
    pub picked: usize,
    pub in_bin: usize,
    pub reached: usize,
    pub grasped: usize,
    pub lifted: usize,
    pub slipped: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneReport {
    pub scene: PathBuf,
    pub runs: u64,
    /// Summed over the runs; `truth` and `events` are the last run's.
    pub sim_seconds: f64,
    pub wall_seconds: f64,
    pub truth: GroundTruth,
    pub events: Vec<WorldEvent>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub picks: Option<Vec<PickOutcome>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub by_family: Option<BTreeMap<String, FamilyScore>>,
}

fn by_family(picks: &[PickOutcome]) -> BTreeMap<String, FamilyScore> {
    let mut scores: BTreeMap<String, FamilyScore> = BTreeMap::new();
    for p in picks {
        let s = scores.entry(p.family.clone()).or_default();
        s.picked += 1;
        s.in_bin += usize::from(p.in_bin);
        s.reached += usize::from(p.reached);
        s.grasped += usize::from(p.grasped);
        s.lifted += usize::from(p.lifted);
        s.slipped += usize::from(p.slipped);
    }
    scores
}

/// Runs the scene file at `path` as `run` says.
pub fn run_scene(path: &Path, run: &SceneRun) -> Result<SceneReport> {
    if !(run.seconds.is_finite() && run.seconds >= 0.0) {
        return Err(Error::Setting {
            what: "seconds",
            expected: "a time >= 0",
            got: run.seconds.to_string(),
        });
    }
    if run.seeds == 0 {
        return Err(Error::Setting {
            what: "seeds",
            expected: "at least 1",
            got: "0".into(),
        });
    }
    let started = Instant::now();
    let scene = Scene::from_file(path)?;
    let mut picks: Vec<PickOutcome> = Vec::new();
    let mut sim_seconds = 0.0;
    let mut last = None;
    for offset in 0..run.seeds {
        let mut scene = scene.clone();
        for block in &mut scene.random {
            block.seed = block.seed.wrapping_add(offset);
        }
        let world = share(World::new(scene)?);
        twinpick_sim::world::lock(&world).run_for(run.seconds);
        if let Some(config) = &run.picks {
            picks.extend(pick_all(&world, config));
        }
        let w = twinpick_sim::world::lock(&world);
        w.check_finite()?;
        sim_seconds += w.time_s();
        last = Some((w.truth(), w.events().to_vec()));
    }
    let Some((truth, events)) = last else {
        unreachable!("at least one run");
    };
    let picks = run.picks.is_some().then_some(picks);
    Ok(SceneReport {
        scene: path.to_path_buf(),
        runs: run.seeds,
        sim_seconds,
        wall_seconds: started.elapsed().as_secs_f64(),
        truth,
        events,
        by_family: picks.as_deref().map(by_family),
        picks,
    })
}

impl SceneReport {
    /// Objects in the bin and objects picked, over every run.
    pub fn in_bin(&self) -> (usize, usize) {
        self.by_family.as_ref().map_or((0, 0), |families| {
            families
                .values()
                .fold((0, 0), |(good, all), s| (good + s.in_bin, all + s.picked))
        })
    }

    /// The report as tables: each pick and the rate per family, or each object's final state.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        self.write_text(&mut out)
            .unwrap_or_else(|_| unreachable!("writing to a String cannot fail"));
        out
    }

    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        writeln!(
            out,
            "{}: {} run(s), {:.1} s simulated in {:.1} s ({:.0}x real time); last run: {} object(s), {} event(s)",
            self.scene.display(),
            self.runs,
            self.sim_seconds,
            self.wall_seconds,
            self.sim_seconds / self.wall_seconds.max(1e-9),
            self.truth.objects.len(),
            self.events.len()
        )?;
        if let Some(stop) = &self.truth.protective_stop {
            writeln!(out, "protective stop: {stop}")?;
        }
        match (&self.picks, &self.by_family) {
            (Some(picks), Some(by_family)) => {
                write_picks(out, picks)?;
                write_families(out, by_family)
            }
            _ => self.write_objects(out),
        }
    }

    fn write_objects(&self, out: &mut String) -> std::fmt::Result {
        writeln!(
            out,
            "{:<4} {:<16} {:<10} {:>26} {:>9}",
            "id", "instance", "state", "position m", "yaw deg"
        )?;
        for o in &self.truth.objects {
            let [x, y, z] = o.pose.xyz_m;
            // The state's name as the JSON report spells it; every state is a unit variant,
            // so it always serialises to a string.
            let state = serde_json::to_value(o.state)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default();
            writeln!(
                out,
                "{:<4} {:<16} {:<10} {:>8.3} {:>8.3} {:>8.3} {:>9.1}",
                o.id, o.instance, state, x, y, z, o.pose.yaw_deg
            )?;
        }
        Ok(())
    }
}

fn write_picks(out: &mut String, picks: &[PickOutcome]) -> std::fmt::Result {
    writeln!(
        out,
        "{:<4} {:<16} {:>8} {:>8} {:>7} {:>7} {:>8} {:>8}  note",
        "id", "instance", "reached", "grasped", "lifted", "in bin", "slipped", "error mm"
    )?;
    let yes = |b: bool| if b { "yes" } else { "-" };
    for p in picks {
        writeln!(
            out,
            "{:<4} {:<16} {:>8} {:>8} {:>7} {:>7} {:>8} {:>8.2}  {}",
            p.object,
            p.instance,
            yes(p.reached),
            yes(p.grasped),
            yes(p.lifted),
            yes(p.in_bin),
            yes(p.slipped),
            p.tcp_error_m * 1e3,
            p.error.as_deref().unwrap_or("")
        )?;
    }
    Ok(())
}

fn write_families(out: &mut String, by_family: &BTreeMap<String, FamilyScore>) -> std::fmt::Result {
    writeln!(
        out,
        "\n{:<14} {:>6} {:>8} {:>8}",
        "family", "picks", "in bin", "rate"
    )?;
    let rate = |good: usize, all: usize| 100.0 * good as f64 / all.max(1) as f64;
    let (mut total, mut good) = (0, 0);
    for (family, s) in by_family {
        total += s.picked;
        good += s.in_bin;
        writeln!(
            out,
            "{family:<14} {:>6} {:>8} {:>7.1}%",
            s.picked,
            s.in_bin,
            rate(s.in_bin, s.picked)
        )?;
    }
    writeln!(
        out,
        "{:<14} {total:>6} {good:>8} {:>7.1}%",
        "all",
        rate(good, total)
    )
}
