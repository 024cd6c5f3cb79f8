//! The parallel sections of a plan: a layer's groups (or a walk and its confirmation, or
//! exact mode's shards) shared between this thread and the pool's others, and the spinners
//! that keep the others awake from one section to the next.

use super::expand::Scratch;
use crate::belief::Layout;
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// The threads a parallel section runs on: this one's scratch, the pool's others' spare
/// scratch, and the layout scratch is sized for.
pub(super) type Workers<'w> = (&'w mut Scratch, &'w Mutex<Vec<Scratch>>, &'w Layout);

/// Keeps the pool's other threads awake from the end of one parallel section of a plan to
/// the start of the next: a sleeping rayon worker takes tens of microseconds to wake on a
/// virtual machine, a good part of a layer. Each helper that joins a section leaves one
/// spinner on its own queue (and the planning thread spawns one after the section for each
/// helper that did not join); once its share is done the spinner spins until the next
/// section begins (or the plan ends) and then returns, so that its thread, awake, takes the
/// new section's work. Spinners never run other work, and one that lands on the planning
/// thread (or a helper's anywhere but on its helper) returns at once, so a spinner can
/// delay another thread by at most one layer and never blocks the plan.
pub(super) struct WarmPool {
    state: Arc<WarmState>,
}

struct WarmState {
    section: AtomicU64,
    stop: AtomicBool,
    owner: Option<usize>,
}

impl WarmPool {
    pub(super) fn new() -> Self {
        Self {
            state: Arc::new(WarmState {
                section: AtomicU64::new(0),
                stop: AtomicBool::new(false),
                owner: rayon::current_thread_index(),
            }),
        }
    }

    /// A parallel section begins: the spinners return.
    fn begin(&self) {
        self.state.section.fetch_add(1, Ordering::Release);
    }

    /// Spawns one spinner for the section now running. A helper calls it as it joins a
    /// section (`Spawned::ByHelper`), so that its thread picks the spinner up from its own
    /// queue as soon as its share is done: spawned by the planning thread at each section's
    /// end, spinners cost that thread about two microseconds a section. The planning thread
    /// still spawns one after a section for each helper that did not join it
    /// (`Spawned::AfterSection`): a helper that has gone to sleep would otherwise get no
    /// spinner, sleep on, and come late to every section after.
    ///
    /// A helper's spinner spins only on the thread that spawned it. Another thread could
    /// steal it while waiting for a rayon scope, and one waiting for this very section's
    /// scope (the planning thread, when the plan was called from outside the pool) would
    /// then spin until a next section that cannot begin. One spawned after the section has
    /// no such scope to block.
    fn spin_after_section(&self, spawned: Spawned) {
        let section = self.state.section.load(Ordering::Acquire);
        let state = Arc::clone(&self.state);
        let pinned = match spawned {
            Spawned::ByHelper => Some(rayon::current_thread_index()),
            Spawned::AfterSection => None,
        };
        rayon::spawn(move || {
            let here = rayon::current_thread_index();
            if pinned.is_some_and(|spawner| here != spawner) || here == state.owner {
                return;
            }
            let mut spins = 0u32;
            while state.section.load(Ordering::Acquire) == section
                && !state.stop.load(Ordering::Acquire)
            {
                pause(&mut spins);
            }
        });
    }
}

/// Who spawns a spinner, and when.
#[derive(Clone, Copy)]
enum Spawned {
    /// A helper, as it joins the section.
    ByHelper,
    /// The planning thread, once the section is over.
    AfterSection,
}

impl Drop for WarmPool {
    fn drop(&mut self) {
        self.state.stop.store(true, Ordering::Release);
    }
}

/// Runs every group of a layer on this thread and on the pool's others: each takes the next
/// group from a shared queue, and this thread spins (never sleeps) until the last group is
/// done. A helper that starts late (its pool busy) finds the queue empty and returns; a
/// sleeping wait for a latch would cost a wake-up per layer, tens of microseconds on a
/// virtual machine. The section begins on `warm` (its spinners return), and each helper
/// leaves a spinner for itself on its own queue.
pub(super) fn share_groups<W: Send>(
    works: Vec<W>,
    (scratch, spare, layout): Workers<'_>,
    warm: &WarmPool,
    run: &(dyn Fn(&mut Scratch, usize, W) + Sync),
) {
    warm.begin();
    let total = works.len();
    let queue = Mutex::new(works.into_iter().enumerate().collect::<VecDeque<_>>());
    let finished = AtomicUsize::new(0);
    // This thread takes groups from the front and the others from the back, so that
    // neighbouring groups, whose per-node rows share cache lines at their ends, are rarely
    // written by two threads at once.
    let drain = |scratch: &mut Scratch, from_front: bool| {
        loop {
            let next = {
                let mut queue = queue.lock().unwrap_or_else(|e| e.into_inner());
                if from_front {
                    queue.pop_front()
                } else {
                    queue.pop_back()
                }
            };
            let Some((g, work)) = next else { break };
            // Counted even if `run` panics, so that the spin below ends and the scope
            // passes the panic on.
            let _done = Finished(&finished);
            run(scratch, g, work);
        }
    };
    // Helpers that joined, and those that have left: this thread waits for the second to
    // catch up with the first before it waits for the scope, since a thread waiting for a
    // scope steals queued jobs, and would take (and drop) a helper's spinner.
    let started = AtomicUsize::new(0);
    let left = AtomicUsize::new(0);
    rayon::scope(|s| {
        // The thread this closure runs on: it may run a helper's job itself, late, while it
        // waits for the scope, and that does not make it a helper.
        let lead = rayon::current_thread_index();
        for _ in 1..rayon::current_num_threads() {
            let (started, left) = (&started, &left);
            s.spawn(move |_| {
                let joined = rayon::current_thread_index() != lead;
                let _left = joined.then(|| {
                    started.fetch_add(1, Ordering::AcqRel);
                    let leaving = Finished(left);
                    warm.spin_after_section(Spawned::ByHelper);
                    leaving
                });
                let taken = spare.lock().unwrap_or_else(|e| e.into_inner()).pop();
                let mut own = taken
                    .filter(|s| s.width() == layout.len() && s.factors() == layout.num_factors())
                    .unwrap_or_else(|| Scratch::new(layout));
                drain(&mut own, false);
                spare.lock().unwrap_or_else(|e| e.into_inner()).push(own);
            });
        }
        drain(scratch, true);
        let mut spins = 0u32;
        while finished.load(Ordering::Acquire) < total
            || left.load(Ordering::Acquire) < started.load(Ordering::Acquire)
        {
            pause(&mut spins);
        }
    });
    for _ in started.into_inner()..rayon::current_num_threads() - 1 {
        warm.spin_after_section(Spawned::AfterSection);
    }
}

/// One step of a spin-wait: a CPU pause, and every so often a yield to the OS, so that a
/// thread spinning on an oversubscribed machine lets the one it waits for run.
pub(super) fn pause(spins: &mut u32) {
    *spins = spins.wrapping_add(1);
    if spins.is_multiple_of(128) {
        std::thread::yield_now();
    } else {
        std::hint::spin_loop();
    }
}

struct Finished<'a>(&'a AtomicUsize);

impl Drop for Finished<'_> {
    fn drop(&mut self) {
        self.0.fetch_add(1, Ordering::Release);
    }
}
