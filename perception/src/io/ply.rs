//! PLY clouds: `ascii 1.0` and `binary_little_endian 1.0`, the `vertex` element's x y z, optional
//! `red green blue` (uchar) and every other scalar vertex property by name. Other elements
//! (faces, edges) are read past and dropped.

use crate::cloud::{ExtraField, PointCloud, ScalarKind};
use crate::error::{Error, Location, Result};
use std::path::Path;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlyEncoding {
    Ascii,
    BinaryLittleEndian,
}

#[derive(Debug, Clone)]
enum Property {
    Scalar { name: String, kind: ScalarKind },
    List { count: ScalarKind, item: ScalarKind },
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

fn kind_of(name: &str) -> Option<ScalarKind> {
    Some(match name {
        "char" | "int8" => ScalarKind::I8,
        "uchar" | "uint8" => ScalarKind::U8,
        "short" | "int16" => ScalarKind::I16,
        "ushort" | "uint16" => ScalarKind::U16,
        "int" | "int32" => ScalarKind::I32,
        "uint" | "uint32" => ScalarKind::U32,
        "float" | "float32" => ScalarKind::F32,
        "double" | "float64" => ScalarKind::F64,
        _ => return None,
    })
}

fn type_name(kind: ScalarKind) -> &'static str {
    match kind {
        ScalarKind::I8 => "char",
        ScalarKind::U8 => "uchar",
        ScalarKind::I16 => "short",
        ScalarKind::U16 => "ushort",
        ScalarKind::I32 => "int",
        ScalarKind::U32 => "uint",
        ScalarKind::F32 => "float",
        ScalarKind::F64 => "double",
    }
}

pub fn read(path: &Path) -> Result<PointCloud> {
    let bytes = std::fs::read(path).map_err(|e| Error::io("read point cloud", path, e))?;
    parse(&bytes, path)
}

/// Parses a PLY file already in memory; `path` only names it in errors.
pub fn parse(bytes: &[u8], path: &Path) -> Result<PointCloud> {
    let (encoding, elements, body_offset, body_line) = parse_header(bytes, path)?;
    let Some(vertex_index) = elements.iter().position(|e| e.name == "vertex") else {
        return Err(Error::format(
            path,
            Location::File,
            "no `vertex` element in the header",
        ));
    };
    let vertex = &elements[vertex_index];
    let names: Vec<&str> = vertex
        .properties
        .iter()
        .map(|p| match p {
            Property::Scalar { name, .. } => name.as_str(),
            Property::List { .. } => "",
        })
        .collect();
    for axis in ["x", "y", "z"] {
        if !names.contains(&axis) {
            return Err(Error::format(
                path,
                Location::File,
                format!("vertex element has no `{axis}` property"),
            ));
        }
    }
    let rows = match encoding {
        PlyEncoding::Ascii => {
            read_ascii(bytes, body_offset, body_line, &elements, vertex_index, path)?
        }
        PlyEncoding::BinaryLittleEndian => {
            read_binary(bytes, body_offset, &elements, vertex_index, path)?
        }
    };
    assemble(&rows, vertex, path)
}

type Header = (PlyEncoding, Vec<Element>, usize, usize);

