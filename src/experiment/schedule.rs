//! The plan of a Table V run, one job per row and training seed, and the scheduler that works
//! through jobs on a few threads. Each job is independent and writes only its own cache entry,
//! so jobs may also run as separate processes, on separate machines, in any order
//! (`racer table5 --job`), and a report built from the entries is the same either way.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use super::cache::{load_cached_run, run_cache_path, save_run};
use super::variants::{train_and_evaluate, variants, Run, Variant};
use crate::agent::EvalConfig;

/// One training run of the table: a row (index into [`Plan::variants`]) and a training seed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Job {
    /// Index of the row in [`Plan::variants`].
    pub variant: usize,
    /// Training seed.
    pub seed: u64,
}

/// What became of a job.
#[derive(Debug)]
pub enum Outcome {
    /// Trained now or read from the cache.
    Done(Box<Run>),
    /// Training or saving failed; the message says why.
    Failed(String),
    /// Not in the cache, and the plan was only to read the cache.
    Missing,
}

/// What [`Plan::run`] reports of a job while it works, from the thread that runs the job.
#[derive(Debug)]
pub enum Event<'a> {
    /// The job's cache entry is not used, for the reason given; the job trains afresh.
    Retraining(&'a str),
    /// The job has finished.
    Finished(&'a Outcome),
}

/// Every job of a Table V run and where its cache lives.
pub struct Plan {
    /// The rows, in table order.
    pub variants: Vec<Variant>,
    /// Every job: each paper row gets every seed, each extension row (no paper numbers) the
    /// first `extension_seeds` (they are the slowest to train).
    pub jobs: Vec<Job>,
    /// How every agent is evaluated.
    pub eval: EvalConfig,
    /// The folder with `runs/` (the cache) and `table5.md`.
    pub out_dir: PathBuf,
}

/// A finished table: each row with its done runs, and the jobs that failed or are missing.
pub struct Table {
    /// Rows with at least one done run, in table order.
    pub rows: Vec<(Variant, Vec<Run>)>,
    /// Jobs that failed, by name, with why.
    pub failed: Vec<(String, String)>,
    /// Jobs with no cache entry, by name.
    pub missing: Vec<String>,
}

impl Plan {
    /// The plan for `seeds` training seeds (`extension_seeds` for the extension rows), the paper
    /// rows' `episodes`, `methods` (row keys; `None` for all) and `eval`.
    pub fn new(
        episodes: u32,
        seeds: u64,
        extension_seeds: u64,
        methods: Option<&[&str]>,
        eval: EvalConfig,
        out_dir: &Path,
    ) -> Result<Plan, String> {
        let mut all = variants(episodes);
        if let Some(wanted) = methods {
            if let Some(bad) = wanted.iter().find(|w| !all.iter().any(|v| v.key == **w)) {
                return Err(format!(
                    "--methods: unknown '{bad}' (known: {})",
                    all.iter()
                        .map(|v| v.key.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
            all.retain(|v| wanted.contains(&v.key.as_str()));
        }
        let jobs = (0..seeds)
            .flat_map(|seed| (0..all.len()).map(move |variant| Job { variant, seed }))
            .filter(|j| all[j.variant].paper.is_some() || j.seed < extension_seeds)
            .collect();
        Ok(Plan {
            variants: all,
            jobs,
            eval,
            out_dir: out_dir.to_path_buf(),
        })
    }

    /// The same plan with the rows named in `counts` (`(key, seeds)`) trained with their own
    /// number of training seeds (`racer table5 --row-seeds cnn=5,laps=10`); every other row keeps
    /// `seeds` (a paper row) or `extension_seeds`. A key that is not a row of the plan is refused.
    pub fn with_row_seeds(
        mut self,
        counts: &[(String, u64)],
        seeds: u64,
        extension_seeds: u64,
    ) -> Result<Plan, String> {
        if let Some((bad, _)) = counts
            .iter()
            .find(|(k, _)| !self.variants.iter().any(|v| &v.key == k))
        {
            return Err(format!(
                "--row-seeds: '{}' is not a row of this table",
                crate::text::excerpt(bad)
            ));
        }
        let count = |v: &Variant| {
            counts
                .iter()
                .find(|(k, _)| *k == v.key)
                .map(|(_, n)| *n)
                .unwrap_or(if v.paper.is_some() {
                    seeds
                } else {
                    extension_seeds
                })
        };
        let most = self.variants.iter().map(count).max().unwrap_or(0);
        let variants = &self.variants;
        self.jobs = (0..most)
            .flat_map(|seed| (0..variants.len()).map(move |variant| Job { variant, seed }))
            .filter(|j| j.seed < count(&variants[j.variant]))
            .collect();
        Ok(self)
    }

    /// A job's name, `key:seed` (`cnn:3`), as `--list-jobs` prints it and `--job` takes it.
    pub fn name(&self, job: Job) -> String {
        format!("{}:{}", self.variants[job.variant].key, job.seed)
    }

    /// The job named `name` (see [`Plan::name`]).
    pub fn find(&self, name: &str) -> Result<Job, String> {
        self.jobs
            .iter()
            .copied()
            .find(|&j| self.name(j) == name)
            .ok_or_else(|| {
                format!(
                    "no job '{}' in this plan (racer table5 --list-jobs with the same options lists them)",
                    crate::text::excerpt(name)
                )
            })
    }

    /// Where `job`'s cache entry is.
    pub fn cache_path(&self, job: Job) -> PathBuf {
        run_cache_path(&self.out_dir, &self.variants[job.variant].key, job.seed)
    }

    /// `job`'s cached run if there is a valid one (`Err`: an entry that is not used, and why).
    pub fn cached(&self, job: Job) -> Result<Option<Run>, String> {
        load_cached_run(
            &self.out_dir,
            &self.variants[job.variant],
            job.seed,
            &self.eval,
        )
    }

    /// Works through `jobs` on up to `threads` threads: a job with a valid cache entry is read,
    /// any other is trained, evaluated and saved (with `train` false it is [`Outcome::Missing`]).
    /// `on_event` hears of each job as it goes (see [`Event`]), from the thread that runs it.
    /// The outcomes come back in the order of `jobs`.
    pub fn run(
        &self,
        jobs: &[Job],
        threads: usize,
        train: bool,
        now: &(dyn Fn() -> f64 + Sync),
        on_event: &(dyn Fn(Job, Event) + Sync),
    ) -> Vec<(Job, Outcome)> {
        let next = AtomicUsize::new(0);
        let done = Mutex::new(Vec::with_capacity(jobs.len()));
        std::thread::scope(|scope| {
            for _ in 0..threads.clamp(1, jobs.len().max(1)) {
                scope.spawn(|| loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(&job) = jobs.get(i) else { break };
                    let outcome = self.run_one(job, train, now, on_event);
                    on_event(job, Event::Finished(&outcome));
                    if let Ok(mut d) = done.lock() {
                        d.push((i, job, outcome));
                    }
                });
            }
        });
        let mut done = done.into_inner().unwrap_or_else(|p| p.into_inner());
        done.sort_by_key(|(i, _, _)| *i);
        done.into_iter().map(|(_, j, o)| (j, o)).collect()
    }

    fn run_one(
        &self,
        job: Job,
        train: bool,
        now: &dyn Fn() -> f64,
        on_event: &dyn Fn(Job, Event),
    ) -> Outcome {
        let variant = &self.variants[job.variant];
        match self.cached(job) {
            Ok(Some(run)) => return Outcome::Done(Box::new(run)),
            Ok(None) => {}
            Err(why) if train => on_event(job, Event::Retraining(&why)),
            Err(why) => return Outcome::Failed(why),
        }
        if !train {
            return Outcome::Missing;
        }
        match train_and_evaluate(variant, job.seed, &self.eval, now) {
            Ok(run) => match save_run(&self.out_dir, &variant.key, &run) {
                Ok(()) => Outcome::Done(Box::new(run)),
                Err(e) => Outcome::Failed(format!("could not cache it: {e}")),
            },
            Err(e) => Outcome::Failed(e.to_string()),
        }
    }

    /// The outcomes of [`Plan::run`] grouped into the table's rows.
    pub fn table(&self, outcomes: Vec<(Job, Outcome)>) -> Table {
        let mut rows: Vec<(Variant, Vec<Run>)> = self
            .variants
            .iter()
            .map(|v| (v.clone(), Vec::new()))
            .collect();
        let mut failed = Vec::new();
        let mut missing = Vec::new();
        for (job, outcome) in outcomes {
            match outcome {
                Outcome::Done(run) => rows[job.variant].1.push(*run),
                Outcome::Failed(why) => failed.push((self.name(job), why)),
                Outcome::Missing => missing.push(self.name(job)),
            }
        }
        for (_, runs) in &mut rows {
            runs.sort_by_key(|r| r.seed);
        }
        rows.retain(|(_, runs)| !runs.is_empty());
        Table {
            rows,
            failed,
            missing,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stale_cache_entry_is_reported_before_its_job_trains_afresh() {
        let dir = std::env::temp_dir().join(format!("racer-schedule-{}", std::process::id()));
        let eval = EvalConfig {
            episodes: 1,
            ..EvalConfig::default()
        };
        let mut plan = Plan::new(2, 1, 0, Some(&["sensor"]), eval, &dir).unwrap();
        plan.variants[0].config.warmup_steps = 50;
        plan.variants[0].config.policy.net.buffer_capacity = 2_000;
        let job = plan.jobs[0];
        std::fs::create_dir_all(dir.join("runs")).unwrap();
        std::fs::write(plan.cache_path(job), "not a record").unwrap();
        let heard = Mutex::new(Vec::new());
        let listen = |_: Job, event: Event| {
            heard.lock().unwrap().push(match event {
                Event::Retraining(why) => format!("retraining: {why}"),
                Event::Finished(Outcome::Done(_)) => "done".into(),
                Event::Finished(other) => format!("{other:?}"),
            });
        };
        // Reading the cache only: the entry's fault is the outcome, and nothing trains.
        let read = plan.run(&[job], 1, false, &|| 0.0, &listen);
        assert!(matches!(&read[0].1, Outcome::Failed(why) if why.contains("unreadable")));
        assert!(!heard.lock().unwrap()[0].starts_with("retraining"));
        heard.lock().unwrap().clear();
        let trained = plan.run(&[job], 1, true, &|| 0.0, &listen);
        assert!(matches!(trained[0].1, Outcome::Done(_)));
        let heard = heard.into_inner().unwrap();
        assert_eq!(heard.len(), 2, "{heard:?}");
        assert!(heard[0].starts_with("retraining: ") && heard[0].contains("unreadable"));
        assert_eq!(heard[1], "done");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
