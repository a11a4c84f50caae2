//! Where the network runs: burn's flex CPU backend always; its wgpu backend with the `gpu`
//! feature. Model files are the same for both.

use crate::error::{Error, Result};
use burn::tensor::Device;

/// A device by name: `cpu`, or `gpu` in a build with the `gpu` feature.
pub fn by_name(name: &str) -> Result<Device> {
    match name {
        "cpu" => Ok(Device::flex()),
        #[cfg(feature = "gpu")]
        "gpu" => Ok(Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)),
        other => Err(Error::config(
            "device",
            format!(
                "expected `cpu`{}, got `{other}`",
                if cfg!(feature = "gpu") {
                    " or `gpu`"
                } else {
                    " (build with the `gpu` feature for `gpu`)"
                }
            ),
        )),
    }
}
