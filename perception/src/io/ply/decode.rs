//! PLY bodies to a cloud: ASCII lines or little-endian binary records, every element read
//! (lists included) so that the vertex element's scalar properties are found wherever it
//! stands, then assembled into points, colour and extra fields.

use super::header::{Element, Property};
use crate::cloud::{ExtraField, PointCloud, ScalarKind};
use crate::error::{FormatError, Location, Result};
use std::path::Path;

/// Scalar properties of the vertex element, one row of values per vertex.
pub(super) type Rows = Vec<Vec<f64>>;

pub(super) fn read_binary(
    bytes: &[u8],
    mut at: usize,
    elements: &[Element],
    vertex_index: usize,
    path: &Path,
) -> Result<Rows> {
    let take = |at: usize, n: usize| -> Result<&[u8]> {
        bytes.get(at..at + n).ok_or_else(|| {
            FormatError::new(
                path,
                Location::Byte(bytes.len()),
                format!("truncated binary data: needed {n} more bytes at byte {at}"),
            )
            .into()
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
                            return Err(FormatError::new(
                                path,
                                Location::Byte(at),
                                format!("list length {n} is invalid"),
                            )
                            .into());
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

pub(super) fn read_ascii(
    bytes: &[u8],
    offset: usize,
    body_line: usize,
    elements: &[Element],
    vertex_index: usize,
    path: &Path,
) -> Result<Rows> {
    let Ok(text) = std::str::from_utf8(&bytes[offset..]) else {
        return Err(
            FormatError::new(path, Location::Line(body_line), "ASCII data is not text").into(),
        );
    };
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let mut rows = Vec::new();
    for (e_index, element) in elements.iter().enumerate().take(vertex_index + 1) {
        for record in 0..element.count {
            let Some((k, line)) = lines.next() else {
                return Err(FormatError::new(
                    path,
                    Location::Point(record),
                    format!(
                        "truncated ASCII data: element `{}` declares {} records, the file ends at record {record}",
                        element.name, element.count
                    ),
                ).into());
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
                            return Err(FormatError::new(
                                path,
                                here,
                                format!("the line ends before property `{name}`"),
                            )
                            .into());
                        };
                        let v: f64 = tok.parse().map_err(|_| {
                            FormatError::new(
                                path,
                                here.clone(),
                                format!("property `{name}`: `{tok}` is not a number"),
                            )
                        })?;
                        if !kind.is_float() && v.fract() != 0.0 {
                            return Err(FormatError::new(
                                path,
                                here,
                                format!("property `{name}`: `{tok}` is not an integer"),
                            )
                            .into());
                        }
                        row.push(v);
                        t += 1;
                    }
                    Property::List { .. } => {
                        let n = tokens
                            .get(t)
                            .and_then(|s| s.parse::<usize>().ok())
                            .ok_or_else(|| {
                                FormatError::new(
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
                return Err(FormatError::new(
                    path,
                    here,
                    format!("expected {t} values in the record, found {}", tokens.len()),
                )
                .into());
            }
            rows.push(row);
        }
    }
    Ok(rows)
}

pub(super) fn assemble(rows: &Rows, vertex: &Element, path: &Path) -> Result<PointCloud> {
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
        return Err(
            FormatError::new(path, Location::File, "vertex element has no x, y or z").into(),
        );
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
    // With no colour properties no column is read as colour: every other one is kept as an
    // extra field.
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
        return Err(FormatError::new(
            path,
            Location::File,
            format!("no finite vertex among the {} in the file", rows.len()),
        )
        .into());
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
