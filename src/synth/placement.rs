//! Where a training frame's objects go and how they are put down: standing at a random yaw,
//! tipped onto their side, or tipped toward a standing neighbour so that they fall against it
//! (leaning) or across it (lying at an angle).

use super::config::SynthConfig;
use super::pose::Placed;
use twinpick_perception::rng::SplitMix64;
use twinpick_sim::placement::{keeps_clear, uniform_point};
use twinpick_sim::scene::ObjectPlacement;

/// An instance of the catalog, with what spacing and tipping it need.
#[derive(Debug, Clone)]
pub struct Candidate {
    pub family: String,
    pub instance: String,
    /// Its standing footprint's radius, metres.
    pub radius_m: f64,
    pub height_m: f64,
    pub has_upright: bool,
}

/// A placement, the circle its object covers while it appears (centre and radius), and
/// whether it stands, so that a leaning object can fall against it.
struct Put {
    placement: ObjectPlacement,
    centre: [f64; 2],
    reach_m: f64,
    standing_height_m: Option<f64>,
}

/// A neighbour lower than this gives a tipped object nothing to lean on.
const SUPPORT_MIN_HEIGHT_M: f64 = 0.05;
/// A leaning object starts tipped this far past the angle it would fall back from, so that it
/// falls toward its neighbour.
const LEAN_PAST_TIPPING_DEG: f64 = 8.0;
const LEAN_MAX_START_DEG: f64 = 60.0;
/// Sides of a neighbour tried for a leaning object before the try is given up.
const LEAN_SIDES_TRIED: usize = 8;
/// Room between a leaning object and its neighbour as it appears.
const LEAN_START_GAP_M: f64 = 0.005;

fn placement(
    c: &Candidate,
    origin: [f64; 2],
    yaw_deg: f64,
    tilt_deg: f64,
    spin_deg: f64,
) -> ObjectPlacement {
    ObjectPlacement {
        family: c.family.clone(),
        instance: c.instance.clone(),
        xy_m: origin,
        yaw_deg,
        tilt_deg,
        spin_deg,
        drop_m: 0.002,
        at_s: 0.0,
    }
}

fn heading(deg: f64) -> [f64; 2] {
    let (s, c) = deg.to_radians().sin_cos();
    [c, s]
}

fn standing(c: &Candidate, config: &SynthConfig, rng: &mut SplitMix64) -> Put {
    let xy = uniform_point(rng, config.region_min_m, config.region_max_m);
    Put {
        placement: placement(c, xy, rng.between(0.0, 360.0), 0.0, 0.0),
        centre: xy,
        reach_m: c.radius_m,
        // Round things roll away from what leans on them.
        standing_height_m: c.has_upright.then_some(c.height_m),
    }
}

/// On its side, its middle at a random spot: its base's centre sits half its height back
/// along its heading.
fn lying(c: &Candidate, config: &SynthConfig, rng: &mut SplitMix64) -> Put {
    let centre = uniform_point(rng, config.region_min_m, config.region_max_m);
    let yaw = rng.between(0.0, 360.0);
    let h = heading(yaw);
    let half = c.height_m / 2.0;
    let origin = [centre[0] - half * h[0], centre[1] - half * h[1]];
    Put {
        placement: placement(c, origin, yaw, 90.0, rng.between(0.0, 360.0)),
        centre,
        reach_m: c.radius_m.hypot(half),
        standing_height_m: None,
    }
}

/// Tipped toward `support` from a random side, far enough off that its top starts clear of
/// the neighbour; `None` when none of a few sides tried leaves it inside the region.
fn leaning(
    c: &Candidate,
    support: &Put,
    support_radius_m: f64,
    config: &SynthConfig,
    rng: &mut SplitMix64,
) -> Option<Put> {
    let tipping = c.radius_m.atan2(c.height_m / 2.0).to_degrees();
    let tilt = (tipping + LEAN_PAST_TIPPING_DEG).min(LEAN_MAX_START_DEG);
    let (sin_t, cos_t) = tilt.to_radians().sin_cos();
    let distance = support_radius_m + c.height_m * sin_t + c.radius_m * cos_t + LEAN_START_GAP_M;
    let inside = |p: [f64; 2]| {
        (0..2).all(|k| (config.region_min_m[k]..=config.region_max_m[k]).contains(&p[k]))
    };
    let (side, origin) = (0..LEAN_SIDES_TRIED).find_map(|_| {
        let side = rng.between(0.0, 360.0);
        let away = heading(side);
        let origin = [0, 1].map(|k| support.centre[k] + distance * away[k]);
        inside(origin).then_some((side, origin))
    })?;
    let away = heading(side);
    // Its footprint's middle, half-way along what it covers toward the neighbour.
    let lean = c.height_m * sin_t / 2.0;
    Some(Put {
        placement: placement(c, origin, side + 180.0, tilt, rng.between(0.0, 360.0)),
        centre: [origin[0] - lean * away[0], origin[1] - lean * away[1]],
        reach_m: c.radius_m + lean,
        standing_height_m: None,
    })
}

