//! A team of threads for the two parallel passes of a step.
//!
//! A step of soft spheres is two short parallel passes (pairs and walls, then sums and kicks), about
//! 200 us each at 10^4 particles on two threads. Under rayon's work stealing, which thread takes
//! which block changes from pass to pass, so half the particles a thread reads were written by
//! the other core in the pass before: measured on the settle scene with two threads, the threads
//! together spent 19% longer on the same work than one thread alone (45% longer in the particle
//! pass). The team keeps each thread on the same part of the data: of T threads, thread k first
//! takes the tasks of the k-th of T equal runs of task indices, in order, and only then helps
//! the others from the backs of their runs. So the blocks a thread writes in the pair pass are
//! the ones it reads in the particle pass, and the particles it moves are the ones it reads in
//! the next step's pair pass. The helpers spin for a short while after a pass ([`SPIN`]), so
//! the next pass, which follows within microseconds, finds them awake, and then sleep. On the
//! settle scene, two threads: 0.0392-0.0441 -> 0.0375-0.0379 us per particle-step.
//!
//! Results come back in task order, so a caller whose tasks each own a fixed part of the data
//! gets the same result whichever thread ran which task.

use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long a helper spins for the next pass before it sleeps: longer than the serial work
/// between two passes (a few microseconds), shorter than anything a user would notice.
const SPIN: Duration = Duration::from_micros(100);

/// The job of one pass, its lifetime erased: valid while the pass's `run` waits for the helpers.
#[derive(Clone, Copy)]
struct Job(*const (dyn Fn(usize) + Sync));
// SAFETY: the closure behind it is Sync, and `run` outlives every use of it.
unsafe impl Send for Job {}

struct Shared {
    /// Bumped (under `lock`) to publish a job.
    generation: AtomicU64,
    job: Mutex<Option<Job>>,
    /// Per thread, the tasks it has left to claim, as front | back << 32: thread k starts with
    /// the k-th of T equal runs of the task indices, takes from its front, and when done takes
    /// from the backs of the others. So each thread keeps the same part of the data from pass to
    /// pass and from step to step (in its own core's cache), and a slower one is still helped.
    runs: Vec<AtomicU64>,
    /// Helpers that have not yet finished the current job.
    pending: AtomicUsize,
    /// Helpers asleep on `wake`.
    sleepers: AtomicUsize,
    quit: AtomicBool,
    panicked: Mutex<Option<Box<dyn std::any::Any + Send>>>,
    lock: Mutex<()>,
    wake: Condvar,
}

/// A team of `size` threads: the caller of [`Team::map`] and `size - 1` helpers.
pub struct Team {
    shared: Arc<Shared>,
    helpers: Vec<JoinHandle<()>>,
}

impl Team {
    /// A team of `size` threads (at least 1; 1 runs every task on the caller).
    pub fn new(size: usize) -> Team {
        let shared = Arc::new(Shared {
            generation: AtomicU64::new(0),
            job: Mutex::new(None),
            runs: (0..size.max(1)).map(|_| AtomicU64::new(0)).collect(),
            pending: AtomicUsize::new(0),
            sleepers: AtomicUsize::new(0),
            quit: AtomicBool::new(false),
            panicked: Mutex::new(None),
            lock: Mutex::new(()),
            wake: Condvar::new(),
        });
        let helpers = (1..size.max(1))
            .filter_map(|k| {
                let s = shared.clone();
                std::thread::Builder::new().name(format!("dem-team-{k}")).spawn(move || helper(&s, k)).ok()
            })
            .collect();
        Team { shared, helpers }
    }

    /// Threads in the team, the caller included.
    pub fn size(&self) -> usize {
        self.helpers.len() + 1
    }

    /// `f` of every item, the items shared out among the team's threads; results in item order.
    pub fn map<T: Send, R: Send>(&self, items: Vec<T>, f: impl Fn(T) -> R + Sync) -> Vec<R> {
        let n = items.len();
        let slots: Vec<Mutex<(Option<T>, Option<R>)>> = items.into_iter().map(|t| Mutex::new((Some(t), None))).collect();
        let task = |i: usize| {
            let mut slot = slots[i].lock().unwrap_or_else(|e| e.into_inner());
            if let Some(t) = slot.0.take() {
                slot.1 = Some(f(t));
            }
        };
        self.run(n, &task);
        slots.into_iter().map(|s| s.into_inner().unwrap_or_else(|e| e.into_inner()).1.expect("every task ran")).collect()
    }

