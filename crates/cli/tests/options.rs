//! Random option values never crash or hang the commands people type numbers into: each run
//! ends within a time limit and a memory limit, by a result or by a usage error, never by a
//! panic (exit 101) or a signal. The values mix what breaks parsers (NaN, infinities, huge and
//! tiny magnitudes, negative counts, words) with small valid ones, so that the runs that pass
//! validation stay short enough to finish.

use std::io::Write as _;
use std::os::unix::process::CommandExt as _;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::test_runner::Config;

const MODEL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models");

/// Wall time a run may take before it counts as a hang: the accepted runs here take a few
/// seconds at most on 2 cores.
const TIME_LIMIT: Duration = Duration::from_secs(60);

/// Address space a run may use (the CLI's own needs are ~200 MB; the rest is thread stacks).
const MEMORY_LIMIT: u64 = 4 << 30;

/// A number as a user might type it, or something that is not one.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec![
            "0",
            "-0",
            "-1",
            "1",
            "NaN",
            "nan",
            "inf",
            "-inf",
            "1e308",
            "-1e308",
            "1e-308",
            "5e-324",
            "18446744073709551616",
            "9999999999",
            "",
            "abc",
            "0x10",
            "1,5",
        ])
        .prop_map(str::to_string),
        (-100.0f64..100.0).prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| v.to_string()),
        any::<i64>().prop_map(|v| v.to_string()),
    ]
}

/// A count or size whose valid values cost time in proportion: hostile, or small and valid.
fn cost(small: std::ops::Range<u32>) -> impl Strategy<Value = String> {
    prop_oneof![number(), small.prop_map(|v| v.to_string())]
}

/// Runs the CLI under the limits, with `stdin` on its standard input, and checks how it ended.
fn ends_cleanly(args: &[String], stdin: &[u8]) -> Result<(), TestCaseError> {
    let mut command = Command::new(env!("CARGO_BIN_EXE_glidewright"));
    command.args(args).stdin(Stdio::piped()).stdout(Stdio::null()).stderr(Stdio::piped());
    // SAFETY: setrlimit is async-signal-safe, and nothing else runs between fork and exec.
    unsafe {
        command.pre_exec(|| {
            let limit = libc::rlimit { rlim_cur: MEMORY_LIMIT, rlim_max: MEMORY_LIMIT };
            if libc::setrlimit(libc::RLIMIT_AS, &limit) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let mut child = command.spawn().expect("the CLI starts");
    let mut input = child.stdin.take().expect("stdin");
    // A command that does not read its input may exit first: a broken pipe is fine.
    let _ = input.write_all(stdin);
    drop(input);
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("waits") {
            break status;
        }
        if started.elapsed() > TIME_LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            return Err(TestCaseError::fail(format!("{args:?} ran past {TIME_LIMIT:?}")));
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let stderr = child.stderr.take().map(std::io::read_to_string).transpose().expect("stderr").unwrap_or_default();
    prop_assert!(status.code().is_some(), "{args:?} ended by a signal ({status}): {stderr}");
    prop_assert!(status.code() != Some(101), "{args:?} panicked: {stderr}");
    prop_assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    Ok(())
}

fn config() -> Config {
    Config { cases: 24, max_shrink_iters: 32, failure_persistence: None, ..Config::default() }
}

fn strings(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn optimize_ends_cleanly(
        aoa in number(), population in cost(2..12), restarts in cost(0..3), evals in cost(1..400),
        sigma0 in number(), tol in number(), caution in number(), seed in number(),
    ) {
        let mut args = strings(&["optimize", "--model", MODEL, "--aoa", &aoa, "--population", &population]);
        args.extend(strings(&["--restarts", &restarts, "--evals", &evals, "--sigma0", &sigma0]));
        args.extend(strings(&["--tol-ld", &tol, "--caution", &caution, "--seed", &seed]));
        ends_cleanly(&args, b"")?;
    }

    #[test]
    fn sweep_ends_cleanly(lo in number(), hi in number(), step in number(), evals in cost(1..200)) {
        let grid = format!("{lo}:{hi}:{step}");
        let args = strings(&["sweep", "--model", MODEL, "--aoa", &grid, "--evals", &evals, "--restarts", "0"]);
        ends_cleanly(&args, b"")?;
    }

    #[test]
    fn simulate_ends_cleanly(
        aoa in number(), duration in cost(1..120), dt in number(), interval in number(), net in number(),
        efficiency in number(), depth in number(), cycles in cost(1..3),
    ) {
        let mut args = strings(&["simulate", "--hydro", "graver", "--aoa", &aoa, "--duration", &duration, "--dt", &dt]);
        args.extend(strings(&["--sample-interval", &interval, "--net-weight", &net, "--pump-efficiency", &efficiency]));
        if depth.len() % 2 == 0 {
            args.extend(strings(&["--dive-depth", &depth, "--cycles", &cycles]));
        }
        ends_cleanly(&args, b"")?;
    }

    #[test]
    fn eval_ends_cleanly(values in prop::collection::vec(number(), 0..80), aoa in number(), raw in any::<Vec<u8>>()) {
        // A well-formed line with hostile numbers (most are not JSON numbers at all), then raw bytes.
        let line = format!("{{\"params\": [{}], \"aoa_deg\": {aoa}}}\n", values.join(","));
        let mut stdin = line.into_bytes();
        stdin.extend(raw);
        stdin.push(b'\n');
        ends_cleanly(&strings(&["eval", "--model", MODEL]), &stdin)?;
    }
}
