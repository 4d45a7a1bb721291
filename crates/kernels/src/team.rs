//! Fork-join over a team of spinning threads, for the short parallel regions of one forward pass or
//! one training step.
//!
//! A batch-1 pass has about a hundred parallel regions of 10–500 µs each. Rayon's idle workers go to
//! sleep between them, and waking one costs a system call and a reschedule; on two cores this took more
//! time than the second core saved. [`run`] instead keeps its helper threads spinning for the length of
//! one closure, and [`for_each`] hands them work through a few atomics. A region inside a task runs
//! serially on the task's thread. Outside [`run`], [`for_each`] is rayon's.

use std::cell::Cell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// A job of `tasks` tasks: the closure with its lifetime erased (see [`Team::for_each`]).
type Job = *const (dyn Fn(usize) + Sync);

/// Shared state of a team: the current job and its counters.
struct Team {
    job: std::sync::Mutex<Option<JobPtr>>,
    /// The current job's door: its number (bits from [`EPOCH_SHIFT`]), whether helpers may still join
    /// it ([`OPEN`]) and how many have (the low bits). Joining is one compare-and-swap on the whole
    /// word, and the caller closes the door once every task is taken, so a helper that the system has
    /// not scheduled in time is not waited for: its share is done by the others.
    door: AtomicUsize,
    /// The next task to hand out, and the task count of the current job.
    next: AtomicUsize,
    tasks: AtomicUsize,
    /// Helpers that have finished their part of the current job.
    done: AtomicUsize,
    panicked: AtomicBool,
    /// Whether a job is running (a nested region then runs serially).
    active: AtomicBool,
    stop: AtomicBool,
    helpers: usize,
}

#[derive(Clone, Copy)]
struct JobPtr(Job);
// SAFETY: the closure behind it is `Sync`, and `Team::for_each` keeps it alive until every helper is done.
unsafe impl Send for JobPtr {}

thread_local! {
    /// The team whose [`run`] is executing on this thread.
    static CURRENT: Cell<Option<*const Team>> = const { Cell::new(None) };
}

/// Runs `f` on this thread with `threads − 1` helper threads spinning beside it, serving every
/// [`for_each`] that `f` makes on this thread. With one thread, `f` runs alone and every [`for_each`]
/// inside it is serial.
pub fn run<R>(threads: usize, f: impl FnOnce() -> R) -> R {
    assert!(threads <= JOINED, "a team of {threads} threads");
    let team = Team {
        job: std::sync::Mutex::new(None),
        door: AtomicUsize::new(0),
        next: AtomicUsize::new(0),
        tasks: AtomicUsize::new(0),
        done: AtomicUsize::new(0),
        panicked: AtomicBool::new(false),
        active: AtomicBool::new(false),
        stop: AtomicBool::new(false),
        helpers: threads.max(1) - 1,
    };
    std::thread::scope(|scope| {
        for _ in 0..team.helpers {
            scope.spawn(|| team.serve());
        }
        let previous = CURRENT.replace(Some(&team as *const Team));
        let result = catch_unwind(AssertUnwindSafe(f));
        CURRENT.set(previous);
        team.stop.store(true, Ordering::Release);
        result.unwrap_or_else(|p| std::panic::resume_unwind(p))
    })
}

/// Calls `f(i)` for every `i` in `0..tasks`, in parallel: on the team of the enclosing [`run`], or on
/// rayon's pool outside one. Tasks are handed out in order, one at a time.
pub fn for_each(tasks: usize, f: impl Fn(usize) + Sync) {
    match CURRENT.get() {
        // SAFETY: `run` keeps the team alive while it is the current one.
        Some(team) => unsafe { &*team }.for_each(tasks, &f),
        None => {
            use rayon::prelude::*;
            (0..tasks).into_par_iter().for_each(&f)
        }
    }
}

/// [`for_each`] over the `chunk`-long pieces of `data` (the last one may be shorter): `f(index, piece)`.
pub fn for_each_chunk_mut<T: Send>(data: &mut [T], chunk: usize, f: impl Fn(usize, &mut [T]) + Sync) {
    let len = data.len();
    let base = SendPtr(data.as_mut_ptr());
    for_each(len.div_ceil(chunk.max(1)), |i| {
        let start = i * chunk;
        // SAFETY: `for_each` calls each index once, so the pieces are disjoint, and each is inside `data`,
        // which stays mutably borrowed for the whole call.
        let piece = unsafe { std::slice::from_raw_parts_mut(base.get().add(start), chunk.min(len - start)) };
        f(i, piece)
    })
}

