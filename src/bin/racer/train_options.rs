//! `racer train`'s options as a training configuration: a `--config` file (or nothing), each
//! option set on top of it (the schema's fields by their flags), resolved by the library's one
//! function for partial configurations, `config::json::config_from_value`.

use clap::ArgMatches;
use serde_json::Value;

use crate::args::{read_json, required, text, value, whole};
use crate::error::{usage, CliError};
use ensemble_racer::config::features::FeatureSet;
use ensemble_racer::config::json::{config_from_value, fill_dependent_defaults, json_object};
use ensemble_racer::config::preset::{Backbone, EnsembleWeights};
use ensemble_racer::config::schema::{self, FieldSpec, FIELDS};
use ensemble_racer::config::{Method, TrainConfig};
use ensemble_racer::text::excerpt;

/// The configuration `racer train`'s options ask for.
pub fn config(m: &ArgMatches) -> Result<TrainConfig, CliError> {
    let method: Method = required(m, "method")?;
    let file = text(m, "config");
    let mut partial = match &file {
        Some(path) => json_object(&read_json(path, "--config")?)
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
    // Every schema field given as an option, checked against its range by its option's name;
    // whole-number fields are read as integers and set as such, exactly.
    for f in FIELDS {
        if f.int {
            if let Some(v) = int_field(m, f)? {
                schema::set_at(&mut partial, f.path, v);
            }
        } else if let Some(x) = value::<f64>(m, f.flag)? {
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
    if let Some(t) = whole(m, "track-seed", 0, u64::MAX)? {
        partial["track_seed"] = t.into();
    }
    if let Some(b) = value::<Backbone>(m, "backbone")? {
        schema::set_at(
            &mut partial,
            &["policy", "backbone"],
            ensemble_racer::json::to_value(&b),
        );
    }
    if let Some(w) = value::<EnsembleWeights>(m, "ensemble-weights")? {
        schema::set_at(
            &mut partial,
            &["policy", "ensemble_weights"],
            ensemble_racer::json::to_value(&w),
        );
    }
    if let Some(f) = value::<FeatureSet>(m, "features")? {
        partial["features"] = ensemble_racer::json::to_value(&f);
    }
    fill_dependent_defaults(&mut partial, method);
    config_from_value(partial, Some(method)).map_err(|e| match &file {
        Some(path) => usage(format!("--config {path}: {e}")),
        None => CliError::from(e),
    })
}

/// The value of the whole-number field `f`'s option, read as an integer and checked against the
/// field's range exactly: `--seed 9007199254740993` is refused, not rounded to a float that
/// passes. An optional field's 0 is `null` (off).
fn int_field(m: &ArgMatches, f: &FieldSpec) -> Result<Option<Value>, CliError> {
    let Some(s) = m.get_one::<String>(f.flag) else {
        return Ok(None);
    };
    // Every whole-number field's bounds are whole numbers below 2^53: exact as f64.
    let (lo, hi) = (f.min as i128, f.max as i128);
    match s.parse::<i128>() {
        Ok(0) if f.optional => return Ok(Some(Value::Null)),
        Ok(n) if (lo..=hi).contains(&n) => {
            if let Ok(n) = i64::try_from(n) {
                return Ok(Some(Value::from(n)));
            }
        }
        _ => {}
    }
    let lo = if f.optional && lo == 0 {
        "0 (exclusive)".to_string()
    } else {
        lo.to_string()
    };
    let off = if f.optional { " (or 0 for off)" } else { "" };
    Err(usage(format!(
        "--{} must be a whole number from {lo} to {hi}{off}, got {}",
        f.flag,
        excerpt(s)
    )))
}