/// Up to `n` of the instances that still need crops, placed apart at random: each try draws
/// one of them, how it is put down and a spot, and keeps them when the spot is clear. A leaning
/// object needs a standing neighbour placed before it; without one the try is spent.
pub fn place(
    wanted: &[&Candidate],
    n: usize,
    config: &SynthConfig,
    rng: &mut SplitMix64,
) -> Vec<ObjectPlacement> {
    let mut placed: Vec<(Put, f64)> = Vec::new();
    let mut pool = wanted.to_vec();
    for _ in 0..200 {
        if placed.len() == n || pool.is_empty() {
            break;
        }
        let k = rng.below(pool.len());
        let candidate = pool[k];
        let how = if candidate.has_upright {
            config.poses.draw(rng.unit())
        } else {
            Placed::Standing
        };
        let (put, beside) = match how {
            Placed::Standing => (standing(candidate, config, rng), None),
            Placed::Lying => (lying(candidate, config, rng), None),
            Placed::Leaning => {
                let supports: Vec<usize> = (0..placed.len())
                    .filter(|&i| {
                        placed[i]
                            .0
                            .standing_height_m
                            .is_some_and(|h| h >= SUPPORT_MIN_HEIGHT_M)
                    })
                    .collect();
                // With no neighbour to lean on yet, another of the wanted uprights stands up
                // first: otherwise a frame fills before one does, and few objects ever lean.
                let s = if supports.is_empty() {
                    let Some(j) = (0..pool.len()).find(|&j| {
                        j != k && pool[j].has_upright && pool[j].height_m >= SUPPORT_MIN_HEIGHT_M
                    }) else {
                        continue;
                    };
                    if placed.len() + 2 > n {
                        continue;
                    }
                    let support = standing(pool[j], config, rng);
                    let others = placed.iter().map(|(p, _)| (p.centre, p.reach_m));
                    if !keeps_clear(others, support.centre, support.reach_m, config.gap_m) {
                        continue;
                    }
                    placed.push((support, pool[j].radius_m));
                    pool.swap_remove(j);
                    placed.len() - 1
                } else {
                    supports[rng.below(supports.len())]
                };

                let (support, radius) = (&placed[s].0, placed[s].1);
                match leaning(candidate, support, radius, config, rng) {
                    Some(put) => (put, Some(s)),
                    None => continue,
                }
            }
        };
        let others = placed
            .iter()
            .enumerate()
            .filter(|(i, _)| Some(*i) != beside)
            .map(|(_, (p, _))| (p.centre, p.reach_m));
        if keeps_clear(others, put.centre, put.reach_m, config.gap_m) {
            // A support stood up for it may have moved it in the pool.
            if let Some(k) = pool.iter().position(|c| std::ptr::eq(*c, candidate)) {
                pool.swap_remove(k);
            }
            placed.push((put, candidate.radius_m));
        }
    }
    placed.into_iter().map(|(p, _)| p.placement).collect()
}

#[cfg(test)]
mod tests {
    use super::super::pose::PoseMix;
    use super::*;

    fn bottle() -> Candidate {
        Candidate {
            family: "water_bottle".into(),
            instance: "water_bottle_1".into(),
            radius_m: 0.03,
            height_m: 0.21,
            has_upright: true,
        }
    }

    #[test]
    fn a_lying_object_is_centred_on_its_spot_and_a_leaning_one_starts_clear_of_its_neighbour() {
        let config = SynthConfig::default();
        let mut rng = SplitMix64::new(3);
        let c = bottle();
        let put = lying(&c, &config, &mut rng);
        let o = put.placement.xy_m;
        let back = (o[0] - put.centre[0]).hypot(o[1] - put.centre[1]);
        assert!((back - 0.105).abs() < 1e-9, "{back}");
        assert_eq!(put.placement.tilt_deg, 90.0);

        let support = standing(&c, &config, &mut rng);
        let Some(lean) = (0..50).find_map(|_| leaning(&c, &support, 0.03, &config, &mut rng))
        else {
            panic!("no leaning spot in 50 tries");
        };
        let tilt = lean.placement.tilt_deg;
        assert!(
            tilt > c.radius_m.atan2(c.height_m / 2.0).to_degrees(),
            "{tilt}"
        );
        // Its top, tipped toward the neighbour, starts short of the neighbour's side.
        let o = lean.placement.xy_m;
        let toward = heading(lean.placement.yaw_deg);
        let (s, co) = tilt.to_radians().sin_cos();
        let top = [0, 1].map(|k| o[k] + (c.height_m * s + c.radius_m * co) * toward[k]);
        let gap = (top[0] - support.centre[0]).hypot(top[1] - support.centre[1]) - 0.03;
        assert!(gap > 0.0 && gap < 0.02, "{gap}");
    }

    #[test]
    fn objects_without_an_upright_always_stand_and_only_stand_ins_with_one_are_leant_on() {
        let only_leaning = SynthConfig {
            poses: PoseMix {
                standing: 0.0,
                lying: 0.0,
                leaning: 1.0,
            },
            ..SynthConfig::default()
        };
        let ball = Candidate {
            family: "ball".into(),
            instance: "ball_1".into(),
            radius_m: 0.04,
            height_m: 0.08,
            has_upright: false,
        };
        let first = bottle();
        let placed = place(&[&ball, &first], 2, &only_leaning, &mut SplitMix64::new(9));
        assert_eq!(placed.len(), 1, "{placed:?}");
        assert_eq!(
            (placed[0].family.as_str(), placed[0].tilt_deg),
            ("ball", 0.0)
        );

        let half = SynthConfig {
            poses: PoseMix {
                standing: 1.0,
                lying: 0.0,
                leaning: 1.0,
            },
            ..SynthConfig::default()
        };
        let second = Candidate {
            instance: "water_bottle_2".into(),
            ..bottle()
        };
        let mut leant = 0;
        for seed in 0..20 {
            let placed = place(&[&first, &second], 2, &half, &mut SplitMix64::new(seed));
            if let [a, b] = placed.as_slice()
                && b.tilt_deg > 0.0
            {
                assert_eq!(a.tilt_deg, 0.0, "leaning on a standing neighbour");
                assert!(b.tilt_deg < LEAN_MAX_START_DEG + 1e-9);
                leant += 1;
            }
        }
        assert!(leant > 0, "no bottle leant on the other in 20 frames");
    }
}
