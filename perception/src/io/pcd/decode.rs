//! PCD bodies to a cloud: ASCII lines, binary records and LZF-compressed field columns, each
//! decoded into one column of values per field, then assembled into the cloud's points,
//! colours, pixel indices and extra fields.

use super::header::{Field, Header};
use crate::cloud::{ExtraField, ImageSize, PointCloud, ScalarKind};
use crate::error::{FormatError, Location, Result};
use crate::io::lzf;
use std::path::Path;

fn point_step(header: &Header) -> usize {
    header.fields.iter().fold(0usize, |acc, f| {
        acc.saturating_add(f.size.saturating_mul(f.count))
    })
}

/// One decoded column per field: `count` values per point.
type Columns = Vec<Vec<f64>>;

fn decode_column(
    field: &Field,
    points: usize,
    mut element: impl FnMut(usize, usize) -> [u8; 8],
) -> Vec<f64> {
    let mut out = Vec::with_capacity(points * field.count);
    let raw_colour = is_colour(&field.name);
    for p in 0..points {
        for c in 0..field.count {
            let b = element(p, c);
            let bytes = &b[..field.size];
            if raw_colour && field.size == 4 {
                // Packed colour: the bit pattern is the value, whatever TYPE says.
                out.push(f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])));
            } else {
                out.push(field.kind.decode_le(bytes));
            }
        }
    }
    out
}

fn is_colour(name: &str) -> bool {
    name == "rgb" || name == "rgba"
}

pub(super) fn read_binary(body: &[u8], header: &Header, path: &Path) -> Result<Columns> {
    let step = point_step(header);
    let needed = step.saturating_mul(header.points);
    if body.len() < needed {
        return Err(FormatError::new(
            path,
            Location::Byte(header.body_offset + body.len()),
            format!(
                "truncated binary data: {} points of {step} bytes need {needed} bytes, the file has {}",
                header.points,
                body.len()
            ),
        ).into());
    }
    let mut columns = Vec::with_capacity(header.fields.len());
    let mut field_offset = 0usize;
    for f in &header.fields {
        let fo = field_offset;
        columns.push(decode_column(f, header.points, |p, c| {
            let at = p * step + fo + c * f.size;
            let mut b = [0u8; 8];
            b[..f.size].copy_from_slice(&body[at..at + f.size]);
            b
        }));
        field_offset += f.size * f.count;
    }
    Ok(columns)
}

pub(super) fn read_compressed(body: &[u8], header: &Header, path: &Path) -> Result<Columns> {
    let at = |off: usize| Location::Byte(header.body_offset + off);
    if body.len() < 8 {
        return Err(FormatError::new(
            path,
            at(body.len()),
            "truncated binary_compressed data: the two size words are missing",
        )
        .into());
    }
    let compressed = u32::from_le_bytes([body[0], body[1], body[2], body[3]]) as usize;
    let uncompressed = u32::from_le_bytes([body[4], body[5], body[6], body[7]]) as usize;
    let step = point_step(header);
    let needed = step.saturating_mul(header.points);
    if uncompressed != needed {
        return Err(FormatError::new(
            path,
            at(4),
            format!(
                "uncompressed size {uncompressed} disagrees with the header: {} points of {step} bytes = {needed}",
                header.points
            ),
        ).into());
    }
    let Some(block) = body.get(8..8 + compressed) else {
        return Err(FormatError::new(
            path,
            at(body.len()),
            format!(
                "truncated binary_compressed data: {compressed} compressed bytes declared, {} present",
                body.len() - 8
            ),
        ).into());
    };
    let raw = lzf::decompress(block, uncompressed).map_err(|e| {
        FormatError::new(
            path,
            at(8 + e.at),
            format!("corrupt LZF block: {}", e.reason),
        )
    })?;
    // Field-major layout: all points' values of the first field, then the next field...
    let mut columns = Vec::with_capacity(header.fields.len());
    let mut field_start = 0usize;
    for f in &header.fields {
        let start = field_start;
        let elem = f.size * f.count;
        columns.push(decode_column(f, header.points, |p, c| {
            let at = start + p * elem + c * f.size;
            let mut b = [0u8; 8];
            b[..f.size].copy_from_slice(&raw[at..at + f.size]);
            b
        }));
        field_start += elem * header.points;
    }
    Ok(columns)
}

