//! A cloud to PLY bytes: a vertex element with x y z, colour and the single-valued extra
//! fields, in ASCII or little-endian binary.

use super::PlyEncoding;
use super::header::type_name;
use crate::cloud::{ExtraField, PointCloud};

/// PLY bytes of the cloud's vertices, colour and single-valued extra fields.
pub fn encode(cloud: &PointCloud, encoding: PlyEncoding) -> Vec<u8> {
    let extras: Vec<&ExtraField> = cloud.fields.iter().filter(|f| f.count == 1).collect();
    let mut header = format!(
        "ply\nformat {} 1.0\ncomment written by twinpick\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n",
        match encoding {
            PlyEncoding::Ascii => "ascii",
            PlyEncoding::BinaryLittleEndian => "binary_little_endian",
        },
        cloud.len()
    );
    if cloud.colors.is_some() {
        header.push_str("property uchar red\nproperty uchar green\nproperty uchar blue\n");
    }
    for f in &extras {
        header.push_str(&format!("property {} {}\n", type_name(f.kind), f.name));
    }
    header.push_str("end_header\n");
    let mut out = header.into_bytes();
    for (i, p) in cloud.points.iter().enumerate() {
        match encoding {
            PlyEncoding::BinaryLittleEndian => {
                for v in p {
                    out.extend_from_slice(&v.to_le_bytes());
                }
                if let Some(c) = &cloud.colors {
                    out.extend_from_slice(&c[i]);
                }
                for f in &extras {
                    f.kind.encode_le(f.values[i], &mut out);
                }
            }
            PlyEncoding::Ascii => {
                let mut line = format!("{} {} {}", p[0], p[1], p[2]);
                if let Some(c) = &cloud.colors {
                    line.push_str(&format!(" {} {} {}", c[i][0], c[i][1], c[i][2]));
                }
                for f in &extras {
                    if f.kind.is_float() {
                        line.push_str(&format!(" {}", f.values[i]));
                    } else {
                        line.push_str(&format!(" {}", f.values[i].round() as i64));
                    }
                }
                line.push('\n');
                out.extend_from_slice(line.as_bytes());
            }
        }
    }
    out
}
