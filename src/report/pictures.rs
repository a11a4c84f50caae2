//! The first frame the cell decided on, annotated in an `image` buffer (the plots are in
//! `plots.rs`).

use crate::perception_report::annotate;
use crate::run::FirstFrame;
use image::{Rgb, RgbImage};
use nalgebra::Point3;

fn put(img: &mut RgbImage, x: i64, y: i64, c: [u8; 3]) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, Rgb(c));
    }
}

fn line(img: &mut RgbImage, a: [f64; 2], b: [f64; 2], c: [u8; 3], thick: i64) {
    let n = ((b[0] - a[0]).abs().max((b[1] - a[1]).abs()).ceil() as usize).max(1);
    for k in 0..=n {
        let t = k as f64 / n as f64;
        let (x, y) = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
        for dx in -thick / 2..=thick / 2 {
            for dy in -thick / 2..=thick / 2 {
                put(img, x.round() as i64 + dx, y.round() as i64 + dy, c);
            }
        }
    }
}

/// The first frame the cell decided on: every detection's box and number, and the chosen
/// grasp as the TCP's cross with a tick towards each finger.
pub fn first_frame(first: &FirstFrame) -> RgbImage {
    let boxed = annotate(&first.rgb, &first.perception);
    let mut img = RgbImage::from_fn(boxed.width, boxed.height, |x, y| {
        Rgb(boxed.pixels[(y * boxed.width + x) as usize])
    });
    if let Some(grasp) = &first.grasp {
        let camera_from_base = first.base_from_camera.inverse();
        let k = &first.frame.intrinsics;
        let project = |p: Point3<f64>| k.project((camera_from_base * p).coords.into());
        let white = [255, 255, 255];
        if let Some(c) = project(grasp.tcp_m) {
            line(&mut img, [c[0] - 8.0, c[1]], [c[0] + 8.0, c[1]], white, 2);
            line(&mut img, [c[0], c[1] - 8.0], [c[0], c[1] + 8.0], white, 2);
            for f in 0..3 {
                let a = grasp.yaw_rad + std::f64::consts::TAU * f64::from(f) / 3.0;
                let tip = grasp.tcp_m + nalgebra::Vector3::new(a.cos(), a.sin(), 0.0) * 0.06;
                if let Some(t) = project(tip) {
                    let colour = if f == 0 {
                        [255, 60, 60]
                    } else {
                        [255, 220, 60]
                    };
                    line(&mut img, c, t, colour, 2);
                }
            }
        }
    }
    img
}
