//! `manifest.json`: what a generated data set says about itself, written by its generator and
//! read by the loader (how many frames to keep) and by people (the counts).

use crate::error::Result;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

pub const MANIFEST_FILE: &str = "manifest.json";

/// The part every generated set has, and `R`, what its generator records of its own run
/// (settings, frames, time), written beside it at the top level of the file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest<R> {
    /// The command that wrote the set.
    pub generator: String,
    /// Frames to keep when loading: a generated set keeps every one (the Washington set's
    /// loader keeps every 5th).
    pub every: usize,
    pub crops: usize,
    pub crops_per_class: BTreeMap<String, usize>,
    pub crops_per_instance: BTreeMap<String, usize>,
    /// The leave-one-instance-out trials, in the set's folder.
    pub trials_file: String,
    /// What each video number of the crops' names holds, when the generator says (the twin's
    /// sets: the pose the objects rest in); the Washington set's videos are camera heights.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub videos: BTreeMap<u32, String>,
    #[serde(flatten)]
    pub run: R,
}

impl<R: Serialize> Manifest<R> {
    pub fn write(&self, dir: &Path) -> Result<()> {
        let path = dir.join(MANIFEST_FILE);
        let text = serde_json::to_string_pretty(self)
            .unwrap_or_else(|e| unreachable!("a manifest of plain values serialises: {e}"));
        Ok(twinpick_files::write(
            &path,
            "write data set manifest",
            text,
        )?)
    }
}

impl Manifest<serde_json::Map<String, serde_json::Value>> {
    /// The manifest in `dir`, with the generator's own fields as they are; `None` for a set
    /// without one (the Washington set itself).
    pub fn read(dir: &Path) -> Result<Option<Self>> {
        let path = dir.join(MANIFEST_FILE);
        if !path.is_file() {
            return Ok(None);
        }
        twinpick_files::read_json::<_, crate::Error>(&path, "read data set manifest").map(Some)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    struct Run {
        frames_rendered: usize,
    }

    #[test]
    fn a_manifest_reads_back_with_its_generators_fields() -> Result<()> {
        let dir = tempfile::tempdir().map_err(|e| crate::error::IoError::new("make", "tmp", e))?;
        let manifest = Manifest {
            generator: "test".into(),
            every: 1,
            crops: 2,
            crops_per_class: BTreeMap::from([("apple".to_string(), 2)]),
            crops_per_instance: BTreeMap::from([("apple_1".to_string(), 2)]),
            trials_file: "testinstance_ids.txt".into(),
            videos: BTreeMap::from([(3, "lying".to_string())]),
            run: Run { frames_rendered: 7 },
        };
        manifest.write(dir.path())?;
        let back = Manifest::read(dir.path())?.expect("written");
        assert_eq!((back.every, back.crops), (1, 2));
        assert_eq!(back.run["frames_rendered"], 7);
        assert_eq!(back.videos[&3], "lying");
        assert_eq!(Manifest::read(&dir.path().join("none"))?, None);
        std::fs::write(dir.path().join(MANIFEST_FILE), "{\"every\": \"all\"}")
            .map_err(|e| crate::error::IoError::new("write", "tmp", e))?;
        let e = Manifest::read(dir.path()).unwrap_err().to_string();
        assert!(
            e.contains("manifest.json") && e.starts_with("line 1"),
            "{e}"
        );
        Ok(())
    }
}
