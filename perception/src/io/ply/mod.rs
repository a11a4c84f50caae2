//! PLY clouds: `ascii 1.0` and `binary_little_endian 1.0`, the `vertex` element's x y z, optional
//! `red green blue` (uchar) and every other scalar vertex property by name. Other elements
//! (faces, edges) are read past and dropped.

mod decode;
mod encode;
mod header;

pub use encode::encode;

use crate::cloud::PointCloud;
use crate::error::{FormatError, Location, Result};
use std::path::Path;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlyEncoding {
    Ascii,
    BinaryLittleEndian,
}

pub fn read(path: &Path) -> Result<PointCloud> {
    let bytes = twinpick_files::read_bytes(path, "read point cloud")?;
    parse(&bytes, path)
}

/// Parses a PLY file already in memory; `path` only names it in errors.
pub fn parse(bytes: &[u8], path: &Path) -> Result<PointCloud> {
    let header::Header {
        encoding,
        elements,
        body_offset,
        body_line,
    } = header::parse(bytes, path)?;
    let Some(vertex_index) = elements.iter().position(|e| e.name == "vertex") else {
        return Err(
            FormatError::new(path, Location::File, "no `vertex` element in the header").into(),
        );
    };
    let vertex = &elements[vertex_index];
    let names: Vec<&str> = vertex
        .properties
        .iter()
        .map(|p| match p {
            header::Property::Scalar { name, .. } => name.as_str(),
            header::Property::List { .. } => "",
        })
        .collect();
    for axis in ["x", "y", "z"] {
        if !names.contains(&axis) {
            return Err(FormatError::new(
                path,
                Location::File,
                format!("vertex element has no `{axis}` property"),
            )
            .into());
        }
    }
    let rows = match encoding {
        PlyEncoding::Ascii => {
            decode::read_ascii(bytes, body_offset, body_line, &elements, vertex_index, path)?
        }
        PlyEncoding::BinaryLittleEndian => {
            decode::read_binary(bytes, body_offset, &elements, vertex_index, path)?
        }
    };
    decode::assemble(&rows, vertex, path)
}

pub fn write(cloud: &PointCloud, path: &Path, encoding: PlyEncoding) -> Result<()> {
    Ok(twinpick_files::write(
        path,
        "write point cloud",
        encode(cloud, encoding),
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::{ExtraField, ScalarKind};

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
