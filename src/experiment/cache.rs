//! The run cache: every finished run of `racer table5` is saved under `<out>/runs/` as a pair,
//! its record `<key>-seed<S>.json` and its agent file `<key>-seed<S>.agent.json`, each written
//! atomically, the agent first.
//!
//! The record (format 2) is the run's result plus `format` (2), `config` (the whole training
//! configuration of its agent), `agent_sha256` (the SHA-256 of the agent file's bytes) and
//! `record_sha256` (the SHA-256 of the record's own bytes with that value written as 64 zeros).
//! A record is used only when both hashes check and its configuration, evaluation and
//! validation are exactly what a new run would use. Anything else (a record of an older racer,
//! which names no hash; another run's agent beside it; a damaged or cut-off file) is not
//! cached, and [`load_cached_run`] says why in one line.
//!
//! A save holds an exclusive lock on the `runs/` folder (`flock`) while it writes the pair, and
//! a read holds a shared one, so concurrent writers of one job leave the last writer's whole
//! pair and a reader never meets one writer's record beside another's agent. Where the folder
//! cannot be locked (some network file systems) the pair is written unlocked; a mixed pair can
//! then be left behind, and it is read as not cached, since the agent's hash disagrees.

use std::fs::File;
use std::path::{Path, PathBuf};

use super::sha256::sha256_hex;
use super::variants::{run_config, Run, Variant};
use crate::agent::{AgentFile, EvalConfig};
use crate::config::json::MAX_JSON_BYTES;
use crate::config::TrainConfig;

/// The record format this build writes and reads (records without a `format` are the first,
/// which named no hashes).
pub const RECORD_FORMAT: u32 = 2;

/// How the record's own hash starts in its text.
const OWN_HASH_KEY: &str = "\"record_sha256\":\"";

/// The value `record_sha256` has while the record's hash is computed.
const ZERO_HASH: &str = "0000000000000000000000000000000000000000000000000000000000000000";

/// Where a run's cached record lives: `<out>/runs/<key>-seed<S>.json`.
pub fn run_cache_path(out_dir: &Path, key: &str, seed: u64) -> PathBuf {
    out_dir.join("runs").join(format!("{key}-seed{seed}.json"))
}

/// Where the agent file of the record at `record` lives: `<key>-seed<S>.agent.json` beside it.
pub fn agent_path(record: &Path) -> PathBuf {
    record.with_extension("agent.json")
}

/// A record as it is written: the format, the hashes and the configuration, then the run.
#[derive(crate::json::ToJson)]
struct RecordOut<'a> {
    format: u32,
    record_sha256: &'a str,
    agent_sha256: String,
    config: &'a TrainConfig,
    #[json(flatten)]
    run: &'a Run,
}

/// The fields of a record beside the run's own (all absent in a first-format record).
#[derive(crate::json::FromJson)]
struct RecordHead {
    format: Option<u32>,
    record_sha256: Option<String>,
    agent_sha256: Option<String>,
    config: Option<TrainConfig>,
}

/// Where the value of a record's first `record_sha256` is in its text (`None`: there is no
/// `record_sha256` followed by 64 characters).
fn own_hash_range(text: &str) -> Option<std::ops::Range<usize>> {
    let at = text.find(OWN_HASH_KEY)? + OWN_HASH_KEY.len();
    text.get(at..at + ZERO_HASH.len())?;
    Some(at..at + ZERO_HASH.len())
}

/// The SHA-256 a record's text must carry as `record_sha256`: of its bytes with that value
/// replaced by zeros (`None`: the text has no `record_sha256` of 64 characters).
pub fn record_hash(text: &str) -> Option<String> {
    let at = own_hash_range(text)?.start;
    let mut zeroed = String::with_capacity(text.len());
    zeroed.push_str(&text[..at]);
    zeroed.push_str(ZERO_HASH);
    zeroed.push_str(&text[at + ZERO_HASH.len()..]);
    Some(sha256_hex(zeroed.as_bytes()))
}

/// The SHA-256 of an agent file's bytes, as a record names it in `agent_sha256`.
pub fn agent_hash(agent_json: &str) -> String {
    sha256_hex(agent_json.as_bytes())
}

/// A parse error as one line, quoting at most 60 characters of what it read.
fn unreadable(e: &str) -> String {
    let said: String = e
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    format!("unreadable ({})", crate::text::excerpt(&said))
}

/// The text of the file at `path`: `Ok(None)` if there is none; an error (naming the path) if
/// it is not a file, is longer than [`MAX_JSON_BYTES`] or is not UTF-8.
fn read_text(path: &Path) -> Result<Option<String>, String> {
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(format!("{}: {e}", path.display())),
    };
    if !meta.is_file() {
        return Err(format!("{} is not a file", path.display()));
    }
    if meta.len() > MAX_JSON_BYTES as u64 {
        return Err(format!(
            "{}: {} bytes is longer than the {MAX_JSON_BYTES} this reads",
            path.display(),
            meta.len()
        ));
    }
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    String::from_utf8(bytes)
        .map(Some)
        .map_err(|_| format!("{} is not UTF-8 text", path.display()))
}

