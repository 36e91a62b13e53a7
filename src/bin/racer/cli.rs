//! The command line's shape: every command and option with its help text, in one place.
//! `racer train`'s training options are not written here but generated from the
//! configuration's schema (`config::schema::FIELDS`): flag, unit, range and help.

use clap::{Arg, ArgAction, Command};

use ensemble_racer::agent::{DEVELOPMENT_TRACKS, TEST_SET};
use ensemble_racer::config::features::FeatureSet;
use ensemble_racer::config::preset::{Backbone, EnsembleWeights};
use ensemble_racer::config::schema::FIELDS;
use ensemble_racer::config::Method;
use ensemble_racer::train::checkpoint::DEFAULT_VALIDATION_SEED;

/// An option that takes a value. Negative numbers are taken as values, so that `--seed -4` is
/// refused by the number's own check ("--seed '-4': …"), not as an unknown option.
fn opt(name: &'static str, value: &'static str, help: impl Into<String>) -> Arg {
    Arg::new(name)
        .long(name)
        .value_name(value)
        .help(help.into())
        .allow_negative_numbers(true)
}

/// An option that takes no value.
fn flag(name: &'static str, help: impl Into<String>) -> Arg {
    Arg::new(name)
        .long(name)
        .help(help.into())
        .action(ArgAction::SetTrue)
}

/// The names of `all`, comma-separated, for a help line.
fn names<T: Copy>(all: &[T], name: fn(T) -> &'static str) -> String {
    all.iter().map(|&x| name(x)).collect::<Vec<_>>().join(", ")
}

/// `racer train`: its own options, then one option per field of the configuration's schema.
fn train_command() -> Command {
    let mut cmd = Command::new("train")
        .about("Train an agent and write its file (progress on stderr)")
        .arg(
            opt(
                "method",
                "M",
                format!(
                    "The method and its preset: {} (laps is ours: TD3, track features, progress reward)",
                    names(&Method::ALL, Method::name)
                ),
            )
            .required(true),
        )
        .arg(opt("out", "FILE", "Where the agent file goes (written atomically)").required(true))
        .arg(opt(
            "config",
            "FILE",
            "A partial configuration (JSON object): fields left out come from the method's preset; options below override it",
        ))
        .arg(opt("log", "FILE", "One JSON line per episode (and per validation), flushed as written; replaces FILE when the run succeeds"))
        .arg(opt("init", "AGENT", "Go on training this agent file (its weights and learner state)"))
        .arg(opt("backbone", "B", format!("Learning algorithm: {}", names(&Backbone::ALL, Backbone::name))))
        .arg(opt("features", "F", format!("What the nets see: {}", names(&FeatureSet::ALL, FeatureSet::name))))
        .arg(opt(
            "ensemble-weights",
            "W",
            format!("How the ensemble combines its actors: {}", names(&EnsembleWeights::ALL, EnsembleWeights::name)),
        ))
        .arg(opt("track-seed", "T", "Seed of the first training track [default: --seed + 1]"))
        .arg(opt("keep-best", "E", "Drive the validation tracks every E episodes (no grass termination) and write the best agent to --out [default: the method's recipe: 25 for laps, off for the paper's methods; 0 = off]"))
        .arg(opt("validate-episodes", "N", "Validation tracks [default: 20]"))
        .arg(opt("validate-seed", "S", format!("Seed of the first validation track [default: {DEFAULT_VALIDATION_SEED}]")));
    for f in FIELDS {
        let value = match (f.unit, f.int) {
            ("", true) => "N",
            ("", false) => "X",
            (unit, _) => unit,
        };
        let help = match f.flag {
            "episodes" => format!("{} Default: the method's preset (its recipe)", f.help()),
            "seed" => format!("{} Default: the method's preset (0)", f.help()),
            _ => f.help(),
        };
        cmd = cmd.arg(opt(f.flag, value, help));
    }
    cmd
}

