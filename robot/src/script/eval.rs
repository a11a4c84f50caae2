//! One URScript thread's statements, walked: the program's main body or a `thread`'s. It runs
//! on a thread of its own and computes alone; whatever reads or moves the robot, starts, joins
//! or kills a thread, or lets time pass is asked of the machine ([`super::machine`]), which
//! answers when the controller has done it, so that only one of a program's threads runs at a
//! time and the program keeps the controller's clock.

use super::ast::{BinaryOp, Expr, Function, Kind, Place, Qualifier, Statement, UnaryOp};
use super::machine::{Event, Program, Resume, ThreadId};
use super::pure;
use super::value::{Value, arithmetic, equal, order};
use std::collections::{HashMap, HashSet};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender};

/// Statements a thread runs before it lets the others have the controller (outside a critical
/// section): a loop with no physical time in it must not hold the controller's cycle.
const STATEMENTS_PER_SLICE: u32 = 20_000;

/// How deep functions may call functions.
const MAX_CALL_DEPTH: usize = 400;

/// Why a thread stopped before its end.
#[derive(Debug, Clone, PartialEq)]
pub enum Stop {
    Error {
        line: usize,
        reason: String,
    },
    /// Killed by another thread, or by the program's end.
    Killed,
    /// `halt`: the program ends.
    Halted,
}

enum Flow {
    Normal,
    Break,
    Continue,
    Return(Value),
}

#[derive(Default)]
struct Frame {
    locals: HashMap<String, Value>,
    declared_local: HashSet<String>,
}

pub(super) struct Walker {
    program: Arc<Program>,
    events: Sender<(ThreadId, Event)>,
    resume: Receiver<Resume>,
    id: ThreadId,
    /// Empty for the program's main body, whose first-level variables are global.
    frames: Vec<Frame>,
    critical: u32,
    run_since_yield: u32,
}

fn err(line: usize, reason: impl Into<String>) -> Stop {
    Stop::Error {
        line,
        reason: reason.into(),
    }
}

impl Walker {
    pub(super) fn new(
        program: Arc<Program>,
        id: ThreadId,
        events: Sender<(ThreadId, Event)>,
        resume: Receiver<Resume>,
    ) -> Walker {
        Walker {
            program,
            events,
            resume,
            id,
            frames: Vec::new(),
            critical: 0,
            run_since_yield: 0,
        }
    }

