//! The run cache: every finished run of `racer table5` is saved under `<out>/runs/` (its
//! result and its agent file, each written atomically, the agent first) and reused only when
//! it was trained with exactly the configuration, evaluation and validation a new run would use.

use std::path::Path;

use super::variants::{run_config, Run, Variant};
use crate::agent::EvalConfig;

/// Where a run's cached result lives: `<out>/runs/<key>-seed<S>.json` (and `.agent.json`).
pub fn run_cache_path(out_dir: &Path, key: &str, seed: u64) -> std::path::PathBuf {
    out_dir.join("runs").join(format!("{key}-seed{seed}.json"))
}

/// A cached run of `variant` with `seed`, if an earlier `racer table5` saved one that was
/// trained with exactly the configuration this run would use (its agent file's config, read
/// with this build's agent format), and evaluated with `eval`. Otherwise `Err` says why the
/// entry is not used (`Ok(None)`: there is none).
pub fn load_cached_run(
    out_dir: &Path,
    variant: &Variant,
    seed: u64,
    eval: &EvalConfig,
) -> Result<Option<Run>, String> {
    let path = run_cache_path(out_dir, &variant.key, seed);
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(None);
    };
    let stale = |why: String| Err(format!("{}: {why}", path.display()));
    let mut run: Run = match serde_json::from_str(&text) {
        Ok(r) => r,
        Err(e) => return stale(format!("unreadable ({e})")),
    };
    let agent_path = path.with_extension("agent.json");
    let agent_json = match std::fs::read_to_string(&agent_path) {
        Ok(t) => t,
        Err(e) => return stale(format!("its agent file {}: {e}", agent_path.display())),
    };
    let file = match crate::agent::AgentFile::from_json(&agent_json) {
        Ok((f, _)) => f,
        Err(e) => return stale(format!("its agent file: {e}")),
    };
    let want = run_config(variant, seed);
    if file.config != want {
        return stale("trained with another configuration".into());
    }
    if run.eval_config != *eval {
        return stale("evaluated with other settings".into());
    }
    if run.keep_best != variant.keep_best {
        return stale("kept by another validation".into());
    }
    run.agent_json = agent_json;
    Ok(Some(run))
}

/// Saves a run (result and agent file) so an interrupted `racer table5` resumes where it was.
pub fn save_run(out_dir: &Path, key: &str, run: &Run) -> Result<(), String> {
    let path = run_cache_path(out_dir, key, run.seed);
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let json = serde_json::to_string(run).map_err(|e| e.to_string())?;
    // The agent first: a run record is only ever beside a whole agent file.
    let agent = path.with_extension("agent.json");
    crate::files::write_atomic(&agent, run.agent_json.as_bytes())
        .map_err(|e| format!("{}: {e}", agent.display()))?;
    crate::files::write_atomic(&path, json.as_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))
}