/// [`for_each`] over the items of `items`, each handed to one task: `f(index, item)`. An item is
/// typically a tuple of one sample's pieces of several buffers (zipped chunks, collected).
pub fn for_each_mut<T: Send>(items: &mut [T], f: impl Fn(usize, &mut T) + Sync) {
    for_each_chunk_mut(items, 1, |i, item| f(i, &mut item[0]))
}

/// A pointer that parallel tasks share, each touching its own elements.
pub(crate) struct SendPtr<T>(pub(crate) *mut T);
impl<T> Clone for SendPtr<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for SendPtr<T> {}
// SAFETY: the users of a `SendPtr` give every task disjoint elements.
unsafe impl<T: Send> Send for SendPtr<T> {}
unsafe impl<T: Send> Sync for SendPtr<T> {}

impl<T> SendPtr<T> {
    pub(crate) fn get(self) -> *mut T {
        self.0
    }
}

/// Spins this many times between looks at the team's state before yielding the core.
const SPINS_PER_YIELD: u32 = 1 << 14;

/// [`Team::door`]: the helpers that joined the job (low bits), whether it is open, its number.
const JOINED: usize = (1 << 15) - 1;
const OPEN: usize = 1 << 15;
const EPOCH_SHIFT: u32 = 16;

impl Team {
    fn for_each(&self, tasks: usize, f: &(dyn Fn(usize) + Sync)) {
        // A region inside a task of another (on this thread) runs serially: the team is busy.
        if self.helpers == 0 || tasks <= 1 || self.active.swap(true, Ordering::Relaxed) {
            return (0..tasks).for_each(f);
        }
        // SAFETY: the lifetime is erased only for the helpers' copy of the pointer; this function does
        // not return before every helper that joined the job has finished with it, and the door is
        // closed to the others first.
        let job: Job = unsafe { std::mem::transmute::<&(dyn Fn(usize) + Sync), Job>(f) };
        *self.job.lock().expect("team job lock") = Some(JobPtr(job));
        self.next.store(0, Ordering::Relaxed);
        self.tasks.store(tasks, Ordering::Relaxed);
        self.done.store(0, Ordering::Relaxed);
        let epoch = (self.door.load(Ordering::Relaxed) >> EPOCH_SHIFT) + 1;
        self.door.store(epoch << EPOCH_SHIFT | OPEN, Ordering::Release);
        let mine = catch_unwind(AssertUnwindSafe(|| self.work(f)));
        // Every task is taken: close the door and wait for those inside.
        let joined = self.door.fetch_and(!OPEN, Ordering::AcqRel) & JOINED;
        let mut spins = 0u32;
        while self.done.load(Ordering::Acquire) != joined {
            pause(&mut spins);
        }
        self.active.store(false, Ordering::Relaxed);
        if let Err(p) = mine {
            std::panic::resume_unwind(p);
        }
        if self.panicked.swap(false, Ordering::Relaxed) {
            panic!("a task of a parallel region panicked on a helper thread");
        }
    }

    /// Takes tasks of the current job until none are left.
    fn work(&self, f: &(dyn Fn(usize) + Sync)) {
        let tasks = self.tasks.load(Ordering::Relaxed);
        loop {
            let i = self.next.fetch_add(1, Ordering::Relaxed);
            if i >= tasks {
                return;
            }
            f(i);
        }
    }

    /// A helper's loop: join each new job while its door is open, do a share, report, until the team
    /// stops.
    fn serve(&self) {
        // A region inside one of this team's tasks runs serially here too, not on rayon's pool.
        CURRENT.set(Some(self as *const Team));
        let mut seen = 0;
        let mut spins = 0u32;
        loop {
            let door = self.door.load(Ordering::Acquire);
            if door >> EPOCH_SHIFT == seen {
                if self.stop.load(Ordering::Acquire) {
                    return;
                }
                pause(&mut spins);
                continue;
            }
            if door & OPEN == 0 {
                seen = door >> EPOCH_SHIFT;
                continue;
            }
            if self.door.compare_exchange_weak(door, door + 1, Ordering::AcqRel, Ordering::Relaxed).is_err() {
                continue;
            }
            seen = door >> EPOCH_SHIFT;
            let JobPtr(job) =
                self.job.lock().expect("team job lock").expect("a job is posted with its epoch");
            // SAFETY: `for_each` keeps the closure alive until `done` counts this helper, below.
            let f = unsafe { &*job };
            if catch_unwind(AssertUnwindSafe(|| self.work(f))).is_err() {
                self.panicked.store(true, Ordering::Relaxed);
            }
            self.done.fetch_add(1, Ordering::Release);
        }
    }
}

