//! An OpenNI2 device (an Asus Xtion, a PrimeSense Carmine, another PS1080-family sensor)
//! through OpenNI2's C API (Debian's `libopenni2-dev`): depth registered to colour, both
//! 640x480 at 30 Hz, frames read in step, with the depth stream's fields of view for the
//! intrinsics. Everything unsafe about the library stays in this file; what leaves it is owned
//! data.

use std::ffi::{CStr, c_char, c_int, c_void};

const ONI_STATUS_OK: c_int = 0;
/// `ONI_CREATE_API_VERSION(2, 2)`.
const ONI_API_VERSION: c_int = 2 * 1000 + 2;
const ONI_SENSOR_COLOR: c_int = 2;
const ONI_SENSOR_DEPTH: c_int = 3;
const ONI_PIXEL_FORMAT_DEPTH_1_MM: c_int = 100;
const ONI_PIXEL_FORMAT_RGB888: c_int = 200;
const ONI_DEVICE_PROPERTY_IMAGE_REGISTRATION: c_int = 5;
const ONI_IMAGE_REGISTRATION_DEPTH_TO_COLOR: c_int = 1;
const ONI_STREAM_PROPERTY_HORIZONTAL_FOV: c_int = 1;
const ONI_STREAM_PROPERTY_VERTICAL_FOV: c_int = 2;
const ONI_STREAM_PROPERTY_VIDEO_MODE: c_int = 3;
/// How long a read may wait for the next frame, ms.
const READ_TIMEOUT_MS: c_int = 2000;

#[repr(C)]
#[derive(Debug, Clone, Copy)]
#[allow(dead_code)]
struct OniVideoMode {
    pixel_format: c_int,
    resolution_x: c_int,
    resolution_y: c_int,
    fps: c_int,
}

/// The library's frame; the fields this side does not read are there for the layout.
#[repr(C)]
#[allow(dead_code)]
struct OniFrame {
    data_size: c_int,
    data: *mut c_void,
    sensor_type: c_int,
    timestamp: u64,
    frame_index: c_int,
    width: c_int,
    height: c_int,
    video_mode: OniVideoMode,
    cropping_enabled: c_int,
    crop_origin_x: c_int,
    crop_origin_y: c_int,
    stride: c_int,
}

#[allow(unsafe_code)]
#[link(name = "OpenNI2")]
unsafe extern "C" {
    fn oniInitialize(api_version: c_int) -> c_int;
    fn oniShutdown();
    fn oniGetExtendedError() -> *const c_char;
    fn oniDeviceOpen(uri: *const c_char, device: *mut *mut c_void) -> c_int;
    fn oniDeviceClose(device: *mut c_void) -> c_int;
    fn oniDeviceCreateStream(device: *mut c_void, sensor: c_int, stream: *mut *mut c_void)
    -> c_int;
    fn oniDeviceSetProperty(
        device: *mut c_void,
        property: c_int,
        data: *const c_void,
        size: c_int,
    ) -> c_int;
    fn oniDeviceEnableDepthColorSync(device: *mut c_void) -> c_int;
    fn oniStreamSetProperty(
        stream: *mut c_void,
        property: c_int,
        data: *const c_void,
        size: c_int,
    ) -> c_int;
    fn oniStreamGetProperty(
        stream: *mut c_void,
        property: c_int,
        data: *mut c_void,
        size: *mut c_int,
    ) -> c_int;
    fn oniStreamStart(stream: *mut c_void) -> c_int;
    fn oniStreamStop(stream: *mut c_void);
    fn oniStreamDestroy(stream: *mut c_void);
    fn oniWaitForAnyStream(
        streams: *mut *mut c_void,
        count: c_int,
        index: *mut c_int,
        timeout_ms: c_int,
    ) -> c_int;
    fn oniStreamReadFrame(stream: *mut c_void, frame: *mut *mut OniFrame) -> c_int;
    fn oniFrameRelease(frame: *mut OniFrame);
}

/// What went wrong with the sensor.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Openni2Error {
    /// A call into OpenNI2 failed at `step`, with the library's own account (empty when it
    /// gave none).
    #[error("OpenNI2: {step} failed{}", account(.detail))]
    Call { step: &'static str, detail: String },
    /// No device could be opened.
    #[error(
        "OpenNI2: opening a device failed{} (is an Xtion or another OpenNI2 sensor plugged in, and readable by this user?)",
        account(.detail)
    )]
    NoDevice { detail: String },
    #[error("OpenNI2: a {width}x{height} frame of {size} bytes, too few for its rows")]
    ShortFrame {
        width: usize,
        height: usize,
        size: usize,
    },
    #[error(
        "OpenNI2: depth is {}x{} but colour {}x{}; registration needs them equal",
        .depth[0], .depth[1], .colour[0], .colour[1]
    )]
    SizesDiffer { depth: [u32; 2], colour: [u32; 2] },
}

