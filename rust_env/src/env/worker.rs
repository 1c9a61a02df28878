//! Each environment as a coroutine, and the few threads that run them.
//!
//! The scripted gait ([`crate::climb::Climber`]) is written as ordinary sequential code that
//! steps the simulation deep inside nested loops; an environment must instead hand control
//! back to the agent after every step. Each environment therefore runs its episodes in a
//! stackful coroutine ([`corosensei`]), and the gait's [`crate::stance::StepHook`] suspends it
//! for the next action: the gait keeps its sequential code and the agent its `step()`.
//! Every command resumes the coroutine once and gets exactly one reply.
//!
//! [`Pool`] runs N such environments on `k = min(N, cores)` lanes: lane 0 on the calling
//! thread, lanes 1..k on helper threads, environment `i` on lane `i % k`. A step costs one
//! hand-off per helper thread (none for a single environment), instead of two thread
//! wake-ups per environment, which cost about 100 µs each on this class of VM, as much as
//! half a simulation step (measured: docs/performance.md).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::mpsc::{channel, Receiver, RecvError, Sender};
use std::thread::JoinHandle;
use std::time::Duration;

use corosensei::stack::DefaultStack;
use corosensei::{Coroutine, CoroutineResult, Yielder};

use super::config::{EnvConfig, Task};
use super::{RenderData, StepOut};
use crate::error::{Error, Result};
use crate::sim::Simulation;

/// How long a waiting thread polls its channel (yielding the CPU between polls) before it
/// sleeps. Waking a sleeping thread costs about 100 µs on this class of VM; a helper's next
/// batch or its reply usually arrives well within this. Helpers never outnumber the cores,
/// so the polling takes no CPU from a thread that has work.
const SPIN: Duration = Duration::from_micros(300);

/// Each coroutine's stack (reserved, touched only as deep as the gait's planner goes).
const STACK_BYTES: usize = 8 << 20;

