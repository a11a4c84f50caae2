//! The shape of one fused convolution layer and how its rows are cut into tiles and bands:
//! what the gemm path, the direct kernel, the AMX tiles and the training convolution all
//! size their work by.

/// Shapes of one fused layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConvShape {
    pub channels_in: usize,
    pub channels_out: usize,
    pub height: usize,
    pub width: usize,
    pub kernel: usize,
    pub pool: bool,
}

impl ConvShape {
    /// Side lengths of the convolution's map, before any pooling.
    pub fn convolved(&self) -> (usize, usize) {
        (self.height + 1 - self.kernel, self.width + 1 - self.kernel)
    }

    /// Side lengths of the output map (after pooling, when pooled).
    pub fn output(&self) -> (usize, usize) {
        let (h, w) = self.convolved();
        if self.pool { (h / 2, w / 2) } else { (h, w) }
    }

    /// Pixels of the convolution's map: the im2col matrix's columns.
    pub fn convolved_plane(&self) -> usize {
        let (h, w) = self.convolved();
        h * w
    }

    /// Rows of the im2col matrix: one per input channel and kernel tap.
    pub fn column_rows(&self) -> usize {
        self.channels_in * self.kernel * self.kernel
    }

    /// Values of one sample's input map.
    pub(super) fn input_len(&self) -> usize {
        self.channels_in * self.height * self.width
    }

    pub(super) fn output_len(&self) -> usize {
        let (h, w) = self.output();
        self.channels_out * h * w
    }
}

/// Bytes of im2col patches a tile aims at: well inside a 2 MB L2 beside the weights.
const TILE_BYTES: usize = 384 * 1024;

impl ConvShape {
    /// Convolved rows that reach the output: pooling drops an odd last row.
    pub(super) fn used_rows(&self) -> usize {
        let (ho, _) = self.convolved();
        if self.pool { ho / 2 * 2 } else { ho }
    }

    /// Convolved rows per tile: even when pooled, and balanced so that tiles are near equal.
    pub(super) fn tile_rows(&self) -> usize {
        let (_, wo) = self.convolved();
        let row_bytes = wo * self.column_rows() * std::mem::size_of::<f32>();
        self.rows_per_part((self.used_rows() * row_bytes).div_ceil(TILE_BYTES))
    }

    /// Convolved rows in each of `parts` near-equal bands of the used rows, even when pooled
    /// (a band then holds whole pooled rows).
    pub(super) fn rows_per_part(&self, parts: usize) -> usize {
        let step = if self.pool { 2 } else { 1 };
        self.used_rows()
            .div_ceil(parts.max(1))
            .div_ceil(step)
            .max(1)
            * step
    }

    /// Output values a band of `rows` convolved rows writes.
    pub(super) fn band_output_len(&self, rows: usize) -> usize {
        let (_, wo) = self.convolved();
        if self.pool {
            rows / 2 * (wo / 2) * self.channels_out
        } else {
            rows * wo * self.channels_out
        }
    }
}