fn account(detail: &str) -> String {
    if detail.is_empty() {
        String::new()
    } else {
        format!(": {detail}")
    }
}

/// OpenNI2's own account of its last failure, trimmed (empty when it gives none).
#[allow(unsafe_code)]
fn last_error_text() -> String {
    // SAFETY: oniGetExtendedError returns a NUL-terminated string owned by the library, valid
    // until the next OpenNI2 call; it is copied out at once.
    let text = unsafe {
        let p = oniGetExtendedError();
        if p.is_null() {
            String::new()
        } else {
            CStr::from_ptr(p).to_string_lossy().into_owned()
        }
    };
    text.trim().to_string()
}

fn last_error(step: &'static str) -> Openni2Error {
    Openni2Error::Call {
        step,
        detail: last_error_text(),
    }
}

/// One frame pair, copied out of the library's buffers.
#[derive(Debug, Clone, PartialEq)]
pub struct Frames {
    pub width: u32,
    pub height: u32,
    /// Depth in millimetres, registered to the colour image (0: no reading).
    pub depth_mm: Vec<u16>,
    /// RGB, 3 bytes per pixel.
    pub rgb: Vec<u8>,
    /// The device's clock, microseconds.
    pub timestamp_us: u64,
}

/// An open device with its depth and colour streams started.
#[derive(Debug)]
pub struct Device {
    device: *mut c_void,
    depth: *mut c_void,
    colour: *mut c_void,
    pub width: u32,
    pub height: u32,
    /// The depth stream's fields of view, radians.
    pub horizontal_fov_rad: f32,
    pub vertical_fov_rad: f32,
}

// SAFETY: the handles are only used through `&mut self` (one thread at a time), which
// OpenNI2 allows for a device and its streams.
#[allow(unsafe_code)]
unsafe impl Send for Device {}

impl Device {
    /// Opens the first device OpenNI2 finds; an error that says so when there is none.
    #[allow(unsafe_code)]
    pub fn open_first() -> Result<Device, Openni2Error> {
        // SAFETY: plain calls into the C API with out-pointers to locals; every handle made
        // is owned by the `Device` returned, or released on the error paths by its `Drop`.
        unsafe {
            if oniInitialize(ONI_API_VERSION) != ONI_STATUS_OK {
                return Err(last_error("initialising"));
            }
            let mut device = std::ptr::null_mut();
            if oniDeviceOpen(std::ptr::null(), &mut device) != ONI_STATUS_OK || device.is_null() {
                let detail = last_error_text();
                oniShutdown();
                return Err(Openni2Error::NoDevice { detail });
            }
            let mut d = Device {
                device,
                depth: std::ptr::null_mut(),
                colour: std::ptr::null_mut(),
                width: 640,
                height: 480,
                horizontal_fov_rad: 0.0,
                vertical_fov_rad: 0.0,
            };
            for (sensor, format, slot) in [
                (ONI_SENSOR_DEPTH, ONI_PIXEL_FORMAT_DEPTH_1_MM, &mut d.depth),
                (ONI_SENSOR_COLOR, ONI_PIXEL_FORMAT_RGB888, &mut d.colour),
            ] {
                if oniDeviceCreateStream(device, sensor, slot) != ONI_STATUS_OK {
                    return Err(last_error("creating a stream"));
                }
                let mode = OniVideoMode {
                    pixel_format: format,
                    resolution_x: 640,
                    resolution_y: 480,
                    fps: 30,
                };
                if oniStreamSetProperty(
                    *slot,
                    ONI_STREAM_PROPERTY_VIDEO_MODE,
                    (&mode as *const OniVideoMode).cast(),
                    std::mem::size_of::<OniVideoMode>() as c_int,
                ) != ONI_STATUS_OK
                {
                    return Err(last_error("setting 640x480 at 30 Hz"));
                }
            }
            let registration = ONI_IMAGE_REGISTRATION_DEPTH_TO_COLOR;
            if oniDeviceSetProperty(
                device,
                ONI_DEVICE_PROPERTY_IMAGE_REGISTRATION,
                (&registration as *const c_int).cast(),
                std::mem::size_of::<c_int>() as c_int,
            ) != ONI_STATUS_OK
            {
                return Err(last_error("registering depth to colour"));
            }
            // Not every device syncs the two; registration is what the cell needs.
            let _ = oniDeviceEnableDepthColorSync(device);
            for (property, slot) in [
                (
                    ONI_STREAM_PROPERTY_HORIZONTAL_FOV,
                    &mut d.horizontal_fov_rad,
                ),
                (ONI_STREAM_PROPERTY_VERTICAL_FOV, &mut d.vertical_fov_rad),
            ] {
                let mut size = std::mem::size_of::<f32>() as c_int;
                if oniStreamGetProperty(d.depth, property, (slot as *mut f32).cast(), &mut size)
                    != ONI_STATUS_OK
                {
                    return Err(last_error("reading the field of view"));
                }
            }
            for stream in [d.depth, d.colour] {
                if oniStreamStart(stream) != ONI_STATUS_OK {
                    return Err(last_error("starting a stream"));
                }
            }
            Ok(d)
        }
    }