fn parse_header(bytes: &[u8], path: &Path) -> Result<Header> {
    let mut offset = 0usize;
    let mut line_no = 0usize;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        if offset >= bytes.len() {
            return Err(Error::format(
                path,
                Location::Line(line_no),
                "header ends without `end_header`",
            ));
        }
        let end = bytes[offset..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |p| offset + p);
        line_no += 1;
        let Ok(line) = std::str::from_utf8(&bytes[offset..end]) else {
            return Err(Error::format(
                path,
                Location::Line(line_no),
                "header line is not text",
            ));
        };
        offset = (end + 1).min(bytes.len());
        let tokens: Vec<&str> = line.split_whitespace().collect();
        let here = Location::Line(line_no);
        if line_no == 1 {
            if tokens.first() != Some(&"ply") {
                return Err(Error::format(
                    path,
                    here,
                    "not a PLY file: the first line must be `ply`",
                ));
            }
            continue;
        }
        match tokens.first().copied() {
            None | Some("comment") | Some("obj_info") => {}
            Some("format") => {
                encoding = Some(match tokens.get(1).copied() {
                    Some("ascii") => PlyEncoding::Ascii,
                    Some("binary_little_endian") => PlyEncoding::BinaryLittleEndian,
                    other => {
                        return Err(Error::format(
                            path,
                            here,
                            format!(
                                "format `{}` is not supported (expected ascii or binary_little_endian)",
                                other.unwrap_or("")
                            ),
                        ));
                    }
                });
            }
            Some("element") => {
                let (Some(name), Some(count)) =
                    (tokens.get(1), tokens.get(2).and_then(|c| c.parse().ok()))
                else {
                    return Err(Error::format(path, here, "expected `element NAME COUNT`"));
                };
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    properties: Vec::new(),
                });
            }
            Some("property") => {
                let Some(element) = elements.last_mut() else {
                    return Err(Error::format(path, here, "property before any element"));
                };
                let property = if tokens.get(1) == Some(&"list") {
                    let (Some(count), Some(item), Some(_name)) = (
                        tokens.get(2).and_then(|t| kind_of(t)),
                        tokens.get(3).and_then(|t| kind_of(t)),
                        tokens.get(4),
                    ) else {
                        return Err(Error::format(
                            path,
                            here,
                            "expected `property list COUNT_TYPE ITEM_TYPE NAME` with known types",
                        ));
                    };
                    if count.is_float() {
                        return Err(Error::format(
                            path,
                            here,
                            "a list count must have an integer type",
                        ));
                    }
                    Property::List { count, item }
                } else {
                    let (Some(kind), Some(name)) =
                        (tokens.get(1).and_then(|t| kind_of(t)), tokens.get(2))
                    else {
                        return Err(Error::format(
                            path,
                            here,
                            format!(
                                "expected `property TYPE NAME` with TYPE one of char uchar short ushort int uint float double, got `{}`",
                                line.trim()
                            ),
                        ));
                    };
                    Property::Scalar {
                        name: name.to_string(),
                        kind,
                    }
                };
                element.properties.push(property);
            }
            Some("end_header") => {
                let Some(encoding) = encoding else {
                    return Err(Error::format(path, here, "no `format` line in the header"));
                };
                return Ok((encoding, elements, offset, line_no + 1));
            }
            Some(other) => {
                return Err(Error::format(
                    path,
                    here,
                    format!("unknown header keyword `{other}`"),
                ));
            }
        }
    }
}

/// Scalar properties of the vertex element, one row of values per vertex.
type Rows = Vec<Vec<f64>>;

fn read_binary(
    bytes: &[u8],
    mut at: usize,
    elements: &[Element],
    vertex_index: usize,
    path: &Path,
) -> Result<Rows> {
    let take = |at: usize, n: usize| -> Result<&[u8]> {
        bytes.get(at..at + n).ok_or_else(|| {
            Error::format(
                path,
                Location::Byte(bytes.len()),
                format!("truncated binary data: needed {n} more bytes at byte {at}"),
            )
        })
    };
    let mut rows = Vec::new();
    for (e_index, element) in elements.iter().enumerate().take(vertex_index + 1) {
        let is_vertex = e_index == vertex_index;
        if is_vertex {
            rows.reserve(element.count.min(bytes.len()));
        }
        if element.properties.is_empty() {
            // Records of nothing take no bytes, however many the header claims.
            continue;
        }
        for _ in 0..element.count {
            let mut row = Vec::new();
            for property in &element.properties {
                match property {
                    Property::Scalar { kind, .. } => {
                        let v = kind.decode_le(take(at, kind.size_bytes())?);
                        at += kind.size_bytes();
                        if is_vertex {
                            row.push(v);
                        }
                    }
                    Property::List { count, item } => {
                        let n = count.decode_le(take(at, count.size_bytes())?);
                        at += count.size_bytes();
                        if !(0.0..=1e9).contains(&n) {
                            return Err(Error::format(
                                path,
                                Location::Byte(at),
                                format!("list length {n} is invalid"),
                            ));
                        }
                        let len = n as usize * item.size_bytes();
                        take(at, len)?;
                        at += len;
                    }
                }
            }
            if is_vertex {
                rows.push(row);
            }
        }
    }
    Ok(rows)
}

