//! The learner's hot loops allocate nothing (issue 3: "keep the hot loops allocation-free"): a
//! counting allocator for this test binary counts the calling thread's allocations while the
//! nets update and while training steps run inside an episode.
#![cfg(not(target_arch = "wasm32"))]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use ensemble_racer::config::{Method, TrainConfig};
use ensemble_racer::rl::ddpg::{Ddpg, DdpgConfig};
use ensemble_racer::rl::ensemble::{Ensemble, EnsembleConfig};
use ensemble_racer::rl::replay::{Batch, ReplayBuffer};
use ensemble_racer::rl::Backbone;
use ensemble_racer::rng::Rng;
use ensemble_racer::train::Trainer;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

struct Counting;

// SAFETY: every call is forwarded to the system allocator unchanged; only a counter is added.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.with(|n| n.set(n.get() + 1));
        // SAFETY: the caller's contract is passed on.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        ALLOCS.with(|n| n.set(n.get() + 1));
        // SAFETY: as above.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.with(|n| n.set(n.get() + 1));
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

fn allocations() -> usize {
    ALLOCS.with(|n| n.get())
}

fn random_replay(action_dim: usize, rng: &mut Rng) -> ReplayBuffer {
    let mut buf = ReplayBuffer::new(2000, 7, action_dim).unwrap();
    for _ in 0..2000 {
        let s: Vec<f32> = (0..7).map(|_| rng.uniform_f32(-1.0, 1.0)).collect();
        let s2: Vec<f32> = (0..7).map(|_| rng.uniform_f32(-1.0, 1.0)).collect();
        let a: Vec<f32> = (0..action_dim)
            .map(|_| rng.uniform_f32(-1.0, 1.0))
            .collect();
        buf.push(&s, &a, rng.uniform_f32(-1.0, 1.0), &s2, false)
            .unwrap();
    }
    buf
}

/// Allocations during 50 updates, after 5 that size every buffer.
fn allocations_per_50_updates(
    buf: &ReplayBuffer,
    batch: &mut Batch,
    rng: &mut Rng,
    update: &mut dyn FnMut(&Batch),
) -> usize {
    for _ in 0..5 {
        buf.sample(batch, rng).unwrap();
        update(batch);
    }
    let before = allocations();
    for _ in 0..50 {
        buf.sample(batch, rng).unwrap();
        update(batch);
    }
    allocations() - before
}

#[test]
fn updates_and_steps_inside_an_episode_allocate_nothing() {
    let mut rng = Rng::new(3);

    let mut ddpg = Ddpg::new(DdpgConfig::default(), 7, 2, 1).unwrap();
    let buf = random_replay(2, &mut rng);
    let mut batch = Batch::new(64, 7, 2);
    let n = allocations_per_50_updates(&buf, &mut batch, &mut rng, &mut |b| {
        ddpg.update(b).unwrap();
    });
    assert_eq!(n, 0, "DDPG updates allocated {n} times");

    for backbone in [Backbone::Ddpg, Backbone::Td3] {
        let cfg = EnsembleConfig {
            backbone,
            ..EnsembleConfig::default()
        };
        let mut ens = Ensemble::new(cfg, 7, 2).unwrap();
        let width = ens.replay_action_dim();
        let buf = random_replay(width, &mut rng);
        let mut batch = Batch::new(64, 7, width);
        let n = allocations_per_50_updates(&buf, &mut batch, &mut rng, &mut |b| {
            ens.update(b).unwrap();
        });
        assert_eq!(n, 0, "{backbone:?} ensemble updates allocated {n} times");
    }

    // Whole training steps (act, env step, replay push, update): only the step that resets the
    // environment (a new track) and the one that ends an episode (its log) may allocate.
    // The CNN's steps render the 96×96 observation every tick; its updates are slow, so it runs
    // fewer steps with a smaller batch (the same code path).
    for (method, steps) in [
        (Method::Sensor, 1500),
        (Method::Ensemble, 1500),
        (Method::Cnn, 100),
    ] {
        let mut cfg = TrainConfig::preset(method);
        cfg.episodes = 50;
        cfg.warmup_steps = 50;
        if method == Method::Cnn {
            cfg.policy.net.batch_size = 8;
            cfg.pixels.replay_capacity = 500;
        }
        let mut t = Trainer::new(cfg).unwrap();
        for _ in 0..steps {
            t.run(1).unwrap();
        }
        let (episodes_before, mut allocating_steps) = (t.episodes_done(), 0u32);
        for _ in 0..steps {
            let before = allocations();
            let ended = !t.run(1).unwrap().is_empty();
            if !ended && allocations() > before {
                allocating_steps += 1;
            }
        }
        // At most one reset per episode started in the window, plus the one running at its start.
        let resets = t.episodes_done() - episodes_before + 1;
        assert!(
            allocating_steps <= resets,
            "{method:?}: {allocating_steps} steps inside episodes allocated, for {resets} resets"
        );
    }
}