    /// Waits for the machine's first go, runs `body` (in a frame of its own for a thread) and
    /// says how it ended.
    pub(super) fn run(mut self, body: &[Statement], in_frame: bool) {
        let events = self.events.clone();
        let id = self.id;
        // The machine waits on this thread's word: a bug here must end the program with a
        // runtime error, never leave the controller waiting.
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || {
            match self.resume.recv() {
                Ok(Resume::Value(_)) => {
                    if in_frame {
                        self.frames.push(Frame::default());
                    }
                    self.block(body).map(|_| ())
                }
                _ => Err(Stop::Killed),
            }
        }))
        .unwrap_or_else(|_| {
            Err(err(
                0,
                "the twin's interpreter failed on this program (a bug in the twin)",
            ))
        });
        let _ = events.send((id, Event::Done(outcome)));
    }

    /// Sends `event` and waits for the machine's answer.
    fn ask(&mut self, event: Event, line: usize) -> Result<Value, Stop> {
        if self.events.send((self.id, event)).is_err() {
            return Err(Stop::Killed);
        }
        self.run_since_yield = 0;
        match self.resume.recv() {
            Ok(Resume::Value(v)) => Ok(v),
            Ok(Resume::Error(reason)) => Err(err(line, reason)),
            Ok(Resume::Kill) | Err(_) => Err(Stop::Killed),
        }
    }

    fn block(&mut self, body: &[Statement]) -> Result<Flow, Stop> {
        for s in body {
            match self.statement(s)? {
                Flow::Normal => {}
                other => return Ok(other),
            }
        }
        Ok(Flow::Normal)
    }

    fn tick(&mut self, line: usize) -> Result<(), Stop> {
        self.run_since_yield += 1;
        if self.run_since_yield >= STATEMENTS_PER_SLICE && self.critical == 0 {
            self.ask(Event::Preempted, line)?;
        }
        Ok(())
    }

    fn statement(&mut self, s: &Statement) -> Result<Flow, Stop> {
        self.tick(s.line)?;
        let line = s.line;
        match &s.kind {
            Kind::Assign {
                place,
                value,
                qualifier,
            } => {
                let v = self.expr(value, line)?;
                self.assign(place, v, *qualifier, line)?;
            }
            Kind::Expr(e) => {
                self.expr(e, line)?;
            }
            Kind::If {
                branches,
                otherwise,
            } => {
                for (condition, body) in branches {
                    if self.condition(condition, line)? {
                        return self.block(body);
                    }
                }
                return self.block(otherwise);
            }
            Kind::While { condition, body } => {
                while self.condition(condition, line)? {
                    match self.block(body)? {
                        Flow::Break => break,
                        Flow::Return(v) => return Ok(Flow::Return(v)),
                        Flow::Normal | Flow::Continue => {}
                    }
                    self.tick(line)?;
                }
            }
            Kind::For {
                variable,
                start,
                stop,
                step,
                body,
            } => {
                let (start, stop, step) = (
                    self.int(start, line, "range's start")?,
                    self.int(stop, line, "range's stop")?,
                    self.int(step, line, "range's step")?,
                );
                if step == 0 {
                    return Err(err(line, "range's step is 0"));
                }
                let mut k = start;
                while (step > 0 && k < stop) || (step < 0 && k > stop) {
                    let place = Place {
                        name: variable.clone(),
                        indices: Vec::new(),
                    };
                    self.assign(&place, Value::Int(k), None, line)?;
                    match self.block(body)? {
                        Flow::Break => break,
                        Flow::Return(v) => return Ok(Flow::Return(v)),
                        Flow::Normal | Flow::Continue => {}
                    }
                    self.tick(line)?;
                    let Some(next) = k.checked_add(step) else {
                        break;
                    };
                    k = next;
                }
            }
            Kind::Return(value) => {
                let v = match value {
                    Some(e) => self.expr(e, line)?,
                    None => Value::None,
                };
                return Ok(Flow::Return(v));
            }
            Kind::Break => return Ok(Flow::Break),
            Kind::Continue => return Ok(Flow::Continue),
            Kind::Halt => return Err(Stop::Halted),
            // Functions and threads are the program's from its start.
            Kind::Def(_) | Kind::Thread(_) => {}
            Kind::Kill(e) => {
                let id = self.thread_handle(e, line)?;
                if let Some(id) = id {
                    self.ask(Event::Kill(id), line)?;
                }
            }
            Kind::Join(e) => {
                let id = self.thread_handle(e, line)?;
                if let Some(id) = id {
                    self.ask(Event::Join(id), line)?;
                }
            }
            Kind::EnterCritical => self.critical += 1,
            Kind::ExitCritical => self.critical = self.critical.saturating_sub(1),
        }
        Ok(Flow::Normal)
    }

    /// A thread's handle, or `None` for 0 (what a program keeps in a handle variable once the
    /// thread is gone: killing or joining it does nothing).
    fn thread_handle(&mut self, e: &Expr, line: usize) -> Result<Option<ThreadId>, Stop> {
        match self.expr(e, line)? {
            Value::Thread(id) => Ok(Some(id)),
            v if v.as_i64() == Some(0) => Ok(None),
            v => Err(err(
                line,
                format!("expected a thread, got {}", v.type_name()),
            )),
        }
    }

    fn condition(&mut self, e: &Expr, line: usize) -> Result<bool, Stop> {
        let v = self.expr(e, line)?;
        v.truth().map_err(|r| err(line, r))
    }

    fn int(&mut self, e: &Expr, line: usize, what: &str) -> Result<i64, Stop> {
        let v = self.expr(e, line)?;
        v.as_i64().ok_or_else(|| {
            err(
                line,
                format!("{what}: expected an int, got {}", v.type_name()),
            )
        })
    }

    fn globals(&self) -> std::sync::MutexGuard<'_, HashMap<String, Value>> {
        self.program
            .globals
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// Whether `name` is a variable the program has set (locally or globally).
    fn defined(&self, name: &str) -> bool {
        self.frames
            .last()
            .is_some_and(|f| f.locals.contains_key(name))
            || self.globals().contains_key(name)
    }

    fn read(&self, name: &str, line: usize) -> Result<Value, Stop> {
        if let Some(frame) = self.frames.last()
            && let Some(v) = frame.locals.get(name)
        {
            return Ok(v.clone());
        }
        self.globals()
            .get(name)
            .cloned()
            .ok_or_else(|| err(line, format!("variable `{name}` is not defined")))
    }

    fn assign(
        &mut self,
        place: &Place,
        value: Value,
        qualifier: Option<Qualifier>,
        line: usize,
    ) -> Result<(), Stop> {
        let local = match (qualifier, self.frames.last()) {
            // The main body's first level is global, whatever the qualifier says.
            (_, None) | (Some(Qualifier::Global), _) => false,
            (Some(Qualifier::Local), Some(_)) => true,
            (None, Some(frame)) => {
                frame.declared_local.contains(&place.name)
                    || frame.locals.contains_key(&place.name)
                    || !self.globals().contains_key(&place.name)
            }
        };
        if let [index] = place.indices.as_slice()
            && place.name == LEGACY_DIGITAL_OUT
            && !self.defined(&place.name)
        {
            // Pre-3.0 URScript's output array, which controllers still take (python-urx
            // sets outputs with it): the same as `set_digital_out`.
            let n = self.expr(index, line)?;
            self.call("set_digital_out", vec![(None, n), (None, value)], line)?;
            return Ok(());
        }
        let value = if place.indices.is_empty() {
            value
        } else {
            let mut whole = self.read(&place.name, line)?;
            let indices: Vec<i64> = place
                .indices
                .iter()
                .map(|i| self.int(i, line, "an index"))
                .collect::<Result<_, _>>()?;
            set_element(&mut whole, &indices, value).map_err(|r| err(line, r))?;
            whole
        };
        if local {
            let Some(frame) = self.frames.last_mut() else {
                return Err(err(line, "a local variable outside a function"));
            };
            if qualifier == Some(Qualifier::Local) {
                frame.declared_local.insert(place.name.clone());
            }
            frame.locals.insert(place.name.clone(), value);
        } else {
            self.globals().insert(place.name.clone(), value);
        }
        Ok(())
    }

    fn expr(&mut self, e: &Expr, line: usize) -> Result<Value, Stop> {
        Ok(match e {
            Expr::Int(v) => Value::Int(*v),
            Expr::Float(v) => Value::Float(*v),
            Expr::Bool(b) => Value::Bool(*b),
            Expr::Str(s) => Value::Str(s.clone()),
            Expr::Name(n) => self.read(n, line)?,
            Expr::List(items) => Value::List(
                items
                    .iter()
                    .map(|i| self.expr(i, line))
                    .collect::<Result<_, _>>()?,
            ),
            Expr::Pose(items) => {
                let mut p = [0.0; 6];
                for (o, i) in p.iter_mut().zip(items.iter()) {
                    let v = self.expr(i, line)?;
                    *o = v.as_f64().ok_or_else(|| {
                        err(line, format!("a pose of numbers, not of {}", v.type_name()))
                    })?;
                }
                Value::Pose(p)
            }
            Expr::Index { of, at } if legacy_io_read(of).is_some_and(|n| !self.defined(n)) => {
                let getter = match legacy_io_read(of) {
                    Some(LEGACY_DIGITAL_IN) => "get_digital_in",
                    _ => "get_digital_out",
                };
                let n = self.expr(at, line)?;
                self.call(getter, vec![(None, n)], line)?
            }
            Expr::Index { of, at } => {
                let whole = self.expr(of, line)?;
                let k = self.int(at, line, "an index")?;
                element(&whole, k).map_err(|r| err(line, r))?
            }
            Expr::Unary(UnaryOp::Negate, x) => match self.expr(x, line)? {
                Value::Int(v) => Value::Int(v.wrapping_neg()),
                Value::Float(v) => Value::Float(-v),
                v => return Err(err(line, format!("cannot negate {}", v.type_name()))),
            },
            Expr::Unary(UnaryOp::Not, x) => Value::Bool(!self.condition(x, line)?),
            Expr::Binary(op, a, b) => self.binary(*op, a, b, line)?,
            Expr::Run(name) => self.ask(Event::Run(name.clone()), line)?,
            Expr::Call { name, args } => {
                let mut given = Vec::with_capacity(args.len());
                for a in args {
                    given.push((a.name.clone(), self.expr(&a.value, line)?));
                }
                self.call(name, given, line)?
            }
        })
    }

    fn binary(&mut self, op: BinaryOp, a: &Expr, b: &Expr, line: usize) -> Result<Value, Stop> {
        // `and` and `or` look at their right side only when the left does not decide.
        match op {
            BinaryOp::And => {
                return Ok(Value::Bool(
                    self.condition(a, line)? && self.condition(b, line)?,
                ));
            }
            BinaryOp::Or => {
                return Ok(Value::Bool(
                    self.condition(a, line)? || self.condition(b, line)?,
                ));
            }
            _ => {}
        }
        let (x, y) = (self.expr(a, line)?, self.expr(b, line)?);
        operate(op, &x, &y).map_err(|r| err(line, r))
    }

    fn call(
        &mut self,
        name: &str,
        given: Vec<(Option<String>, Value)>,
        line: usize,
    ) -> Result<Value, Stop> {
        let program = self.program.clone();
        if let Some(f) = program.functions.get(name) {
            return self.call_own(f, given, line);
        }
        // Checked first, so that a host call's arguments are not copied for nothing.
        if pure::is_pure(name) {
            let r = pure::call(name, given).unwrap_or_else(|| Err("not a pure built-in".into()));
            return r.map_err(|reason| err(line, format!("{name}: {reason}")));
        }
        self.ask(
            Event::Call {
                name: name.to_string(),
                args: given,
                line,
            },
            line,
        )
    }

    fn call_own(
        &mut self,
        f: &Function,
        given: Vec<(Option<String>, Value)>,
        line: usize,
    ) -> Result<Value, Stop> {
        if self.frames.len() >= MAX_CALL_DEPTH {
            return Err(err(
                line,
                format!("calls nested deeper than {MAX_CALL_DEPTH}"),
            ));
        }
        let names: Vec<&str> = f.params.iter().map(|(n, _)| n.as_str()).collect();
        let args = pure::Args::resolve(given, &names)
            .map_err(|r| err(line, format!("{}: {r}", f.name)))?;
        let mut frame = Frame::default();
        for (k, (param, default)) in f.params.iter().enumerate() {
            let v = if args.given(k) {
                args.get(k).clone()
            } else if let Some(d) = default {
                self.expr(d, line)?
            } else {
                return Err(err(line, format!("{}: `{param}` not given", f.name)));
            };
            frame.declared_local.insert(param.clone());
            frame.locals.insert(param.clone(), v);
        }
        self.frames.push(frame);
        let flow = self.block(&f.body);
        self.frames.pop();
        match flow? {
            Flow::Return(v) => Ok(v),
            _ => Ok(Value::None),
        }
    }
}

