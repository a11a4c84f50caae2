//! The twin's camera over the network, so that a cell in another process sees the world the
//! twin's arm moves in. A client sends `capture\n`; the server renders the Xtion's frame now
//! and answers one package: `TPF1`, a u32 length, then width and height (u32), fx, fy, cx, cy
//! and the timestamp (f64), a colour flag (u8), depth in millimetres (u16 per pixel) and the
//! colour (3 bytes per pixel). An error is `TPE1`, a u32 length and its text. Big-endian
//! throughout, as the controller's own protocols.

use super::controller::Shared;
use super::incoming::{Line, read_line};
use crate::camera::XtionSim;
use std::io::{BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use twinpick_frame::{Camera, CameraError, CameraIntrinsics, DepthImage, RgbImage, RgbdFrame};

const FRAME: &[u8; 4] = b"TPF1";
const ERROR: &[u8; 4] = b"TPE1";
/// The request line.
pub const CAPTURE: &str = "capture";
/// Larger than any frame a PrimeSense-family sensor gives (1280x1024 colour and depth).
pub const MAX_FRAME_BYTES: usize = 8 << 20;
const MAX_REQUEST: usize = 256;
const HEADER: usize = 4 + 4 + 8 * 5 + 1;

/// A frame as one package.
pub fn encode(frame: &RgbdFrame) -> Vec<u8> {
    let k = frame.intrinsics;
    let n = (k.width * k.height) as usize;
    let mut body = Vec::with_capacity(HEADER + 5 * n);
    body.extend_from_slice(&k.width.to_be_bytes());
    body.extend_from_slice(&k.height.to_be_bytes());
    for v in [k.fx, k.fy, k.cx, k.cy, frame.timestamp_secs] {
        body.extend_from_slice(&v.to_be_bytes());
    }
    body.push(u8::from(frame.rgb.is_some()));
    for i in 0..n {
        let mm = frame.depth.metres_at(i).map_or(0, |z| {
            (f64::from(z) * 1000.0).round().clamp(0.0, 65535.0) as u16
        });
        body.extend_from_slice(&mm.to_be_bytes());
    }
    if let Some(rgb) = &frame.rgb {
        for p in &rgb.pixels {
            body.extend_from_slice(p);
        }
    }
    package(FRAME, &body)
}

fn package(magic: &[u8; 4], body: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(8 + body.len());
    out.extend_from_slice(magic);
    out.extend_from_slice(&(body.len() as u32).to_be_bytes());
    out.extend_from_slice(body);
    out
}

/// What is wrong with a frame package's body.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PackageError {
    #[error("frame of {0} bytes: expected at least the {HEADER}-byte header")]
    Short(usize),
    #[error("frame of {width}x{height} pixels")]
    TooManyPixels { width: u32, height: u32 },
    #[error("frame of {width}x{height}{with_colour}: expected {want} bytes, got {got}")]
    Length {
        width: u32,
        height: u32,
        /// `" with colour"` or nothing.
        with_colour: &'static str,
        want: usize,
        got: usize,
    },
    #[error("intrinsics: {0}")]
    Intrinsics(twinpick_frame::FrameError),
    #[error("timestamp {0}: expected a finite time")]
    Timestamp(f64),
    #[error(transparent)]
    Frame(#[from] twinpick_frame::FrameError),
}

/// A frame package's body back as a frame; what is wrong with it otherwise.
pub fn decode(body: &[u8]) -> Result<RgbdFrame, PackageError> {
    if body.len() < HEADER {
        return Err(PackageError::Short(body.len()));
    }
    let u32_at = |k: usize| u32::from_be_bytes([body[k], body[k + 1], body[k + 2], body[k + 3]]);
    let f64_at = |k: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&body[k..k + 8]);
        f64::from_be_bytes(b)
    };
    let (width, height) = (u32_at(0), u32_at(4));
    let [fx, fy, cx, cy, timestamp] = [8, 16, 24, 32, 40].map(f64_at);
    let has_rgb = body[48] != 0;
    let n = (width as usize)
        .checked_mul(height as usize)
        .ok_or(PackageError::TooManyPixels { width, height })?;
    let want = HEADER + n * if has_rgb { 5 } else { 2 };
    if body.len() != want {
        return Err(PackageError::Length {
            width,
            height,
            with_colour: if has_rgb { " with colour" } else { "" },
            want,
            got: body.len(),
        });
    }
    let intrinsics = CameraIntrinsics {
        fx,
        fy,
        cx,
        cy,
        width,
        height,
    };
    intrinsics.validate().map_err(PackageError::Intrinsics)?;
    let depth: Vec<u16> = body[HEADER..HEADER + 2 * n]
        .chunks_exact(2)
        .map(|c| u16::from_be_bytes([c[0], c[1]]))
        .collect();
    let rgb = has_rgb.then(|| RgbImage {
        width,
        height,
        pixels: body[HEADER + 2 * n..]
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect(),
    });
    if !timestamp.is_finite() {
        return Err(PackageError::Timestamp(timestamp));
    }
    Ok(RgbdFrame::new(
        intrinsics,
        DepthImage::Millimetres(depth),
        rgb,
        timestamp,
    )?)
}

