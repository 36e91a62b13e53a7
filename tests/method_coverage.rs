//! A method added to `config::Method` must reach everything that lists methods: the pinned
//! determinism runs (`train::fingerprint::REFERENCE_RUNS`) and Table V's rows
//! (`experiment::variants`). The page, the d.ts and Python take the list from the catalogue
//! (tests/e2e/catalogue.test.mjs); these two lists are Rust's own, so this test names a method
//! either of them misses.

use ensemble_racer::config::Method;
use ensemble_racer::experiment::variants;
use ensemble_racer::train::fingerprint::{reference_config, REFERENCE_RUNS};

#[test]
fn every_method_has_a_pinned_run_and_a_table_row() {
    let pinned: Vec<Method> = REFERENCE_RUNS
        .iter()
        .map(|(name, _)| {
            reference_config(name)
                .expect("a pinned run's config")
                .method
        })
        .collect();
    let rows: Vec<Method> = variants(10).iter().map(|v| v.config.method).collect();
    for m in Method::ALL {
        assert!(
            pinned.contains(&m),
            "method {} has no pinned run in REFERENCE_RUNS",
            m.name()
        );
        assert!(
            rows.contains(&m),
            "method {} has no row in experiment::variants",
            m.name()
        );
    }
}
