//! The feeder's drops, drawn from its seed: when each object comes, of which family and
//! instance, where across the lane, standing or on its side. Each waits until the belt has
//! carried the objects before it clear of where it lands.

use crate::error::{Result, bad_field};
use crate::objects::Catalog;
use crate::placement::Spawn;
use crate::scene::Scene;
use crate::scene::feeder::FeederConfig;
use nalgebra::Vector2;
use twinpick_rng::SplitMix64;

/// The feeder's spawns for `scene` (none without a feeder), in the order they come.
pub fn feed(scene: &Scene, catalog: &Catalog) -> Result<Vec<Spawn>> {
    let Some(feeder) = &scene.feeder else {
        return Ok(Vec::new());
    };
    let path = &scene.source;
    let c = &scene.conveyor;
    if c.speed_mps == 0.0 {
        return Err(bad_field(
            path,
            "feeder",
            "a feeder needs a running belt: conveyor.speed_mps is 0",
        ));
    }
    let mix = weighted_mix(feeder, catalog).map_err(|e| bad_field(path, "feeder.mix", e))?;
    let total: f64 = mix.iter().map(|(_, w)| w).sum();
    let yaw = c.direction_deg.to_radians();
    // Downstream, the way the belt carries what lies on it.
    let downstream = Vector2::new(yaw.cos(), yaw.sin()) * c.speed_mps.signum();
    let across = Vector2::new(-downstream.y, downstream.x);
    let centre = Vector2::new(c.centre_m[0], c.centre_m[1]);
    let drop_point = centre - downstream * (c.length_m / 2.0 - feeder.drop_from_end_m);
    let speed = c.speed_mps.abs();
    let mean_gap_s = 60.0 / feeder.rate_per_min;
    let end_s = feeder.start_s + feeder.duration_s;
    let mut rng = SplitMix64::new(feeder.seed);
    let mut spawns: Vec<Spawn> = Vec::new();
    let mut due_s = feeder.start_s;
    loop {
        // A Poisson feed's gap: exponential about the mean.
        due_s += -mean_gap_s * (1.0 - rng.unit()).ln();
        if due_s > end_s {
            break;
        }
        let mut pick = rng.unit() * total;
        let family = mix
            .iter()
            .find(|(_, w)| {
                pick -= w;
                pick < 0.0
            })
            .map_or(mix[mix.len() - 1].0, |(f, _)| *f);
        let instances = &catalog.family(family)?.spec.instances;
        let instance = &instances[rng.below(instances.len())].name;
        let model = catalog.model(family, instance)?;
        let tipped = rng.unit() < feeder.tipped_share;
        let lateral = feeder.lane_half_width_m * (2.0 * rng.unit() - 1.0);
        let xy = drop_point + across * lateral;
        let spawn = Spawn {
            at_s: due_s,
            model,
            xy_m: [xy.x, xy.y],
            yaw_rad: std::f64::consts::TAU * rng.unit(),
            tilt_rad: if tipped {
                std::f64::consts::FRAC_PI_2
            } else {
                0.0
            },
            spin_rad: if tipped {
                std::f64::consts::TAU * rng.unit()
            } else {
                0.0
            },
            drop_m: feeder.drop_m,
        };
        let at_s = spawns
            .iter()
            .map(|earlier| clear_of(earlier, &spawn, downstream, speed, feeder.gap_m))
            .fold(spawn.at_s, f64::max);
        if at_s > end_s {
            break;
        }
        due_s = at_s;
        spawns.push(Spawn { at_s, ..spawn });
    }
    Ok(spawns)
}

/// The families the feeder draws from and their weights, in a fixed order.
fn weighted_mix<'c>(
    feeder: &FeederConfig,
    catalog: &'c Catalog,
) -> std::result::Result<Vec<(&'c str, f64)>, String> {
    if feeder.mix.is_empty() {
        return Ok(catalog.families.iter().map(|f| (f.name(), 1.0)).collect());
    }
    feeder
        .mix
        .iter()
        .filter(|(_, w)| **w > 0.0)
        .map(|(name, w)| {
            catalog
                .family(name)
                .map(|f| (f.name(), *w))
                .map_err(|e| e.to_string())
        })
        .collect()
}

