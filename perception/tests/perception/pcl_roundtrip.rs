//! PCD files we write load in PCL's own tools unchanged: PCL (`pcl_convert_pcd_ascii_binary`,
//! Debian's pcl-tools) reads each file we write and writes it back binary and
//! binary_compressed; we read PCL's files and must get our cloud back, every channel equal.
//! `scripts/setup.sh` installs the tool.

use crate::support::data_dir;
use std::path::Path;
use std::process::Command;
use twinpick_perception::io::pcd::{self, PcdEncoding};
use twinpick_perception::io::read_cloud;

const TOOL: &str = "pcl_convert_pcd_ascii_binary";

fn pcl_convert(input: &Path, output: &Path, format: u8) {
    let out = Command::new(TOOL)
        .arg(input)
        .arg(output)
        .arg(format.to_string())
        .output()
        .unwrap_or_else(|e| {
            panic!("cannot run {TOOL} ({e}): install Debian's pcl-tools (scripts/setup.sh does)")
        });
    assert!(
        out.status.success(),
        "{TOOL} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn written_pcd_files_load_back_through_pcl_unchanged() {
    let dir = tempfile::tempdir().expect("temp dir");
    // Organised with colour and labels; unorganised with colour and labels.
    for rel in ["mOSD/test31.pcd", "mOSD/test43.pcd"] {
        let original = read_cloud(&data_dir().join(rel)).unwrap_or_else(|e| panic!("{e}"));
        for encoding in [PcdEncoding::Ascii, PcdEncoding::Binary] {
            let ours = dir.path().join("ours.pcd");
            pcd::write(&original, &ours, encoding).expect("writes");
            for format in [1u8, 2] {
                let theirs = dir.path().join(format!("pcl_{format}.pcd"));
                pcl_convert(&ours, &theirs, format);
                let back = read_cloud(&theirs).unwrap_or_else(|e| panic!("{e}"));
                let case = format!("{rel}, written {encoding:?}, through PCL as format {format}");
                assert_eq!(back.image_size, original.image_size, "{case}");
                same(
                    &case,
                    "pixels",
                    back.pixels.as_deref(),
                    original.pixels.as_deref(),
                );
                same(
                    &case,
                    "colours",
                    back.colors.as_deref(),
                    original.colors.as_deref(),
                );
                same(&case, "points", Some(&back.points), Some(&original.points));
                assert_eq!(back.fields.len(), original.fields.len(), "{case}");
                for (b, o) in back.fields.iter().zip(&original.fields) {
                    assert_eq!(
                        (&b.name, b.kind, b.count),
                        (&o.name, o.kind, o.count),
                        "{case}"
                    );
                    same(&case, &b.name, Some(&b.values), Some(&o.values));
                }
            }
        }
    }
}

/// Equal slices, or a short message naming the first difference.
fn same<T: PartialEq + std::fmt::Debug>(
    case: &str,
    what: &str,
    got: Option<&[T]>,
    want: Option<&[T]>,
) {
    let (Some(got), Some(want)) = (got, want) else {
        assert_eq!(
            got.is_some(),
            want.is_some(),
            "{case}: {what} present in one cloud only"
        );
        return;
    };
    assert_eq!(got.len(), want.len(), "{case}: {what} count");
    if let Some(i) = (0..got.len()).find(|&i| got[i] != want[i]) {
        panic!(
            "{case}: {what} differ first at {i}: {:?} instead of {:?}",
            got[i], want[i]
        );
    }
}