/// `x op y` on two values already read (the walker decides `and` and `or` before reading
/// their right side; here they take both).
fn operate(op: BinaryOp, x: &Value, y: &Value) -> Result<Value, String> {
    match op {
        BinaryOp::And => Ok(Value::Bool(x.truth()? && y.truth()?)),
        BinaryOp::Or => Ok(Value::Bool(x.truth()? || y.truth()?)),
        BinaryOp::Xor => Ok(Value::Bool(x.truth()? != y.truth()?)),
        BinaryOp::Equal => Ok(Value::Bool(equal(x, y))),
        BinaryOp::NotEqual => Ok(Value::Bool(!equal(x, y))),
        BinaryOp::Less => order("<", x, y).map(Value::Bool),
        BinaryOp::LessEqual => order("<=", x, y).map(Value::Bool),
        BinaryOp::Greater => order(">", x, y).map(Value::Bool),
        BinaryOp::GreaterEqual => order(">=", x, y).map(Value::Bool),
        BinaryOp::Add => arithmetic('+', x, y),
        BinaryOp::Subtract => arithmetic('-', x, y),
        BinaryOp::Multiply => arithmetic('*', x, y),
        BinaryOp::Divide => arithmetic('/', x, y),
        BinaryOp::Remainder => arithmetic('%', x, y),
    }
}