fn read_ascii(
    bytes: &[u8],
    offset: usize,
    body_line: usize,
    elements: &[Element],
    vertex_index: usize,
    path: &Path,
) -> Result<Rows> {
    let Ok(text) = std::str::from_utf8(&bytes[offset..]) else {
        return Err(Error::format(
            path,
            Location::Line(body_line),
            "ASCII data is not text",
        ));
    };
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let mut rows = Vec::new();
    for (e_index, element) in elements.iter().enumerate().take(vertex_index + 1) {
        for record in 0..element.count {
            let Some((k, line)) = lines.next() else {
                return Err(Error::format(
                    path,
                    Location::Point(record),
                    format!(
                        "truncated ASCII data: element `{}` declares {} records, the file ends at record {record}",
                        element.name, element.count
                    ),
                ));
            };
            if e_index != vertex_index {
                continue;
            }
            let here = Location::Line(body_line + k);
            let tokens: Vec<&str> = line.split_whitespace().collect();
            let mut row = Vec::with_capacity(element.properties.len());
            let mut t = 0usize;
            for property in &element.properties {
                match property {
                    Property::Scalar { name, kind } => {
                        let Some(tok) = tokens.get(t) else {
                            return Err(Error::format(
                                path,
                                here,
                                format!("the line ends before property `{name}`"),
                            ));
                        };
                        let v: f64 = tok.parse().map_err(|_| {
                            Error::format(
                                path,
                                here.clone(),
                                format!("property `{name}`: `{tok}` is not a number"),
                            )
                        })?;
                        if !kind.is_float() && v.fract() != 0.0 {
                            return Err(Error::format(
                                path,
                                here,
                                format!("property `{name}`: `{tok}` is not an integer"),
                            ));
                        }
                        row.push(v);
                        t += 1;
                    }
                    Property::List { .. } => {
                        let n = tokens
                            .get(t)
                            .and_then(|s| s.parse::<usize>().ok())
                            .ok_or_else(|| {
                                Error::format(
                                    path,
                                    here.clone(),
                                    "list length missing or not an integer",
                                )
                            })?;
                        t += 1 + n;
                    }
                }
            }
            if t != tokens.len() {
                return Err(Error::format(
                    path,
                    here,
                    format!("expected {t} values in the record, found {}", tokens.len()),
                ));
            }
            rows.push(row);
        }
    }
    Ok(rows)
}

