//! The machine over a host that keeps a log and a clock of cycles.

use super::machine::{Ended, Host, HostReply, Machine, ThreadId};
use super::value::Value;

#[derive(Default)]
struct Bench {
    cycle: u64,
    log: Vec<String>,
    registers: [i64; 4],
    abandoned: Vec<ThreadId>,
}

impl Host for Bench {
    /// The cycle the wait ends on.
    type Wait = u64;

    fn call(
        &mut self,
        _thread: ThreadId,
        name: &str,
        args: Vec<(Option<String>, Value)>,
        _line: usize,
    ) -> HostReply<u64> {
        let arg = |k: usize| args.get(k).map(|(_, v)| v.clone()).unwrap_or(Value::None);
        match name {
            "textmsg" => {
                let text: String = args.iter().map(|(_, v)| v.to_string()).collect();
                self.log.push(text);
                HostReply::Value(Value::None)
            }
            "sync" => HostReply::Wait(self.cycle + 1),
            // Whole cycles here.
            "sleep" => HostReply::Wait(self.cycle + arg(0).as_i64().unwrap_or(1) as u64),
            "read_input_integer_register" => HostReply::Value(Value::Int(
                self.registers[arg(0).as_i64().unwrap_or(0) as usize],
            )),
            "write_output_integer_register" => {
                self.registers[arg(0).as_i64().unwrap_or(0) as usize] =
                    arg(1).as_i64().unwrap_or(0);
                HostReply::Value(Value::None)
            }
            "movej" => HostReply::Wait(self.cycle + 50),
            "set_digital_out" => {
                self.log.push(format!("out {} {}", arg(0), arg(1)));
                HostReply::Value(Value::None)
            }
            "get_digital_in" | "get_digital_out" => {
                self.log.push(format!("{name} {}", arg(0)));
                HostReply::Value(Value::Bool(true))
            }
            other => HostReply::Error(format!("the bench has no {other}")),
        }
    }

    fn poll(&mut self, _thread: ThreadId, until: &u64) -> Option<Value> {
        (self.cycle >= *until).then_some(Value::None)
    }

    fn abandon(&mut self, thread: ThreadId, _wait: u64) {
        self.abandoned.push(thread);
    }
}

fn start(text: &str) -> Machine<u64> {
    Machine::start(super::read(text).expect("reads"))
}

/// Cycles until the program ends or `most` cycles have run; the cycles it took.
fn run(m: &mut Machine<u64>, bench: &mut Bench, most: u64) -> u64 {
    for k in 0..most {
        m.cycle(bench);
        bench.cycle += 1;
        if m.ended().is_some() {
            return k + 1;
        }
    }
    most
}

#[test]
fn a_program_computes_calls_its_functions_and_keeps_the_scoping_rules() {
    let mut bench = Bench::default();
    let mut m = start(
        r#"def prog():
  global a = 0
  b = 10
  def bump(n, by=1):
    a = a + by
    local b = n * 2
    c = b + 1
    return c
  end
  def fact(n):
    if n <= 1:
      return 1
    end
    return n * fact(n - 1)
  end
  x = bump(5) + bump(1, by=4)
  textmsg("x=", x)
  textmsg("a=", a)
  textmsg("b=", b)
  textmsg("fact=", fact(10))
  q = [0, 1, 2]
  q[1] = 7
  pose = p[0.1, 0.2, 0.3, 0, 0, 0]
  pose[2] = pose[2] / 2
  textmsg(q, pose[2])
  total = 0
  for i in range(1, 10, 3):
    total = total + i
  end
  textmsg("total=", total)
end"#,
    );
    let cycles = run(&mut m, &mut bench, 10);
    assert_eq!(m.ended(), Some(&Ended::Finished), "{:?}", bench.log);
    assert_eq!(cycles, 1, "nothing in it takes time");
    assert_eq!(
        bench.log,
        [
            "x=14",
            "a=5",
            "b=10",
            "fact=3628800",
            "[0, 7, 2]0.150000",
            "total=12"
        ]
    );
}