    /// Waits for the next frame of `stream` and copies it out: its pixels, size and stamp.
    #[allow(unsafe_code)]
    fn read(
        stream: *mut c_void,
        bytes_per_pixel: usize,
    ) -> Result<(Vec<u8>, u32, u32, u64), Openni2Error> {
        // SAFETY: `stream` is a started stream of this device; the frame the library hands
        // out is read within its `dataSize` and released before returning.
        unsafe {
            let mut streams = [stream];
            let mut index = 0;
            if oniWaitForAnyStream(streams.as_mut_ptr(), 1, &mut index, READ_TIMEOUT_MS)
                != ONI_STATUS_OK
            {
                return Err(last_error("waiting for a frame"));
            }
            let mut frame: *mut OniFrame = std::ptr::null_mut();
            if oniStreamReadFrame(stream, &mut frame) != ONI_STATUS_OK || frame.is_null() {
                return Err(last_error("reading a frame"));
            }
            let f = &*frame;
            let (w, h) = (f.width.max(0) as usize, f.height.max(0) as usize);
            let stride = (f.stride.max(0) as usize).max(w * bytes_per_pixel);
            let size = f.data_size.max(0) as usize;
            let result = if f.data.is_null()
                || size < stride * h.saturating_sub(1) + w * bytes_per_pixel
            {
                Err(Openni2Error::ShortFrame {
                    width: w,
                    height: h,
                    size,
                })
            } else {
                let data = std::slice::from_raw_parts(f.data.cast::<u8>(), size);
                let mut out = Vec::with_capacity(w * h * bytes_per_pixel);
                for row in 0..h {
                    out.extend_from_slice(&data[row * stride..row * stride + w * bytes_per_pixel]);
                }
                Ok((out, w as u32, h as u32, f.timestamp))
            };
            oniFrameRelease(frame);
            result
        }
    }

    /// The next depth frame and the colour frame after it.
    pub fn frames(&mut self) -> Result<Frames, Openni2Error> {
        let (depth, w, h, timestamp_us) = Self::read(self.depth, 2)?;
        let (rgb, cw, ch, _) = Self::read(self.colour, 3)?;
        if (w, h) != (cw, ch) {
            return Err(Openni2Error::SizesDiffer {
                depth: [w, h],
                colour: [cw, ch],
            });
        }
        let depth_mm = depth
            .chunks_exact(2)
            .map(|b| u16::from_ne_bytes([b[0], b[1]]))
            .collect();
        Ok(Frames {
            width: w,
            height: h,
            depth_mm,
            rgb,
            timestamp_us,
        })
    }
}

impl Drop for Device {
    #[allow(unsafe_code)]
    fn drop(&mut self) {
        // SAFETY: each handle was made by this device and is released once, streams first.
        unsafe {
            for stream in [self.depth, self.colour] {
                if !stream.is_null() {
                    oniStreamStop(stream);
                    oniStreamDestroy(stream);
                }
            }
            if !self.device.is_null() {
                let _ = oniDeviceClose(self.device);
            }
            oniShutdown();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_call_names_its_step_and_the_library_account_when_there_is_one() {
        let bare = Openni2Error::Call {
            step: "starting a stream",
            detail: String::new(),
        };
        assert_eq!(bare.to_string(), "OpenNI2: starting a stream failed");
        let told = Openni2Error::Call {
            step: "starting a stream",
            detail: "device busy".into(),
        };
        assert_eq!(
            told.to_string(),
            "OpenNI2: starting a stream failed: device busy"
        );
    }

    #[test]
    fn no_device_says_what_to_check() {
        let none = Openni2Error::NoDevice {
            detail: "DeviceOpen using default: no devices found".into(),
        };
        let text = none.to_string();
        assert!(text.starts_with("OpenNI2: opening a device failed: DeviceOpen"));
        assert!(text.ends_with("readable by this user?)"), "{text}");
    }
}
