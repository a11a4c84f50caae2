//! PCL's PCD format, v0.7: ASCII, binary and binary_compressed bodies.
//!
//! Reading keeps `x y z`, colour from `rgb`/`rgba` (packed 0x00RRGGBB in 4 bytes, whatever the
//! declared type) and every other field by name (`label`, normals...); `_` padding fields are
//! skipped. Points with a non-finite coordinate are dropped; for an organised cloud (height
//! above 1) the survivors keep their pixel index, so writing reproduces the holes as NaN.

use super::lzf;
use crate::cloud::{ExtraField, ImageSize, PointCloud, ScalarKind};
use crate::error::{Error, Location, Result};
use std::path::Path;

/// Body encoding for [`write()`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PcdEncoding {
    Ascii,
    Binary,
}

#[derive(Debug, Clone)]
struct Field {
    name: String,
    size: usize,
    kind: ScalarKind,
    count: usize,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Body {
    Ascii,
    Binary,
    Compressed,
}

struct Header {
    fields: Vec<Field>,
    width: usize,
    height: usize,
    points: usize,
    body: Body,
    /// Byte offset where the body starts.
    body_offset: usize,
    /// Line number (1-based) of the first body line, for ASCII errors.
    body_line: usize,
}

pub fn read(path: &Path) -> Result<PointCloud> {
    let bytes = std::fs::read(path).map_err(|e| Error::io("read point cloud", path, e))?;
    parse(&bytes, path)
}

/// Parses a PCD file already in memory; `path` only names it in errors.
pub fn parse(bytes: &[u8], path: &Path) -> Result<PointCloud> {
    let header = parse_header(bytes, path)?;
    let body = &bytes[header.body_offset..];
    let columns = match header.body {
        Body::Ascii => read_ascii(body, &header, path)?,
        Body::Binary => read_binary(body, &header, path)?,
        Body::Compressed => read_compressed(body, &header, path)?,
    };
    assemble(columns, &header, path)
}

fn kind_of(size: usize, ty: &str) -> Option<ScalarKind> {
    Some(match (ty, size) {
        ("I", 1) => ScalarKind::I8,
        ("U", 1) => ScalarKind::U8,
        ("I", 2) => ScalarKind::I16,
        ("U", 2) => ScalarKind::U16,
        ("I", 4) => ScalarKind::I32,
        ("U", 4) => ScalarKind::U32,
        ("F", 4) => ScalarKind::F32,
        ("F", 8) => ScalarKind::F64,
        _ => return None,
    })
}

fn parse_header(bytes: &[u8], path: &Path) -> Result<Header> {
    let mut names: Option<Vec<String>> = None;
    let mut sizes: Option<(usize, Vec<usize>)> = None;
    let mut types: Option<(usize, Vec<String>)> = None;
    let mut counts: Option<(usize, Vec<usize>)> = None;
    let mut width = None;
    let mut height = None;
    let mut points = None;
    let mut offset = 0usize;
    let mut line_no = 0usize;
    loop {
        if offset >= bytes.len() {
            return Err(Error::format(
                path,
                Location::Line(line_no),
                "header ends without a DATA line",
            ));
        }
        let end = bytes[offset..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |p| offset + p);
        line_no += 1;
        let line_bytes = &bytes[offset..end];
        offset = (end + 1).min(bytes.len());
        let Ok(line) = std::str::from_utf8(line_bytes) else {
            return Err(Error::format(
                path,
                Location::Line(line_no),
                "header line is not text",
            ));
        };
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut tokens = line.split_whitespace();
        let key = tokens.next().unwrap_or_default().to_ascii_uppercase();
        let rest: Vec<&str> = tokens.collect();
        let here = Location::Line(line_no);
        let parse_usizes = |what: &str| -> Result<Vec<usize>> {
            rest.iter()
                .map(|t| {
                    t.parse::<usize>().map_err(|_| {
                        Error::format(
                            path,
                            here.clone(),
                            format!("{what}: expected a non-negative integer, got `{t}`"),
                        )
                    })
                })
                .collect()
        };
        match key.as_str() {
            "VERSION" | "VIEWPOINT" => {}
            "FIELDS" | "COLUMNS" => names = Some(rest.iter().map(|s| s.to_string()).collect()),
            "SIZE" => sizes = Some((line_no, parse_usizes("SIZE")?)),
            "TYPE" => {
                types = Some((
                    line_no,
                    rest.iter().map(|s| s.to_ascii_uppercase()).collect(),
                ))
            }
            "COUNT" => counts = Some((line_no, parse_usizes("COUNT")?)),
            "WIDTH" | "HEIGHT" | "POINTS" => {
                let v = parse_usizes(&key)?;
                let [v] = v[..] else {
                    return Err(Error::format(
                        path,
                        here,
                        format!("{key}: expected one integer"),
                    ));
                };
                match key.as_str() {
                    "WIDTH" => width = Some(v),
                    "HEIGHT" => height = Some(v),
                    _ => points = Some((line_no, v)),
                }
            }
            "DATA" => {
                let body = match rest.first().map(|s| s.to_ascii_lowercase()).as_deref() {
                    Some("ascii") => Body::Ascii,
                    Some("binary") => Body::Binary,
                    Some("binary_compressed") => Body::Compressed,
                    other => {
                        return Err(Error::format(
                            path,
                            here,
                            format!(
                                "DATA: expected ascii, binary or binary_compressed, got `{}`",
                                other.unwrap_or("")
                            ),
                        ));
                    }
                };
                let Some(names) = names else {
                    return Err(Error::format(path, here, "no FIELDS line before DATA"));
                };
                let n = names.len();
                let Some((size_line, sizes)) = sizes else {
                    return Err(Error::format(path, here, "no SIZE line before DATA"));
                };
                let Some((type_line, types)) = types else {
                    return Err(Error::format(path, here, "no TYPE line before DATA"));
                };
                let (count_line, counts) = counts.unwrap_or((line_no, vec![1; n]));
                for (what, line, len) in [
                    ("SIZE", size_line, sizes.len()),
                    ("TYPE", type_line, types.len()),
                    ("COUNT", count_line, counts.len()),
                ] {
                    if len != n {
                        return Err(Error::format(
                            path,
                            Location::Line(line),
                            format!("{what} has {len} entries, FIELDS has {n}"),
                        ));
                    }
                }
                let mut fields = Vec::with_capacity(n);
                for i in 0..n {
                    let Some(kind) = kind_of(sizes[i], &types[i]) else {
                        return Err(Error::format(
                            path,
                            Location::Line(type_line),
                            format!(
                                "field `{}`: unsupported type {} of size {} (expected I1/2/4, U1/2/4, F4 or F8)",
                                names[i], types[i], sizes[i]
                            ),
                        ));
                    };
                    if counts[i] == 0 {
                        return Err(Error::format(
                            path,
                            Location::Line(count_line),
                            format!("field `{}`: COUNT must be at least 1", names[i]),
                        ));
                    }
                    fields.push(Field {
                        name: names[i].clone(),
                        size: sizes[i],
                        kind,
                        count: counts[i],
                    });
                }
                for axis in ["x", "y", "z"] {
                    match fields.iter().find(|f| f.name == axis) {
                        None => {
                            return Err(Error::format(
                                path,
                                Location::Line(line_no),
                                format!("no `{axis}` field: a point cloud needs x, y and z"),
                            ));
                        }
                        Some(f) if !f.kind.is_float() || f.count != 1 => {
                            return Err(Error::format(
                                path,
                                Location::Line(type_line),
                                format!("field `{axis}` must be one F4 or F8 value"),
                            ));
                        }
                        Some(_) => {}
                    }
                }
                let Some(width) = width else {
                    return Err(Error::format(path, here, "no WIDTH line before DATA"));
                };
                let height = height.unwrap_or(1);
                let (points_line, points) = points.unwrap_or((line_no, width * height));
                if width.checked_mul(height) != Some(points) {
                    return Err(Error::format(
                        path,
                        Location::Line(points_line),
                        format!(
                            "header counts disagree: WIDTH {width} x HEIGHT {height} != POINTS {points}"
                        ),
                    ));
                }
                return Ok(Header {
                    fields,
                    width,
                    height,
                    points,
                    body,
                    body_offset: offset,
                    body_line: line_no + 1,
                });
            }
            _ => {
                return Err(Error::format(
                    path,
                    here,
                    format!("unknown header keyword `{key}`"),
                ));
            }
        }
    }
}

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

fn read_binary(body: &[u8], header: &Header, path: &Path) -> Result<Columns> {
    let step = point_step(header);
    let needed = step.saturating_mul(header.points);
    if body.len() < needed {
        return Err(Error::format(
            path,
            Location::Byte(header.body_offset + body.len()),
            format!(
                "truncated binary data: {} points of {step} bytes need {needed} bytes, the file has {}",
                header.points,
                body.len()
            ),
        ));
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

fn read_compressed(body: &[u8], header: &Header, path: &Path) -> Result<Columns> {
    let at = |off: usize| Location::Byte(header.body_offset + off);
    if body.len() < 8 {
        return Err(Error::format(
            path,
            at(body.len()),
            "truncated binary_compressed data: the two size words are missing",
        ));
    }
    let compressed = u32::from_le_bytes([body[0], body[1], body[2], body[3]]) as usize;
    let uncompressed = u32::from_le_bytes([body[4], body[5], body[6], body[7]]) as usize;
    let step = point_step(header);
    let needed = step.saturating_mul(header.points);
    if uncompressed != needed {
        return Err(Error::format(
            path,
            at(4),
            format!(
                "uncompressed size {uncompressed} disagrees with the header: {} points of {step} bytes = {needed}",
                header.points
            ),
        ));
    }
    let Some(block) = body.get(8..8 + compressed) else {
        return Err(Error::format(
            path,
            at(body.len()),
            format!(
                "truncated binary_compressed data: {compressed} compressed bytes declared, {} present",
                body.len() - 8
            ),
        ));
    };
    let raw = lzf::decompress(block, uncompressed).map_err(|e| {
        Error::format(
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

fn read_ascii(body: &[u8], header: &Header, path: &Path) -> Result<Columns> {
    let Ok(text) = std::str::from_utf8(body) else {
        return Err(Error::format(
            path,
            Location::Line(header.body_line),
            "ASCII data is not text",
        ));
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
            return Err(Error::format(
                path,
                Location::Line(line_no),
                format!(
                    "more data lines than the {} POINTS in the header",
                    header.points
                ),
            ));
        }
        let mut tokens = line.split_whitespace();
        for (f, column) in header.fields.iter().zip(columns.iter_mut()) {
            for _ in 0..f.count {
                let Some(tok) = tokens.next() else {
                    return Err(Error::format(
                        path,
                        Location::Line(line_no),
                        format!(
                            "expected {values_per_point} values per point, the line ends early at field `{}`",
                            f.name
                        ),
                    ));
                };
                column.push(parse_ascii_value(tok, f).ok_or_else(|| {
                    Error::format(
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
            return Err(Error::format(
                path,
                Location::Line(line_no),
                format!("more than the {values_per_point} values per point the header declares"),
            ));
        }
        read += 1;
    }
    if read != header.points {
        return Err(Error::format(
            path,
            Location::Point(read),
            format!(
                "truncated ASCII data: {read} points of the {} in the header",
                header.points
            ),
        ));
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

fn assemble(columns: Columns, header: &Header, path: &Path) -> Result<PointCloud> {
    let col = |name: &str| header.fields.iter().position(|f| f.name == name);
    let (Some(ix), Some(iy), Some(iz)) = (col("x"), col("y"), col("z")) else {
        return Err(Error::format(path, Location::File, "missing x, y or z"));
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
        return Err(Error::format(
            path,
            Location::File,
            format!("no finite point among the {} in the file", header.points),
        ));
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

/// Writes `cloud` as PCD v0.7. A cloud with an image size and pixel indices is written
/// organised (width x height, NaN where no point), any other as one row.
pub fn write(cloud: &PointCloud, path: &Path, encoding: PcdEncoding) -> Result<()> {
    let bytes = encode(cloud, encoding)?;
    std::fs::write(path, bytes).map_err(|e| Error::io("write point cloud", path, e))
}

/// The PCD bytes [`write()`] would write.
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

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("test.pcd")
    }

    const ASCII: &str = "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb label\nSIZE 4 4 4 4 4\nTYPE F F F F U\nCOUNT 1 1 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n0 0 1 16711680 7\nnan nan nan 0 0\n1.5 -2 3 255 9\n";

    #[test]
    fn ascii_with_colour_label_and_nan() {
        let cloud = parse(ASCII.as_bytes(), p()).expect("valid file");
        assert_eq!(cloud.points, vec![[0.0, 0.0, 1.0], [1.5, -2.0, 3.0]]);
        assert_eq!(cloud.colors, Some(vec![[255, 0, 0], [0, 0, 255]]));
        let label = cloud.field("label").expect("label kept");
        assert_eq!(label.values, vec![7.0, 9.0]);
        assert!(cloud.pixels.is_none());
    }

    #[test]
    fn binary_round_trip_of_an_organised_cloud() {
        let cloud = PointCloud {
            points: vec![[0.1, 0.2, 0.3], [1.0, 2.0, 3.0]],
            colors: Some(vec![[1, 2, 3], [200, 100, 50]]),
            pixels: Some(vec![1, 5]),
            image_size: Some(ImageSize {
                width: 3,
                height: 2,
            }),
            fields: vec![ExtraField {
                name: "label".into(),
                kind: ScalarKind::U32,
                count: 1,
                values: vec![21.0, 4_000_000_000.0],
            }],
        };
        for enc in [PcdEncoding::Binary, PcdEncoding::Ascii] {
            let bytes = encode(&cloud, enc).expect("encodes");
            let back = parse(&bytes, p()).expect("reads back");
            assert_eq!(back, cloud, "{enc:?}");
        }
    }

    #[test]
    fn malformed_headers_name_the_line() {
        let cases = [
            (
                ASCII.replace("POINTS 3", "POINTS 4"),
                "header counts disagree",
                10,
            ),
            (
                ASCII.replace("TYPE F F F F U", "TYPE F F F Q U"),
                "unsupported type",
                5,
            ),
            (
                ASCII.replace("SIZE 4 4 4 4 4", "SIZE 4 4 4 4"),
                "SIZE has 4 entries",
                4,
            ),
            (
                ASCII.replace("DATA ascii", "DATA zip"),
                "DATA: expected",
                11,
            ),
            (
                ASCII.replace("1.5 -2 3 255 9\n", ""),
                "truncated ASCII data",
                0,
            ),
            (
                ASCII.replace("0 0 1 16711680 7", "0 0 1 16711680"),
                "ends early",
                12,
            ),
            (
                ASCII.replace("0 0 1 16711680 7", "0 0 one 16711680 7"),
                "`one` is not",
                12,
            ),
        ];
        for (text, expect, line) in cases {
            let err = parse(text.as_bytes(), p()).unwrap_err().to_string();
            assert!(err.contains(expect), "{err}");
            if line > 0 {
                assert!(err.starts_with(&format!("line {line}:")), "{err}");
            }
            assert!(err.ends_with("test.pcd"), "{err}");
        }
    }

    #[test]
    fn nan_only_cloud_is_an_error() {
        let text = ASCII
            .replace("0 0 1 16711680 7", "nan 0 1 0 0")
            .replace("1.5 -2 3 255 9", "1 nan 3 0 0");
        let err = parse(text.as_bytes(), p()).unwrap_err().to_string();
        assert!(err.contains("no finite point"), "{err}");
    }

    #[test]
    fn truncated_binary_names_the_offset() {
        let cloud = PointCloud::from_points(vec![[1.0, 2.0, 3.0]; 4]);
        let bytes = encode(&cloud, PcdEncoding::Binary).expect("encodes");
        let err = parse(&bytes[..bytes.len() - 5], p())
            .unwrap_err()
            .to_string();
        assert!(err.contains("truncated binary data"), "{err}");
        assert!(err.starts_with("byte "), "{err}");
    }
}