/// Pre-3.0 URScript's I/O arrays, which controllers still take: `digital_out[n] = b` sets an
/// output, `digital_in[n]` and `digital_out[n]` read one.
const LEGACY_DIGITAL_OUT: &str = "digital_out";
const LEGACY_DIGITAL_IN: &str = "digital_in";

/// The legacy I/O array an indexing reads, if it is one.
fn legacy_io_read(of: &Expr) -> Option<&str> {
    match of {
        Expr::Name(n) if n == LEGACY_DIGITAL_OUT || n == LEGACY_DIGITAL_IN => Some(n.as_str()),
        _ => None,
    }
}

/// Index `k` into something of `len` elements.
fn index(k: i64, len: usize) -> Result<usize, String> {
    usize::try_from(k)
        .ok()
        .filter(|&i| i < len)
        .ok_or_else(|| format!("index {k} out of 0..{len}"))
}

fn element(whole: &Value, k: i64) -> Result<Value, String> {
    let index = |len: usize| index(k, len);
    match whole {
        Value::List(items) => Ok(items[index(items.len())?].clone()),
        Value::Pose(p) => Ok(Value::Float(p[index(6)?])),
        v => Err(format!("cannot index {}", v.type_name())),
    }
}

fn set_element(whole: &mut Value, indices: &[i64], value: Value) -> Result<(), String> {
    let Some((&k, rest)) = indices.split_first() else {
        *whole = value;
        return Ok(());
    };
    let index = |len: usize| index(k, len);
    match whole {
        Value::List(items) => {
            let i = index(items.len())?;
            set_element(&mut items[i], rest, value)
        }
        Value::Pose(p) if rest.is_empty() => {
            let i = index(6)?;
            p[i] = value
                .as_f64()
                .ok_or_else(|| format!("a pose holds numbers, not {}", value.type_name()))?;
            Ok(())
        }
        v => Err(format!("cannot index {}", v.type_name())),
    }
}
