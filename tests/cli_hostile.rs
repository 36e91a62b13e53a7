//! Hostile input to the `racer` command line: endless input files, output paths that cannot be
//! files, arguments that are not UTF-8, agent files with wrong content, a closed standard
//! output and integers past what a float holds. Each is one line on stderr with exit 2 (input)
//! or 1 (a failed run), never a panic, a hang or a growing process. Generated cases go through
//! the library functions the command line uses (`files::read_bounded_from`,
//! `files::check_writable`), in-process.
#![cfg(all(unix, not(target_arch = "wasm32")))]

use std::os::unix::ffi::OsStrExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use ensemble_racer::files::{check_writable, read_bounded_from, same_target, Content, ReadError};
use proptest::prelude::*;

const RACER: &str = env!("CARGO_BIN_EXE_racer");

/// An empty folder of its own for one test, under the system's temporary folder.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("racer-hostile-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

/// Waits for `child` at most `limit`; a child still running then is killed and the test fails.
fn finish_within(mut child: Child, limit: Duration, what: &str) -> Output {
    let start = Instant::now();
    while child.try_wait().expect("racer is waited for").is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what}: still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.wait_with_output().expect("racer's output")
}

/// `racer args`, with nothing on stdin, killed (and the test failed) past `limit`.
fn racer_within(args: &[&str], limit: Duration) -> Output {
    let child = Command::new(RACER)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("racer starts");
    finish_within(child, limit, &format!("{args:?}"))
}

/// Asserts exit `code` and one line on stderr that contains `needle`; returns the line.
fn one_line(out: &Output, code: i32, needle: &str, what: &str) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(code), "{what}: {err}");
    assert_eq!(err.lines().count(), 1, "{what}: one line: {err}");
    assert!(
        err.contains(needle),
        "{what}: expected '{needle}' in: {err}"
    );
    assert!(!err.contains("panicked"), "{what}: {err}");
    err
}

/// `racer args` run by GNU time (when `/usr/bin/time` is there): its output, how long it took
/// (bounded by `limit`) and its peak resident size in kB.
fn racer_measured(args: &[&str], limit: Duration, dir: &Path) -> (Output, Duration, Option<u64>) {
    let time = Path::new("/usr/bin/time");
    let report = dir.join("peak-kb");
    let _ = std::fs::remove_file(&report);
    let mut cmd = if time.exists() {
        let mut c = Command::new(time);
        c.arg("-f").arg("%M").arg("-o").arg(&report).arg(RACER);
        c
    } else {
        Command::new(RACER)
    };
    let start = Instant::now();
    let child = cmd
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("racer starts");
    let out = finish_within(child, limit, &format!("{args:?}"));
    let took = start.elapsed();
    let peak = std::fs::read_to_string(&report)
        .ok()
        .and_then(|s| s.lines().last()?.trim().parse().ok());
    (out, took, peak)
}

/// Largest peak resident size an endless input may cost, kB (100 MB).
const PEAK_KB: u64 = 100_000;

