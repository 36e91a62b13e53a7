//! What docs/design.md says is generated, checked against the program: `racer train --help`
//! carries one option per field of `config::schema::FIELDS`, with that field's help line, and
//! names every method and feature set from their `ALL` lists.
#![cfg(not(target_arch = "wasm32"))]

use ensemble_racer::config::features::FeatureSet;
use ensemble_racer::config::schema::FIELDS;
use ensemble_racer::config::Method;

fn train_help() -> String {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_racer"))
        .args(["train", "--help"])
        .output()
        .expect("racer runs");
    assert!(out.status.success());
    // clap wraps long lines: compare with whitespace collapsed.
    String::from_utf8(out.stdout)
        .unwrap()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

#[test]
fn the_training_options_and_their_help_come_from_the_schema() {
    let help = train_help();
    for f in FIELDS {
        assert!(
            help.contains(&format!("--{} ", f.flag)),
            "no option --{}",
            f.flag
        );
        let line = f.help().split_whitespace().collect::<Vec<_>>().join(" ");
        assert!(
            help.contains(&line),
            "--{}'s help is not the schema's: {line}",
            f.flag
        );
    }
    for m in Method::ALL {
        assert!(
            help.contains(m.name()),
            "method {} missing from the help",
            m.name()
        );
    }
    for s in FeatureSet::ALL {
        assert!(
            help.contains(s.name()),
            "feature set {} missing from the help",
            s.name()
        );
    }
}
