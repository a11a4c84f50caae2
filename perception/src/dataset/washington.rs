//! The Washington RGB-D Object data set's own layout:
//!
//! ```text
//! DATA/<category>/<category>_<n>/<category>_<n>_<video>_<frame>_crop.png       8-bit colour
//!                               <category>_<n>_<video>_<frame>_depthcrop.png  16-bit mm, 0 none
//!                               <category>_<n>_<video>_<frame>_maskcrop.png   8-bit, optional
//! DATA/testinstance_ids.txt    trials: a `******trial 1******` line, one id per line, a blank
//! ```
//!
//! The data set's crops are already cut to the object, so the whole crop is the region handed
//! to [`classifier_input`]: the same rescale, tiling and standardisation as inference. The mask
//! is not used, since inference crops are boxes too.

use super::{Dataset, Sample};
use crate::crop::{ClassifierInput, CropConfig, PixelBox, classifier_input};
use crate::error::{Error, FormatError, IoError, Location, Result};
use crate::frame::{DepthImage, RgbImage};
use crate::io::rgbd::{read_depth_png, read_rgb_png, write_depth_png, write_rgb_png};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub const TRIALS_FILE: &str = "testinstance_ids.txt";

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoadConfig {
    /// Keep every n-th frame of each video (the paper's 5; a synthetic set has 1).
    pub every: usize,
    pub crop: CropConfig,
}

impl Default for LoadConfig {
    fn default() -> Self {
        LoadConfig {
            every: 5,
            crop: CropConfig::default(),
        }
    }
}

/// Frames to keep from the set in `dir`: `asked` when given, else what its manifest says
/// (a generated set keeps every frame), else the paper's every 5th.
pub fn every_for(dir: &Path, asked: Option<usize>) -> Result<usize> {
    if let Some(n) = asked {
        return Ok(n);
    }
    Ok(super::manifest::Manifest::read(dir)?.map_or(LoadConfig::default().every, |m| m.every))
}

/// A frame's files, found by name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FrameFiles {
    pub class: usize,
    pub instance: String,
    pub video: u32,
    pub frame: u32,
    pub crop: PathBuf,
    pub depth: PathBuf,
}

/// The number of an instance id (`apple_12` -> 12).
pub fn instance_number(id: &str) -> Option<u32> {
    id.rsplit_once('_')?.1.parse().ok()
}

/// `<instance>_<video>_<frame>` from a colour crop's name, when it is one.
fn parse_crop_name(name: &str, instance: &str) -> Option<(u32, u32)> {
    let stem = name.strip_suffix("_crop.png")?;
    let (rest, frame) = stem.rsplit_once('_')?;
    let (id, video) = rest.rsplit_once('_')?;
    (id == instance).then_some(())?;
    Some((video.parse().ok()?, frame.parse().ok()?))
}

fn sorted_dirs(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries =
        std::fs::read_dir(dir).map_err(|e| IoError::new("list data set folder", dir, e))?;
    let mut dirs: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    Ok(dirs)
}

/// The last component of `path`; empty for a path that ends in `..`, which a directory
/// listing never yields.
fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Every kept frame's files, and the category names, under `root`.
pub fn scan(root: &Path, every: usize) -> Result<(Vec<String>, Vec<FrameFiles>)> {
    if every == 0 {
        return Err(Error::config("every", "must be at least 1"));
    }
    let mut classes = Vec::new();
    let mut frames = Vec::new();
    for category_dir in sorted_dirs(root)? {
        let category = file_name(&category_dir);
        let class = classes.len();
        let mut found = false;
        for instance_dir in sorted_dirs(&category_dir)? {
            let instance = file_name(&instance_dir);
            if instance.rsplit_once('_').map(|(c, _)| c) != Some(category.as_str())
                || instance_number(&instance).is_none()
            {
                return Err(FormatError::new(
                    &instance_dir,
                    Location::File,
                    format!("expected an instance folder named {category}_<number>"),
                )
                .into());
            }
            let mut by_video: BTreeMap<u32, Vec<(u32, PathBuf)>> = BTreeMap::new();
            let entries = std::fs::read_dir(&instance_dir)
                .map_err(|e| IoError::new("list instance folder", &instance_dir, e))?;
            for path in entries.filter_map(|e| e.ok().map(|e| e.path())) {
                if let Some((video, frame)) = parse_crop_name(&file_name(&path), &instance) {
                    by_video.entry(video).or_default().push((frame, path));
                }
            }
            for (video, mut list) in by_video {
                list.sort();
                for (frame, crop) in list.into_iter().step_by(every) {
                    let depth =
                        instance_dir.join(format!("{instance}_{video}_{frame}_depthcrop.png"));
                    if !depth.is_file() {
                        return Err(FormatError::new(
                            &crop,
                            Location::File,
                            format!("colour crop without its depth crop {}", file_name(&depth)),
                        )
                        .into());
                    }
                    found = true;
                    frames.push(FrameFiles {
                        class,
                        instance: instance.clone(),
                        video,
                        frame,
                        crop,
                        depth,
                    });
                }
            }
        }
        if found {
            classes.push(category);
        }
    }
    if frames.is_empty() {
        return Err(FormatError::new(
            root,
            Location::File,
            "no <category>/<category>_<n>/*_crop.png found",
        )
        .into());
    }
    Ok((classes, frames))
}

