//! The seeded random suite: FMI 2.0 call sequences with hostile values against every FMU
//! (the seed modulo 4 picks the plant, the controller, the Trajectory source or the
//! WrenchSource), each case in a child process (this test binary re-run with `FUZZ_CHILD`),
//! under the rules of `amfmu_fuzz::sequence`. A failing case is shrunk to a minimal call
//! sequence.
//!
//! CI runs a slice (`FUZZ_CASES`, default 200); the long run is
//! `FUZZ_CASES=10000 cargo test --release -p amfmu-fuzz --test random_sequences -- --nocapture`
//! (`FUZZ_SEED` shifts the seeds).

use amfmu_fuzz::models::{self, MODELS};
use amfmu_fuzz::sequence::{case_calls, Call};
use std::process::Command;
use std::time::{Duration, Instant};

const CALL_BOUND: Duration = Duration::from_secs(1);
const CASE_LIMIT: Duration = Duration::from_secs(30);

/// In the child: run one case (`FUZZ_CHILD=seed`, optional `FUZZ_KEEP` = the call indices
/// kept while shrinking), report on stdout, exit 0 when every rule held.
fn child(seed: u64) -> ! {
    let calls = case_calls(seed);
    let keep: Option<Vec<usize>> = std::env::var("FUZZ_KEEP").ok().map(|s| s.split(',').filter_map(|x| x.parse().ok()).collect());
    let keep_fn = |k: usize| keep.as_ref().is_none_or(|v| v.contains(&k));
    let r = models::run(seed as usize % MODELS.len(), &calls, &keep_fn, CALL_BOUND);
    match r {
        Ok(()) => std::process::exit(0),
        Err(e) => {
            if let Ok(path) = std::env::var("FUZZ_OUT") {
                let _ = std::fs::write(path, &e);
            }
            std::process::exit(3)
        }
    }
}

/// Runs one case in a child process; `Err` with what went wrong.
fn run_child(seed: u64, keep: Option<&[usize]>) -> Result<(), String> {
    let exe = std::env::current_exe().unwrap();
    let mut cmd = Command::new(exe);
    let out_file = std::env::temp_dir().join(format!("amfmu-fuzz-{}-{seed}.txt", std::process::id()));
    let _ = std::fs::remove_file(&out_file);
    cmd.args(["--exact", "fuzz_child", "--nocapture", "--test-threads", "1"])
        .env("FUZZ_CHILD", seed.to_string())
        .env("FUZZ_OUT", &out_file);
    if let Some(k) = keep {
        cmd.env("FUZZ_KEEP", k.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(","));
    }
    let mut ch = cmd.stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null()).spawn().unwrap();
    let t0 = Instant::now();
    loop {
        if let Some(st) = ch.try_wait().unwrap() {
            let msg = std::fs::read_to_string(&out_file).unwrap_or_default();
            let _ = std::fs::remove_file(&out_file);
            return match st.code() {
                Some(0) => Ok(()),
                Some(3) => Err(msg),
                code => Err(format!("crash: exit {code:?} (a signal if None)")),
            };
        }
        if t0.elapsed() > CASE_LIMIT {
            let _ = ch.kill();
            return Err(format!("hang: the case ran past {CASE_LIMIT:?}"));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// The child's entry point (a no-op unless `FUZZ_CHILD` is set).
#[test]
fn fuzz_child() {
    if let Ok(s) = std::env::var("FUZZ_CHILD") {
        child(s.parse().unwrap());
    }
}

#[test]
fn random_call_sequences_break_no_rule() {
    if std::env::var("FUZZ_CHILD").is_ok() {
        return;
    }
    let cases: u64 = std::env::var("FUZZ_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(200);
    let base: u64 = std::env::var("FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(0);
    let mut failures = Vec::new();
    let mut calls = 0usize;
    for seed in base..base + cases {
        calls += case_calls(seed).len();
        if let Err(e) = run_child(seed, None) {
            // shrink: drop calls one at a time while the case still fails
            let n = case_calls(seed).len();
            let mut keep: Vec<usize> = (0..n).collect();
            let mut i = 0;
            while i < keep.len() {
                let mut trial = keep.clone();
                trial.remove(i);
                if run_child(seed, Some(&trial)).is_err() {
                    keep = trial;
                } else {
                    i += 1;
                }
            }
            let minimal: Vec<Call> = keep.iter().map(|&k| case_calls(seed)[k]).collect();
            failures.push(format!("seed {seed}: {e}\n  minimal sequence ({} calls): {minimal:?}", minimal.len()));
        }
    }
    println!("fuzz: {cases} cases (seeds {base}..{}), {calls} calls, {} failures", base + cases, failures.len());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