/// Serves one client: a frame per request line until it leaves.
pub fn serve(shared: Arc<Shared>, camera: Arc<Mutex<XtionSim>>, stream: TcpStream) {
    let _ = stream.set_read_timeout(Some(Duration::from_millis(200)));
    let _ = stream.set_nodelay(true);
    let Ok(mut writer) = stream.try_clone() else {
        return;
    };
    let mut reader = BufReader::new(stream);
    while let Some(line) = read_line(&shared.stopping, &mut reader, MAX_REQUEST) {
        let Line::Text(line) = line else {
            let _ = writer.write_all(&package(ERROR, b"request longer than any request"));
            return;
        };
        let request = line.trim().to_string();
        let reply = if request == CAPTURE {
            let frame = camera
                .lock()
                .map_err(|_| "the camera failed earlier".to_string())
                .and_then(|mut c| c.capture().map_err(|e| e.to_string()));
            match frame {
                Ok(f) => encode(&f),
                Err(e) => package(ERROR, e.as_bytes()),
            }
        } else {
            package(
                ERROR,
                format!("unknown request {request:?}: expected {CAPTURE:?}").as_bytes(),
            )
        };
        if writer.write_all(&reply).is_err() {
            return;
        }
    }
}

/// The twin's camera, in a process of its own: a `Camera` over the twin server's frames.
#[derive(Debug)]
pub struct TwinCamera {
    addr: SocketAddr,
    timeout: Duration,
    stream: Option<TcpStream>,
}

impl TwinCamera {
    /// Connects to the twin's camera port.
    pub fn connect(addr: SocketAddr, timeout: Duration) -> Result<TwinCamera, CameraError> {
        let mut camera = TwinCamera {
            addr,
            timeout,
            stream: None,
        };
        camera.open()?;
        Ok(camera)
    }

    fn open(&mut self) -> Result<&mut TcpStream, CameraError> {
        if self.stream.is_none() {
            let s = TcpStream::connect_timeout(&self.addr, self.timeout).map_err(|e| {
                CameraError::Disconnected(format!("twin camera at {}: {e}", self.addr))
            })?;
            let _ = s.set_nodelay(true);
            s.set_read_timeout(Some(self.timeout))
                .map_err(|e| CameraError::Device(e.to_string()))?;
            self.stream = Some(s);
        }
        self.stream
            .as_mut()
            .ok_or_else(|| CameraError::Disconnected("no connection".into()))
    }

    fn request(&mut self) -> Result<RgbdFrame, CameraError> {
        let addr = self.addr;
        let timeout_secs = self.timeout.as_secs_f64();
        let lost = move |e: std::io::Error| match e.kind() {
            std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut => {
                CameraError::Timeout { timeout_secs }
            }
            _ => CameraError::Disconnected(format!("twin camera at {addr}: {e}")),
        };
        let stream = self.open()?;
        stream
            .write_all(format!("{CAPTURE}\n").as_bytes())
            .map_err(lost)?;
        let mut head = [0u8; 8];
        stream.read_exact(&mut head).map_err(lost)?;
        let size = u32::from_be_bytes([head[4], head[5], head[6], head[7]]) as usize;
        if size > MAX_FRAME_BYTES {
            return Err(CameraError::Device(format!(
                "twin camera at {addr}: a package of {size} bytes, more than a frame's {MAX_FRAME_BYTES}"
            )));
        }
        let mut body = vec![0u8; size];
        stream.read_exact(&mut body).map_err(lost)?;
        match &head[..4] {
            m if m == FRAME => decode(&body)
                .map_err(|e| CameraError::Device(format!("twin camera at {addr}: {e}"))),
            m if m == ERROR => Err(CameraError::Device(format!(
                "twin camera at {addr}: {}",
                String::from_utf8_lossy(&body)
            ))),
            other => Err(CameraError::Device(format!(
                "twin camera at {addr}: package starts {other:?}, expected TPF1 or TPE1"
            ))),
        }
    }
}

impl Camera for TwinCamera {
    fn capture(&mut self) -> Result<RgbdFrame, CameraError> {
        let result = self.request();
        if matches!(
            result,
            Err(CameraError::Disconnected(_) | CameraError::Timeout { .. })
        ) {
            // The stream is out of step or gone: the next capture connects again.
            self.stream = None;
        }
        if let Err(CameraError::Disconnected(_)) = result {
            return self.request();
        }
        result
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_reads_back_as_sent_and_a_cut_one_is_refused() {
        let k = CameraIntrinsics {
            width: 4,
            height: 2,
            ..CameraIntrinsics::XTION
        };
        let rgb = RgbImage {
            width: 4,
            height: 2,
            pixels: (0..8).map(|i| [i as u8, 2, 3]).collect(),
        };
        let frame = RgbdFrame::new(
            k,
            DepthImage::Millimetres(vec![0, 700, 701, 1500, 2, 3, 4, 65535]),
            Some(rgb),
            12.5,
        )
        .unwrap();
        let bytes = encode(&frame);
        assert_eq!(&bytes[..4], FRAME);
        assert_eq!(decode(&bytes[8..]).unwrap(), frame);
        let e = decode(&bytes[8..bytes.len() - 1]).unwrap_err().to_string();
        assert!(e.contains("expected 89 bytes"), "{e}");
        assert!(decode(&bytes[8..20]).is_err());
    }
}
