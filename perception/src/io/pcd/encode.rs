//! A cloud to PCD v0.7 bytes: the header from its fields, then ASCII lines or binary records,
//! organised (width x height, NaN where no point) when the cloud has pixel indices.

use super::PcdEncoding;
use crate::cloud::{ExtraField, PointCloud, ScalarKind};
use crate::error::{Error, Result};

/// The PCD bytes [`super::write`] would write.
pub fn encode(cloud: &PointCloud, encoding: PcdEncoding) -> Result<Vec<u8>> {
    let layout = match (&cloud.pixels, cloud.image_size) {
        (Some(pixels), Some(size)) => {
            let mut slot = vec![u32::MAX; size.pixel_count()];
            for (k, &p) in pixels.iter().enumerate() {
                let Some(s) = slot.get_mut(p as usize) else {
                    return Err(Error::Mismatch {
                        what: "organised cloud",
                        reason: format!(
                            "pixel index {p} outside the {}x{} image",
                            size.width, size.height
                        ),
                    });
                };
                *s = k as u32;
            }
            Some((size, slot))
        }
        _ => None,
    };
    let (width, height) = layout.as_ref().map_or((cloud.len(), 1), |(s, _)| {
        (s.width as usize, s.height as usize)
    });
    let total = width * height;
    let extras: Vec<&ExtraField> = cloud.fields.iter().collect();

    let mut names = vec!["x".to_string(), "y".into(), "z".into()];
    let mut sizes = vec!["4".to_string(); 3];
    let mut types = vec!["F".to_string(); 3];
    let mut counts = vec!["1".to_string(); 3];
    if cloud.colors.is_some() {
        // `rgba` as an unsigned integer, opaque: PCL reads an ASCII `rgb` float field as a
        // float value, not as the packed bits, so only the integer type survives every body.
        names.push("rgba".into());
        sizes.push("4".into());
        types.push("U".into());
        counts.push("1".into());
    }
    for f in &extras {
        names.push(f.name.clone());
        sizes.push(f.kind.size_bytes().to_string());
        types.push(
            match f.kind {
                ScalarKind::I8 | ScalarKind::I16 | ScalarKind::I32 => "I",
                ScalarKind::U8 | ScalarKind::U16 | ScalarKind::U32 => "U",
                ScalarKind::F32 | ScalarKind::F64 => "F",
            }
            .into(),
        );
        counts.push(f.count.to_string());
    }
    let mut out = format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {}\nSIZE {}\nTYPE {}\nCOUNT {}\nWIDTH {width}\nHEIGHT {height}\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {total}\nDATA {}\n",
        names.join(" "),
        sizes.join(" "),
        types.join(" "),
        counts.join(" "),
        match encoding {
            PcdEncoding::Ascii => "ascii",
            PcdEncoding::Binary => "binary",
        }
    )
    .into_bytes();

    let source = |slot: usize| -> Option<usize> {
        match &layout {
            Some((_, slots)) => (slots[slot] != u32::MAX).then_some(slots[slot] as usize),
            None => Some(slot),
        }
    };
    for slot in 0..total {
        let src = source(slot);
        let xyz = src.map_or([f32::NAN; 3], |k| cloud.points[k]);
        let rgb = cloud.colors.as_ref().map(|c| {
            src.map_or(0u32, |k| {
                let [r, g, b] = c[k];
                0xff00_0000 | (u32::from(r) << 16) | (u32::from(g) << 8) | u32::from(b)
            })
        });
        match encoding {
            PcdEncoding::Binary => {
                for v in xyz {
                    out.extend_from_slice(&v.to_le_bytes());
                }
                if let Some(rgb) = rgb {
                    out.extend_from_slice(&rgb.to_le_bytes());
                }
                for f in &extras {
                    for c in 0..f.count {
                        let v = src.map_or(if f.kind.is_float() { f64::NAN } else { 0.0 }, |k| {
                            f.values[k * f.count + c]
                        });
                        f.kind.encode_le(v, &mut out);
                    }
                }
            }
            PcdEncoding::Ascii => {
                let mut line: Vec<String> = xyz.iter().map(|v| fmt_f32(*v)).collect();
                if let Some(rgb) = rgb {
                    line.push(rgb.to_string());
                }
                for f in &extras {
                    for c in 0..f.count {
                        let v = src.map_or(if f.kind.is_float() { f64::NAN } else { 0.0 }, |k| {
                            f.values[k * f.count + c]
                        });
                        line.push(match f.kind {
                            ScalarKind::F32 => fmt_f32(v as f32),
                            ScalarKind::F64 => {
                                if v.is_nan() {
                                    "nan".into()
                                } else {
                                    format!("{v}")
                                }
                            }
                            _ => format!("{}", v.round() as i64),
                        });
                    }
                }
                out.extend_from_slice(line.join(" ").as_bytes());
                out.push(b'\n');
            }
        }
    }
    Ok(out)
}

/// Shortest text that parses back to the same f32, `nan` for NaN as PCL writes it.
fn fmt_f32(v: f32) -> String {
    if v.is_nan() {
        "nan".into()
    } else {
        format!("{v}")
    }
}
