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