    /// Runs `task(i)` for i in 0..n on the team, returning when all have run.
    fn run(&self, n: usize, task: &(dyn Fn(usize) + Sync)) {
        let s = &*self.shared;
        if self.helpers.is_empty() || n <= 1 {
            (0..n).for_each(task);
            return;
        }
        // SAFETY: the helpers use the job only between seeing the new generation and their
        // decrement of `pending`, and this function returns only after `pending` is zero.
        let job = Job(unsafe { std::mem::transmute::<*const (dyn Fn(usize) + Sync + '_), *const (dyn Fn(usize) + Sync)>(task) });
        *s.job.lock().unwrap_or_else(|e| e.into_inner()) = Some(job);
        let t = s.runs.len();
        for (k, r) in s.runs.iter().enumerate() {
            r.store((k * n / t) as u64 | (((k + 1) * n / t) as u64) << 32, Ordering::SeqCst);
        }
        s.pending.store(self.helpers.len(), Ordering::SeqCst);
        {
            let _g = s.lock.lock().unwrap_or_else(|e| e.into_inner());
            s.generation.fetch_add(1, Ordering::SeqCst);
            if s.sleepers.load(Ordering::SeqCst) > 0 {
                s.wake.notify_all();
            }
        }
        claim(s, 0, task);
        while s.pending.load(Ordering::Acquire) > 0 {
            std::hint::spin_loop();
        }
        if let Some(p) = s.panicked.lock().unwrap_or_else(|e| e.into_inner()).take() {
            resume_unwind(p);
        }
    }
}

/// Claims and runs tasks until none is left; a panic is kept for the caller.
fn claim(s: &Shared, me: usize, task: &(dyn Fn(usize) + Sync)) {
    let t = s.runs.len();
    loop {
        // own run first, from the front; then the others', from the back
        let Some(i) = (0..t).find_map(|d| take(&s.runs[(me + d) % t], d == 0)) else {
            return;
        };
        if let Err(p) = catch_unwind(AssertUnwindSafe(|| task(i))) {
            s.panicked.lock().unwrap_or_else(|e| e.into_inner()).get_or_insert(p);
        }
    }
}

/// One task index from a run, from its front or its back; `None` when the run is empty.
fn take(run: &AtomicU64, front: bool) -> Option<usize> {
    let mut cur = run.load(Ordering::Acquire);
    loop {
        let (a, b) = (cur & 0xffff_ffff, cur >> 32);
        if a >= b {
            return None;
        }
        let (next, i) = if front { (cur + 1, a) } else { (a | (b - 1) << 32, b - 1) };
        match run.compare_exchange_weak(cur, next, Ordering::AcqRel, Ordering::Acquire) {
            Ok(_) => return Some(i as usize),
            Err(c) => cur = c,
        }
    }
}

fn helper(s: &Shared, me: usize) {
    let mut seen = 0;
    loop {
        // spin a while for the next job, then sleep until one comes
        let t0 = Instant::now();
        let mut k = 0u32;
        while s.generation.load(Ordering::Acquire) == seen && !s.quit.load(Ordering::Relaxed) {
            std::hint::spin_loop();
            k += 1;
            if k.is_multiple_of(256) && t0.elapsed() > SPIN {
                let mut g = s.lock.lock().unwrap_or_else(|e| e.into_inner());
                s.sleepers.fetch_add(1, Ordering::SeqCst);
                while s.generation.load(Ordering::SeqCst) == seen && !s.quit.load(Ordering::SeqCst) {
                    g = s.wake.wait(g).unwrap_or_else(|e| e.into_inner());
                }
                s.sleepers.fetch_sub(1, Ordering::SeqCst);
                break;
            }
        }
        if s.quit.load(Ordering::SeqCst) {
            return;
        }
        seen = s.generation.load(Ordering::Acquire);
        let job = *s.job.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(Job(task)) = job {
            // SAFETY: see `Team::run`.
            claim(s, me, unsafe { &*task });
        }
        s.pending.fetch_sub(1, Ordering::Release);
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        {
            let _g = self.shared.lock.lock().unwrap_or_else(|e| e.into_inner());
            self.shared.quit.store(true, Ordering::SeqCst);
            self.shared.wake.notify_all();
        }
        for h in self.helpers.drain(..) {
            let _ = h.join();
        }
    }
}

impl std::fmt::Debug for Team {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Team({})", self.size())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_in_item_order_whoever_ran_them() {
        let team = Team::new(3);
        for round in 0..200u64 {
            let items: Vec<u64> = (0..37).map(|i| i * round).collect();
            let out = team.map(items.clone(), |x| x * 2 + 1);
            assert_eq!(out, items.iter().map(|x| x * 2 + 1).collect::<Vec<_>>());
        }
        // after the helpers have fallen asleep
        std::thread::sleep(Duration::from_millis(5));
        assert_eq!(team.map(vec![1, 2, 3], |x| x + 1), vec![2, 3, 4]);
    }

    #[test]
    fn a_panicking_task_reaches_the_caller_and_the_team_goes_on() {
        let team = Team::new(2);
        let r = catch_unwind(AssertUnwindSafe(|| team.map((0..8).collect(), |x: i32| if x == 5 { panic!("task 5") } else { x })));
        assert!(r.is_err());
        assert_eq!(team.map((0..8).collect(), |x: i32| x), (0..8).collect::<Vec<_>>());
    }
}