/// The earliest time `next` may land where it is to, `gap_m` clear of `earlier`'s footprint
/// as the belt carries it downstream at `speed` m/s.
fn clear_of(
    earlier: &Spawn,
    next: &Spawn,
    downstream: Vector2<f64>,
    speed: f64,
    gap_m: f64,
) -> f64 {
    let ((a, ra), (b, rb)) = (earlier.footprint(), next.footprint());
    let apart = Vector2::new(a[0] - b[0], a[1] - b[1]);
    let reach = ra + rb + gap_m;
    let sideways = apart.dot(&Vector2::new(-downstream.y, downstream.x));
    if sideways.abs() >= reach {
        return earlier.at_s;
    }
    // How far downstream of the new one's footprint the earlier must be.
    let needed = (reach * reach - sideways * sideways).sqrt();
    let ahead = apart.dot(&downstream);
    earlier.at_s + ((needed - ahead) / speed).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;
    use std::path::Path;

    fn scene(feeder: &str, speed: f64) -> Scene {
        Scene::from_toml(
            &format!("[conveyor]\nspeed_mps = {speed}\n[feeder]\n{feeder}"),
            Path::new("feed.toml"),
        )
        .expect("a valid scene")
    }

    fn catalog(scene: &Scene) -> Catalog {
        Catalog::load(&scene.objects_dir).expect("the shipped objects")
    }

    #[test]
    fn the_feed_comes_at_its_rate_from_the_upstream_end_and_apart() {
        let s = scene(
            "rate_per_min = 10.0\nduration_s = 600.0\nseed = 3\nlane_half_width_m = 0.1",
            0.2,
        );
        let spawns = feed(&s, &catalog(&s)).expect("a feed");
        // 100 expected over ten minutes; a Poisson count's spread is 10.
        assert!(
            (70..=120).contains(&spawns.len()),
            "{} objects fed",
            spawns.len()
        );
        let (c, hl) = (&s.conveyor, s.conveyor.length_m / 2.0);
        for w in spawns.windows(2) {
            assert!(w[1].at_s >= w[0].at_s, "in the order they come");
        }
        for (k, spawn) in spawns.iter().enumerate() {
            // The belt runs along +y at 0.2 m/s: the upstream end is its -y end.
            let drop_y = c.centre_m[1] - hl + 0.15;
            assert!((spawn.xy_m[1] - drop_y).abs() < 1e-9, "{:?}", spawn.xy_m);
            assert!((spawn.xy_m[0] - c.centre_m[0]).abs() <= 0.1 + 1e-9);
            assert!(spawn.at_s <= 600.0);
            // Where each earlier object is when this one lands: none within the gap.
            for earlier in &spawns[..k] {
                let (mut a, ra) = earlier.footprint();
                a[1] += 0.2 * (spawn.at_s - earlier.at_s);
                let (b, rb) = spawn.footprint();
                let apart = (a[0] - b[0]).hypot(a[1] - b[1]);
                assert!(apart >= ra + rb + 0.05 - 1e-9, "{apart} m apart");
            }
        }
    }

    #[test]
    fn a_seed_gives_one_feed_and_the_mix_its_shares() {
        let text = "rate_per_min = 30.0\nduration_s = 600.0\nseed = 9\ntipped_share = 0.25\n\
                    [feeder.mix]\nsoda_can = 3.0\nball = 1.0\norange = 0.0";
        let s = scene(text, 0.3);
        let cat = catalog(&s);
        let (one, two) = (feed(&s, &cat).unwrap(), feed(&s, &cat).unwrap());
        let summary = |f: &[Spawn]| -> Vec<(String, u64)> {
            f.iter()
                .map(|s| (s.model.instance.clone(), s.at_s.to_bits()))
                .collect()
        };
        assert_eq!(summary(&one), summary(&two));
        let cans = one.iter().filter(|s| s.model.family == "soda_can").count();
        let balls = one.iter().filter(|s| s.model.family == "ball").count();
        assert_eq!(cans + balls, one.len(), "only the weighted families");
        let share = cans as f64 / one.len() as f64;
        assert!((0.65..0.85).contains(&share), "soda cans {share}");
        let tipped = one.iter().filter(|s| s.tilt_rad > 0.0).count() as f64 / one.len() as f64;
        assert!((0.15..0.35).contains(&tipped), "tipped {tipped}");
        let other = scene(&text.replace("seed = 9", "seed = 10"), 0.3);
        assert_ne!(summary(&feed(&other, &cat).unwrap()), summary(&one));
    }

    #[test]
    fn a_belt_that_runs_the_other_way_is_fed_from_its_other_end() {
        let s = scene("seed = 1", -0.1);
        let spawns = feed(&s, &catalog(&s)).unwrap();
        assert!(!spawns.is_empty());
        let drop_y = s.conveyor.centre_m[1] + s.conveyor.length_m / 2.0 - 0.15;
        assert!(spawns.iter().all(|s| (s.xy_m[1] - drop_y).abs() < 1e-9));
    }

    #[test]
    fn what_a_feed_cannot_do_is_refused_by_name() {
        let still = scene("seed = 1", 0.0);
        let err = feed(&still, &catalog(&still)).unwrap_err().to_string();
        assert!(err.contains("running belt"), "{err}");
        let unknown = scene("[feeder.mix]\nteapot = 1.0", 0.1);
        let err = feed(&unknown, &catalog(&unknown)).unwrap_err().to_string();
        assert!(
            err.contains("feeder.mix") && err.contains("teapot"),
            "{err}"
        );
        for (text, field) in [
            ("rate_per_min = 0.0", "feeder.rate_per_min"),
            ("tipped_share = 1.5", "feeder.tipped_share"),
            ("lane_half_width_m = 0.4", "feeder.lane_half_width_m"),
            ("drop_from_end_m = 3.0", "feeder.drop_from_end_m"),
            ("[feeder.mix]\nball = -1.0", "feeder.mix.ball"),
            ("[feeder.mix]\nball = 0.0", "feeder.mix"),
            (
                "rate_per_min = 100.0\nduration_s = 3600.0",
                "feeder.duration_s",
            ),
        ] {
            let err = Scene::from_toml(
                &format!("[conveyor]\nspeed_mps = 0.1\n[feeder]\n{text}"),
                Path::new("feed.toml"),
            )
            .unwrap_err()
            .to_string();
            assert!(err.contains(field), "{text}: {err}");
        }
    }
}
