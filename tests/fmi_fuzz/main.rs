//! A stateful fuzzer of both FMUs through the C ABI: random call sequences checked against
//! an oracle built from the FMI 2.0 Co-Simulation state table (transcribed from the
//! standard, §4.2.4: [`state_table::STANDARD_TABLE`]), the calling-sequence rule of
//! docs/robustness.md and the FMUs' variable tables. See docs/fuzzing.md.
//!
//! Environment: `CSIFOC_FUZZ_SEED` (default [`DEFAULT_SEED`]), `CSIFOC_FUZZ_SEQUENCES`
//! (default [`DEFAULT_SEQUENCES`]), `CSIFOC_FUZZ_SECONDS` (run until that many seconds have
//! passed), `CSIFOC_FUZZ_ONLY` (replay one sequence index), `CSIFOC_FUZZ_TRACE=1` (print every
//! call before it is made, to find the call of a crash), `CSIFOC_FUZZ_CALL_LIMIT_MS` (hang
//! limit per call, default 2000), `CSIFOC_FUZZ_TOLERATE` (finding classes to count instead of
//! failing on, comma-separated), `CSIFOC_FUZZ_HEAVY=1` (legal steps up to the FMUs' own work
//! bound).
//!
//! Modules, each using only those before it (this root declares them, reads the
//! environment and prints the summary; none of them uses it): `state_table` (the oracle's
//! rules), `fmus` (the FMUs under test), `oracle` (what the oracle knows), `stats` (options
//! and counts), `random` (random values), `world` (one call sequence, its calls in its own
//! modules); all may use `common`.

// A test of the FMUs through their C ABI: it calls the raw `fmi2*` functions (with bad
// arguments on purpose), which is `unsafe` by nature; each block says what it passes.
#![allow(unsafe_code)]

#[path = "../common/mod.rs"]
mod common;
mod fmus;
mod oracle;
mod random;
mod state_table;
mod stats;
mod world;

use std::time::{Duration, Instant};

use crate::fmus::{Def, Which};
use crate::state_table::FSM_ALL;
use crate::stats::{Opts, Stats};
use crate::world::World;

const DEFAULT_SEED: u64 = 0x00c5_1f0c_f022_2026;
const DEFAULT_SEQUENCES: u64 = 20_000;

fn env_u64(name: &str) -> Option<u64> {
    std::env::var(name).ok().map(|v| {
        let v = v.trim();
        let parsed = match v.strip_prefix("0x") {
            Some(hex) => u64::from_str_radix(hex, 16),
            None => v.parse(),
        };
        parsed.unwrap_or_else(|_| panic!("{name} = {v:?} is not a number"))
    })
}

#[test]
fn random_call_sequences_follow_the_fmi2_state_table() {
    let seed = env_u64("CSIFOC_FUZZ_SEED").unwrap_or(DEFAULT_SEED);
    let seconds = env_u64("CSIFOC_FUZZ_SECONDS");
    let sequences =
        env_u64("CSIFOC_FUZZ_SEQUENCES").unwrap_or(if seconds.is_some() { u64::MAX } else { DEFAULT_SEQUENCES });
    let only = env_u64("CSIFOC_FUZZ_ONLY");
    let tolerate = std::env::var("CSIFOC_FUZZ_TOLERATE")
        .unwrap_or_default()
        .split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect();
    let opts = Opts {
        live_trace: std::env::var_os("CSIFOC_FUZZ_TRACE").is_some(),
        limit: Duration::from_millis(env_u64("CSIFOC_FUZZ_CALL_LIMIT_MS").unwrap_or(2000)),
        tolerate,
    };
    let defs = [Def::load(Which::Plant), Def::load(Which::Controller)];
    let mut stats = Stats::default();
    let started = Instant::now();
    let deadline = seconds.map(|s| started + Duration::from_secs(s));
    let range = match only {
        Some(i) => i..i + 1,
        None => 0..sequences,
    };
    let what = match (only, seconds) {
        (Some(i), _) => format!("sequence {i} only"),
        (None, Some(s)) => format!("for {s} s"),
        (None, None) => format!("{sequences} sequences"),
    };
    eprintln!("FMI fuzzer: seed {seed} ({seed:#x}), {what}");
    let mut last_report = Instant::now();
    for index in range {
        if deadline.is_some_and(|d| Instant::now() >= d) {
            break;
        }
        World::new(&defs, &opts, seed, index, &mut stats).run();
        stats.sequences += 1;
        if last_report.elapsed() > Duration::from_secs(60) {
            last_report = Instant::now();
            let s = started.elapsed().as_secs_f64();
            eprintln!("FMI fuzzer: {} sequences, {} calls, {s:.0} s", stats.sequences, stats.calls);
        }
    }
    let secs = started.elapsed().as_secs_f64();
    eprintln!(
        "FMI fuzzer: seed {seed}: {} sequences, {} calls in {secs:.1} s ({:.0} calls/s); statuses OK {} / Warning {} \
         / Discard {} / Error {}; {} steps failed in the model; {} forged states accepted; {} replays; {} resets \
         compared; slowest call {:?}: {}",
        stats.sequences,
        stats.calls,
        stats.calls as f64 / secs,
        stats.statuses[0],
        stats.statuses[1],
        stats.statuses[2],
        stats.statuses[3],
        stats.step_errors,
        stats.forged_accepted,
        stats.replays,
        stats.resets_checked,
        stats.max_call,
        stats.max_call_what
    );
    eprintln!("FMI fuzzer: checked calls by state {FSM_ALL:?}: {:?}", stats.by_state);
    for (kind, n) in &stats.note_counts {
        eprintln!("FMI fuzzer: note {kind}: {n} times");
    }
    for (kind, msg) in &stats.notes {
        eprintln!("  {kind}: {msg}");
    }
}