/// Receive from `rx`, polling for [`SPIN`] before sleeping.
fn recv_spin<T>(rx: &Receiver<T>) -> std::result::Result<T, RecvError> {
    use std::sync::mpsc::TryRecvError;
    let start = std::time::Instant::now();
    loop {
        match rx.try_recv() {
            Ok(v) => return Ok(v),
            Err(TryRecvError::Disconnected) => return Err(RecvError),
            Err(TryRecvError::Empty) if start.elapsed() < SPIN => std::thread::yield_now(),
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

/// The environment's side, inside its coroutine: how it suspends for the next command, and
/// its configuration, passed to the task code.
pub(crate) struct Ctx<'y> {
    yielder: &'y Yielder<Cmd, Reply>,
    /// The command the coroutine was started with, not yet handled.
    first: Option<Cmd>,
    /// The reply to the command being handled, handed out at the next suspension.
    out: Option<Reply>,
    /// A reset or close that arrived while an episode was running: the episode unwinds and
    /// the main loop handles it.
    pending: Option<Cmd>,
    /// A command waits for its reply.
    owed: bool,
    pub cfg: EnvConfig,
    pub config_dir: PathBuf,
    pub task: Task,
}

impl Ctx<'_> {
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
        self.out = Some(r);
    }

    /// The next command: suspend with the reply to the last one.
    fn recv(&mut self) -> Cmd {
        if let Some(c) = self.first.take() {
            return c;
        }
        let r = self.out.take().unwrap_or_else(|| {
            Reply::Err(Error::Internal(
                "an environment handled a command without replying".into(),
            ))
        });
        self.yielder.suspend(r)
    }

    /// Wait for the next action, answering render requests with `sim`'s state. A reset or
    /// close ends the episode: it is kept for the main loop and this returns
    /// [`Error::Interrupted`], which the gait passes up unchanged.
    pub fn next_action(&mut self, sim: &Simulation) -> Result<Vec<f64>> {
        loop {
            let cmd = self.recv();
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

/// One environment: its coroutine, resumed once per command.
pub(crate) struct Env {
    co: Coroutine<Cmd, Reply, (), DefaultStack>,
    /// The coroutine returned (closed) or panicked out: it cannot be resumed.
    dead: bool,
}

// SAFETY: `Coroutine` is not `Send` because Rust cannot see what a suspended stack holds.
// This one only ever holds this crate's own values (the `Ctx` with its config, a
// `Simulation`, the gait's planner, the task's state), which are all `Send` (they lived on
// their own `std::thread` before the coroutines), and it keeps no reference to
// thread-local data across a suspension. The `Yielder` is only used from inside the
// coroutine, on whichever thread resumed it.
unsafe impl Send for Env {}

impl Env {
    /// A new environment of `task`, waiting for its first command.
    pub fn new(task: Task, cfg: EnvConfig, config_dir: PathBuf) -> Result<Env> {
        let stack = DefaultStack::new(STACK_BYTES)
            .map_err(|e| Error::invalid("n_envs", format!("cannot allocate a stack: {e}")))?;
        let co = Coroutine::with_stack(stack, move |yielder: &Yielder<Cmd, Reply>, first| {
            let mut ctx = Ctx {
                yielder,
                first: Some(first),
                out: None,
                pending: None,
                owed: false,
                cfg,
                config_dir,
                task,
            };
            main_loop(&mut ctx);
        });
        Ok(Env { co, dead: false })
    }

    /// Run `cmd` to its reply.
    pub fn call(&mut self, cmd: Cmd) -> Reply {
        if self.dead {
            return Reply::Err(dead());
        }
        match catch_unwind(AssertUnwindSafe(|| self.co.resume(cmd))) {
            Ok(CoroutineResult::Yield(r)) => r,
            Ok(CoroutineResult::Return(())) => {
                self.dead = true;
                Reply::Err(dead())
            }
            Err(p) => {
                // main_loop catches the episodes' panics; this is one outside them.
                self.dead = true;
                Reply::Err(panicked(p.as_ref()))
            }
        }
    }
}

impl Drop for Env {
    fn drop(&mut self) {
        // Let the episode unwind and the loop return, rather than force-unwinding the stack.
        if !self.dead && self.co.started() && !self.co.done() {
            let _ = catch_unwind(AssertUnwindSafe(|| self.co.resume(Cmd::Close)));
        }
    }
}

fn dead() -> Error {
    Error::invalid("env", "the environment has stopped (closed?)")
}

/// Commands for some of a lane's environments (by index within the lane), or replies.
type Batch<T> = Vec<(usize, T)>;

/// A helper thread that runs one lane's environments.
struct Helper {
    tx: Option<Sender<Batch<Cmd>>>,
    rx: Receiver<Batch<Reply>>,
    handle: Option<JoinHandle<()>>,
}

impl Drop for Helper {
    fn drop(&mut self) {
        // Closing the channel ends the thread, which drops (closes) its environments.
        self.tx.take();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// N environments on `min(N, cores)` lanes (see the module documentation).
pub(crate) struct Pool {
    n: usize,
    local: Vec<Env>,
    helpers: Vec<Helper>,
}

impl Pool {
    /// `n` environments of `task`.
    pub fn new(task: Task, cfg: &EnvConfig, config_dir: PathBuf, n: usize) -> Result<Pool> {
        let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
        let lanes = n.clamp(1, cores.max(1));
        let on_lane = |l: usize| (l..n).step_by(lanes).count();
        let local = (0..on_lane(0))
            .map(|_| Env::new(task, cfg.clone(), config_dir.clone()))
            .collect::<Result<Vec<_>>>()?;
        let mut helpers = Vec::with_capacity(lanes - 1);
        for l in 1..lanes {
            let (tx, hrx) = channel::<Batch<Cmd>>();
            let (htx, rx) = channel::<Batch<Reply>>();
            let (cfg, dir, count) = (cfg.clone(), config_dir.clone(), on_lane(l));
            // The thread builds its own environments and reports whether that worked.
            let (ready_tx, ready_rx) = channel::<Result<()>>();
            let handle = std::thread::Builder::new()
                .name(format!("cricket-env-{l}"))
                .spawn(move || {
                    let envs = (0..count)
                        .map(|_| Env::new(task, cfg.clone(), dir.clone()))
                        .collect::<Result<Vec<_>>>();
                    let mut envs = match envs {
                        Ok(e) => {
                            let _ = ready_tx.send(Ok(()));
                            e
                        }
                        Err(e) => {
                            let _ = ready_tx.send(Err(e));
                            return;
                        }
                    };
                    while let Ok(batch) = recv_spin(&hrx) {
                        let out = batch
                            .into_iter()
                            .map(|(i, c)| (i, envs[i].call(c)))
                            .collect();
                        if htx.send(out).is_err() {
                            return;
                        }
                    }
                })
                .map_err(|e| Error::invalid("n_envs", format!("cannot start a thread: {e}")))?;
            let helper = Helper {
                tx: Some(tx),
                rx,
                handle: Some(handle),
            };
            ready_rx.recv().map_err(|_| helper_died())??;
            helpers.push(helper);
        }
        Ok(Pool { n, local, helpers })
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Run each `(environment, command)` pair; the replies come back in the same order.
    /// The calling thread runs lane 0's share while the helpers run theirs.
    pub fn call(&mut self, cmds: Vec<(usize, Cmd)>) -> Result<Vec<Reply>> {
        let lanes = self.helpers.len() + 1;
        let order: Vec<(usize, usize)> = cmds.iter().map(|(i, _)| (i % lanes, i / lanes)).collect();
        let mut per_lane: Vec<Batch<Cmd>> = (0..lanes).map(|_| Vec::new()).collect();
        for (i, c) in cmds {
            if i >= self.n {
                return Err(Error::invalid(
                    "index",
                    format!("must be < {}, got {i}", self.n),
                ));
            }
            per_lane[i % lanes].push((i / lanes, c));
        }
        let mut local_cmds = std::mem::take(&mut per_lane[0]);
        for (h, batch) in self.helpers.iter().zip(per_lane.drain(1..)) {
            if !batch.is_empty() {
                h.tx.as_ref()
                    .ok_or_else(helper_died)?
                    .send(batch)
                    .map_err(|_| helper_died())?;
            }
        }
        let mut replies: Vec<Vec<Option<Reply>>> = (0..lanes).map(|_| Vec::new()).collect();
        replies[0] = (0..self.local.len()).map(|_| None).collect();
        for (i, c) in local_cmds.drain(..) {
            replies[0][i] = Some(self.local[i].call(c));
        }
        for (l, h) in self.helpers.iter().enumerate() {
            let lane = l + 1;
            if !order.iter().any(|&(ln, _)| ln == lane) {
                continue;
            }
            let got = recv_spin(&h.rx).map_err(|_| helper_died())?;
            let slots = &mut replies[lane];
            for (i, r) in got {
                if slots.len() <= i {
                    slots.resize_with(i + 1, || None);
                }
                slots[i] = Some(r);
            }
        }
        order
            .into_iter()
            .map(|(l, i)| {
                replies[l]
                    .get_mut(i)
                    .and_then(Option::take)
                    .ok_or_else(helper_died)
            })
            .collect()
    }
}

fn helper_died() -> Error {
    Error::Internal("an environment thread stopped unexpectedly".into())
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

fn main_loop(ctx: &mut Ctx) {
    loop {
        let cmd = match ctx.pending.take() {
            Some(c) => c,
            None => ctx.recv(),
        };
        ctx.owed = true;
        match cmd {
            Cmd::Close => return,
            Cmd::Reset(seed) => {
                let r = catch_unwind(AssertUnwindSafe(|| super::tasks::episode(ctx, seed)));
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
                        broken(ctx, e);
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
        let cmd = ctx.recv();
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