/// `racer` and its commands.
pub fn cli() -> Command {
    Command::new("racer")
        .version(env!("CARGO_PKG_VERSION"))
        .about("ensemble-racer's command line: the CarRacing environment, training, evaluation, benchmarks and Table V")
        .subcommand_required(true)
        .subcommand(
            Command::new("track")
                .about("One track's summary as JSON")
                .arg(opt("seed", "S", "Track seed").required(true)),
        )
        .subcommand(
            Command::new("rollout")
                .about("Step one car through CSV actions (steer,gas,brake per line); one JSON object per step, written as it happens")
                .arg(opt("seed", "S", "Track seed").required(true))
                .arg(opt("actions", "FILE", "The actions [default: standard input]")),
        )
        .subcommand(train_command())
        .subcommand(
            Command::new("eval")
                .about("Evaluate an agent file on unseen tracks, without exploration noise")
                .arg(opt("agent", "FILE", "The agent file").required(true))
                .arg(opt("episodes", "N", format!("Tracks [default: {}, the development {}]", DEVELOPMENT_TRACKS.episodes, DEVELOPMENT_TRACKS.describe())))
                .arg(opt("seed", "S", format!("Seed of the first track [default: {}]", DEVELOPMENT_TRACKS.seed_start)).conflicts_with("test-set"))
                .arg(flag("test-set", format!("Evaluate on the test set, {}, which no development touched (the published numbers)", TEST_SET.describe())))
                .arg(flag("json", "The summary as one JSON object"))
                .arg(flag("per-episode", "One JSON line per episode before the summary"))
                .arg(flag("no-grass-termination", "Episodes go on when the car leaves the road (as gym scores them)")),
        )
        .subcommand(
            Command::new("bench")
                .about("The environment's, the learners' or their kernels' speed on this machine, with the CPU's vector features and the kernel path taken (RACER_KERNELS=reference|avx2|avx512 forces one)")
                .arg(
                    Arg::new("what")
                        .required(true)
                        .value_parser(["env", "learn", "kernels", "profile"])
                        .help("env, learn, kernels (Adam and the matrix products) or profile (where each learner's update goes; a build with --features profile: make profile)"),
                )
                .arg(flag("json", "One JSON object"))
                .arg(opt("seconds", "T", "How long each measurement runs [default: 3]"))
                .arg(
                    Arg::new("clock")
                        .long("clock")
                        .value_name("wall|cpu")
                        .value_parser(["wall", "cpu"])
                        .help("Time by the wall clock, or by this thread's CPU time (Linux) [default: wall]"),
                ),
        )
        .subcommand(
            Command::new("plot")
                .about("Validation gym score and laps against wall time of `racer train --keep-best --log` runs, as a PNG")
                .arg(opt("logs", "A.jsonl,B.jsonl", "The runs' logs").required(true))
                .arg(opt("out", "FILE.png", "The image").required(true))
                .arg(opt("names", "a,b", "The runs' names in the legend [default: the paths]")),
        )
        .subcommand(
            Command::new("table5")
                .about("Train and evaluate every method over several seeds and write docs/table5.md; finished runs are cached in <out>/runs/ and reused")
                .arg(opt("seeds", "N", "Training seeds of each paper row [default: 3]"))
                .arg(opt("extension-seeds", "N", "Training seeds of each row that is not the paper's [default: 1]"))
                .arg(opt("row-seeds", "KEY=N,…", "Rows trained with their own number of training seeds, e.g. cnn=5,laps=10 (the others keep --seeds or --extension-seeds)"))
                .arg(opt("episodes", "N", "Training episodes of the paper rows (the CNN gets 5/8, laps 5/2) [default: 400]"))
                .arg(opt("eval-episodes", "N", format!("Evaluation tracks from seed {} [default: {}]", DEVELOPMENT_TRACKS.seed_start, DEVELOPMENT_TRACKS.episodes)))
                .arg(opt("methods", "a,b,..", "Only these rows"))
                .arg(opt("out", "DIR", "Where table5.md and runs/ are [default: docs]"))
                .arg(opt("threads", "N", "Jobs run at once [default: 2]"))
                .arg(flag("report-only", "Train nothing: build the report from the cached runs; with any job missing, name them, write no report and exit 1"))
                .arg(flag("allow-missing", "With --report-only: write the report without the missing jobs, naming them on stderr, instead of failing").requires("report-only"))
                .arg(flag("test-set", "With --report-only: evaluate every cached agent again on the test set (100 tracks no development touched) and write table5-test-set.md instead").requires("report-only"))
                .arg(flag("list-jobs", "Print one line per job (name, cache file, state) and stop"))
                .arg(opt("job", "NAME", "Run only this job (method:seed, as --list-jobs names it) and write its cache entry; no report")),
        )
}
