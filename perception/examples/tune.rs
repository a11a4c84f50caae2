#[path = "../tests/support/mod.rs"]
mod support;
use twinpick_perception::cluster::ClusteringMode;
use twinpick_perception::io::read_cloud;
use twinpick_perception::{Pipeline, PipelineConfig};
fn main() {
    let text = std::env::args().nth(1).unwrap_or_default();
    let mut config: PipelineConfig = toml::from_str(&text).expect("toml");
    config.clustering.mode = ClusteringMode::Separate;
    let p = Pipeline::new(config).expect("valid");
    {
        use support::raycast::{Scene, Shape};
        let s = Scene {
            shapes: vec![
                Shape::Cylinder {
                    x: -0.15,
                    y: 0.0,
                    radius: 0.033,
                    height: 0.12,
                },
                Shape::Cuboid {
                    x: -0.15 + 0.033 + 0.04,
                    y: 0.0,
                    size: [0.08, 0.07, 0.07],
                    yaw: 0.0,
                },
                Shape::Cylinder {
                    x: 0.12,
                    y: 0.02,
                    radius: 0.0325,
                    height: 0.20,
                },
                Shape::Cylinder {
                    x: 0.12 + 0.0655,
                    y: 0.02,
                    radius: 0.033,
                    height: 0.12,
                },
                Shape::Sphere {
                    x: 0.0,
                    y: 0.15,
                    radius: 0.035,
                },
                Shape::Cuboid {
                    x: 0.2,
                    y: -0.15,
                    size: [0.07, 0.07, 0.05],
                    yaw: -0.3,
                },
            ],
            height_m: 1.0,
            tilt_deg: 20.0,
            table_half: [0.45, 0.3],
        };
        let (frame, _) = s.render(&twinpick_perception::CameraIntrinsics::XTION);
        let frame = {
            let twinpick_perception::DepthImage::Millimetres(depth) = &frame.depth else {
                unreachable!()
            };
            let mut rng = twinpick_perception::rng::SplitMix64::new(11);
            let mut gauss = || {
                let u1 = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 + 1e-12;
                let u2 = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
            };
            let noisy = depth
                .iter()
                .map(|&d| {
                    if d == 0 {
                        return 0;
                    }
                    let z = f64::from(d) / 1000.0;
                    let sigma = 0.0012 + 0.0019 * (z - 0.4).powi(2);
                    ((z + sigma * gauss()) * 1000.0).round() as u16
                })
                .collect();
            twinpick_perception::RgbdFrame {
                depth: twinpick_perception::DepthImage::Millimetres(noisy),
                ..frame.clone()
            }
        };
        let r = p.run_frame(&frame).expect("run");
        let (w, h) = (640u32, 480u32);
        let mut img = image::RgbImage::new(w, h);
        let pal = |k: u64| {
            image::Rgb([
                ((k * 97) % 255) as u8,
                ((k * 57 + 80) % 255) as u8,
                ((k * 151 + 30) % 255) as u8,
            ])
        };
        for (k, o) in r.objects.iter().enumerate() {
            let reg = o.image_region.as_ref().unwrap();
            for yy in 0..reg.height {
                for xx in 0..reg.width {
                    if reg.mask[(yy * reg.width + xx) as usize] {
                        img.put_pixel(reg.x + xx, reg.y + yy, pal(k as u64 + 2));
                    }
                }
            }
        }
        img.save("/tmp/tune_synth.png").unwrap();
        println!(
            "synth: {} objects sizes {:?}",
            r.objects.len(),
            r.objects.iter().map(|o| o.shape.points).collect::<Vec<_>>()
        );
    }
    for f in ["test31", "test43", "test55"] {
        let cloud = read_cloud(&support::data_dir().join(format!("mOSD/{f}.pcd"))).expect("load");
        let truth = support::mosd_objects(&cloud);
        let r = p.run_cloud(&cloud).expect("run");
        let found: Vec<[f64; 3]> = r.objects.iter().map(|o| o.shape.centroid_m).collect();
        let (m, e) = support::match_centroids(&truth, &found, 0.05);
        let sizes: Vec<usize> = r.objects.iter().map(|o| o.shape.points).collect();
        if let Some(size) = cloud.image_size {
            let (w, h) = (size.width, size.height);
            let mut img = image::RgbImage::new(w * 2, h);
            let label = cloud.field("label").unwrap();
            let pal = |k: u64| {
                image::Rgb([
                    ((k * 97) % 255) as u8,
                    ((k * 57 + 80) % 255) as u8,
                    ((k * 151 + 30) % 255) as u8,
                ])
            };
            for (i, &px) in cloud.pixels.as_ref().unwrap().iter().enumerate() {
                let l = label.value(i) as u64;
                let c = if l >= 20 {
                    pal(l / 10)
                } else {
                    image::Rgb([60, 60, 60])
                };
                img.put_pixel(px % w, px / w, c);
            }
            for (k, o) in r.objects.iter().enumerate() {
                let reg = o.image_region.as_ref().unwrap();
                for yy in 0..reg.height {
                    for xx in 0..reg.width {
                        if reg.mask[(yy * reg.width + xx) as usize] {
                            img.put_pixel(w + reg.x + xx, reg.y + yy, pal(k as u64 + 2));
                        }
                    }
                }
            }
            img.save(format!("/tmp/tune_{f}.png")).unwrap();
        }
        println!(
            "{f}: {m}/{} extra {e} sizes {sizes:?} clustering {:.1} ms",
            truth.len(),
            r.times.0[3].1
        );
    }
}

#[allow(dead_code)]
fn unused() {}
