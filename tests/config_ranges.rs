//! Every number of the training configuration has a declared range: the configuration's serde
//! fields, traced from its `Deserialize` (so a field added to any config struct is seen), each
//! name a path in `config::schema::FIELDS` or `config::schema::LIMITS`, with matching kind (whole
//! numbers as integers, optional as `Option`, lists as lists).
#![cfg(not(target_arch = "wasm32"))]

use ensemble_racer::config::features::FeatureSet;
use ensemble_racer::config::preset::{Backbone, EnsembleWeights};
use ensemble_racer::config::schema::{FieldSpec, FIELDS, LIMITS};
use ensemble_racer::config::stages::StageReward;
use ensemble_racer::config::{Method, TrainConfig};
use ensemble_racer::env::reward::AngleTerm;
use serde_reflection::{ContainerFormat, Format, Registry, Tracer, TracerConfig};

/// A number the configuration holds: its path and what kind it is.
#[derive(Debug)]
struct Number {
    path: Vec<String>,
    int: bool,
    optional: bool,
    list: bool,
}

fn numbers(format: &Format, registry: &Registry, path: &mut Vec<String>, out: &mut Vec<Number>) {
    let int = |f: &Format| {
        matches!(
            f,
            Format::I8
                | Format::I16
                | Format::I32
                | Format::I64
                | Format::U8
                | Format::U16
                | Format::U32
                | Format::U64
        )
    };
    let number = |f: &Format| int(f) || matches!(f, Format::F32 | Format::F64);
    let (inner, optional, list) = match format {
        Format::Option(f) => (f.as_ref(), true, false),
        Format::Seq(f) => (f.as_ref(), false, true),
        f => (f, false, false),
    };
    if number(inner) {
        out.push(Number {
            path: path.clone(),
            int: int(inner),
            optional,
            list,
        });
        return;
    }
    if let Format::TypeName(name) = inner {
        if let Some(ContainerFormat::Struct(fields)) = registry.get(name) {
            for field in fields {
                path.push(field.name.clone());
                numbers(&field.value, registry, path, out);
                path.pop();
            }
        }
    }
}

fn traced() -> Vec<Number> {
    let mut tracer = Tracer::new(TracerConfig::default());
    // The enums first, each traced through all its variants (a new enum in the configuration
    // fails below with `MissingVariants` naming it: add it here).
    tracer.trace_simple_type::<AngleTerm>().unwrap();
    tracer.trace_simple_type::<Backbone>().unwrap();
    tracer.trace_simple_type::<EnsembleWeights>().unwrap();
    tracer.trace_simple_type::<FeatureSet>().unwrap();
    tracer.trace_simple_type::<Method>().unwrap();
    tracer.trace_simple_type::<StageReward>().unwrap();
    let (format, _) = tracer.trace_simple_type::<TrainConfig>().unwrap();
    let registry = tracer.registry().unwrap();
    let mut out = Vec::new();
    numbers(&format, &registry, &mut Vec::new(), &mut out);
    out
}

fn spec(path: &[String]) -> Option<&'static FieldSpec> {
    FIELDS
        .iter()
        .chain(LIMITS)
        .find(|f| f.path.iter().copied().eq(path.iter().map(String::as_str)))
}

#[test]
fn every_number_of_the_configuration_has_a_range_of_its_kind() {
    let found = traced();
    assert!(found.len() > 30, "the trace found {} numbers", found.len());
    let mut missing = Vec::new();
    for n in &found {
        let name = n.path.join(".");
        let Some(f) = spec(&n.path) else {
            missing.push(name);
            continue;
        };
        assert_eq!(f.int, n.int, "{name}: whole-number flag");
        assert_eq!(f.each, n.list, "{name}: list flag");
        assert!(
            f.min <= f.max && f.min.is_finite() && f.max.is_finite(),
            "{name}"
        );
        // An optional number's range starts at 0 (its "off"); a required one may not be
        // optional in the schema.
        assert!(
            !f.optional || n.optional,
            "{name}: optional in the schema only"
        );
    }
    assert!(missing.is_empty(), "numbers without a range: {missing:?}");
    // And the lists name nothing the configuration does not have.
    for f in FIELDS.iter().chain(LIMITS) {
        assert!(
            found
                .iter()
                .any(|n| n.path.iter().map(String::as_str).eq(f.path.iter().copied())),
            "the schema names {:?}, which the configuration does not have",
            f.path
        );
    }
}
