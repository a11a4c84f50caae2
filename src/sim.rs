//! `twinpick sim`: the twin's world on its own, before camera and cell: run a scene and report
//! where everything ended up, or pick every object from ground truth and score the physics.

use anyhow::{Context, Result};
use clap::Args;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;
use twinpick_sim::backend::share;
use twinpick_sim::scripted::{PickOutcome, ScriptedPickConfig, pick_all};
use twinpick_sim::{GroundTruth, Scene, World, WorldEvent};

#[derive(Debug, Args)]
pub struct SimArgs {
    /// Scene file (format: assets/scenes/README.md).
    pub scene: PathBuf,
    /// Sim time to run, seconds (with --scripted-picks: time given to the scene before the
    /// picks start, so that scheduled objects appear).
    #[arg(long, default_value_t = 5.0)]
    pub seconds: f64,
    /// Pick every object, one after the other, from its ground-truth pose, and report each.
    #[arg(long)]
    pub scripted_picks: bool,
    /// Settings of the scripted picks (TOML; missing keys keep their defaults).
    #[arg(long)]
    pub pick_config: Option<PathBuf>,
    /// Run the scene this many times, adding 0, 1, ... to every random placement's seed, and
    /// score all the picks together.
    #[arg(long, default_value_t = 1)]
    pub seeds: u64,
    /// Print one JSON document instead of the tables.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Serialize)]
struct FamilyScore {
    picked: usize,
    in_bin: usize,
    reached: usize,
    grasped: usize,
    lifted: usize,
    slipped: usize,
}

#[derive(Debug, Serialize)]
struct Report {
    scene: PathBuf,
    /// Summed over the runs; `truth` and `events` are the last run's.
    sim_seconds: f64,
    wall_seconds: f64,
    truth: GroundTruth,
    events: Vec<WorldEvent>,
    #[serde(skip_serializing_if = "Option::is_none")]
    picks: Option<Vec<PickOutcome>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    by_family: Option<BTreeMap<String, FamilyScore>>,
}

fn score(picks: &[PickOutcome]) -> BTreeMap<String, FamilyScore> {
    let mut by_family: BTreeMap<String, FamilyScore> = BTreeMap::new();
    for p in picks {
        let s = by_family.entry(p.family.clone()).or_insert(FamilyScore {
            picked: 0,
            in_bin: 0,
            reached: 0,
            grasped: 0,
            lifted: 0,
            slipped: 0,
        });
        s.picked += 1;
        s.in_bin += usize::from(p.in_bin);
        s.reached += usize::from(p.reached);
        s.grasped += usize::from(p.grasped);
        s.lifted += usize::from(p.lifted);
        s.slipped += usize::from(p.slipped);
    }
    by_family
}

pub fn run(args: &SimArgs) -> Result<()> {
    anyhow::ensure!(
        args.seconds.is_finite() && args.seconds >= 0.0,
        "--seconds: expected a time >= 0, got {}",
        args.seconds
    );
    let pick_config: ScriptedPickConfig = match &args.pick_config {
        None => ScriptedPickConfig::default(),
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read pick config {}", path.display()))?;
            toml::from_str(&text).with_context(|| format!("pick config {}", path.display()))?
        }
    };
    anyhow::ensure!(args.seeds >= 1, "--seeds: expected at least 1");
    let started = Instant::now();
    let scene = Scene::from_file(&args.scene)?;
    let mut all_picks: Vec<PickOutcome> = Vec::new();
    let mut sim_seconds = 0.0;
    let mut last = None;
    for offset in 0..args.seeds {
        let mut scene = scene.clone();
        for block in &mut scene.random {
            block.seed = block.seed.wrapping_add(offset);
        }
        let world = share(World::new(scene)?);
        let mut w = world
            .lock()
            .map_err(|_| anyhow::anyhow!("world lock poisoned"))?;
        w.run_for(args.seconds);
        drop(w);
        if args.scripted_picks {
            all_picks.extend(pick_all(&world, &pick_config));
        }
        let w = world
            .lock()
            .map_err(|_| anyhow::anyhow!("world lock poisoned"))?;
        w.check_finite()?;
        sim_seconds += w.time_s();
        last = Some((w.truth(), w.events().to_vec()));
    }
    let (truth, events) = last.context("no run")?;
    let picks = args.scripted_picks.then_some(all_picks);
    let report = Report {
        scene: args.scene.clone(),
        sim_seconds,
        wall_seconds: started.elapsed().as_secs_f64(),
        truth,
        events,
        by_family: picks.as_deref().map(score),
        picks,
    };
    let mut out = String::new();
    if args.json {
        out = serde_json::to_string_pretty(&report)?;
        out.push('\n');
        return emit(&out);
    }
    writeln!(
        out,
        "{}: {} run(s), {:.1} s simulated in {:.1} s ({:.0}x real time); last run: {} object(s), {} event(s)",
        report.scene.display(),
        args.seeds,
        report.sim_seconds,
        report.wall_seconds,
        report.sim_seconds / report.wall_seconds.max(1e-9),
        report.truth.objects.len(),
        report.events.len()
    )?;
    if let Some(stop) = &report.truth.protective_stop {
        writeln!(out, "protective stop: {stop}")?;
    }
    match (&report.picks, &report.by_family) {
        (Some(picks), Some(by_family)) => {
            writeln!(
                out,
                "{:<4} {:<16} {:>8} {:>8} {:>7} {:>7} {:>8} {:>8}  note",
                "id", "instance", "reached", "grasped", "lifted", "in bin", "slipped", "error mm"
            )?;
            for p in picks {
                let yes = |b: bool| if b { "yes" } else { "-" };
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
            writeln!(
                out,
                "\n{:<14} {:>6} {:>8} {:>8}",
                "family", "picks", "in bin", "rate"
            )?;
            let (mut total, mut good) = (0, 0);
            for (family, s) in by_family {
                total += s.picked;
                good += s.in_bin;
                writeln!(
                    out,
                    "{family:<14} {:>6} {:>8} {:>7.1}%",
                    s.picked,
                    s.in_bin,
                    100.0 * s.in_bin as f64 / s.picked.max(1) as f64
                )?;
            }
            writeln!(
                out,
                "{:<14} {total:>6} {good:>8} {:>7.1}%",
                "all",
                100.0 * good as f64 / total.max(1) as f64
            )?;
        }
        _ => {
            writeln!(
                out,
                "{:<4} {:<16} {:<10} {:>26} {:>9}",
                "id", "instance", "state", "position m", "yaw deg"
            )?;
            for o in &report.truth.objects {
                let [x, y, z] = o.pose.xyz_m;
                writeln!(
                    out,
                    "{:<4} {:<16} {:<10} {:>8.3} {:>8.3} {:>8.3} {:>9.1}",
                    o.id,
                    o.instance,
                    serde_json::to_string(&o.state)?.trim_matches('"'),
                    x,
                    y,
                    z,
                    o.pose.yaw_deg
                )?;
            }
        }
    }
    emit(&out)
}

/// Writes the report to stdout; a reader that went away (`| head`) is not an error.
fn emit(text: &str) -> Result<()> {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}
