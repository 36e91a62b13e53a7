//! `racer train`'s options as a training configuration: a `--config` file (or nothing), each
//! option set on top of it (the schema's fields by their flags), resolved by the library's one
//! function for partial configurations, `config::json::config_from_value`.

use clap::ArgMatches;
use serde_json::Value;

use crate::args::{read_bounded, required, text, value};
use crate::error::{usage, CliError};
use ensemble_racer::config::features::FeatureSet;
use ensemble_racer::config::json::{config_from_value, fill_dependent_defaults, json_object};
use ensemble_racer::config::preset::{Backbone, EnsembleWeights};
use ensemble_racer::config::schema::{self, FIELDS};
use ensemble_racer::config::{Method, TrainConfig};

/// The configuration `racer train`'s options ask for.
pub fn config(m: &ArgMatches) -> Result<TrainConfig, CliError> {
    let method: Method = required(m, "method")?;
    let file = text(m, "config");
    let mut partial = match &file {
        Some(path) => json_object(&read_bounded(path, "--config")?)
            .map_err(|e| usage(format!("--config {path}: {e}")))?,
        None => Value::Object(Default::default()),
    };
    if method == Method::Laps {
        for name in ["ensemble-size", "ensemble-weights", "stage-switch"] {
            if m.get_one::<String>(name).is_some() {
                return Err(usage(format!(
                    "--method laps trains one TD3 learner in one stage: drop --{name}"
                )));
            }
        }
    }
    // Every schema field given as an option, checked against its range by its option's name.
    for f in FIELDS {
        if let Some(x) = value::<f64>(m, f.flag)? {
            if !x.is_finite() {
                return Err(usage(format!(
                    "--{} must be a finite number, got {x}",
                    f.flag
                )));
            }
            let off = f.optional && x == 0.0;
            if !off {
                f.check_value(x, &format!("--{}", f.flag), "0")
                    .map_err(usage)?;
            }
            schema::set(&mut partial, f, x);
        }
    }
    if let Some(t) = value::<u64>(m, "track-seed")? {
        partial["track_seed"] = t.into();
    }
    if let Some(b) = value::<Backbone>(m, "backbone")? {
        schema::set_at(
            &mut partial,
            &["policy", "backbone"],
            serde_json::to_value(b)?,
        );
    }
    if let Some(w) = value::<EnsembleWeights>(m, "ensemble-weights")? {
        schema::set_at(
            &mut partial,
            &["policy", "ensemble_weights"],
            serde_json::to_value(w)?,
        );
    }
    if let Some(f) = value::<FeatureSet>(m, "features")? {
        partial["features"] = serde_json::to_value(f)?;
    }
    fill_dependent_defaults(&mut partial, method);
    config_from_value(partial, Some(method)).map_err(|e| match &file {
        Some(path) => usage(format!("--config {path}: {e}")),
        None => CliError::from(e),
    })
}
