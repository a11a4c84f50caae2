//! The flex backend's tensors as the kernels take them: contiguous f32 slices. Shared by the
//! fused inference layers, the training ops and the optimiser, none of which needs the others.

use burn::backend::flex::FlexTensor;

/// `t` as contiguous f32 storage, copied or converted only when it is not so already.
pub(super) fn into_f32(t: FlexTensor) -> FlexTensor {
    let t = t.to_contiguous();
    if t.as_slice::<f32>().is_some() {
        t
    } else {
        FlexTensor::from_data(t.into_data().convert::<f32>())
    }
}

/// The f32 storage of `t`; empty for another storage type, which does not arise: every caller
/// passes a tensor [`into_f32`] made or one the kernels wrote in f32.
pub(super) fn f32_slice(t: &FlexTensor) -> &[f32] {
    t.as_slice::<f32>().unwrap_or_default()
}
