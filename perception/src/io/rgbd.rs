//! RGB-D pairs as PNG files: 8-bit colour and 16-bit depth in millimetres (0 = no reading),
//! the layout of the Washington RGB-D data set and most sensor tools; intrinsics as TOML or JSON.

use crate::error::{Error, FormatError, IoError, Location, Result};
use crate::frame::{CameraIntrinsics, DepthImage, RgbImage, RgbdFrame};
use image::{DynamicImage, ImageBuffer, Luma, Rgb};
use std::path::Path;

fn open(path: &Path) -> Result<DynamicImage> {
    let bytes = twinpick_files::read_bytes(path, "read image")?;
    image::load_from_memory_with_format(&bytes, image::ImageFormat::Png).map_err(|e| {
        FormatError::new(
            path,
            Location::File,
            format!("not a readable PNG image ({e})"),
        )
        .into()
    })
}

/// Reads a colour PNG (RGB, RGBA or grey; 8 or 16 bit are reduced to 8-bit RGB).
pub fn read_rgb_png(path: &Path) -> Result<RgbImage> {
    let rgb = open(path)?.to_rgb8();
    Ok(RgbImage {
        width: rgb.width(),
        height: rgb.height(),
        pixels: rgb.pixels().map(|p| p.0).collect(),
    })
}

/// Reads a 16-bit single-channel depth PNG in millimetres. Anything else is refused rather than
/// guessed at: an 8-bit image cannot hold millimetre depth.
pub fn read_depth_png(path: &Path) -> Result<(u32, u32, Vec<u16>)> {
    match open(path)? {
        DynamicImage::ImageLuma16(img) => Ok((img.width(), img.height(), img.into_raw())),
        other => Err(FormatError::new(
            path,
            Location::File,
            format!(
                "depth must be a 16-bit single-channel PNG in millimetres, this one is {:?}",
                other.color()
            ),
        )
        .into()),
    }
}

/// Reads intrinsics from a `.toml` or `.json` file holding fx, fy, cx, cy, width, height.
pub fn read_intrinsics(path: &Path) -> Result<CameraIntrinsics> {
    let text =
        std::fs::read_to_string(path).map_err(|e| IoError::new("read intrinsics", path, e))?;
    let parsed: CameraIntrinsics = if path.extension().is_some_and(|e| e == "json") {
        serde_json::from_str(&text).map_err(|e| {
            FormatError::new(path, Location::Line(e.line()), format!("intrinsics: {e}"))
        })?
    } else {
        toml::from_str(&text).map_err(|e| {
            let line = e.span().map_or(0, |s| {
                text[..s.start.min(text.len())].matches('\n').count() + 1
            });
            FormatError::new(
                path,
                Location::Line(line),
                format!("intrinsics: {}", e.message()),
            )
        })?
    };
    parsed
        .validate()
        .map_err(|e| FormatError::new(path, Location::File, e.to_string()))?;
    Ok(parsed)
}

/// Loads a colour + depth pair into a frame; the images must match the intrinsics' size.
pub fn read_rgbd_pair(
    rgb_path: Option<&Path>,
    depth_path: &Path,
    intrinsics: CameraIntrinsics,
) -> Result<RgbdFrame> {
    let (w, h, depth) = read_depth_png(depth_path)?;
    if (w, h) != (intrinsics.width, intrinsics.height) {
        return Err(FormatError::new(
            depth_path,
            Location::File,
            format!(
                "depth image is {w}x{h}, the intrinsics are for {}x{}",
                intrinsics.width, intrinsics.height
            ),
        )
        .into());
    }
    let rgb = match rgb_path {
        Some(p) => {
            let rgb = read_rgb_png(p)?;
            if (rgb.width, rgb.height) != (w, h) {
                return Err(FormatError::new(
                    p,
                    Location::File,
                    format!(
                        "colour image is {}x{}, the depth image is {w}x{h}",
                        rgb.width, rgb.height
                    ),
                )
                .into());
            }
            Some(rgb)
        }
        None => None,
    };
    Ok(RgbdFrame::new(
        intrinsics,
        DepthImage::Millimetres(depth),
        rgb,
        0.0,
    )?)
}

pub fn write_depth_png(path: &Path, width: u32, height: u32, depth_mm: &[u16]) -> Result<()> {
    let img: ImageBuffer<Luma<u16>, Vec<u16>> =
        ImageBuffer::from_raw(width, height, depth_mm.to_vec()).ok_or_else(|| Error::Mismatch {
            what: "depth image",
            reason: format!("{} values for {width}x{height}", depth_mm.len()),
        })?;
    img.save(path)
        .map_err(|e| IoError::new("write depth image", path, std::io::Error::other(e)).into())
}

pub fn write_rgb_png(path: &Path, image: &RgbImage) -> Result<()> {
    let raw: Vec<u8> = image.pixels.iter().flatten().copied().collect();
    let img: ImageBuffer<Rgb<u8>, Vec<u8>> = ImageBuffer::from_raw(image.width, image.height, raw)
        .ok_or_else(|| Error::Mismatch {
            what: "colour image",
            reason: format!(
                "{} pixels for {}x{}",
                image.pixels.len(),
                image.width,
                image.height
            ),
        })?;
    img.save(path)
        .map_err(|e| IoError::new("write colour image", path, std::io::Error::other(e)).into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pair_round_trip_and_size_checks() {
        let dir = tempfile::tempdir().expect("temp dir");
        let k = CameraIntrinsics {
            width: 4,
            height: 3,
            ..CameraIntrinsics::XTION
        };
        let depth: Vec<u16> = (0..12).map(|i| i * 100).collect();
        let rgb = RgbImage {
            width: 4,
            height: 3,
            pixels: (0..12u8).map(|i| [i, 2 * i, 3 * i]).collect(),
        };
        let (dp, cp) = (dir.path().join("d.png"), dir.path().join("c.png"));
        write_depth_png(&dp, 4, 3, &depth).expect("writes depth");
        write_rgb_png(&cp, &rgb).expect("writes colour");
        let frame = read_rgbd_pair(Some(&cp), &dp, k).expect("reads back");
        assert_eq!(frame.depth, DepthImage::Millimetres(depth));
        assert_eq!(frame.rgb, Some(rgb));

        let err = read_rgbd_pair(Some(&cp), &dp, CameraIntrinsics::XTION)
            .unwrap_err()
            .to_string();
        assert!(err.contains("depth image is 4x3"), "{err}");
        let err = read_depth_png(&cp).unwrap_err().to_string();
        assert!(err.contains("16-bit"), "{err}");
    }

    #[test]
    fn intrinsics_file_errors_name_the_field() {
        let dir = tempfile::tempdir().expect("temp dir");
        let p = dir.path().join("k.toml");
        std::fs::write(
            &p,
            "fx = 500.0\nfy = 500.0\ncx = 10\ncy = 10.0\nwidth = 20\nheight = 20\nfocal = 3\n",
        )
        .expect("write");
        let err = read_intrinsics(&p).unwrap_err().to_string();
        assert!(err.contains("focal"), "{err}");
        std::fs::write(
            &p,
            "fx = -1.0\nfy = 500.0\ncx = 10.0\ncy = 10.0\nwidth = 20\nheight = 20\n",
        )
        .expect("write");
        let err = read_intrinsics(&p).unwrap_err().to_string();
        assert!(err.contains("fx"), "{err}");
    }
}
