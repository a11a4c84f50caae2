//! LZF decompression, the codec of PCD's `binary_compressed` data.
//!
//! The stream is a sequence of runs. A control byte below 32 starts a literal run of
//! `ctrl + 1` bytes; otherwise its top three bits give a back-reference length (7 means one
//! more length byte follows) and its low five bits, with the next byte, the distance back.

/// Why a compressed block could not be expanded; `at` is the offset in the compressed block.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LzfError {
    pub at: usize,
    pub reason: &'static str,
}

/// Expands `input` into exactly `expected_len` bytes.
pub fn decompress(input: &[u8], expected_len: usize) -> Result<Vec<u8>, LzfError> {
    // A declared size is only a claim: reserve what the block could at most expand to.
    let mut out: Vec<u8> = Vec::with_capacity(expected_len.min(input.len().saturating_mul(132)));
    let mut ip = 0usize;
    while ip < input.len() {
        let ctrl = usize::from(input[ip]);
        let ctrl_at = ip;
        ip += 1;
        if ctrl < 32 {
            let len = ctrl + 1;
            let Some(literal) = input.get(ip..ip + len) else {
                return Err(LzfError {
                    at: ctrl_at,
                    reason: "literal run past the end of the block",
                });
            };
            if out.len() + len > expected_len {
                return Err(LzfError {
                    at: ctrl_at,
                    reason: "output longer than the declared uncompressed size",
                });
            }
            out.extend_from_slice(literal);
            ip += len;
        } else {
            let mut len = ctrl >> 5;
            if len == 7 {
                let Some(&extra) = input.get(ip) else {
                    return Err(LzfError {
                        at: ctrl_at,
                        reason: "back-reference length byte missing",
                    });
                };
                len += usize::from(extra);
                ip += 1;
            }
            let Some(&low) = input.get(ip) else {
                return Err(LzfError {
                    at: ctrl_at,
                    reason: "back-reference distance byte missing",
                });
            };
            ip += 1;
            let distance = ((ctrl & 0x1f) << 8) + usize::from(low) + 1;
            len += 2;
            if distance > out.len() {
                return Err(LzfError {
                    at: ctrl_at,
                    reason: "back-reference before the start of the output",
                });
            }
            if out.len() + len > expected_len {
                return Err(LzfError {
                    at: ctrl_at,
                    reason: "output longer than the declared uncompressed size",
                });
            }
            let start = out.len() - distance;
            // Byte by byte: a reference may overlap the bytes it produces (run-length style).
            for k in 0..len {
                let b = out[start + k];
                out.push(b);
            }
        }
    }
    if out.len() != expected_len {
        return Err(LzfError {
            at: input.len(),
            reason: "output shorter than the declared uncompressed size",
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn literal_and_overlapping_reference() {
        // "ab" literal, then a reference of length 6 at distance 2: "abababab".
        let block = [1u8, b'a', b'b', (4 << 5), 1];
        assert_eq!(decompress(&block, 8).expect("valid block"), b"abababab");
    }

    #[test]
    fn long_reference_uses_extra_length_byte() {
        // "x" then length 7 + 3 + 2 = 12 at distance 1.
        let block = [0u8, b'x', 7 << 5, 3, 0];
        assert_eq!(decompress(&block, 13).expect("valid block"), vec![b'x'; 13]);
    }

    #[test]
    fn malformed_blocks_are_errors() {
        assert!(decompress(&[5, b'a'], 6).is_err());
        assert!(decompress(&[(1 << 5), 0], 3).is_err());
        assert!(decompress(&[0, b'a'], 2).is_err());
        assert!(decompress(&[0, b'a', 7 << 5], 20).is_err());
    }
}
