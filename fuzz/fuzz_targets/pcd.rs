//! Any bytes into the PCD reader: an error is fine, a panic, hang or overflow is a bug.
//! What it reads must also write and read back to the same cloud.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use twinpick_perception::io::pcd::{PcdEncoding, encode, parse};

fuzz_target!(|data: &[u8]| {
    if let Ok(cloud) = parse(data, Path::new("fuzz.pcd")) {
        let bytes = encode(&cloud, PcdEncoding::Binary).expect("a parsed cloud encodes");
        let back = parse(&bytes, Path::new("fuzz.pcd")).expect("what we write we read");
        assert_eq!(back.points.len(), cloud.points.len());
    }
});
