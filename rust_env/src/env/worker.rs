//! One environment on its own thread.
//!
//! The scripted gait ([`crate::climb::Climber`]) is written as ordinary sequential code that
//! steps the simulation deep inside nested loops; an environment must instead hand control
//! back to the agent after every step. Rust has no stable coroutines, so each environment
//! runs its episodes on a worker thread, and the gait's [`crate::stance::StepHook`] blocks on
//! a channel for the next action: the gait keeps its sequential code and the agent its
//! `step()`. The same threads are what runs N environments in parallel on the machine's
//! cores. Every command gets exactly one reply.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::mpsc::{channel, Receiver, RecvError, Sender};
use std::thread::JoinHandle;
use std::time::Duration;

use super::config::{EnvConfig, Task};
use super::{RenderData, StepOut};
use crate::error::{Error, Result};
use crate::sim::Simulation;

/// How long a waiting thread polls its channel (yielding the CPU between polls) before it
/// sleeps, when the batch has no more environments than the machine has cores. Waking a
/// sleeping thread costs about 100 µs on this class of VM, twice per step, about half of what
/// a simulation step costs; an agent's next action or a worker's reply usually arrives well
/// within this. With more environments than cores the polling would take the CPU from the
/// workers that still have a step to do, so threads sleep at once (measured:
/// `cargo run --release --example bench_env_core`, docs/performance.md).
const SPIN: Duration = Duration::from_micros(300);

/// The polling time for a batch of `n_envs`: [`SPIN`], or zero above the core count.
pub(crate) fn spin_for(n_envs: usize) -> Duration {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if n_envs <= cores {
        SPIN
    } else {
        Duration::ZERO
    }
}

/// Receive from `rx`, polling for `spin` before sleeping.
fn recv_spin<T>(rx: &Receiver<T>, spin: Duration) -> std::result::Result<T, RecvError> {
    use std::sync::mpsc::TryRecvError;
    if spin.is_zero() {
        return rx.recv();
    }
    let start = std::time::Instant::now();
    loop {
        match rx.try_recv() {
            Ok(v) => return Ok(v),
            Err(TryRecvError::Disconnected) => return Err(RecvError),
            Err(TryRecvError::Empty) if start.elapsed() < spin => std::thread::yield_now(),
            Err(TryRecvError::Empty) => return rx.recv(),
        }
    }
}

/// A request to a worker.
pub(crate) enum Cmd {
    /// Start an episode from this seed.
    Reset(u64),
    /// One action (already validated: right length, finite).
    Step(Vec<f64>),
    /// What to draw.
    Render,
    /// End the thread.
    Close,
    /// Test hook: panic on the worker (the panic must come back as an error reply).
    Panic,
}

/// A worker's answer.
pub(crate) enum Reply {
    Out(Box<StepOut>),
    Render(Box<RenderData>),
    Err(Error),
}

/// The worker's side: its channels and configuration, passed to the task code.
pub(crate) struct Ctx {
    rx: Receiver<Cmd>,
    tx: Sender<Reply>,
    /// A reset or close that arrived while an episode was running: the episode unwinds and
    /// the main loop handles it.
    pending: Option<Cmd>,
    /// A command waits for its reply.
    owed: bool,
    /// See [`spin_for`].
    spin: Duration,
    pub cfg: EnvConfig,
    pub config_dir: PathBuf,
    pub task: Task,
}

impl Ctx {
    /// Answer the command that is waiting (observations clipped to ±[`super::OBS_BOUND`]).
    pub fn reply(&mut self, mut out: StepOut) {
        for x in &mut out.obs {
            *x = x.clamp(-super::OBS_BOUND, super::OBS_BOUND);
        }
        self.send(Reply::Out(Box::new(out)));
    }

    fn send(&mut self, r: Reply) {
        debug_assert!(self.owed, "a reply nobody asked for");
        self.owed = false;
        // The other end only disappears when the environment is dropped; nothing to do then.
        let _ = self.tx.send(r);
    }

    /// Wait for the next action, answering render requests with `sim`'s state. A reset or
    /// close ends the episode: it is kept for the main loop and this returns
    /// [`Error::Interrupted`], which the gait passes up unchanged.
    pub fn next_action(&mut self, sim: &Simulation) -> Result<Vec<f64>> {
        loop {
            let cmd = recv_spin(&self.rx, self.spin).unwrap_or(Cmd::Close);
            self.owed = true;
            match cmd {
                Cmd::Step(a) => return Ok(a),
                Cmd::Render => {
                    let d = RenderData::from_sim(sim);
                    self.send(Reply::Render(Box::new(d)));
                }
                Cmd::Panic => panic!("deliberate test panic inside an episode"),
                other => {
                    self.pending = Some(other);
                    return Err(Error::Interrupted("reset or close".into()));
                }
            }
        }
    }

