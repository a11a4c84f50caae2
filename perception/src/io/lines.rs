//! The text header both PCD and PLY files open with: lines up to a keyword, then the body
//! from the byte after it.

/// The header's lines in turn: `(line number from 1, the line's bytes without its newline,
/// the offset of the byte after it)`.
pub(super) fn header_lines(bytes: &[u8]) -> impl Iterator<Item = (usize, &[u8], usize)> {
    let mut offset = 0usize;
    let mut line_no = 0usize;
    std::iter::from_fn(move || {
        if offset >= bytes.len() {
            return None;
        }
        let end = bytes[offset..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |p| offset + p);
        line_no += 1;
        let line = &bytes[offset..end];
        offset = (end + 1).min(bytes.len());
        Some((line_no, line, offset))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_number_from_one_and_say_where_the_next_begins() {
        let lines: Vec<_> = header_lines(b"ply\nformat ascii 1.0\nend").collect();
        assert_eq!(
            lines,
            [
                (1, &b"ply"[..], 4),
                (2, &b"format ascii 1.0"[..], 21),
                (3, &b"end"[..], 24)
            ]
        );
        assert_eq!(header_lines(b"").count(), 0);
    }
}
