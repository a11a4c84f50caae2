//! From a segmented frame to labelled crops: each cluster's box cut out of the frame exactly
//! as the cell cuts its inference crops, and named after the object most of its pixels show in
//! the perfect render's instance ids.

use super::config::SynthConfig;
use std::collections::BTreeMap;
use twinpick_perception::dataset::washington::CropImages;
use twinpick_perception::objects::ImageRegion;
use twinpick_perception::{DepthImage, RgbImage, RgbdFrame};
use twinpick_sim::camera::ID_FIRST_OBJECT;

/// The cut-out of one cluster's box: colour, depth and the cluster's mask.
pub fn cut(frame: &RgbdFrame, rgb: &RgbImage, region: &ImageRegion) -> Option<CropImages> {
    let DepthImage::Millimetres(depth) = &frame.depth else {
        return None;
    };
    let w = rgb.width as usize;
    let mut pixels = Vec::new();
    let mut depth_mm = Vec::new();
    for y in region.y..region.y + region.height {
        for x in region.x..region.x + region.width {
            let i = y as usize * w + x as usize;
            pixels.push(rgb.pixels[i]);
            depth_mm.push(depth[i]);
        }
    }
    Some(CropImages {
        rgb: RgbImage {
            width: region.width,
            height: region.height,
            pixels,
        },
        depth_mm,
        mask: region.mask.clone(),
    })
}

/// The index of the object (in the frame's spawn order) a cluster is, when at least
/// `min_purity` of its pixels show it and it has `min_pixels`; `ids` is the id image, `width`
/// its width.
pub fn label(ids: &[u32], width: u32, region: &ImageRegion, config: &SynthConfig) -> Option<usize> {
    let mut votes: BTreeMap<u32, usize> = BTreeMap::new();
    for (k, _) in region.mask.iter().enumerate().filter(|(_, m)| **m) {
        let (x, y) = (
            region.x + k as u32 % region.width,
            region.y + k as u32 / region.width,
        );
        *votes.entry(ids[(y * width + x) as usize]).or_default() += 1;
    }
    let (&id, &count) = votes.iter().max_by_key(|(_, c)| **c)?;
    let pure = count as f64 >= config.min_purity * region.pixels.max(1) as f64;
    (pure && id >= ID_FIRST_OBJECT && region.pixels >= config.min_pixels)
        .then(|| (id - ID_FIRST_OBJECT) as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn region(mask: Vec<bool>, width: u32) -> ImageRegion {
        let pixels = mask.iter().filter(|m| **m).count();
        ImageRegion {
            x: 1,
            y: 0,
            width,
            height: mask.len() as u32 / width,
            mask,
            pixels,
        }
    }

    #[test]
    fn a_cluster_is_named_after_the_object_most_of_it_shows() {
        let config = SynthConfig {
            min_purity: 0.75,
            min_pixels: 3,
            ..SynthConfig::default()
        };
        // A 4-wide image; the cluster's box is columns 1..3 of two rows.
        let ids = [0, 103, 103, 0, 0, 103, 1, 0];
        let all = region(vec![true; 4], 2);
        assert_eq!(
            label(&ids, 4, &all, &config),
            Some(3),
            "three of four pixels are object 3"
        );
        let strict = SynthConfig {
            min_purity: 0.8,
            ..config.clone()
        };
        assert_eq!(
            label(&ids, 4, &all, &strict),
            None,
            "75 % is not pure enough"
        );
        let cell = [0, 1, 1, 0, 0, 1, 1, 0];
        assert_eq!(
            label(&cell, 4, &all, &config),
            None,
            "the belt is no object"
        );
        let small = region(vec![true, true, false, false], 2);
        assert_eq!(
            label(&ids, 4, &small, &config),
            None,
            "two pixels are too few"
        );
    }
}