    /// After the episode ended: every step is an error until the next reset.
    pub fn serve_ended(&mut self, sim: &Simulation) -> Result<()> {
        loop {
            self.next_action(sim)?;
            self.send(Reply::Err(Error::invalid(
                "step",
                "the episode has ended (terminated or truncated); call reset() first",
            )));
        }
    }
}

/// The main thread's handle on one worker.
pub(crate) struct Worker {
    tx: Sender<Cmd>,
    rx: Receiver<Reply>,
    handle: Option<JoinHandle<()>>,
    spin: Duration,
}

impl Worker {
    /// Start a worker thread for `task`.
    pub fn spawn(
        task: Task,
        cfg: EnvConfig,
        config_dir: PathBuf,
        spin: Duration,
    ) -> Result<Worker> {
        let (tx, wrx) = channel();
        let (wtx, rx) = channel();
        let ctx = Ctx {
            rx: wrx,
            tx: wtx,
            pending: None,
            owed: false,
            spin,
            cfg,
            config_dir,
            task,
        };
        let handle = std::thread::Builder::new()
            .name("cricket-env".into())
            // The gait's planner recurses little; 8 MiB is generous and only reserved.
            .stack_size(8 << 20)
            .spawn(move || main_loop(ctx))
            .map_err(|e| Error::invalid("n_envs", format!("cannot start a thread: {e}")))?;
        Ok(Worker {
            tx,
            rx,
            handle: Some(handle),
            spin,
        })
    }

    /// Send a command (the reply comes from [`Worker::recv`]).
    pub fn send(&self, cmd: Cmd) -> Result<()> {
        self.tx.send(cmd).map_err(|_| dead())
    }

    /// The reply to the last command.
    pub fn recv(&self) -> Result<Reply> {
        recv_spin(&self.rx, self.spin).map_err(|_| dead())
    }
}

fn dead() -> Error {
    Error::invalid(
        "env",
        "the environment's worker thread has stopped (closed?)",
    )
}

impl Drop for Worker {
    fn drop(&mut self) {
        let _ = self.tx.send(Cmd::Close);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

fn main_loop(mut ctx: Ctx) {
    loop {
        let cmd = match ctx.pending.take() {
            Some(c) => c,
            None => ctx.rx.recv().unwrap_or(Cmd::Close),
        };
        ctx.owed = true;
        match cmd {
            Cmd::Close => return,
            Cmd::Reset(seed) => {
                let r = catch_unwind(AssertUnwindSafe(|| super::tasks::episode(&mut ctx, seed)));
                let err = match r {
                    Ok(Ok(())) | Ok(Err(Error::Interrupted(_))) => None,
                    Ok(Err(e)) => Some(e),
                    Err(p) => Some(panicked(p.as_ref())),
                };
                if let Some(e) = err {
                    if ctx.owed {
                        ctx.send(Reply::Err(e));
                    } else {
                        // Failed between commands: the next step reports it.
                        broken(&mut ctx, e);
                    }
                }
            }
            Cmd::Step(_) | Cmd::Render => ctx.send(Reply::Err(Error::invalid(
                "step",
                "call reset() before step() or render()",
            ))),
            Cmd::Panic => {
                let r = catch_unwind(|| panic!("deliberate test panic between episodes"));
                let p = r.expect_err("panicked");
                ctx.send(Reply::Err(panicked(p.as_ref())));
            }
        }
    }
}

fn panicked(payload: &(dyn std::any::Any + Send)) -> Error {
    Error::Internal(format!(
        "panic on an environment's thread: {}",
        panic_message(payload)
    ))
}

/// Answer every step with `e` until a reset.
fn broken(ctx: &mut Ctx, e: Error) {
    let msg = e.to_string();
    loop {
        let cmd = ctx.rx.recv().unwrap_or(Cmd::Close);
        ctx.owed = true;
        match cmd {
            Cmd::Step(_) | Cmd::Render | Cmd::Panic => ctx.send(Reply::Err(Error::invalid(
                "env",
                format!("the episode failed ({msg}); call reset()"),
            ))),
            other => {
                ctx.pending = Some(other);
                ctx.owed = false;
                return;
            }
        }
    }
}
