//! How every port of the twin reads its clients. The read timeout on each socket is only a
//! chance to see whether the server is stopping; a client that closes, a connection that
//! fails and a server that stops all end the reading the same way. RTDE and the secondary
//! interface take bytes as they come and cut them into packages and scripts themselves; the
//! dashboard and the camera port speak in lines, refused past a length.

use std::io::{BufRead, ErrorKind, Read};
use std::sync::atomic::{AtomicBool, Ordering};

fn waiting(e: &std::io::Error) -> bool {
    matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut)
}

/// The bytes that have come into `chunk`, waiting while none have: `Ok(None)` once the client
/// has closed or `stopping` is set, `Err` when the connection failed.
pub(super) fn read_some(
    stopping: &AtomicBool,
    stream: &mut impl Read,
    chunk: &mut [u8],
) -> std::io::Result<Option<usize>> {
    while !stopping.load(Ordering::Relaxed) {
        match stream.read(chunk) {
            Ok(0) => return Ok(None),
            Ok(n) => return Ok(Some(n)),
            Err(e) if waiting(&e) => {}
            Err(e) => return Err(e),
        }
    }
    Ok(None)
}

/// One line of a client that speaks in lines.
#[derive(Debug, PartialEq)]
pub(super) enum Line {
    /// The line, its end of line left on.
    Text(String),
    /// More than the longest line the port takes came without an end of line.
    TooLong,
}

/// The next line from `reader`, at most `max_bytes` long; `None` once the client has closed,
/// the connection failed or `stopping` is set.
pub(super) fn read_line(
    stopping: &AtomicBool,
    reader: &mut impl BufRead,
    max_bytes: usize,
) -> Option<Line> {
    let mut line = Vec::new();
    while !stopping.load(Ordering::Relaxed) {
        match reader.read_until(b'\n', &mut line) {
            Ok(0) => return None,
            Ok(_) if line.ends_with(b"\n") => {
                if line.len() > max_bytes {
                    return Some(Line::TooLong);
                }
                return Some(Line::Text(String::from_utf8_lossy(&line).into_owned()));
            }
            // A part of a line: the rest is still to come.
            Ok(_) => {}
            Err(e) if waiting(&e) => {
                if line.len() > max_bytes {
                    return Some(Line::TooLong);
                }
            }
            Err(_) => return None,
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    #[test]
    fn lines_come_one_by_one_with_their_end_and_then_the_end() {
        let going = AtomicBool::new(false);
        let mut input = Cursor::new(b"power on\nplay\n".to_vec());
        let read = |input: &mut Cursor<Vec<u8>>| read_line(&going, input, 16);
        assert_eq!(read(&mut input), Some(Line::Text("power on\n".into())));
        assert_eq!(read(&mut input), Some(Line::Text("play\n".into())));
        assert_eq!(read(&mut input), None);
    }

    #[test]
    fn a_line_past_the_limit_is_refused() {
        let going = AtomicBool::new(false);
        let mut input = Cursor::new(b"load /a/program/path/far/too/long.urp\n".to_vec());
        assert_eq!(read_line(&going, &mut input, 16), Some(Line::TooLong));
    }

    #[test]
    fn a_stopping_server_reads_nothing_more() {
        let stopped = AtomicBool::new(true);
        let mut input = Cursor::new(b"play\n".to_vec());
        assert_eq!(read_line(&stopped, &mut input, 16), None);
        let mut chunk = [0u8; 8];
        assert!(matches!(
            read_some(&stopped, &mut input, &mut chunk),
            Ok(None)
        ));
    }

    #[test]
    fn bytes_come_as_they_are_until_the_client_closes() {
        let going = AtomicBool::new(false);
        let mut input = Cursor::new(vec![1u8, 2, 3]);
        let mut chunk = [0u8; 2];
        assert_eq!(
            read_some(&going, &mut input, &mut chunk).ok(),
            Some(Some(2))
        );
        assert_eq!(
            read_some(&going, &mut input, &mut chunk).ok(),
            Some(Some(1))
        );
        assert_eq!(read_some(&going, &mut input, &mut chunk).ok(), Some(None));
    }
}
