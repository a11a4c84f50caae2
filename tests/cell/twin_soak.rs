//! The served twin under connection churn, as health checks, port scanners and clients that
//! fail half-way through their handshake give it: thousands of connections to every port, each
//! closed at a different step, and then the twin's threads and open descriptors are back to
//! what they were, and its memory close to it. Measured on a `twinpick twin` process of its own
//! (`/proc/PID`), so that nothing else this test binary runs is counted.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

/// How many times each way of leaving is tried, per port.
const ROUNDS: usize = 80;

struct Twin {
    child: std::process::Child,
    offset: u16,
}

impl Drop for Twin {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Twin {
    fn start() -> Twin {
        let offset = crate::hardware_mode::offset();
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_twinpick"))
            .args([
                "twin",
                "scenarios/empty_belt.toml",
                "--port-offset",
                &offset.to_string(),
                "--for",
                "600",
            ])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("twinpick twin starts");
        let out = child.stdout.take().expect("stdout");
        let mut reader = std::io::BufReader::new(out);
        let mut banner = String::new();
        std::io::BufRead::read_line(&mut reader, &mut banner).expect("banner");
        assert!(banner.contains("RTDE"), "{banner}");
        std::thread::spawn(move || for _ in std::io::BufRead::lines(reader) {});
        Twin { child, offset }
    }

    fn connect(&self, port: u16) -> TcpStream {
        let s = TcpStream::connect(("127.0.0.1", port + self.offset)).expect("connect");
        s.set_read_timeout(Some(Duration::from_secs(20)))
            .expect("timeout");
        s.set_nodelay(true).expect("nodelay");
        s
    }

