//! How much faster this machine runs trivially parallel work on two threads than on one,
//! right now: a compute loop with no shared data, split in two halves, timed on a one- and a
//! two-thread pool in turn (`parallel_capacity [REPS]`). On a shared virtual machine this
//! moves from run to run; quote it beside any two-thread speed-up measured at the same time.
//! The third probe splits the same kind of loop into short sections (about 50 µs a half, a
//! join after each), as the planner's layers synchronize: long chunks do not see a second
//! vCPU that the host takes away for moments at a time.
use std::hint::black_box;
use std::time::Instant;

fn work(n: u64) -> f64 {
    let mut x = 1.0f64;
    for i in 0..n {
        x = (x * 1.000_000_1 + i as f64 * 1e-12).sqrt() + 0.5;
    }
    x
}

/// Sweeps over a private 1 MiB buffer (L2-resident), for memory-bound work.
fn sweep(buf: &mut [f64], rounds: usize) -> f64 {
    let mut acc = 0.0;
    for r in 0..rounds {
        for (i, x) in buf.iter_mut().enumerate() {
            *x = *x * 0.999 + (i ^ r) as f64;
            acc += *x;
        }
    }
    acc
}

/// The short-section probe: this many joins, each of two halves of `SECTION_ITERS` steps.
const SECTIONS: usize = 400;
const SECTION_ITERS: u64 = 8_000;

fn main() {
    let reps: usize = std::env::args()
        .nth(1)
        .map(|a| a.parse().expect("number"))
        .unwrap_or(20);
    let pools: Vec<rayon::ThreadPool> = [1, 2]
        .iter()
        .map(|&n| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .unwrap()
        })
        .collect();
    let n = 4_000_000;
    let mut bufs = [vec![1.0f64; 1 << 17], vec![1.0f64; 1 << 17]];
    let mut compute = Vec::new();
    let mut memory = Vec::new();
    let mut short = Vec::new();
    for _ in 0..reps {
        let mut pair = [0.0; 2];
        for (k, pool) in pools.iter().enumerate() {
            let started = Instant::now();
            let (a, b) = pool.install(|| rayon::join(|| work(black_box(n)), || work(black_box(n))));
            black_box(a + b);
            pair[k] = started.elapsed().as_secs_f64();
        }
        compute.push(pair[0] / pair[1]);
        for (k, pool) in pools.iter().enumerate() {
            let [x, y] = &mut bufs;
            let started = Instant::now();
            let (a, b) = pool.install(|| rayon::join(|| sweep(x, 40), || sweep(y, 40)));
            black_box(a + b);
            pair[k] = started.elapsed().as_secs_f64();
        }
        memory.push(pair[0] / pair[1]);
        for (k, pool) in pools.iter().enumerate() {
            let started = Instant::now();
            let sum: f64 = pool.install(|| {
                (0..SECTIONS)
                    .map(|_| {
                        let (a, b) = rayon::join(
                            || work(black_box(SECTION_ITERS)),
                            || work(black_box(SECTION_ITERS)),
                        );
                        a + b
                    })
                    .sum()
            });
            black_box(sum);
            pair[k] = started.elapsed().as_secs_f64();
        }
        short.push(pair[0] / pair[1]);
    }
    for (what, ratios) in [
        ("compute-bound", &mut compute),
        ("L2-resident sweeps", &mut memory),
        ("short sections", &mut short),
    ] {
        ratios.sort_by(f64::total_cmp);
        println!(
            "two-thread speed-up, {what}: median {:.3} (min {:.3}, max {:.3})",
            ratios[ratios.len() / 2],
            ratios[0],
            ratios[ratios.len() - 1]
        );
    }
}
