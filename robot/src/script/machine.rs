//! A running URScript program: its threads, scheduled as a controller schedules them, one at a
//! time in a fixed order each control cycle, each running until it lets time pass (a move,
//! `sleep`, `sync`), waits on another, or has had its slice. Whatever touches the robot is the
//! [`Host`]'s: the controller, which answers a call at once or holds the thread until the
//! motion or the time it asked for is over. Every thread of the program ends with it.

use super::ast::{Function, Kind, Statement};
use super::eval::{Stop, Walker};
use super::value::Value;
use std::collections::HashMap;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

pub type ThreadId = u32;

/// What a program's thread asks of the machine.
#[derive(Debug)]
pub(super) enum Event {
    /// A built-in the host runs.
    Call {
        name: String,
        args: Vec<(Option<String>, Value)>,
        line: usize,
    },
    Run(String),
    Join(ThreadId),
    Kill(ThreadId),
    /// Its slice is used up: it goes on next cycle.
    Preempted,
    Done(Result<(), Stop>),
}

/// The machine's answer to a thread.
#[derive(Debug)]
pub(super) enum Resume {
    Value(Value),
    Error(String),
    Kill,
}

/// The host's answer to a built-in call.
#[derive(Debug)]
pub enum HostReply<W> {
    Value(Value),
    /// The thread waits until [`Host::poll`] says this is over.
    Wait(W),
    /// A runtime error: the program stops.
    Error(String),
}

/// The controller a program runs on.
pub trait Host {
    /// What a thread can wait on: a move, a time.
    type Wait;
    fn call(
        &mut self,
        thread: ThreadId,
        name: &str,
        args: Vec<(Option<String>, Value)>,
        line: usize,
    ) -> HostReply<Self::Wait>;
    /// The value a waiting call gives once its wait is over, or `None` while it goes on.
    fn poll(&mut self, thread: ThreadId, wait: &Self::Wait) -> Option<Value>;
    /// A waiting thread was killed: what it waited on is dropped (its move stops).
    fn abandon(&mut self, thread: ThreadId, wait: Self::Wait);
}

/// A program's functions, threads and globals, shared by its threads.
#[derive(Debug)]
pub(super) struct Program {
    pub functions: HashMap<String, Function>,
    pub threads: HashMap<String, Function>,
    pub globals: Mutex<HashMap<String, Value>>,
}

/// How a program ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Ended {
    /// Its main body ran to its end, or it halted.
    Finished,
    /// A runtime error in one of its threads.
    Error {
        thread: String,
        line: usize,
        reason: String,
    },
}

enum State<W> {
    Ready(Resume),
    Waiting(W),
    Joining(ThreadId),
    Done,
}

struct Slot<W> {
    id: ThreadId,
    name: String,
    resume: Sender<Resume>,
    state: State<W>,
    handle: Option<JoinHandle<()>>,
}

/// Events a thread may send in one cycle before it waits for the next, so that a loop of calls
/// that take no time (a register read) cannot hold the controller.
const EVENTS_PER_SLICE: usize = 1000;

/// Big enough for the walker's recursion at the parser's and the calls' depth limits.
const THREAD_STACK: usize = 32 << 20;

pub struct Machine<W> {
    program: Arc<Program>,
    slots: Vec<Slot<W>>,
    events: Receiver<(ThreadId, Event)>,
    sender: Sender<(ThreadId, Event)>,
    next_id: ThreadId,
    ended: Option<Ended>,
    name: String,
}

impl<W> std::fmt::Debug for Machine<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Machine")
            .field("name", &self.name)
            .field("threads", &self.slots.len())
            .field("ended", &self.ended)
            .finish_non_exhaustive()
    }
}

fn collect(
    body: &[Statement],
    functions: &mut HashMap<String, Function>,
    threads: &mut HashMap<String, Function>,
) {
    for s in body {
        match &s.kind {
            Kind::Def(f) => {
                functions.insert(f.name.clone(), f.clone());
                collect(&f.body, functions, threads);
            }
            Kind::Thread(f) => {
                threads.insert(f.name.clone(), f.clone());
                collect(&f.body, functions, threads);
            }
            Kind::If {
                branches,
                otherwise,
            } => {
                for (_, b) in branches {
                    collect(b, functions, threads);
                }
                collect(otherwise, functions, threads);
            }
            Kind::While { body, .. } | Kind::For { body, .. } => {
                collect(body, functions, threads);
            }
            _ => {}
        }
    }
}

