//! The point cloud every stage passes along.
//!
//! A cloud is dense: it holds finite points only. A cloud that came from an image (an organised
//! PCD, a depth frame) remembers the image size and, for each point, the pixel it came from, so
//! clusters map back to image regions and an organised file can be written back with its holes.

use serde::{Deserialize, Serialize};

/// Width and height of the image a cloud was taken from.
pub use twinpick_frame::ImageSize;

/// Storage type of a per-point field, as the file declared it (kept so a write reproduces it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ScalarKind {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl ScalarKind {
    pub fn size_bytes(self) -> usize {
        match self {
            ScalarKind::I8 | ScalarKind::U8 => 1,
            ScalarKind::I16 | ScalarKind::U16 => 2,
            ScalarKind::I32 | ScalarKind::U32 | ScalarKind::F32 => 4,
            ScalarKind::F64 => 8,
        }
    }

    /// Decodes one little-endian value; `bytes` holds exactly `size_bytes()` bytes.
    pub(crate) fn decode_le(self, bytes: &[u8]) -> f64 {
        let mut b8 = [0u8; 8];
        b8[..bytes.len()].copy_from_slice(bytes);
        match self {
            ScalarKind::I8 => f64::from(b8[0] as i8),
            ScalarKind::U8 => f64::from(b8[0]),
            ScalarKind::I16 => f64::from(i16::from_le_bytes([b8[0], b8[1]])),
            ScalarKind::U16 => f64::from(u16::from_le_bytes([b8[0], b8[1]])),
            ScalarKind::I32 => f64::from(i32::from_le_bytes([b8[0], b8[1], b8[2], b8[3]])),
            ScalarKind::U32 => f64::from(u32::from_le_bytes([b8[0], b8[1], b8[2], b8[3]])),
            ScalarKind::F32 => f64::from(f32::from_le_bytes([b8[0], b8[1], b8[2], b8[3]])),
            ScalarKind::F64 => f64::from_le_bytes(b8),
        }
    }

    /// Appends one value little-endian; values are rounded and saturated to integer kinds.
    pub(crate) fn encode_le(self, value: f64, out: &mut Vec<u8>) {
        match self {
            ScalarKind::I8 => out.push((value.round() as i8) as u8),
            ScalarKind::U8 => out.push(value.round() as u8),
            ScalarKind::I16 => out.extend_from_slice(&(value.round() as i16).to_le_bytes()),
            ScalarKind::U16 => out.extend_from_slice(&(value.round() as u16).to_le_bytes()),
            ScalarKind::I32 => out.extend_from_slice(&(value.round() as i32).to_le_bytes()),
            ScalarKind::U32 => out.extend_from_slice(&(value.round() as u32).to_le_bytes()),
            ScalarKind::F32 => out.extend_from_slice(&(value as f32).to_le_bytes()),
            ScalarKind::F64 => out.extend_from_slice(&value.to_le_bytes()),
        }
    }

    pub fn is_float(self) -> bool {
        matches!(self, ScalarKind::F32 | ScalarKind::F64)
    }
}

/// A per-point field other than position and colour (a label, normals, intensity...).
#[derive(Debug, Clone, PartialEq)]
pub struct ExtraField {
    pub name: String,
    pub kind: ScalarKind,
    /// Values per point (PCD's COUNT); `values.len() == count * points`.
    pub count: usize,
    pub values: Vec<f64>,
}

impl ExtraField {
    /// The field's first value for point `i`.
    pub fn value(&self, i: usize) -> f64 {
        self.values[i * self.count]
    }
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointCloud {
    /// Positions in metres, all finite.
    pub points: Vec<[f32; 3]>,
    /// 8-bit RGB per point, when the source had colour.
    pub colors: Option<Vec<[u8; 3]>>,
    /// Row-major pixel index (`v * width + u`) per point, when the source was an image.
    pub pixels: Option<Vec<u32>>,
    pub image_size: Option<ImageSize>,
    pub fields: Vec<ExtraField>,
}

impl PointCloud {
    pub fn from_points(points: Vec<[f32; 3]>) -> Self {
        PointCloud {
            points,
            ..Default::default()
        }
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    pub fn field(&self, name: &str) -> Option<&ExtraField> {
        self.fields.iter().find(|f| f.name == name)
    }

    /// A new cloud holding the given points, in that order, with every channel.
    pub fn select(&self, indices: &[u32]) -> PointCloud {
        let pick = |i: &u32| *i as usize;
        PointCloud {
            points: indices.iter().map(|i| self.points[pick(i)]).collect(),
            colors: self
                .colors
                .as_ref()
                .map(|c| indices.iter().map(|i| c[pick(i)]).collect()),
            pixels: self
                .pixels
                .as_ref()
                .map(|p| indices.iter().map(|i| p[pick(i)]).collect()),
            image_size: self.image_size,
            fields: self
                .fields
                .iter()
                .map(|f| ExtraField {
                    name: f.name.clone(),
                    kind: f.kind,
                    count: f.count,
                    values: indices
                        .iter()
                        .flat_map(|i| {
                            f.values[pick(i) * f.count..(pick(i) + 1) * f.count]
                                .iter()
                                .copied()
                        })
                        .collect(),
                })
                .collect(),
        }
    }
}

/// Mean of a set of points, accumulated in f64; `None` for an empty set.
pub fn mean_of<'a>(points: impl Iterator<Item = &'a [f32; 3]>) -> Option<[f64; 3]> {
    let mut sum = [0.0f64; 3];
    let mut n = 0usize;
    for p in points {
        for k in 0..3 {
            sum[k] += f64::from(p[k]);
        }
        n += 1;
    }
    (n > 0).then(|| sum.map(|s| s / n as f64))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn select_keeps_every_channel_in_order() {
        let cloud = PointCloud {
            points: vec![[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [2.0, 0.0, 1.0]],
            colors: Some(vec![[1, 1, 1], [2, 2, 2], [3, 3, 3]]),
            pixels: Some(vec![10, 11, 12]),
            image_size: Some(ImageSize {
                width: 4,
                height: 4,
            }),
            fields: vec![ExtraField {
                name: "normal".into(),
                kind: ScalarKind::F32,
                count: 2,
                values: vec![0.0, 0.1, 1.0, 1.1, 2.0, 2.1],
            }],
        };
        let sub = cloud.select(&[2, 0]);
        assert_eq!(sub.points, vec![[2.0, 0.0, 1.0], [0.0, 0.0, 1.0]]);
        assert_eq!(sub.colors, Some(vec![[3, 3, 3], [1, 1, 1]]));
        assert_eq!(sub.pixels, Some(vec![12, 10]));
        assert_eq!(sub.fields[0].values, vec![2.0, 2.1, 0.0, 0.1]);
    }

    #[test]
    fn scalar_kinds_round_trip() {
        for (kind, v) in [
            (ScalarKind::I8, -5.0),
            (ScalarKind::U16, 65535.0),
            (ScalarKind::I32, -70000.0),
            (ScalarKind::U32, 4_000_000_000.0),
            (ScalarKind::F32, 0.25),
            (ScalarKind::F64, 1e-300),
        ] {
            let mut buf = Vec::new();
            kind.encode_le(v, &mut buf);
            assert_eq!(buf.len(), kind.size_bytes());
            assert_eq!(kind.decode_le(&buf), v);
        }
    }
}