/// One step of a spin wait: a pause instruction, and the core yielded now and then so that an
/// oversubscribed machine still makes progress.
fn pause(spins: &mut u32) {
    *spins += 1;
    if spins.is_multiple_of(SPINS_PER_YIELD) {
        std::thread::yield_now();
    } else {
        std::hint::spin_loop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU64;

    #[test]
    fn every_task_runs_once_inside_and_outside_a_team() {
        for threads in [1, 2, 3] {
            let sums: Vec<u64> = run(threads, || {
                (0..50)
                    .map(|round| {
                        let sum = AtomicU64::new(0);
                        for_each(round, |i| {
                            sum.fetch_add(1 << (i % 40), Ordering::Relaxed);
                        });
                        sum.into_inner()
                    })
                    .collect()
            });
            for (round, sum) in sums.into_iter().enumerate() {
                let want: u64 = (0..round).map(|i| 1u64 << (i % 40)).sum();
                assert_eq!(sum, want, "{threads} threads, {round} tasks");
            }
        }
        let hits = AtomicU64::new(0);
        for_each(7, |_| {
            hits.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(hits.into_inner(), 7);
    }

    /// Many short regions race the helpers' joining against the caller's closing of the door.
    #[test]
    fn short_regions_in_quick_succession_run_every_task_once() {
        for threads in [2, 3] {
            let total = run(threads, || {
                let sum = AtomicU64::new(0);
                for round in 0..20_000u64 {
                    for_each(1 + round as usize % 3, |i| {
                        sum.fetch_add(i as u64 + 1, Ordering::Relaxed);
                    });
                }
                sum.into_inner()
            });
            let want: u64 = (0..20_000u64).map(|r| (1..=1 + r % 3).sum::<u64>()).sum();
            assert_eq!(total, want, "{threads} threads");
        }
    }

    #[test]
    fn a_region_inside_a_task_runs_on_the_tasks_thread() {
        let strays = AtomicU64::new(0);
        run(2, || {
            for_each(8, |_| {
                let outer = std::thread::current().id();
                for_each(4, |_| {
                    if std::thread::current().id() != outer {
                        strays.fetch_add(1, Ordering::Relaxed);
                    }
                });
            })
        });
        assert_eq!(strays.into_inner(), 0);
    }

    #[test]
    fn chunks_cover_the_slice_once() {
        let mut v = vec![0usize; 23];
        run(2, || for_each_chunk_mut(&mut v, 5, |i, piece| piece.iter_mut().for_each(|x| *x += i + 1)));
        let want: Vec<usize> = (0..23).map(|j| j / 5 + 1).collect();
        assert_eq!(v, want);
        // Zipped pieces of two buffers, each item to one task with its index.
        let (mut a, mut b) = (vec![0usize; 12], vec![0usize; 4]);
        let mut items: Vec<_> = a.chunks_mut(3).zip(b.iter_mut()).collect();
        run(2, || {
            for_each_mut(&mut items, |i, (piece, n)| {
                piece.iter_mut().for_each(|x| *x += i);
                **n += 10 + i;
            })
        });
        assert_eq!(a, [0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3]);
        assert_eq!(b, [10, 11, 12, 13]);
    }

    #[test]
    fn a_panicking_task_panics_the_caller_and_the_team_ends() {
        let result = std::panic::catch_unwind(|| {
            run(2, || {
                for_each(8, |i| assert!(i != 5, "task five"));
            })
        });
        assert!(result.is_err());
        // The thread-local team is gone: this runs on rayon.
        let hits = AtomicU64::new(0);
        for_each(3, |_| {
            hits.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(hits.into_inner(), 3);
    }
}