pub(super) fn read_ascii(body: &[u8], header: &Header, path: &Path) -> Result<Columns> {
    let Ok(text) = std::str::from_utf8(body) else {
        return Err(FormatError::new(
            path,
            Location::Line(header.body_line),
            "ASCII data is not text",
        )
        .into());
    };
    let values_per_point = header
        .fields
        .iter()
        .fold(0usize, |acc, f| acc.saturating_add(f.count));
    // Capacity from the text's size, not the header's claim.
    let mut columns: Columns = header
        .fields
        .iter()
        .map(|f| Vec::with_capacity(header.points.saturating_mul(f.count).min(body.len() / 2)))
        .collect();
    let mut read = 0usize;
    for (k, line) in text.lines().enumerate() {
        let line_no = header.body_line + k;
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        if read == header.points {
            return Err(FormatError::new(
                path,
                Location::Line(line_no),
                format!(
                    "more data lines than the {} POINTS in the header",
                    header.points
                ),
            )
            .into());
        }
        let mut tokens = line.split_whitespace();
        for (f, column) in header.fields.iter().zip(columns.iter_mut()) {
            for _ in 0..f.count {
                let Some(tok) = tokens.next() else {
                    return Err(FormatError::new(
                        path,
                        Location::Line(line_no),
                        format!(
                            "expected {values_per_point} values per point, the line ends early at field `{}`",
                            f.name
                        ),
                    ).into());
                };
                column.push(parse_ascii_value(tok, f).ok_or_else(|| {
                    FormatError::new(
                        path,
                        Location::Line(line_no),
                        format!(
                            "field `{}`: `{tok}` is not a valid {:?} value",
                            f.name, f.kind
                        ),
                    )
                })?);
            }
        }
        if tokens.next().is_some() {
            return Err(FormatError::new(
                path,
                Location::Line(line_no),
                format!("more than the {values_per_point} values per point the header declares"),
            )
            .into());
        }
        read += 1;
    }
    if read != header.points {
        return Err(FormatError::new(
            path,
            Location::Point(read),
            format!(
                "truncated ASCII data: {read} points of the {} in the header",
                header.points
            ),
        )
        .into());
    }
    Ok(columns)
}

fn parse_ascii_value(tok: &str, f: &Field) -> Option<f64> {
    if is_colour(&f.name) && f.size == 4 {
        // PCL writes packed colour as an integer; older files hold the float with those bits.
        if let Ok(v) = tok.parse::<u32>() {
            return Some(f64::from(v));
        }
        return tok.parse::<f32>().ok().map(|v| f64::from(v.to_bits()));
    }
    let v: f64 = if f.kind.is_float() {
        let v = tok.parse::<f64>().ok()?;
        if tok.eq_ignore_ascii_case("nan") {
            f64::NAN
        } else {
            v
        }
    } else {
        let v = tok.parse::<i64>().ok()? as f64;
        let (lo, hi) = match f.kind {
            ScalarKind::I8 => (-128.0, 127.0),
            ScalarKind::U8 => (0.0, 255.0),
            ScalarKind::I16 => (-32768.0, 32767.0),
            ScalarKind::U16 => (0.0, 65535.0),
            ScalarKind::I32 => (f64::from(i32::MIN), f64::from(i32::MAX)),
            _ => (0.0, f64::from(u32::MAX)),
        };
        if v < lo || v > hi {
            return None;
        }
        v
    };
    Some(v)
}

pub(super) fn assemble(columns: Columns, header: &Header, path: &Path) -> Result<PointCloud> {
    let col = |name: &str| header.fields.iter().position(|f| f.name == name);
    let (Some(ix), Some(iy), Some(iz)) = (col("x"), col("y"), col("z")) else {
        return Err(FormatError::new(path, Location::File, "missing x, y or z").into());
    };
    let colour = col("rgb").or_else(|| col("rgba"));
    let organised = header.height > 1;
    let mut keep: Vec<u32> = Vec::with_capacity(header.points);
    let mut points = Vec::with_capacity(header.points);
    let xyz = columns[ix].iter().zip(&columns[iy]).zip(&columns[iz]);
    for (i, ((&x, &y), &z)) in xyz.enumerate() {
        // Finite as f32, the type clouds are kept in: a double beyond its range is no point.
        let p = [x, y, z].map(|v| v as f32);
        if p.iter().all(|v| v.is_finite()) {
            points.push(p);
            keep.push(i as u32);
        }
    }
    if points.is_empty() {
        return Err(FormatError::new(
            path,
            Location::File,
            format!("no finite point among the {} in the file", header.points),
        )
        .into());
    }
    let colors = colour.map(|c| {
        keep.iter()
            .map(|&i| {
                let v = columns[c][i as usize] as u32;
                [(v >> 16) as u8, (v >> 8) as u8, v as u8]
            })
            .collect()
    });
    let fields = header
        .fields
        .iter()
        .enumerate()
        .filter(|(k, f)| ![ix, iy, iz].contains(k) && Some(*k) != colour && f.name != "_")
        .map(|(k, f)| ExtraField {
            name: f.name.clone(),
            kind: f.kind,
            count: f.count,
            values: keep
                .iter()
                .flat_map(|&i| {
                    let i = i as usize;
                    columns[k][i * f.count..(i + 1) * f.count].iter().copied()
                })
                .collect(),
        })
        .collect();
    Ok(PointCloud {
        points,
        colors,
        pixels: organised.then_some(keep),
        image_size: organised.then_some(ImageSize {
            width: header.width as u32,
            height: header.height as u32,
        }),
        fields,
    })
}
