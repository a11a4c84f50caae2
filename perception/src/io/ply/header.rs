//! The PLY header: `ply`, the format line, then elements with their properties up to
//! `end_header`.

use super::super::lines::header_lines;
use super::PlyEncoding;
use crate::cloud::ScalarKind;
use crate::error::{FormatError, Location, Result};
use std::path::Path;

#[derive(Debug, Clone)]
pub(super) enum Property {
    Scalar { name: String, kind: ScalarKind },
    List { count: ScalarKind, item: ScalarKind },
}

#[derive(Debug, Clone)]
pub(super) struct Element {
    pub name: String,
    pub count: usize,
    pub properties: Vec<Property>,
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

pub(super) fn type_name(kind: ScalarKind) -> &'static str {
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

pub(super) struct Header {
    pub encoding: PlyEncoding,
    pub elements: Vec<Element>,
    /// Byte offset where the body starts.
    pub body_offset: usize,
    /// Line number (1-based) of the first body line, for ASCII errors.
    pub body_line: usize,
}

fn error(path: &Path, line: usize, reason: impl Into<String>) -> crate::Error {
    FormatError::new(path, Location::Line(line), reason).into()
}

/// Reads the header of the PLY file `bytes`; `path` only names it in errors.
pub(super) fn parse(bytes: &[u8], path: &Path) -> Result<Header> {
    let mut line_no = 0usize;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    for (at, line_bytes, offset) in header_lines(bytes) {
        line_no = at;
        let line = std::str::from_utf8(line_bytes)
            .map_err(|_| error(path, line_no, "header line is not text"))?;
        let tokens: Vec<&str> = line.split_whitespace().collect();
        if line_no == 1 {
            if tokens.first() != Some(&"ply") {
                return Err(error(
                    path,
                    line_no,
                    "not a PLY file: the first line must be `ply`",
                ));
            }
            continue;
        }
        match tokens.first().copied() {
            None | Some("comment") | Some("obj_info") => {}
            Some("format") => encoding = Some(format_of(tokens.get(1).copied(), path, line_no)?),
            Some("element") => {
                let (Some(name), Some(count)) =
                    (tokens.get(1), tokens.get(2).and_then(|c| c.parse().ok()))
                else {
                    return Err(error(path, line_no, "expected `element NAME COUNT`"));
                };
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    properties: Vec::new(),
                });
            }
            Some("property") => {
                let Some(element) = elements.last_mut() else {
                    return Err(error(path, line_no, "property before any element"));
                };
                element
                    .properties
                    .push(property(&tokens, line, path, line_no)?);
            }
            Some("end_header") => {
                let Some(encoding) = encoding else {
                    return Err(error(path, line_no, "no `format` line in the header"));
                };
                return Ok(Header {
                    encoding,
                    elements,
                    body_offset: offset,
                    body_line: line_no + 1,
                });
            }
            Some(other) => {
                return Err(error(
                    path,
                    line_no,
                    format!("unknown header keyword `{other}`"),
                ));
            }
        }
    }
    Err(error(path, line_no, "header ends without `end_header`"))
}

fn format_of(word: Option<&str>, path: &Path, line: usize) -> Result<PlyEncoding> {
    match word {
        Some("ascii") => Ok(PlyEncoding::Ascii),
        Some("binary_little_endian") => Ok(PlyEncoding::BinaryLittleEndian),
        other => Err(error(
            path,
            line,
            format!(
                "format `{}` is not supported (expected ascii or binary_little_endian)",
                other.unwrap_or("")
            ),
        )),
    }
}

/// A `property TYPE NAME` or `property list COUNT_TYPE ITEM_TYPE NAME` line.
fn property(tokens: &[&str], line: &str, path: &Path, line_no: usize) -> Result<Property> {
    if tokens.get(1) == Some(&"list") {
        let (Some(count), Some(item), Some(_name)) = (
            tokens.get(2).and_then(|t| kind_of(t)),
            tokens.get(3).and_then(|t| kind_of(t)),
            tokens.get(4),
        ) else {
            return Err(error(
                path,
                line_no,
                "expected `property list COUNT_TYPE ITEM_TYPE NAME` with known types",
            ));
        };
        if count.is_float() {
            return Err(error(
                path,
                line_no,
                "a list count must have an integer type",
            ));
        }
        return Ok(Property::List { count, item });
    }
    let (Some(kind), Some(name)) = (tokens.get(1).and_then(|t| kind_of(t)), tokens.get(2)) else {
        return Err(error(
            path,
            line_no,
            format!(
                "expected `property TYPE NAME` with TYPE one of char uchar short ushort int uint float double, got `{}`",
                line.trim()
            ),
        ));
    };
    Ok(Property::Scalar {
        name: name.to_string(),
        kind,
    })
}