    /// Threads, open descriptors and resident memory (KiB) of the twin's process.
    fn usage(&self) -> (usize, usize, u64) {
        let proc = format!("/proc/{}", self.child.id());
        let count = |dir: &str| {
            std::fs::read_dir(format!("{proc}/{dir}"))
                .map(|d| d.count())
                .unwrap_or(0)
        };
        let status = std::fs::read_to_string(format!("{proc}/status")).unwrap_or_default();
        let rss = status
            .lines()
            .find_map(|l| l.strip_prefix("VmRSS:"))
            .and_then(|v| v.split_whitespace().next()?.parse().ok())
            .unwrap_or(0);
        (count("task"), count("fd"), rss)
    }
}

fn rtde_packet(kind: u8, payload: &[u8]) -> Vec<u8> {
    let mut p = ((payload.len() + 3) as u16).to_be_bytes().to_vec();
    p.push(kind);
    p.extend_from_slice(payload);
    p
}

/// One RTDE reply: its type and payload.
fn rtde_reply(s: &mut TcpStream) -> (u8, Vec<u8>) {
    let mut head = [0u8; 3];
    s.read_exact(&mut head).expect("reply header");
    let size = usize::from(u16::from_be_bytes([head[0], head[1]]));
    let mut payload = vec![0u8; size.saturating_sub(3)];
    s.read_exact(&mut payload).expect("reply payload");
    (head[2], payload)
}

/// An RTDE client that leaves after `steps` steps of the handshake ur_rtde makes (0: right
/// after connecting; 6: after its first data package).
fn rtde_client(twin: &Twin, steps: usize) {
    let mut s = twin.connect(30004);
    let mut outputs = 125.0f64.to_be_bytes().to_vec();
    outputs.extend_from_slice(b"timestamp,actual_q,");
    let requests: [(u8, Vec<u8>); 5] = [
        (b'V', vec![0, 2]),
        (b'v', Vec::new()),
        (b'O', outputs),
        (b'I', b"input_int_register_24,".to_vec()),
        (b'S', Vec::new()),
    ];
    for (kind, payload) in requests.iter().take(steps) {
        s.write_all(&rtde_packet(*kind, payload)).expect("request");
        let (got, _) = rtde_reply(&mut s);
        assert_eq!(got, *kind, "the reply to {:?}", *kind as char);
    }
    if steps > requests.len() {
        // The stream has started: the next package is data.
        let (got, _) = rtde_reply(&mut s);
        assert_eq!(got, b'U');
    }
}

/// The primary and secondary interfaces and their read-only variants (30001, 30002, 30011,
/// 30012).
fn secondary_client(twin: &Twin, port: u16, steps: usize) {
    let mut s = twin.connect(port);
    if steps >= 1 {
        // The version message comes first.
        let mut head = [0u8; 5];
        s.read_exact(&mut head).expect("version message");
        assert_eq!(head[4], 20, "a robot message");
    }
    if steps >= 2 {
        // A program that never gets its end.
        s.write_all(b"def half_sent():\n  textmsg(\"x\")\n")
            .expect("script");
    }
}

/// One line from `s`, its end left off.
fn line(s: &mut TcpStream) -> String {
    let mut bytes = Vec::new();
    let mut byte = [0u8; 1];
    while s.read_exact(&mut byte).is_ok() && byte[0] != b'\n' {
        bytes.push(byte[0]);
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

fn dashboard_client(twin: &Twin, steps: usize) {
    let mut s = twin.connect(29999);
    if steps >= 1 {
        assert!(line(&mut s).starts_with("Connected"));
    }
    if steps >= 2 {
        s.write_all(b"robotmode\n").expect("command");
        assert!(line(&mut s).starts_with("Robotmode"));
    }
    if steps >= 3 {
        s.write_all(b"robotm").expect("half a line");
    }
}

/// The real-time interface and its read-only variant (30003, 30013).
fn realtime_client(twin: &Twin, port: u16, steps: usize) {
    let mut s = twin.connect(port);
    if steps >= 1 {
        let mut packet = vec![0u8; twinpick_robot::realtime::PACKET_BYTES];
        s.read_exact(&mut packet).expect("a state packet");
    }
    if steps >= 2 {
        s.write_all(b"def half_sent():\n  textmsg(\"x\")\n")
            .expect("script");
    }
}

fn camera_client(twin: &Twin, steps: usize) {
    let mut s = twin.connect(30100);
    if steps >= 1 {
        s.write_all(b"capt").expect("half a request");
    }
}

/// Every way of leaving, once each: the connection at every step of every port.
fn every_way_once(twin: &Twin) {
    for steps in 0..=6 {
        rtde_client(twin, steps);
    }
    for port in [30001, 30002, 30011, 30012] {
        for steps in 0..=2 {
            secondary_client(twin, port, steps);
        }
    }
    for port in [30003, 30013] {
        for steps in 0..=2 {
            realtime_client(twin, port, steps);
        }
    }
    for steps in 0..=3 {
        dashboard_client(twin, steps);
    }
    for steps in 0..=1 {
        camera_client(twin, steps);
    }
}

#[test]
fn connections_cut_at_every_step_leave_nothing_behind() {
    let twin = Twin::start();
    // One of each first: what the twin allocates once (buffers, the first stream's state) is
    // then in the baseline.
    every_way_once(&twin);
    let settled = |twin: &Twin, like: Option<(usize, usize)>| {
        // The serving threads notice a closed socket within their read timeouts (0.2 s).
        let deadline = Instant::now() + Duration::from_secs(60);
        let mut last = twin.usage();
        loop {
            std::thread::sleep(Duration::from_millis(500));
            let now = twin.usage();
            let steady = (now.0, now.1) == (last.0, last.1);
            let home = like.is_none_or(|l| (now.0, now.1) == l);
            if (steady && home) || Instant::now() > deadline {
                return now;
            }
            last = now;
        }
    };
    let (threads, fds, rss) = settled(&twin, None);
    for _ in 0..ROUNDS {
        every_way_once(&twin);
    }
    let connects = ROUNDS * 31;
    let (threads_after, fds_after, rss_after) = settled(&twin, Some((threads, fds)));
    eprintln!(
        "{connects} connections: threads {threads} -> {threads_after}, descriptors {fds} -> \
         {fds_after}, resident {rss} -> {rss_after} KiB"
    );
    assert_eq!(
        threads_after, threads,
        "threads left behind by {connects} connections"
    );
    assert_eq!(
        fds_after, fds,
        "descriptors left open by {connects} connections"
    );
    // The allocator keeps some of what it handed out; a leak of a connection's buffers would
    // be megabytes over this many.
    assert!(
        rss_after < rss + 16 * 1024,
        "resident memory {rss} -> {rss_after} KiB over {connects} connections"
    );
}