/// Reads a colour crop and its depth crop and pre-processes them as one object's region.
pub fn load_crop_pair(
    crop_png: &Path,
    depth_png: &Path,
    crop: &CropConfig,
) -> Result<ClassifierInput> {
    let rgb = read_rgb_png(crop_png)?;
    let (w, h, depth) = read_depth_png(depth_png)?;
    if (w, h) != (rgb.width, rgb.height) {
        return Err(FormatError::new(
            depth_png,
            Location::File,
            format!(
                "depth crop is {w}x{h}, its colour crop {}x{}",
                rgb.width, rgb.height
            ),
        )
        .into());
    }
    let region = PixelBox {
        x: 0,
        y: 0,
        width: w,
        height: h,
    };
    classifier_input(&rgb, &DepthImage::Millimetres(depth), region, crop)
}

/// Reads one frame's crops and pre-processes them.
pub fn load_frame(files: &FrameFiles, crop: &CropConfig) -> Result<Sample> {
    Ok(Sample {
        class: files.class,
        instance: files.instance.clone(),
        video: files.video,
        input: load_crop_pair(&files.crop, &files.depth, crop)?,
        source: files.crop.clone(),
    })
}

/// Parses `testinstance_ids.txt`: trials in file order, each a list of held-out instance ids.
pub fn parse_trials(text: &str, path: &Path) -> Result<Vec<Vec<String>>> {
    let mut trials: Vec<Vec<String>> = Vec::new();
    let mut open = false;
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.starts_with("******") {
            trials.push(Vec::new());
            open = true;
        } else if line.is_empty() {
            open = false;
        } else if open {
            if let Some(trial) = trials.last_mut() {
                trial.push(line.to_string());
            }
        } else {
            return Err(FormatError::new(
                path,
                Location::Line(n + 1),
                format!("expected a `******trial N******` header before `{line}`"),
            )
            .into());
        }
    }
    if trials.iter().all(Vec::is_empty) {
        return Err(FormatError::new(path, Location::File, "no trial lists an instance").into());
    }
    Ok(trials)
}

pub fn format_trials(trials: &[Vec<String>]) -> String {
    let mut out = String::new();
    for (k, ids) in trials.iter().enumerate() {
        out += &format!("******trial {}******\n", k + 1);
        for id in ids {
            out += id;
            out.push('\n');
        }
        out.push('\n');
    }
    out
}

/// Reads the data set under `root`: every kept frame, pre-processed, and its trials.
pub fn load(root: &Path, config: &LoadConfig) -> Result<Dataset> {
    config.crop.validate()?;
    let (classes, frames) = scan(root, config.every)?;
    let samples = frames
        .par_iter()
        .map(|f| load_frame(f, &config.crop))
        .collect::<Result<Vec<_>>>()?;
    let trials_path = root.join(TRIALS_FILE);
    let trials = if trials_path.is_file() {
        let text = std::fs::read_to_string(&trials_path)
            .map_err(|e| IoError::new("read trials", &trials_path, e))?;
        let trials = parse_trials(&text, &trials_path)?;
        for id in trials.iter().flatten() {
            if !samples.iter().any(|s| &s.instance == id) {
                return Err(FormatError::new(
                    &trials_path,
                    Location::File,
                    format!("trial instance {id} has no frames in the data set"),
                )
                .into());
            }
        }
        trials
    } else {
        Vec::new()
    };
    let videos = super::manifest::Manifest::read(root)?.map_or_else(BTreeMap::new, |m| m.videos);
    Ok(Dataset {
        classes,
        samples,
        trials,
        crop: config.crop,
        videos,
    })
}

/// A crop to write: colour, depth in millimetres (0 = none) and the object's mask.
#[derive(Debug, Clone, PartialEq)]
pub struct CropImages {
    pub rgb: RgbImage,
    pub depth_mm: Vec<u16>,
    pub mask: Vec<bool>,
}

/// Writes one frame's three crops in the layout [`scan`] reads; returns the colour crop's path.
pub fn write_frame(
    root: &Path,
    instance: &str,
    video: u32,
    frame: u32,
    images: &CropImages,
) -> Result<PathBuf> {
    let category = instance
        .rsplit_once('_')
        .map(|(c, _)| c)
        .filter(|_| instance_number(instance).is_some())
        .ok_or_else(|| Error::config("instance", format!("`{instance}` is not <category>_<n>")))?;
    let dir = root.join(category).join(instance);
    std::fs::create_dir_all(&dir).map_err(|e| IoError::new("create instance folder", &dir, e))?;
    let base = format!("{instance}_{video}_{frame}");
    let (w, h) = (images.rgb.width, images.rgb.height);
    let crop = dir.join(format!("{base}_crop.png"));
    write_rgb_png(&crop, &images.rgb)?;
    write_depth_png(
        &dir.join(format!("{base}_depthcrop.png")),
        w,
        h,
        &images.depth_mm,
    )?;
    let mask_path = dir.join(format!("{base}_maskcrop.png"));
    let bytes = images
        .mask
        .iter()
        .map(|&m| if m { 255 } else { 0 })
        .collect();
    image::GrayImage::from_raw(w, h, bytes)
        .ok_or_else(|| Error::Mismatch {
            what: "mask crop",
            reason: format!("{} values for a {w}x{h} crop", images.mask.len()),
        })?
        .save(&mask_path)
        .map_err(|e| IoError::new("write mask crop", &mask_path, std::io::Error::other(e)))?;
    Ok(crop)
}