#[test]
fn endless_input_files_are_refused_at_once_in_little_memory() {
    let dir = scratch("zero");
    let out = dir.join("a.json");
    let out = out.to_str().unwrap();
    let png = dir.join("a.png");
    let train = [
        "train",
        "--method",
        "sensor",
        "--episodes",
        "1",
        "--seed",
        "0",
    ];
    let cases: [(Vec<&str>, &str); 5] = [
        (
            [&train[..], &["--out", out, "--config", "/dev/zero"]].concat(),
            "--config /dev/zero: not JSON",
        ),
        (
            [&train[..], &["--out", out, "--init", "/dev/zero"]].concat(),
            "--init /dev/zero: not JSON",
        ),
        (
            vec!["eval", "--agent", "/dev/zero"],
            "--agent /dev/zero: not JSON",
        ),
        (
            vec![
                "plot",
                "--logs",
                "/dev/zero",
                "--out",
                png.to_str().unwrap(),
            ],
            "--logs /dev/zero: not JSON",
        ),
        // Actions are read a line at a time, each line bounded.
        (
            vec!["rollout", "--seed", "1", "--actions", "/dev/zero"],
            "actions line 1: longer than 4096 bytes",
        ),
    ];
    for (args, needle) in cases {
        let (result, took, peak) = racer_measured(&args, Duration::from_secs(2), &dir);
        one_line(&result, 2, needle, &args.join(" "));
        eprintln!("{}: exit 2 in {took:?}, peak {peak:?} kB", args.join(" "));
        if let Some(kb) = peak {
            assert!(kb < PEAK_KB, "{args:?}: peak {kb} kB");
        }
    }
    assert!(!Path::new(out).exists() && !png.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A FIFO at `path` whose writer, a process of its own, writes `first` and then spaces (or
/// zero bytes) for ever.
fn endless_fifo(path: &Path, first: &str, fill: &str) -> Child {
    let made = Command::new("mkfifo")
        .arg(path)
        .status()
        .expect("mkfifo runs");
    assert!(made.success());
    Command::new("sh")
        .arg("-c")
        .arg(r#"exec > "$1"; printf '%s' "$2"; exec tr '\000' "$3" < /dev/zero"#)
        .args(["sh", path.to_str().unwrap(), first, fill])
        .stderr(Stdio::null())
        .spawn()
        .expect("the writer starts")
}

#[test]
fn a_fifo_whose_writer_never_stops_is_refused_at_the_bound() {
    let dir = scratch("fifo");
    let out = dir.join("a.json");
    // Valid JSON as far as it goes ('{' and then whitespace): only the bound stops it.
    let fifo = dir.join("config.fifo");
    let mut writer = endless_fifo(&fifo, "{", " ");
    let args = [
        "train",
        "--method",
        "sensor",
        "--episodes",
        "1",
        "--seed",
        "0",
        "--out",
        out.to_str().unwrap(),
        "--config",
        fifo.to_str().unwrap(),
    ];
    let (result, took, peak) = racer_measured(&args, Duration::from_secs(2), &dir);
    let _ = writer.kill();
    let _ = writer.wait();
    one_line(
        &result,
        2,
        "longer than the 67108864 bytes this reads",
        "config FIFO",
    );
    eprintln!("--config FIFO of '{{' and spaces: exit 2 in {took:?}, peak {peak:?} kB");
    if let Some(kb) = peak {
        assert!(kb < PEAK_KB, "peak {kb} kB");
    }
    // Zero bytes: refused at the first one.
    let fifo = dir.join("agent.fifo");
    let mut writer = endless_fifo(&fifo, "", "\\000");
    let args = ["eval", "--agent", fifo.to_str().unwrap()];
    let (result, took, peak) = racer_measured(&args, Duration::from_secs(2), &dir);
    let _ = writer.kill();
    let _ = writer.wait();
    one_line(&result, 2, "not JSON (byte 0 is 0x00)", "agent FIFO");
    eprintln!("--agent FIFO of zero bytes: exit 2 in {took:?}, peak {peak:?} kB");
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn outputs_that_cannot_be_written_are_refused_before_training() {
    let dir = scratch("outputs");
    let good = dir.join("a.json");
    let good = good.to_str().unwrap();
    let folder = dir.join("sub");
    std::fs::create_dir(&folder).unwrap();
    let folder = folder.to_str().unwrap();
    let slash = format!("{good}/");
    let same = format!("{folder}/../a.json");
    // A run this long would be seen: every case must be refused before its first episode.
    let train = [
        "train",
        "--method",
        "sensor",
        "--episodes",
        "1000000",
        "--seed",
        "0",
    ];
    let cases: [(&[&str], &str); 9] = [
        (&["--out", ""], "--out '': the path is empty"),
        (&["--out", &slash], "ends in '/'"),
        (&["--out", folder], "is a folder"),
        (&["--out", "/dev/null"], "not a regular file"),
        (
            &["--out", "/sys/racer-hostile.json"],
            "cannot create a file in /sys",
        ),
        (&["--out", good, "--log", ""], "--log '': the path is empty"),
        (&["--out", good, "--log", folder], "--log '"),
        (
            &["--out", good, "--log", &same],
            "--out and --log name the same file",
        ),
        (
            &["--out", good, "--log", &format!("{folder}/missing/l.jsonl")],
            "cannot create",
        ),
    ];
    for (extra, needle) in cases {
        let args = [&train[..], extra].concat();
        let out = racer_within(&args, Duration::from_secs(60));
        let err = one_line(&out, 2, needle, &format!("{extra:?}"));
        assert!(
            !err.contains("episode") && !err.contains("trained"),
            "{err}"
        );
        assert!(out.stdout.is_empty());
        // Nothing was written: no agent, no log, no temporary file.
        assert!(
            std::fs::read_dir(&dir).unwrap().count() == 1,
            "{extra:?}: a stray file"
        );
        assert!(
            std::fs::read_dir(folder).unwrap().count() == 0,
            "{extra:?}: a stray file"
        );
    }
    // `racer plot` checks its --out before reading any log, and refuses one over a log.
    let log = dir.join("run.jsonl");
    std::fs::write(&log, "{\"episode\":0}\n").unwrap();
    let log = log.to_str().unwrap();
    let out = racer_within(
        &["plot", "--logs", log, "--out", folder],
        Duration::from_secs(60),
    );
    one_line(&out, 2, "--out '", "plot --out folder");
    let out = racer_within(
        &["plot", "--logs", log, "--out", log],
        Duration::from_secs(60),
    );
    one_line(
        &out,
        2,
        "--out and --logs name the same file",
        "plot over its log",
    );
    assert_eq!(std::fs::read_to_string(log).unwrap(), "{\"episode\":0}\n");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn arguments_that_are_not_utf8_are_one_line_with_exit_2() {
    for args in [
        vec![&b"track"[..], b"--seed", b"\xff"],
        vec![b"\xff"],
        vec![b"train", b"--out", b"a\xfe.json"],
    ] {
        let out = Command::new(RACER)
            .args(args.iter().map(|a| std::ffi::OsStr::from_bytes(a)))
            .stdin(Stdio::null())
            .output()
            .unwrap();
        one_line(&out, 2, "is not UTF-8 text", &format!("{args:?}"));
    }
}

#[test]
fn racer_alone_prints_a_short_usage_naming_the_full_help() {
    let out = racer_within(&[], Duration::from_secs(60));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.lines().count() <= 5, "{err}");
    assert!(err.contains("racer --help"), "{err}");
    assert!(err.contains("train"), "{err}");
}

#[test]
fn a_closed_standard_output_is_an_error_and_a_gone_reader_is_not() {
    for command in ["track --seed 1", "--version"] {
        let out = Command::new("sh")
            .arg("-c")
            .arg(format!(r#"exec "$0" {command} >&-"#))
            .arg(RACER)
            .stdin(Stdio::null())
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        one_line(&out, 1, "standard output is closed", command);
    }
    // Standard output on /dev/null, opened for reading and writing as a closed one is replaced,
    // is an open output.
    let out = Command::new("sh")
        .arg("-c")
        .arg(r#"exec "$0" track --seed 1 1<>/dev/null"#)
        .arg(RACER)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // A reader that goes away at once: quiet, exit 0.
    let out = Command::new("sh")
        .arg("-c")
        .arg(r#""$0" track --seed 1 | true"#)
        .arg(RACER)
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    assert!(out.status.success() && out.stderr.is_empty(), "{out:?}");
}

/// An agent file trained here (one short episode) in `dir`.
fn trained_agent(dir: &Path) -> serde_json::Value {
    let path = dir.join("agent.json");
    let out = racer_within(
        &[
            "train",
            "--method",
            "sensor",
            "--episodes",
            "1",
            "--seed",
            "0",
            "--out",
            path.to_str().unwrap(),
        ],
        Duration::from_secs(120),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn an_agent_file_with_wrong_content_is_input_with_exit_2() {
    let dir = scratch("agent");
    let agent = trained_agent(&dir);
    let layer = "/weights/actor/net/layers/0/weights";
    let mut infinite = agent.clone();
    infinite.pointer_mut(layer).unwrap()[0] = serde_json::json!(1e39);
    let mut short = agent.clone();
    short
        .pointer_mut(layer)
        .unwrap()
        .as_array_mut()
        .unwrap()
        .pop();
    let mut features = agent.clone();
    features["config"]["features"] = serde_json::json!("track");
    for (name, file, needle) in [
        ("infinite", infinite, "NaN or infinite"),
        ("short", short, "expected 448 weights"),
        ("features", features, "--agent"),
    ] {
        let path = dir.join(format!("{name}.json"));
        std::fs::write(&path, file.to_string()).unwrap();
        let path = path.to_str().unwrap();
        let eval = racer_within(
            &["eval", "--agent", path, "--episodes", "1"],
            Duration::from_secs(60),
        );
        one_line(&eval, 2, needle, &format!("eval {name}"));
        let out = dir.join("next.json");
        let init = racer_within(
            &[
                "train",
                "--method",
                "sensor",
                "--episodes",
                "2",
                "--seed",
                "0",
                "--init",
                path,
                "--out",
                out.to_str().unwrap(),
            ],
            Duration::from_secs(60),
        );
        one_line(&init, 2, "--init", &format!("init {name}"));
        assert!(!out.exists());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn whole_number_options_are_read_exactly() {
    let dir = scratch("integers");
    let out = dir.join("a.json");
    let out = out.to_str().unwrap();
    let train = ["train", "--method", "sensor", "--out", out];
    let refused: [(&[&str], &str); 8] = [
        (
            &["--episodes", "1", "--seed", "9007199254740993"],
            "--seed must be a whole number from 0 to 9007199254740991, got 9007199254740993",
        ),
        (
            &["--episodes", "1", "--seed", "9007199254740992"],
            "--seed must be a whole number from 0 to 9007199254740991",
        ),
        (
            &["--episodes", "1000001", "--seed", "0"],
            "--episodes must be a whole number from 1 to 1000000, got 1000001",
        ),
        (
            &["--episodes", "2.0", "--seed", "0"],
            "--episodes must be a whole number",
        ),
        (
            &["--episodes", "1e3", "--seed", "0"],
            "--episodes must be a whole number",
        ),
        (
            &["--episodes", "1", "--seed", "0", "--batch-size", "4097"],
            "--batch-size must be a whole number from 1 to 4096",
        ),
        (
            &[
                "--episodes",
                "1",
                "--seed",
                "0",
                "--track-seed",
                "18446744073709551616",
            ],
            "--track-seed must be a whole number",
        ),
        (
            &["--episodes", "1", "--seed", "-1"],
            "--seed must be a whole number from 0",
        ),
    ];
    for (extra, needle) in refused {
        let args = [&train[..], extra].concat();
        one_line(
            &racer_within(&args, Duration::from_secs(60)),
            2,
            needle,
            &format!("{extra:?}"),
        );
    }
    for (args, needle) in [
        (
            vec!["track", "--seed", "18446744073709551616"],
            "--seed must be a whole number from 0 to 18446744073709551615",
        ),
        (
            vec!["rollout", "--seed", "1.5"],
            "--seed must be a whole number",
        ),
        (
            vec!["eval", "--agent", out, "--episodes", "4294967296"],
            "--episodes must be a whole number from 1 to 4294967295",
        ),
        (
            vec!["eval", "--agent", out, "--seed", "9223372036854775808"],
            "--seed must be a whole number from 0 to 9223372036854775807",
        ),
    ] {
        one_line(
            &racer_within(&args, Duration::from_secs(60)),
            2,
            needle,
            &args.join(" "),
        );
    }
    // The largest seed is recorded exactly, and so is the largest track seed.
    let ok = racer_within(
        &[
            &train[..],
            &["--episodes", "1", "--seed", "9007199254740991"],
        ]
        .concat(),
        Duration::from_secs(120),
    );
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap();
    assert_eq!(file["config"]["seed"].as_u64(), Some(9_007_199_254_740_991));
    let track = racer_within(
        &["track", "--seed", "18446744073709551615"],
        Duration::from_secs(60),
    );
    assert!(
        track.status.success(),
        "{}",
        String::from_utf8_lossy(&track.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&track.stdout).unwrap();
    assert_eq!(v["seed"].as_u64(), Some(u64::MAX));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Bytes that look like the start of JSON, or not: whitespace, JSON's first bytes, zero bytes,
/// bytes that are not UTF-8.
fn content() -> impl Strategy<Value = Vec<u8>> {
    let byte = prop_oneof![
        Just(b' '),
        Just(b'\n'),
        Just(b'{'),
        Just(b'['),
        Just(b'"'),
        Just(b'1'),
        Just(0u8),
        Just(0xffu8),
        Just(b'x'),
        any::<u8>(),
    ];
    proptest::collection::vec(byte, 0..200)
}

/// What [`read_bounded_from`] must answer for `bytes` under `limit`, worked out directly.
fn expected(bytes: &[u8], limit: u64, content: Content) -> &'static str {
    let first = bytes
        .iter()
        .position(|b| !matches!(b, b' ' | b'\t' | b'\n' | b'\r'));
    let json_start = |b: u8| {
        matches!(
            b,
            b'{' | b'[' | b'"' | b'-' | b'0'..=b'9' | b't' | b'f' | b'n'
        )
    };
    match first {
        // The first byte that is not whitespace is refused within the bound: it is read in
        // the same chunk as everything before it, and the bound is checked after.
        Some(i) if content == Content::Json && !json_start(bytes[i]) && (i as u64) <= limit => {
            "not json"
        }
        _ if bytes.len() as u64 > limit => "too long",
        _ if std::str::from_utf8(bytes).is_err() => "not utf-8",
        _ => "ok",
    }
}

/// A reader that gives its bytes a few at a time, as a pipe may.
struct Trickle<'a>(&'a [u8], usize);

impl std::io::Read for Trickle<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.0.len().min(buf.len()).min(self.1);
        buf[..n].copy_from_slice(&self.0[..n]);
        self.0 = &self.0[n..];
        Ok(n)
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn a_bounded_read_gives_the_content_or_one_refusal(
        bytes in content(),
        limit in 0u64..250,
        json in any::<bool>(),
        step in 1usize..300,
    ) {
        let content = if json { Content::Json } else { Content::Text };
        let want = expected(&bytes, limit, content);
        let got = read_bounded_from(Trickle(&bytes, step), limit, content);
        match (&got, want) {
            (Ok(text), "ok") => prop_assert_eq!(text.as_bytes(), &bytes[..]),
            (Err(ReadError::TooLong { limit: l }), "too long") => prop_assert_eq!(*l, limit),
            (Err(ReadError::NotUtf8 { .. }), "not utf-8") => {}
            (Err(ReadError::NotJson { .. }), "not json") => {}
            _ => prop_assert!(false, "{:?} for {:?} (limit {limit}, {content:?}): {:?}", want, bytes, got),
        }
        if let Err(e) = &got {
            let msg = e.to_string();
            prop_assert!(!msg.contains('\n') && msg.len() < 100, "{msg}");
        }
    }
}

/// Pieces of an output path under a scratch folder that holds a file `f`, a folder `d` and a
/// symbolic link `l` to the file.
fn path_piece() -> impl Strategy<Value = &'static str> {
    prop_oneof![
        Just("f"),
        Just("d"),
        Just("l"),
        Just("new.json"),
        Just("missing"),
        Just("."),
        Just(".."),
        Just(""),
        Just("/"),
    ]
}

/// Every file, folder and link under `dir`, recursively.
fn tree(dir: &Path) -> Vec<PathBuf> {
    let mut all = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if std::fs::symlink_metadata(&p).unwrap().is_dir() {
            all.extend(tree(&p));
        }
        all.push(p);
    }
    all.sort();
    all
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn an_output_path_is_accepted_only_where_a_file_can_go_and_nothing_is_left(
        pieces in proptest::collection::vec(path_piece(), 0..5),
    ) {
        use std::sync::OnceLock;
        // Four levels deep, so that the '..'s stay inside the scratch folder; each level holds
        // the file, the folder and the link.
        static ROOT: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
        let (root, dir) = ROOT.get_or_init(|| {
            let root = scratch("paths");
            let mut dir = root.clone();
            for level in 0..5 {
                if level > 0 {
                    dir = dir.join("d");
                }
                std::fs::create_dir_all(dir.join("d")).unwrap();
                std::fs::write(dir.join("f"), "file").unwrap();
                std::os::unix::fs::symlink(dir.join("f"), dir.join("l")).unwrap();
            }
            (root, dir)
        });
        let text = format!("{}/{}", dir.display(), pieces.join("/"));
        let path = Path::new(&text);
        let before = tree(root);
        let result = check_writable(path);
        prop_assert_eq!(&before, &tree(root), "a stray file for {}", text);
        prop_assert_eq!(std::fs::read_to_string(dir.join("f")).unwrap(), "file");
        let names_folder = text.ends_with('/') || text.ends_with("/.") || text.ends_with("/..")
            || path.is_dir();
        prop_assert!(!(names_folder && result.is_ok()), "{} accepted", text);
        if result.is_ok() {
            // Accepted: the folder exists and the name is a file or free.
            prop_assert!(path.parent().unwrap().is_dir(), "{}", text);
            prop_assert!(!path.exists() || path.is_file(), "{}", text);
            prop_assert!(same_target(path, path));
        } else {
            // Refused: the name is a folder, or its folder is missing or is not a folder.
            let file_in_a_folder = path.parent().is_some_and(Path::is_dir)
                && (!path.exists() || path.is_file());
            prop_assert!(names_folder || !file_in_a_folder, "{} refused: {:?}", text, result);
        }
        if let Err(e) = &result {
            let msg = e.to_string();
            prop_assert!(!msg.contains('\n') && !msg.is_empty(), "{msg}");
        }
    }
}
