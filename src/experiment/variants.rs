//! The rows of Table V: each method with its settings ([`Variant`]), and one training seed of
//! one row trained and evaluated ([`train_and_evaluate`]) into a [`Run`].

use crate::agent::eval::Driver;
use crate::agent::{evaluate, EvalConfig, EvalReport, Policy};
use crate::config::features::FeatureSet;
use crate::config::preset::{Backbone, EnsembleWeights, Method};
use crate::config::{TrainConfig, TrainError};
use crate::train::checkpoint::{train_to_end, BestKeeper, DEFAULT_VALIDATION_SEED};
use crate::train::{EpisodeLog, Trainer};

/// One row of the table: a method and its settings.
#[derive(Clone, Debug)]
pub struct Variant {
    /// Short file-safe name (`sensor`, `ensemble-td3-lookahead`, …).
    pub key: String,
    /// The row label.
    pub label: String,
    /// The paper's row (reward, length, speed), if it has one.
    pub paper: Option<(f64, f64, f64)>,
    /// Training configuration (seed fields are overwritten per run).
    pub config: TrainConfig,
    /// Track seed of training seed S: `track_seed_base + S`.
    pub track_seed_base: u64,
    /// Keep the best agent on validation tracks (as `racer train --keep-best`), if set.
    pub keep_best: Option<KeepBest>,
}

/// `racer train --keep-best E --validate-episodes V --validate-seed S` as a table row's setting.
#[derive(Clone, Copy, Debug, PartialEq, crate::json::ToJson, crate::json::FromJson)]
pub struct KeepBest {
    /// Validate every this many episodes.
    pub every: u32,
    /// Validation tracks.
    pub episodes: u32,
    /// Seed of the first validation track.
    pub seed_start: u64,
}

/// The paper's five rows plus the §VII extensions and the laps recipe. `episodes` is the paper
/// rows' budget (400 by default); two rows scale it: the CNN, which trains ~20× slower per step,
/// gets 5/8 of it (250 at the default) and the laps recipe 5/2 (its 1000).
pub fn variants(episodes: u32) -> Vec<Variant> {
    let with = |m: Method| {
        let mut c = TrainConfig::preset(m);
        c.episodes = episodes;
        if m == Method::Multistage {
            c.stages.stage_switch = Some(episodes / 2);
        }
        c
    };
    let mut td3 = with(Method::Ensemble);
    td3.policy.backbone = Backbone::Td3;
    let mut learned = with(Method::Ensemble);
    learned.policy.ensemble_weights = EnsembleWeights::Learned;
    let mut td3_look = td3.clone();
    td3_look.features = FeatureSet::Lookahead;
    let row =
        |key: &str, label: &str, paper: Option<(f64, f64, f64)>, config: TrainConfig| Variant {
            key: key.into(),
            label: label.into(),
            paper,
            config,
            track_seed_base: 1000,
            keep_best: None,
        };
    // The laps recipe as docs/results.md trains it with `racer train --method laps --episodes
    // 1000 --seed S --keep-best 25`, with `racer train`'s track seed S + 1, so at the default
    // budget the table's runs are those agents.
    let mut laps = TrainConfig::preset(Method::Laps);
    laps.episodes = episodes.saturating_mul(5) / 2;
    vec![
        row(
            "cnn",
            "CNN baseline",
            Some((23313.0, 104.0, 25.6)),
            TrainConfig {
                episodes: (episodes.saturating_mul(5) / 8).max(1),
                ..with(Method::Cnn)
            },
        ),
        row(
            "sensor",
            "Sensor net baseline",
            Some((40593.0, 201.0, 35.0)),
            with(Method::Sensor),
        ),
        row(
            "bootstrap",
            "Bootstrapping",
            Some((42536.0, 220.0, 36.0)),
            with(Method::Bootstrap),
        ),
        row(
            "multistage",
            "Multistage training + bootstrapping",
            Some((50277.0, 306.0, 28.0)),
            with(Method::Multistage),
        ),
        row(
            "ensemble",
            "Ensemble + bootstrapping",
            Some((77162.0, 331.0, 28.0)),
            with(Method::Ensemble),
        ),
        row(
            "ensemble-td3",
            "Ensemble + bootstrapping, TD3 backbone (ours)",
            None,
            td3,
        ),
        row(
            "ensemble-learned",
            "Ensemble + bootstrapping, learned weights (ours)",
            None,
            learned,
        ),
        row(
            "ensemble-td3-lookahead",
            "Ensemble + TD3 + lookahead sensors (ours, not in the paper)",
            None,
            td3_look,
        ),
        Variant {
            track_seed_base: 1,
            keep_best: Method::Laps.recipe_keep_best().map(|every| KeepBest {
                every,
                episodes: 20,
                seed_start: DEFAULT_VALIDATION_SEED,
            }),
            ..row(
                "laps",
                "Laps recipe: TD3 + track features + progress reward (ours, not in the paper)",
                None,
                laps,
            )
        },
    ]
}

/// One trained and evaluated agent.
#[derive(Clone, Debug, crate::json::ToJson, crate::json::FromJson)]
pub struct Run {
    /// Training seed.
    pub seed: u64,
    /// Every training episode.
    pub history: Vec<EpisodeLog>,
    /// Evaluation on the unseen tracks.
    pub eval: EvalReport,
    /// Wall time of training, s.
    pub train_s: f64,
    /// The evaluation settings the run was evaluated with (runs cached before this field was
    /// recorded used the default: 100 tracks from seed 0 with grass termination).
    #[json(default)]
    pub eval_config: EvalConfig,
    /// The validation the agent was kept by, if the row keeps the best (`None` in runs cached
    /// before this field was recorded: those rows kept none).
    #[json(default)]
    pub keep_best: Option<KeepBest>,
    /// The trained agent file (JSON), so the best runs can be shipped as pretrained agents.
    #[json(skip)]
    pub agent_json: String,
}

/// Trains `variant` with `seed` and evaluates it.
pub fn train_and_evaluate(
    variant: &Variant,
    seed: u64,
    eval: &EvalConfig,
    now: &dyn Fn() -> f64,
) -> Result<Run, TrainError> {
    let cfg = run_config(variant, seed);
    let start = now();
    let mut trainer = Trainer::new(cfg.clone())?;
    let mut keeper = match variant.keep_best {
        Some(k) => Some(BestKeeper::new(k.every, k.episodes, k.seed_start)?),
        None => None,
    };
    train_to_end(&mut trainer, keeper.as_mut(), |_, _, _| {
        Ok::<(), TrainError>(())
    })?;
    let train_s = now() - start;
    let (mut file, mut driver) = match keeper.as_ref().and_then(|k| k.best()) {
        Some((_, kept)) => {
            let policy = Policy::from_weights(&kept.weights)?;
            (kept.clone(), Driver::from_file(kept, policy))
        }
        None => (trainer.agent_file()?, trainer.driver()?),
    };
    let report = evaluate(&mut driver, eval)?;
    let mut summary_eval = report.clone();
    summary_eval.per_episode.clear();
    file.summary.evaluation = Some(summary_eval);
    Ok(Run {
        seed,
        history: trainer.history().to_vec(),
        eval: report,
        train_s,
        eval_config: eval.clone(),
        keep_best: variant.keep_best,
        agent_json: file.to_json()?,
    })
}

/// The training configuration `variant` resolves to for `seed`: what the cache must match.
pub fn run_config(variant: &Variant, seed: u64) -> TrainConfig {
    let mut cfg = variant.config.clone();
    cfg.seed = seed;
    cfg.track_seed = variant.track_seed_base + seed;
    cfg
}
