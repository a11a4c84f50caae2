//! The PCD header: keyword lines up to `DATA`, checked against each other (one SIZE, TYPE and
//! COUNT per field, x y z present as single floats, WIDTH x HEIGHT = POINTS), into the layout
//! the body is decoded with.

use super::super::lines::header_lines;
use crate::cloud::ScalarKind;
use crate::error::{FormatError, Location, Result};
use std::path::Path;

#[derive(Debug, Clone)]
pub(super) struct Field {
    pub name: String,
    pub size: usize,
    pub kind: ScalarKind,
    pub count: usize,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Body {
    Ascii,
    Binary,
    Compressed,
}

pub(super) struct Header {
    pub fields: Vec<Field>,
    pub width: usize,
    pub height: usize,
    pub points: usize,
    pub body: Body,
    /// Byte offset where the body starts.
    pub body_offset: usize,
    /// Line number (1-based) of the first body line, for ASCII errors.
    pub body_line: usize,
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

fn error(path: &Path, line: usize, reason: impl Into<String>) -> crate::Error {
    FormatError::new(path, Location::Line(line), reason).into()
}

/// What the keyword lines said so far, each with the line it was on.
#[derive(Debug, Default)]
struct Keywords {
    names: Option<Vec<String>>,
    sizes: Option<(usize, Vec<usize>)>,
    types: Option<(usize, Vec<String>)>,
    counts: Option<(usize, Vec<usize>)>,
    width: Option<usize>,
    height: Option<usize>,
    points: Option<(usize, usize)>,
}

/// Reads the header of the PCD file `bytes`; `path` only names it in errors.
pub(super) fn parse(bytes: &[u8], path: &Path) -> Result<Header> {
    let mut said = Keywords::default();
    let mut line_no = 0usize;
    for (at, line_bytes, offset) in header_lines(bytes) {
        line_no = at;
        let line = std::str::from_utf8(line_bytes)
            .map_err(|_| error(path, line_no, "header line is not text"))?
            .trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut tokens = line.split_whitespace();
        let Some(key) = tokens.next().map(str::to_ascii_uppercase) else {
            continue;
        };
        let rest: Vec<&str> = tokens.collect();
        if key == "DATA" {
            let body = body_of(rest.first().copied(), path, line_no)?;
            return said.finish(body, offset, line_no, path);
        }
        said.take(&key, &rest, line_no, path)?;
    }
    Err(error(path, line_no, "header ends without a DATA line"))
}

fn body_of(word: Option<&str>, path: &Path, line: usize) -> Result<Body> {
    match word.map(str::to_ascii_lowercase).as_deref() {
        Some("ascii") => Ok(Body::Ascii),
        Some("binary") => Ok(Body::Binary),
        Some("binary_compressed") => Ok(Body::Compressed),
        other => Err(error(
            path,
            line,
            format!(
                "DATA: expected ascii, binary or binary_compressed, got `{}`",
                other.unwrap_or("")
            ),
        )),
    }
}

impl Keywords {
    /// One keyword line before `DATA`.
    fn take(&mut self, key: &str, rest: &[&str], line: usize, path: &Path) -> Result<()> {
        let integers = |what: &str| -> Result<Vec<usize>> {
            rest.iter()
                .map(|t| {
                    t.parse::<usize>().map_err(|_| {
                        error(
                            path,
                            line,
                            format!("{what}: expected a non-negative integer, got `{t}`"),
                        )
                    })
                })
                .collect()
        };
        match key {
            "VERSION" | "VIEWPOINT" => {}
            "FIELDS" | "COLUMNS" => self.names = Some(rest.iter().map(|s| s.to_string()).collect()),
            "SIZE" => self.sizes = Some((line, integers("SIZE")?)),
            "TYPE" => {
                self.types = Some((line, rest.iter().map(|s| s.to_ascii_uppercase()).collect()))
            }
            "COUNT" => self.counts = Some((line, integers("COUNT")?)),
            "WIDTH" | "HEIGHT" | "POINTS" => {
                let [v] = integers(key)?[..] else {
                    return Err(error(path, line, format!("{key}: expected one integer")));
                };
                match key {
                    "WIDTH" => self.width = Some(v),
                    "HEIGHT" => self.height = Some(v),
                    _ => self.points = Some((line, v)),
                }
            }
            _ => return Err(error(path, line, format!("unknown header keyword `{key}`"))),
        }
        Ok(())
    }

    /// The header, once `DATA` (on `line`, the body starting at byte `body_offset`) ends it.
    fn finish(self, body: Body, body_offset: usize, line: usize, path: &Path) -> Result<Header> {
        let fields = self.fields(line, path)?;
        let Some(width) = self.width else {
            return Err(error(path, line, "no WIDTH line before DATA"));
        };
        let height = self.height.unwrap_or(1);
        let (points_line, points) = self.points.unwrap_or((line, width * height));
        if width.checked_mul(height) != Some(points) {
            return Err(error(
                path,
                points_line,
                format!(
                    "header counts disagree: WIDTH {width} x HEIGHT {height} != POINTS {points}"
                ),
            ));
        }
        Ok(Header {
            fields,
            width,
            height,
            points,
            body,
            body_offset,
            body_line: line + 1,
        })
    }

    /// FIELDS with their SIZE, TYPE and COUNT, one of each per field, and x y z among them.
    fn fields(&self, line: usize, path: &Path) -> Result<Vec<Field>> {
        let Some(names) = &self.names else {
            return Err(error(path, line, "no FIELDS line before DATA"));
        };
        let n = names.len();
        let Some((size_line, sizes)) = &self.sizes else {
            return Err(error(path, line, "no SIZE line before DATA"));
        };
        let Some((type_line, types)) = &self.types else {
            return Err(error(path, line, "no TYPE line before DATA"));
        };
        let (count_line, counts) = self.counts.clone().unwrap_or((line, vec![1; n]));
        for (what, at, len) in [
            ("SIZE", *size_line, sizes.len()),
            ("TYPE", *type_line, types.len()),
            ("COUNT", count_line, counts.len()),
        ] {
            if len != n {
                return Err(error(
                    path,
                    at,
                    format!("{what} has {len} entries, FIELDS has {n}"),
                ));
            }
        }
        let mut fields = Vec::with_capacity(n);
        for i in 0..n {
            let Some(kind) = kind_of(sizes[i], &types[i]) else {
                return Err(error(
                    path,
                    *type_line,
                    format!(
                        "field `{}`: unsupported type {} of size {} (expected I1/2/4, U1/2/4, F4 or F8)",
                        names[i], types[i], sizes[i]
                    ),
                ));
            };
            if counts[i] == 0 {
                return Err(error(
                    path,
                    count_line,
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
                    return Err(error(
                        path,
                        line,
                        format!("no `{axis}` field: a point cloud needs x, y and z"),
                    ));
                }
                Some(f) if !f.kind.is_float() || f.count != 1 => {
                    return Err(error(
                        path,
                        *type_line,
                        format!("field `{axis}` must be one F4 or F8 value"),
                    ));
                }
                Some(_) => {}
            }
        }
        Ok(fields)
    }
}
