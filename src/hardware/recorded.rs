//! Recorded RGB-D frames, as `twinpick record` saves them and a `recorded:DIR` camera plays
//! them back: a folder with `intrinsics.toml` (fx, fy, cx, cy, width, height), `frames.csv`
//! (`index,timestamp_s,colour,depth`, one row per frame, file names relative to the folder),
//! and per frame an 8-bit RGB PNG and a 16-bit depth PNG in millimetres (0: no depth).

use std::io::Write;
use std::path::{Path, PathBuf};
use twinpick_files::{FormatError, IoError, Location};
use twinpick_perception::io::rgbd::{
    read_intrinsics, read_rgbd_pair, write_depth_png, write_rgb_png,
};
use twinpick_perception::{Camera, CameraError, CameraIntrinsics, RgbdFrame};

pub const INTRINSICS: &str = "intrinsics.toml";
pub const INDEX: &str = "frames.csv";
const HEADER: &str = "index,timestamp_s,colour,depth";

#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    #[error(transparent)]
    Io(#[from] IoError),
    #[error(transparent)]
    Format(#[from] FormatError),
    #[error(transparent)]
    Perception(#[from] twinpick_perception::Error),
}

#[derive(Debug, Clone, PartialEq)]
struct Entry {
    timestamp_s: f64,
    colour: PathBuf,
    depth: PathBuf,
}

/// A recording played back frame by frame, in order; at its end, an error (or, looping, the
/// first frame again).
#[derive(Debug)]
pub struct RecordedCamera {
    dir: PathBuf,
    intrinsics: CameraIntrinsics,
    entries: Vec<Entry>,
    next: usize,
    looping: bool,
}

impl RecordedCamera {
    /// Reads the folder's intrinsics and index; the images are read as they are played.
    pub fn open(dir: &Path, looping: bool) -> Result<RecordedCamera, RecordingError> {
        let intrinsics = read_intrinsics(&dir.join(INTRINSICS))?;
        let index = dir.join(INDEX);
        let text = twinpick_files::read_text(&index, "read the recording's index")?;
        let mut lines = text.lines().enumerate();
        match lines.next() {
            Some((_, h)) if h.trim() == HEADER => {}
            other => {
                return Err(FormatError::new(
                    &index,
                    Location::Line(1),
                    format!(
                        "expected the header {HEADER:?}, got {:?}",
                        other.map_or("", |(_, h)| h)
                    ),
                )
                .into());
            }
        }
        let mut entries = Vec::new();
        for (i, line) in lines {
            if line.trim().is_empty() {
                continue;
            }
            let bad = |reason: String| FormatError::new(&index, Location::Line(i + 1), reason);
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            let [_, t, colour, depth] = fields.as_slice() else {
                return Err(bad(format!(
                    "expected 4 fields ({HEADER}), got {}",
                    fields.len()
                ))
                .into());
            };
            let timestamp_s: f64 = t
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| bad(format!("timestamp_s: expected seconds, got {t:?}")))?;
            if let Some(last) = entries.last().map(|e: &Entry| e.timestamp_s)
                && timestamp_s < last
            {
                return Err(bad(format!(
                    "timestamp_s: {timestamp_s} comes before the previous frame's {last}"
                ))
                .into());
            }
            entries.push(Entry {
                timestamp_s,
                colour: dir.join(colour),
                depth: dir.join(depth),
            });
        }
        if entries.is_empty() {
            return Err(FormatError::new(&index, Location::File, "no frames listed").into());
        }
        Ok(RecordedCamera {
            dir: dir.to_path_buf(),
            intrinsics,
            entries,
            next: 0,
            looping,
        })
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

impl Camera for RecordedCamera {
    fn capture(&mut self) -> Result<RgbdFrame, CameraError> {
        if self.next >= self.entries.len() {
            if !self.looping {
                return Err(CameraError::Disconnected(format!(
                    "{}: all {} recorded frames have been played",
                    self.dir.display(),
                    self.entries.len()
                )));
            }
            self.next = 0;
        }
        let entry = &self.entries[self.next];
        self.next += 1;
        let mut frame = read_rgbd_pair(Some(&entry.colour), &entry.depth, self.intrinsics)
            .map_err(|e| CameraError::Device(e.to_string()))?;
        frame.timestamp_secs = entry.timestamp_s;
        Ok(frame)
    }
}

/// Writes frames into a recording folder, the index kept whole after every frame.
#[derive(Debug)]
pub struct FrameWriter {
    dir: PathBuf,
    intrinsics: Option<CameraIntrinsics>,
    index: std::fs::File,
    written: usize,
}

impl FrameWriter {
    pub fn create(dir: &Path) -> Result<FrameWriter, RecordingError> {
        twinpick_files::create_dir(dir, "create the recording's folder")?;
        let path = dir.join(INDEX);
        let mut index = std::fs::File::create(&path)
            .map_err(|e| IoError::new("create the recording's index", &path, e))?;
        writeln!(index, "{HEADER}")
            .map_err(|e| IoError::new("write the recording's index", &path, e))?;
        Ok(FrameWriter {
            dir: dir.to_path_buf(),
            intrinsics: None,
            index,
            written: 0,
        })
    }

    /// Saves one frame; every frame of a recording has the first one's intrinsics.
    pub fn write(&mut self, frame: &RgbdFrame) -> Result<(), RecordingError> {
        let k = frame.intrinsics;
        match self.intrinsics {
            None => {
                let text = format!(
                    "fx = {}\nfy = {}\ncx = {}\ncy = {}\nwidth = {}\nheight = {}\n",
                    k.fx, k.fy, k.cx, k.cy, k.width, k.height
                );
                twinpick_files::write(&self.dir.join(INTRINSICS), "write the intrinsics", text)?;
                self.intrinsics = Some(k);
            }
            Some(first) if first != k => {
                return Err(FormatError::new(
                    self.dir.join(INTRINSICS),
                    Location::File,
                    format!(
                        "frame {} has intrinsics {k:?}, the recording {first:?}",
                        self.written
                    ),
                )
                .into());
            }
            Some(_) => {}
        }
        let n = self.written;
        let colour = format!("colour_{n:06}.png");
        let depth = format!("depth_{n:06}.png");
        let mm: Vec<u16> = (0..frame.depth.len())
            .map(|i| {
                frame.depth.metres_at(i).map_or(0, |z| {
                    (f64::from(z) * 1000.0).round().clamp(0.0, 65535.0) as u16
                })
            })
            .collect();
        write_depth_png(&self.dir.join(&depth), k.width, k.height, &mm)?;
        match &frame.rgb {
            Some(rgb) => write_rgb_png(&self.dir.join(&colour), rgb)?,
            None => {
                let grey = twinpick_perception::RgbImage {
                    width: k.width,
                    height: k.height,
                    pixels: vec![[0, 0, 0]; (k.width * k.height) as usize],
                };
                write_rgb_png(&self.dir.join(&colour), &grey)?;
            }
        }
        let path = self.dir.join(INDEX);
        writeln!(self.index, "{n},{},{colour},{depth}", frame.timestamp_secs)
            .and_then(|()| self.index.flush())
            .map_err(|e| IoError::new("write the recording's index", &path, e))?;
        self.written += 1;
        Ok(())
    }

    pub fn written(&self) -> usize {
        self.written
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use twinpick_perception::{DepthImage, RgbImage};

    fn frame(t: f64, z: u16) -> RgbdFrame {
        let k = CameraIntrinsics {
            width: 4,
            height: 3,
            ..CameraIntrinsics::XTION
        };
        RgbdFrame::new(
            k,
            DepthImage::Millimetres(vec![z; 12]),
            Some(RgbImage {
                width: 4,
                height: 3,
                pixels: vec![[10, 20, 30]; 12],
            }),
            t,
        )
        .expect("frame")
    }

    #[test]
    fn frames_play_back_as_they_were_recorded() {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut w = FrameWriter::create(dir.path()).expect("creates");
        w.write(&frame(0.5, 700)).expect("writes");
        w.write(&frame(0.6, 0)).expect("writes");
        let mut c = RecordedCamera::open(dir.path(), false).expect("opens");
        assert_eq!(c.len(), 2);
        assert_eq!(c.capture().expect("first"), frame(0.5, 700));
        assert_eq!(c.capture().expect("second"), frame(0.6, 0));
        let end = c.capture().expect_err("no third");
        assert!(end.to_string().contains("all 2 recorded frames"), "{end}");
    }

    #[test]
    fn a_bad_index_names_its_line_and_field() {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut w = FrameWriter::create(dir.path()).expect("creates");
        w.write(&frame(0.5, 700)).expect("writes");
        std::fs::write(
            dir.path().join(INDEX),
            format!("{HEADER}\n0,0.5,colour_000000.png,depth_000000.png\n1,soon,a.png,b.png\n"),
        )
        .expect("writes");
        let e = RecordedCamera::open(dir.path(), false)
            .expect_err("refused")
            .to_string();
        assert!(e.contains("line 3") && e.contains("timestamp_s"), "{e}");
        std::fs::write(dir.path().join(INDEX), "frame,time\n").expect("writes");
        let e = RecordedCamera::open(dir.path(), false)
            .expect_err("refused")
            .to_string();
        assert!(e.contains("line 1") && e.contains("header"), "{e}");
    }
}
