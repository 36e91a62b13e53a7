//! The test set is held out: its tracks are disjoint from every other set of tracks, and no
//! tuning document or command names it — only the published numbers (`make test-set`, the
//! Stable-Baselines3 comparison's evaluations (`make sb3-compare`, whose SB3 side is given
//! published hyper-parameters, not tuned), docs/results.md, docs/table5-test-set.md) use it.
#![cfg(not(target_arch = "wasm32"))]

use ensemble_racer::agent::{DEVELOPMENT_TRACKS, TEST_SET};
use ensemble_racer::train::checkpoint::DEFAULT_VALIDATION_SEED;
use ensemble_racer::train::episode::train_track_seed;

fn range(seed_start: u64, episodes: u32) -> std::ops::Range<u64> {
    seed_start..seed_start + u64::from(episodes)
}

#[test]
fn the_test_set_shares_no_track_with_development_validation_or_training() {
    let test = range(TEST_SET.seed_start, TEST_SET.episodes);
    let dev = range(DEVELOPMENT_TRACKS.seed_start, DEVELOPMENT_TRACKS.episodes);
    // `racer train --validate-episodes` allows up to 10,000 validation tracks.
    let validation = range(DEFAULT_VALIDATION_SEED, 10_000);
    for other in [&dev, &validation] {
        assert!(
            test.end <= other.start || other.end <= test.start,
            "{test:?} meets {other:?}"
        );
    }
    for episode in 0..1000 {
        assert!(!test.contains(&train_track_seed(episode as u64, episode)));
    }
    assert!(test.end < 1 << 63, "training tracks start at 2^63");
}

#[test]
fn no_tuning_document_or_command_names_the_test_set() {
    let root = env!("CARGO_MANIFEST_DIR");
    let seed = TEST_SET.seed_start;
    let spellings = [
        seed.to_string(),
        format!(
            "{},{:03},{:03}",
            seed / 1_000_000,
            seed / 1000 % 1000,
            seed % 1000
        ),
        "--test-set".to_string(),
        "TEST_SET".to_string(),
    ];
    for doc in ["docs/tuning.md", "docs/methods.md", "docs/cluster.md"] {
        let text = std::fs::read_to_string(format!("{root}/{doc}")).unwrap();
        for s in &spellings {
            assert!(!text.contains(s.as_str()), "{doc} names the test set ({s})");
        }
    }
    // In the Makefile only the targets that publish numbers use it.
    let makefile = std::fs::read_to_string(format!("{root}/Makefile")).unwrap();
    let mut target = "";
    for line in makefile.lines() {
        if let Some((name, _)) = line.split_once(':') {
            if !line.starts_with(['\t', ' ', '#']) && !name.contains(' ') && !name.contains('=') {
                target = name;
            }
        }
        if !line.starts_with('#') && spellings.iter().any(|s| line.contains(s.as_str())) {
            assert!(
                ["test-set", "sb3-compare"].contains(&target),
                "Makefile target {target} names the test set: {line}"
            );
        }
    }
}