/// The `runs/` folder `dir` locked, shared or exclusive, for as long as the file lives; `None`
/// where it cannot be (the folder is missing, or its file system has no locks).
fn lock(dir: &Path, exclusive: bool) -> Option<File> {
    let folder = File::open(dir).ok()?;
    let locked = if exclusive {
        folder.lock()
    } else {
        folder.lock_shared()
    };
    locked.ok().map(|()| folder)
}

/// The run in `text`, a record of `variant` with `seed`, and the hash it names for its agent,
/// if it is a whole format 2 record of the run `want` with `eval`; otherwise why not.
fn read_record(
    text: &str,
    variant: &Variant,
    seed: u64,
    want: &TrainConfig,
    eval: &EvalConfig,
) -> Result<(Run, String), String> {
    let value = crate::config::json::strict_fields(text).map_err(|e| unreadable(&e))?;
    let head: RecordHead = crate::json::from_value(&value).map_err(|e| unreadable(&e.message))?;
    match head.format {
        Some(RECORD_FORMAT) => {}
        None => {
            return Err(format!(
                "a record of an older racer: it names no hash of its agent (format {RECORD_FORMAT} records do)"
            ))
        }
        Some(f) => {
            return Err(format!(
                "record format {f}; this build reads format {RECORD_FORMAT}"
            ))
        }
    }
    let (Some(own), Some(agent), Some(config)) =
        (head.record_sha256, head.agent_sha256, head.config)
    else {
        return Err("incomplete: a record names its record_sha256, agent_sha256 and config".into());
    };
    if record_hash(text).as_deref() != Some(own.as_str()) {
        return Err("damaged: its content does not match its record_sha256".into());
    }
    let run: Run = crate::json::from_value(&value).map_err(|e| unreadable(&e.message))?;
    if run.seed != seed {
        return Err(format!("a record of seed {}, not {seed}", run.seed));
    }
    if config != *want {
        return Err("trained with another configuration".into());
    }
    if run.eval_config != *eval {
        return Err("evaluated with other settings".into());
    }
    if run.keep_best != variant.keep_best {
        return Err("kept by another validation".into());
    }
    Ok((run, agent))
}

/// The agent file at `path`, if its bytes hash to `sha256` and it is an agent trained with
/// `want`; otherwise why not.
fn read_agent(path: &Path, sha256: &str, want: &TrainConfig) -> Result<String, String> {
    let text = match read_text(path) {
        Ok(Some(t)) => t,
        Ok(None) => return Err(format!("its agent file {} is missing", path.display())),
        Err(e) => return Err(format!("its agent file {e}")),
    };
    if agent_hash(&text) != sha256 {
        return Err(format!(
            "its agent file {} is not the agent it was saved with (another run's, or changed since)",
            path.display()
        ));
    }
    let (file, _) = AgentFile::from_json(&text).map_err(|e| format!("its agent file: {e}"))?;
    if file.config != *want {
        return Err("its agent was trained with another configuration".into());
    }
    Ok(text)
}

/// A cached run of `variant` with `seed`, if an earlier `racer table5` saved one whose record
/// and agent file agree (see the module docs), trained with exactly the configuration this run
/// would use and evaluated with `eval`. Otherwise `Err` says in one line why the entry is not
/// used (`Ok(None)`: there is none).
pub fn load_cached_run(
    out_dir: &Path,
    variant: &Variant,
    seed: u64,
    eval: &EvalConfig,
) -> Result<Option<Run>, String> {
    let path = run_cache_path(out_dir, &variant.key, seed);
    let _lock = path.parent().and_then(|dir| lock(dir, false));
    let Some(text) = read_text(&path)? else {
        return Ok(None);
    };
    let stale = |why: String| format!("{}: {why}", path.display());
    let want = run_config(variant, seed);
    let (mut run, agent_sha256) = read_record(&text, variant, seed, &want, eval).map_err(stale)?;
    run.agent_json = read_agent(&agent_path(&path), &agent_sha256, &want).map_err(stale)?;
    Ok(Some(run))
}

/// The record of `run` as [`save_run`] writes it, for its agent file `run.agent_json` trained
/// with `config`.
pub fn record_text(run: &Run, config: &TrainConfig) -> Result<String, String> {
    let unsealed = crate::json::to_string(&RecordOut {
        format: RECORD_FORMAT,
        record_sha256: ZERO_HASH,
        agent_sha256: agent_hash(&run.agent_json),
        config,
        run,
    });
    let (Some(own), Some(range)) = (record_hash(&unsealed), own_hash_range(&unsealed)) else {
        return Err("a record without its record_sha256".into());
    };
    let mut sealed = unsealed;
    sealed.replace_range(range, &own);
    Ok(sealed)
}

/// Saves a run (agent file, then record) so an interrupted `racer table5` resumes where it was,
/// holding the `runs/` folder's exclusive lock while it writes (see the module docs).
pub fn save_run(out_dir: &Path, key: &str, run: &Run) -> Result<(), String> {
    let path = run_cache_path(out_dir, key, run.seed);
    let dir = out_dir.join("runs");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let (file, _) =
        AgentFile::from_json(&run.agent_json).map_err(|e| format!("the agent to cache: {e}"))?;
    let record = record_text(run, &file.config)?;
    let agent = agent_path(&path);
    let _lock = lock(&dir, true);
    crate::files::write_atomic(&agent, run.agent_json.as_bytes())
        .map_err(|e| format!("{}: {e}", agent.display()))?;
    crate::files::write_atomic(&path, record.as_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))
}