#[test]
fn threads_share_globals_wait_on_time_and_end_with_the_program() {
    let mut bench = Bench::default();
    let mut m = start(
        r#"def prog():
  global ticks = 0
  global worker = 0
  thread counter():
    while True:
      ticks = ticks + 1
      sync()
    end
  end
  thread mover():
    movej([0, 0, 0, 0, 0, 0])
    textmsg("never")
  end
  worker = run counter()
  mover_thread = run mover()
  sleep(10)
  kill mover_thread
  textmsg("ticks=", ticks)
  t = run counter()
  join worker
end"#,
    );
    // The main thread joins a thread that never ends: the program runs on.
    let cycles = run(&mut m, &mut bench, 40);
    assert_eq!(cycles, 40);
    assert!(m.ended().is_none());
    assert_eq!(
        m.running_threads(),
        3,
        "main, counter and the second counter"
    );
    // The counter ran once a cycle while main slept ten cycles; the mover's move was dropped
    // when it was killed, and it never got to its message.
    assert_eq!(bench.log, ["ticks=10"]);
    assert_eq!(bench.abandoned, [3]);
    drop(m);
}

#[test]
fn a_loop_without_time_lets_the_cycle_end_and_a_runtime_error_names_its_line() {
    let mut bench = Bench::default();
    let mut m = start("def spin():\n  x = 0\n  while True:\n    x = x + 1\n  end\nend");
    let cycles = run(&mut m, &mut bench, 3);
    assert_eq!(cycles, 3);
    assert!(m.ended().is_none());

    let mut m = start("def bad():\n  x = [1, 2]\n  textmsg(\"ok\")\n  y = x[5]\nend");
    run(&mut m, &mut bench, 3);
    let Some(Ended::Error { line, reason, .. }) = m.ended() else {
        panic!("{:?}", m.ended());
    };
    assert_eq!(*line, 4);
    assert!(reason.contains("index 5"), "{reason}");

    // A call the host refuses is a runtime error too, at its line.
    let mut m = start("def host_error():\n  sleep(1)\n  popup(\"x\")\nend\n");
    run(&mut m, &mut bench, 5);
    assert!(
        matches!(m.ended(), Some(Ended::Error { line: 3, reason, .. }) if reason.contains("popup")),
        "{:?}",
        m.ended()
    );
}

#[test]
fn registers_drive_a_command_loop_as_a_client_s_script_does() {
    let mut bench = Bench::default();
    let mut m = start(
        r#"def server():
  keep = True
  while keep:
    cmd = read_input_integer_register(0)
    if cmd == 1:
      write_output_integer_register(1, read_input_integer_register(2) * 2)
      write_output_integer_register(0, 2)
    elif cmd == 255:
      keep = False
    else:
      write_output_integer_register(0, 1)
    end
    sync()
  end
  textmsg("stopped")
end"#,
    );
    run(&mut m, &mut bench, 3);
    assert_eq!(bench.registers[0], 1, "ready");
    bench.registers[2] = 21;
    bench.registers[0] = 1;
    run(&mut m, &mut bench, 2);
    assert_eq!(bench.registers[1], 42);
    bench.registers[0] = 255;
    let cycles = run(&mut m, &mut bench, 5);
    assert!(cycles <= 2);
    assert_eq!(m.ended(), Some(&Ended::Finished));
    assert_eq!(bench.log, ["stopped"]);
}

#[test]
fn the_pre_3_0_io_arrays_set_and_read_the_outputs_unless_the_program_has_its_own() {
    let mut bench = Bench::default();
    let mut m =
        start("digital_out[3]=True\nx = digital_in[2]\ny = digital_out[3]\ntextmsg(x, y)\n");
    run(&mut m, &mut bench, 5);
    assert_eq!(m.ended(), Some(&Ended::Finished), "{:?}", bench.log);
    assert_eq!(
        bench.log,
        [
            "out 3 True",
            "get_digital_in 2",
            "get_digital_out 3",
            "TrueTrue"
        ]
    );
    // A program's own variable of that name is an ordinary list.
    let mut bench = Bench::default();
    let mut m =
        start("digital_out = [False, False]\ndigital_out[1] = True\ntextmsg(digital_out[1])\n");
    run(&mut m, &mut bench, 5);
    assert_eq!(bench.log, ["True"]);
}
