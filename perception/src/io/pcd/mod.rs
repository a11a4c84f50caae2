//! PCL's PCD format, v0.7: ASCII, binary and binary_compressed bodies.
//!
//! Reading keeps `x y z`, colour from `rgb`/`rgba` (packed 0x00RRGGBB in 4 bytes, whatever the
//! declared type) and every other field by name (`label`, normals...); `_` padding fields are
//! skipped. Points with a non-finite coordinate are dropped; for an organised cloud (height
//! above 1) the survivors keep their pixel index, so writing reproduces the holes as NaN.

mod decode;
mod encode;
mod header;

pub use encode::encode;

use crate::cloud::PointCloud;
use crate::error::Result;
use std::path::Path;

/// Body encoding for [`write()`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PcdEncoding {
    Ascii,
    Binary,
}

pub fn read(path: &Path) -> Result<PointCloud> {
    let bytes = twinpick_files::read_bytes(path, "read point cloud")?;
    parse(&bytes, path)
}

/// Parses a PCD file already in memory; `path` only names it in errors.
pub fn parse(bytes: &[u8], path: &Path) -> Result<PointCloud> {
    let header = header::parse(bytes, path)?;
    let body = &bytes[header.body_offset..];
    let columns = match header.body {
        header::Body::Ascii => decode::read_ascii(body, &header, path)?,
        header::Body::Binary => decode::read_binary(body, &header, path)?,
        header::Body::Compressed => decode::read_compressed(body, &header, path)?,
    };
    decode::assemble(columns, &header, path)
}

/// Writes `cloud` as PCD v0.7. A cloud with an image size and pixel indices is written
/// organised (width x height, NaN where no point), any other as one row.
pub fn write(cloud: &PointCloud, path: &Path, encoding: PcdEncoding) -> Result<()> {
    let bytes = encode(cloud, encoding)?;
    Ok(twinpick_files::write(path, "write point cloud", bytes)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::{ExtraField, ImageSize, ScalarKind};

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