fn assemble(rows: &Rows, vertex: &Element, path: &Path) -> Result<PointCloud> {
    let scalars: Vec<(&str, ScalarKind)> = vertex
        .properties
        .iter()
        .filter_map(|p| match p {
            Property::Scalar { name, kind } => Some((name.as_str(), *kind)),
            Property::List { .. } => None,
        })
        .collect();
    let col = |n: &str| scalars.iter().position(|(name, _)| *name == n);
    let (Some(ix), Some(iy), Some(iz)) = (col("x"), col("y"), col("z")) else {
        return Err(Error::format(
            path,
            Location::File,
            "vertex element has no x, y or z",
        ));
    };
    let rgb = match (col("red"), col("green"), col("blue")) {
        (Some(r), Some(g), Some(b)) => Some([r, g, b]),
        _ => match (
            col("diffuse_red"),
            col("diffuse_green"),
            col("diffuse_blue"),
        ) {
            (Some(r), Some(g), Some(b)) => Some([r, g, b]),
            _ => None,
        },
    };
    let colour_cols: Vec<usize> = rgb.map(|c| c.to_vec()).unwrap_or_default();
    let mut points = Vec::with_capacity(rows.len());
    let mut keep = Vec::with_capacity(rows.len());
    for (i, row) in rows.iter().enumerate() {
        // Finite as f32, the type clouds are kept in: a double beyond its range is no point.
        let p = [row[ix], row[iy], row[iz]].map(|v| v as f32);
        if p.iter().all(|v| v.is_finite()) {
            points.push(p);
            keep.push(i);
        }
    }
    if points.is_empty() {
        return Err(Error::format(
            path,
            Location::File,
            format!("no finite vertex among the {} in the file", rows.len()),
        ));
    }
    let colors = rgb.map(|[r, g, b]| {
        keep.iter()
            .map(|&i| {
                let to8 = |c: usize, kind: ScalarKind| {
                    let v = rows[i][c];
                    if kind.is_float() {
                        (v * 255.0).round().clamp(0.0, 255.0) as u8
                    } else {
                        v.clamp(0.0, 255.0) as u8
                    }
                };
                [
                    to8(r, scalars[r].1),
                    to8(g, scalars[g].1),
                    to8(b, scalars[b].1),
                ]
            })
            .collect()
    });
    let fields = scalars
        .iter()
        .enumerate()
        .filter(|(k, _)| ![ix, iy, iz].contains(k) && !colour_cols.contains(k))
        .map(|(k, (name, kind))| ExtraField {
            name: name.to_string(),
            kind: *kind,
            count: 1,
            values: keep.iter().map(|&i| rows[i][k]).collect(),
        })
        .collect();
    Ok(PointCloud {
        points,
        colors,
        pixels: None,
        image_size: None,
        fields,
    })
}

pub fn write(cloud: &PointCloud, path: &Path, encoding: PlyEncoding) -> Result<()> {
    std::fs::write(path, encode(cloud, encoding))
        .map_err(|e| Error::io("write point cloud", path, e))
}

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

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("t.ply")
    }

    fn sample() -> PointCloud {
        PointCloud {
            points: vec![[0.0, 1.0, 2.0], [-0.5, 0.25, 3.0]],
            colors: Some(vec![[10, 20, 30], [255, 0, 128]]),
            fields: vec![ExtraField {
                name: "intensity".into(),
                kind: ScalarKind::F32,
                count: 1,
                values: vec![0.5, 0.75],
            }],
            ..Default::default()
        }
    }

    #[test]
    fn round_trip_both_encodings() {
        for enc in [PlyEncoding::Ascii, PlyEncoding::BinaryLittleEndian] {
            let back = parse(&encode(&sample(), enc), p()).expect("reads back");
            assert_eq!(back, sample(), "{enc:?}");
        }
    }

    #[test]
    fn faces_before_and_after_vertices_are_skipped() {
        let text = "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n3 0 1 2\n1 2 3\n4 5 6\n";
        let cloud = parse(text.as_bytes(), p()).expect("valid file");
        assert_eq!(cloud.points, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
    }

    #[test]
    fn malformed_files_are_errors() {
        let good = String::from_utf8(encode(&sample(), PlyEncoding::Ascii)).expect("utf8");
        let cases = [
            (good.replace("ply\n", "plx\n"), "not a PLY file"),
            (good.replace("ascii", "binary_big_endian"), "not supported"),
            (good.replace("vertex 2", "vertex 3"), "truncated ASCII data"),
            (
                good.replace("property float y\n", "property float32x y\n"),
                "expected `property TYPE NAME`",
            ),
            (
                good.replace(" 0.75", ""),
                "the line ends before property `intensity`",
            ),
        ];
        for (text, expect) in cases {
            let err = parse(text.as_bytes(), p()).unwrap_err().to_string();
            assert!(err.contains(expect), "{expect}: {err}");
        }
        let bin = encode(&sample(), PlyEncoding::BinaryLittleEndian);
        let err = parse(&bin[..bin.len() - 3], p()).unwrap_err().to_string();
        assert!(err.contains("truncated binary data"), "{err}");
    }
}
