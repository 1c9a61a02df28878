//! Each environment as a coroutine, and the few threads that run them.
//!
//! The scripted gait ([`crate::locomotion::climb::Climber`]) is written as ordinary sequential code that
//! steps the simulation deep inside nested loops; an environment must instead hand control
//! back to the agent after every step. Each environment therefore runs its episodes in a
//! stackful coroutine ([`corosensei`]), and the gait's [`crate::locomotion::stance::StepHook`] suspends it
//! for the next action: the gait keeps its sequential code and the agent its `step()`.
//! Every command resumes the coroutine once and gets exactly one reply.
//!
//! [`Pool`] runs N such environments on the calling thread and `min(N, cores) - 1` helper
//! threads, each stepping its own share of them and then any the others have not started. A
//! step costs one hand-off per helper (none for a single environment), instead of two thread
//! wake-ups per environment, which cost about 100 µs each on this class of VM, as much as half
//! a simulation step (measured: docs/performance.md).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{channel, Receiver, RecvError, Sender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use corosensei::stack::DefaultStack;
use corosensei::{Coroutine, CoroutineResult, Yielder};

use super::config::{EnvConfig, EnvFiles, Task};
use super::{RenderData, StepOut};
use crate::error::{Error, Result};
use crate::physics::sim::Simulation;

/// How long a waiting thread polls its channel (yielding the CPU between polls) before it
/// sleeps. Waking a sleeping thread costs about 100 µs on this class of VM; during stepping
/// a helper's next job usually arrives well within this. Helpers never outnumber the cores,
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

