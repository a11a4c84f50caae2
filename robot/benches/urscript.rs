//! How fast the twin's URScript interpreter runs a program: a tight arithmetic loop (a
//! comparison, an addition and an assignment each turn), and reading a program as large as
//! ur_rtde's control script. Compare the loop with the controller's own control period, 8 ms
//! on a CB3 (2 ms on an e-Series): how many turns fit in one.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use twinpick_robot::script::{Host, HostReply, Machine, ThreadId, Value, read};

/// Takes the program's one message; nothing in the loop waits.
struct Quiet;

impl Host for Quiet {
    type Wait = ();
    fn call(
        &mut self,
        _: ThreadId,
        _: &str,
        _: Vec<(Option<String>, Value)>,
        _: usize,
    ) -> HostReply<()> {
        HostReply::Value(Value::None)
    }
    fn poll(&mut self, _: ThreadId, _: &()) -> Option<Value> {
        Some(Value::None)
    }
    fn abandon(&mut self, _: ThreadId, _: ()) {}
}

const TURNS: i64 = 100_000;

fn benches(c: &mut Criterion) {
    let text = format!(
        "def count():\n  x = 0\n  while x < {TURNS}:\n    x = x + 1\n  end\n  textmsg(x)\nend\n"
    );
    let program = read(&text).expect("reads");
    let mut group = c.benchmark_group("urscript");
    group.sample_size(20);
    group.bench_function("loop_100k_turns", |b| {
        b.iter(|| {
            let mut m: Machine<()> = Machine::start(program.clone());
            while m.ended().is_none() {
                m.cycle(&mut Quiet);
            }
            black_box(m.ended().cloned())
        })
    });
    // A program of ur_rtde's control script's size: 120 functions of eight statements.
    let mut big = String::from("def big():\n");
    for k in 0..120 {
        big.push_str(&format!(
            "  def f{k}(a, b=2):\n    x = a * b + {k}\n    if x > 10:\n      x = x - 1\n    elif x < 0:\n      x = 0\n    end\n    q = p[0, 0, x, 0, 3.14, 0]\n    return q\n  end\n"
        ));
    }
    big.push_str("  textmsg(f0(1))\nend\n");
    group.bench_function("read_1400_lines", |b| b.iter(|| read(black_box(&big))));
    group.finish();
}

criterion_group!(urscript, benches);
criterion_main!(urscript);