impl<W> Machine<W> {
    /// Starts `program` (checked by [`super::read`]): its main thread runs from the next cycle.
    pub fn start(program: super::Program) -> Machine<W> {
        let mut functions = HashMap::new();
        let mut threads = HashMap::new();
        collect(&program.body, &mut functions, &mut threads);
        let shared = Arc::new(Program {
            functions,
            threads,
            globals: Mutex::new(HashMap::new()),
        });
        let (sender, events) = channel();
        let mut m = Machine {
            program: shared,
            slots: Vec::new(),
            events,
            sender,
            next_id: 1,
            ended: None,
            name: program.name.clone(),
        };
        let body = Arc::new(program.body);
        m.spawn(program.name, move |walker| walker.run(&body, false));
        m
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// How the program ended, once it has.
    pub fn ended(&self) -> Option<&Ended> {
        self.ended.as_ref()
    }

    /// Threads not yet ended, the main one included.
    pub fn running_threads(&self) -> usize {
        self.slots
            .iter()
            .filter(|s| !matches!(s.state, State::Done))
            .count()
    }

    fn spawn(&mut self, name: String, body: impl FnOnce(Walker) + Send + 'static) -> ThreadId {
        let id = self.next_id;
        self.next_id += 1;
        let (resume, resumed) = channel();
        let walker = Walker::new(self.program.clone(), id, self.sender.clone(), resumed);
        let handle = std::thread::Builder::new()
            .name(format!("urscript {name}"))
            .stack_size(THREAD_STACK)
            .spawn(move || body(walker))
            .ok();
        let state = if handle.is_some() {
            State::Ready(Resume::Value(Value::None))
        } else {
            State::Done
        };
        self.slots.push(Slot {
            id,
            name,
            resume,
            state,
            handle,
        });
        id
    }

    fn index(&self, id: ThreadId) -> Option<usize> {
        self.slots.iter().position(|s| s.id == id)
    }

    /// Whether thread `id` has not ended yet.
    fn alive(&self, id: ThreadId) -> bool {
        self.index(id)
            .is_some_and(|i| !matches!(self.slots[i].state, State::Done))
    }

    /// One control cycle: every thread that can go, in the order they were started.
    pub fn cycle<H: Host<Wait = W>>(&mut self, host: &mut H) {
        let mut k = 0;
        while k < self.slots.len() && self.ended.is_none() {
            self.run_slot(k, host);
            k += 1;
        }
        if self.ended.is_some() {
            self.stop_all(host);
        }
    }

    fn run_slot<H: Host<Wait = W>>(&mut self, k: usize, host: &mut H) {
        let id = self.slots[k].id;
        let go = match std::mem::replace(&mut self.slots[k].state, State::Done) {
            State::Done => return,
            State::Ready(r) => r,
            State::Waiting(w) => match host.poll(id, &w) {
                Some(v) => Resume::Value(v),
                None => {
                    self.slots[k].state = State::Waiting(w);
                    return;
                }
            },
            State::Joining(other) => {
                if self.alive(other) {
                    self.slots[k].state = State::Joining(other);
                    return;
                }
                Resume::Value(Value::None)
            }
        };
        if self.slots[k].resume.send(go).is_err() {
            return;
        }
        let mut events = 0;
        loop {
            let Ok((from, event)) = self.events.recv() else {
                return;
            };
            if from != id {
                // A killed thread's last word; it is already marked done.
                continue;
            }
            events += 1;
            let answer = match event {
                Event::Call { name, args, line } => match host.call(id, &name, args, line) {
                    HostReply::Value(v) => Resume::Value(v),
                    HostReply::Error(e) => Resume::Error(e),
                    HostReply::Wait(w) => {
                        self.slots[k].state = State::Waiting(w);
                        return;
                    }
                },
                Event::Run(name) => match self.program.threads.get(&name).cloned() {
                    Some(f) => {
                        let child = self.spawn(name, move |walker| walker.run(&f.body, true));
                        Resume::Value(Value::Thread(child))
                    }
                    None => Resume::Error(format!("no thread `{name}`")),
                },
                Event::Join(other) => {
                    if self.alive(other) {
                        self.slots[k].state = State::Joining(other);
                        return;
                    }
                    Resume::Value(Value::None)
                }
                Event::Kill(other) if other == id => Resume::Kill,
                Event::Kill(other) => {
                    self.kill(other, host);
                    Resume::Value(Value::None)
                }
                Event::Preempted => {
                    self.slots[k].state = State::Ready(Resume::Value(Value::None));
                    return;
                }
                Event::Done(outcome) => {
                    self.slots[k].state = State::Done;
                    if let Some(h) = self.slots[k].handle.take() {
                        let _ = h.join();
                    }
                    let main = k == 0;
                    match outcome {
                        Ok(()) | Err(Stop::Killed) if main => self.ended = Some(Ended::Finished),
                        Ok(()) | Err(Stop::Killed) => {}
                        Err(Stop::Halted) => self.ended = Some(Ended::Finished),
                        Err(Stop::Error { line, reason }) => {
                            self.ended = Some(Ended::Error {
                                thread: self.slots[k].name.clone(),
                                line,
                                reason,
                            });
                        }
                    }
                    return;
                }
            };
            if events >= EVENTS_PER_SLICE {
                self.slots[k].state = State::Ready(answer);
                return;
            }
            if self.slots[k].resume.send(answer).is_err() {
                return;
            }
        }
    }

    /// Ends thread `id`: what it waited on is dropped, and its own thread unwinds.
    fn kill<H: Host<Wait = W>>(&mut self, id: ThreadId, host: &mut H) {
        let Some(i) = self.index(id) else {
            return;
        };
        match std::mem::replace(&mut self.slots[i].state, State::Done) {
            State::Done => return,
            State::Waiting(w) => host.abandon(id, w),
            State::Ready(_) | State::Joining(_) => {}
        }
        let _ = self.slots[i].resume.send(Resume::Kill);
        if let Some(h) = self.slots[i].handle.take() {
            let _ = h.join();
        }
    }

    /// Kills every thread still there (the program ended, or was stopped or replaced).
    pub fn stop_all<H: Host<Wait = W>>(&mut self, host: &mut H) {
        let ids: Vec<ThreadId> = self.slots.iter().map(|s| s.id).collect();
        for id in ids {
            self.kill(id, host);
        }
        if self.ended.is_none() {
            self.ended = Some(Ended::Finished);
        }
    }
}

impl<W> Drop for Machine<W> {
    /// Threads unwind on their own when told to; what they waited on is the host's to drop
    /// ([`Machine::stop_all`] first, where there is a host).
    fn drop(&mut self) {
        for s in &mut self.slots {
            let _ = s.resume.send(Resume::Kill);
            if let Some(h) = s.handle.take() {
                let _ = h.join();
            }
        }
    }
}