/// What an environment runs for each reset: one episode from the seed, returning when a reset
/// or close interrupts it (the task code, `super::tasks::episode`, handed in by the caller so
/// that this module does not depend on the tasks).
pub(crate) type EpisodeFn = fn(&mut Ctx<'_>, u64) -> Result<()>;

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
    /// The config files, read once when the environment was made.
    pub files: Arc<EnvFiles>,
    pub task: Task,
    /// Simulated time at which the episode's clock (`info["time_s"]`) starts; rendered frames
    /// show the same clock.
    pub time_origin_s: f64,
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
                    let mut d = RenderData::from_sim(sim);
                    d.time_s -= self.time_origin_s;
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
// `Simulation`, the gait's planner, the task's state), which are all `Send` (checked for the
// config, the files and the simulation below), and it keeps no reference to thread-local
// data across a suspension. The `Yielder` is only used from inside the coroutine, on
// whichever thread resumed it.
unsafe impl Send for Env {}

const _: () = {
    const fn assert_send<T: Send>() {}
    assert_send::<EnvConfig>();
    assert_send::<Arc<EnvFiles>>();
    assert_send::<Simulation>();
};

impl Env {
    /// A new environment of `task`, waiting for its first command.
    pub fn new(
        task: Task,
        cfg: EnvConfig,
        files: Arc<EnvFiles>,
        episode: EpisodeFn,
    ) -> Result<Env> {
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
                files,
                task,
                time_origin_s: 0.0,
            };
            main_loop(&mut ctx, episode);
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

/// One [`Pool::call`]: the commands, each claimed once by one of the `workers` threads (the
/// calling thread and the helpers sent the job), and their replies.
struct Job {
    envs: std::sync::Arc<Vec<Mutex<Env>>>,
    cmds: Vec<Mutex<Option<(usize, Cmd)>>>,
    /// Threads working on this job: worker `w` owns the `w`-th contiguous share of `cmds`.
    workers: usize,
    replies: Vec<Mutex<Option<Reply>>>,
    /// Replies stored so far: the job is finished at `cmds.len()`.
    done: AtomicUsize,
}

impl Job {
    /// Worker `w` runs its own share of the commands, front to back, then whatever the
    /// other shares still hold, back to front (a thread with a slow step, a reset or a
    /// re-plan, is helped, not waited for). Owning a share keeps each environment on the
    /// same thread from step to step while the work is even, so its simulation stays in that
    /// core's cache; taking the next free command instead moved environments between cores
    /// and made a step with 4 environments on 2 threads about 30 % dearer.
    fn work(&self, w: usize) {
        let k = self.cmds.len();
        let share = |v: usize| v * k / self.workers;
        let own = share(w)..share(w + 1);
        let others = (0..k).rev().filter(|j| !own.contains(j));
        for j in own.clone().chain(others) {
            let Some((i, cmd)) = lock(&self.cmds[j]).take() else {
                continue;
            };
            let r = lock(&self.envs[i]).call(cmd);
            *lock(&self.replies[j]) = Some(r);
            self.done.fetch_add(1, Ordering::Release);
        }
    }
}

/// A lock that a panic elsewhere cannot poison for good (every value here is replaced
/// whole, never left half-written).
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// A helper thread: it works on each [`Job`] it is sent until none of its commands is left.
struct Helper {
    tx: Option<Sender<std::sync::Arc<Job>>>,
    handle: Option<JoinHandle<()>>,
}

impl Drop for Helper {
    fn drop(&mut self) {
        // Closing the channel ends the thread.
        self.tx.take();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// N environments stepped by the calling thread and `min(N, cores) - 1` helper threads,
/// each stepping its own share of the environments and then helping with what is left: an
/// environment with a slow step (a reset, a re-plan) does not hold up the others' threads.
pub(crate) struct Pool {
    envs: std::sync::Arc<Vec<Mutex<Env>>>,
    helpers: Vec<Helper>,
}

impl Pool {
    /// `n` environments of `task`.
    pub fn new(
        task: Task,
        cfg: &EnvConfig,
        files: Arc<EnvFiles>,
        n: usize,
        episode: EpisodeFn,
    ) -> Result<Pool> {
        let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
        let threads = n.clamp(1, cores.max(1));
        let envs = (0..n)
            .map(|_| Env::new(task, cfg.clone(), files.clone(), episode).map(Mutex::new))
            .collect::<Result<Vec<_>>>()?;
        let mut helpers = Vec::with_capacity(threads - 1);
        for h in 1..threads {
            let (tx, hrx) = channel::<std::sync::Arc<Job>>();
            let handle = std::thread::Builder::new()
                .name(format!("cricket-env-{h}"))
                .spawn(move || {
                    while let Ok(job) = recv_spin(&hrx) {
                        job.work(h);
                    }
                })
                .map_err(|e| Error::invalid("n_envs", format!("cannot start a thread: {e}")))?;
            helpers.push(Helper {
                tx: Some(tx),
                handle: Some(handle),
            });
        }
        Ok(Pool {
            envs: std::sync::Arc::new(envs),
            helpers,
        })
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Run each `(environment, command)` pair; the replies come back in the same order.
    /// An environment appears at most once.
    pub fn call(&mut self, cmds: Vec<(usize, Cmd)>) -> Result<Vec<Reply>> {
        let n = self.len();
        if let Some(&(i, _)) = cmds.iter().find(|(i, _)| *i >= n) {
            return Err(Error::invalid("index", format!("must be < {n}, got {i}")));
        }
        let k = cmds.len();
        // Helpers only for a job with work to share.
        let helping = self.helpers.len().min(k.saturating_sub(1));
        let job = std::sync::Arc::new(Job {
            envs: self.envs.clone(),
            cmds: cmds.into_iter().map(|c| Mutex::new(Some(c))).collect(),
            workers: helping + 1,
            replies: (0..k).map(|_| Mutex::new(None)).collect(),
            done: AtomicUsize::new(0),
        });
        for h in &self.helpers[..helping] {
            h.tx.as_ref()
                .ok_or_else(helper_died)?
                .send(job.clone())
                .map_err(|_| helper_died())?;
        }
        job.work(0);
        // Wait only for commands a helper has claimed and not yet finished; a helper that
        // wakes after the calling thread took everything finds nothing to do, and is not
        // waited for (waking a sleeping thread is the cost this pool exists to avoid).
        while job.done.load(Ordering::Acquire) < k {
            if self
                .helpers
                .iter()
                .any(|h| h.handle.as_ref().is_some_and(|t| t.is_finished()))
            {
                return Err(helper_died());
            }
            std::thread::yield_now();
        }
        job.replies
            .iter()
            .map(|r| lock(r).take().ok_or_else(helper_died))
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

fn main_loop(ctx: &mut Ctx, episode: EpisodeFn) {
    loop {
        let cmd = match ctx.pending.take() {
            Some(c) => c,
            None => ctx.recv(),
        };
        ctx.owed = true;
        match cmd {
            Cmd::Close => return,
            Cmd::Reset(seed) => {
                ctx.time_origin_s = 0.0;
                let r = catch_unwind(AssertUnwindSafe(|| episode(ctx, seed)));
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
        "panic inside an environment: {}",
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
